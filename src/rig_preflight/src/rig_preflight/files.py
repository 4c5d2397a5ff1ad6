"""preflight.yaml: what the preflight found, its verdict and the configuration it proposes; and its
use (`--use-preflight FILE`): copies of the turntable, solver and rig files with the proposed values.

    preflight:
      format: 1
      created: 2026-12-24T06:00:00Z
      verdict: go | fix this first
      findings: [{item, subject, measured, assumed, verdict, todo, fixed_by_proposal}]
      proposed:                          # only the keys the preflight changes
        turntable: {settle: {dwell_s, tolerance_arcsec, encoder_noise_arcsec}}   config/turntable.yaml
        solver: {pairing: {encoder_noise_arcsec, angle_accuracy_arcsec}}         config/solver.yaml
        rig: {turntable: {encoder_sigma_arcsec}, planning: {corner_sigma_px}}    config/rig_nominal.yaml
      plan: {description, poses, assumed: {...}, measured: {...}}   the plan's predicted 1-sigma
      files: {bag, measured, turntable_config, solver_config, rig}
      measured: {...}                    preflight_measured.yaml's content
"""
import os
import time

import yaml

FORMAT = 1
SECTIONS = ("turntable", "solver", "rig")


class PreflightFileError(RuntimeError):
    """A preflight.yaml that cannot be used; the message names the file and the key."""


def write(path, doc):
    """Atomically (a temporary beside it, then rename)."""
    tmp = "%s.tmp-%d" % (path, os.getpid())
    with open(tmp, "w") as f:
        f.write("# The rig preflight (rosrun rig_preflight preflight; src/rig_preflight/files.py)\n")
        yaml.safe_dump({"preflight": doc}, f, sort_keys=False, width=120)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def document(findings, verdict, proposed, plan, files, measured):
    return {"format": FORMAT, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "verdict": verdict,
            "findings": [f.to_dict() for f in findings], "proposed": proposed, "plan": plan, "files": files,
            "measured": measured}


def read(path):
    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
    except OSError as e:
        raise PreflightFileError("%s: %s" % (path, e.strerror or e))
    except yaml.YAMLError as e:
        raise PreflightFileError("%s: not YAML: %s" % (path, e))
    p = (doc or {}).get("preflight") if isinstance(doc, dict) else None
    if not isinstance(p, dict):
        raise PreflightFileError("%s: no `preflight` mapping: not a preflight.yaml" % path)
    if p.get("format") != FORMAT:
        raise PreflightFileError("%s: preflight.format %r, expected %d" % (path, p.get("format"), FORMAT))
    for key in ("verdict", "findings", "proposed"):
        if key not in p:
            raise PreflightFileError("%s: preflight.%s is missing" % (path, key))
    for s in p["proposed"] or {}:
        if s not in SECTIONS:
            raise PreflightFileError("%s: preflight.proposed.%s: unknown (expected %s)" % (path, s, ", ".join(SECTIONS)))
    return p


class PreflightRefused(RuntimeError):
    """The preflight found what its proposals do not fix: no sweep until it is fixed."""


def usable(path):
    """The preflight.yaml at `path` for --use-preflight: PreflightFileError when it cannot be read,
    PreflightRefused (naming each finding and its fix) while it has findings its proposals do not fix."""
    pre = read(path)
    left = blocking(pre)
    if left:
        raise PreflightRefused("the preflight %s found what its proposals do not fix; fix it and run the preflight "
                               "again:\n%s" % (path, "\n".join("  %s %s: %s" % (f["subject"], f["item"], f["todo"])
                                                               for f in left)))
    return pre


def apply_all(pre, preflight_path, out_dir, turntable, solver, rig):
    """(turntable, solver, rig) configuration paths with the preflight's proposals (copies in out_dir)."""
    return tuple(apply(pre, src, section, out_dir, preflight_path)
                 for src, section in ((turntable, "turntable"), (solver, "solver"), (rig, "rig")))


def blocking(pre):
    """The findings that the proposals do not fix: with any, a sweep must not start."""
    return [f for f in pre["findings"] if f["verdict"] == "fix this first" and not f.get("fixed_by_proposal")]


def absolute_board_files(doc, base):
    """A configuration document (solver configuration, sim world) copied away from its folder `base`:
    its boards' files (`kalibr_target`, relative to that folder) made absolute, in place."""
    for entry in [doc.get("board") or {}] + list(doc.get("placements") or []):
        if isinstance(entry, dict) and isinstance(entry.get("kalibr_target"), str) and \
                not os.path.isabs(entry["kalibr_target"]):
            entry["kalibr_target"] = os.path.join(base, entry["kalibr_target"])


def for_run(path, remeasure):
    """The preflight.yaml for a run on its proposals: a preflight again (`remeasure`) takes it as it is,
    a sweep only while nothing is left that its proposals do not fix (usable)."""
    return read(path) if remeasure else usable(path)


def _merge(doc, changes, where, path=""):
    for k, v in changes.items():
        if isinstance(v, dict):
            if not isinstance(doc.get(k), dict):
                raise PreflightFileError("%s: no mapping %s%s to set the preflight's values in" % (where, path, k))
            _merge(doc[k], v, where, path + k + ".")
        else:
            doc[k] = v


def apply(pre, source, section, out_dir, preflight_path):
    """A copy of the configuration file `source` in out_dir with the proposed values of `section`
    (turntable, solver or rig); `source` itself when the preflight proposes nothing for it.
    Paths inside that are relative to source's folder (kalibr_target) are made absolute."""
    changes = (pre.get("proposed") or {}).get(section)
    if not changes:
        return source
    with open(source) as f:
        doc = yaml.safe_load(f)
    _merge(doc, changes, source)
    absolute_board_files(doc, os.path.dirname(os.path.abspath(source)))
    os.makedirs(out_dir, exist_ok=True)
    name, ext = os.path.splitext(os.path.basename(source))
    # a copy made before (the same proposals): written again in place, not copied twice
    out = os.path.join(out_dir, "%s%s" % (name if name.endswith("_preflight") else name + "_preflight", ext))
    with open(out, "w") as f:
        f.write("# %s with the values the preflight %s proposed: %s\n" % (
            source, preflight_path, ", ".join("%s" % k for k in leaves(changes))))
        yaml.safe_dump(doc, f, sort_keys=False, width=120)
    return out


def leaves(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from leaves(v, prefix + k + ".")
        else:
            yield "%s%s %s" % (prefix, k, v)
