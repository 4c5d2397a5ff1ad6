#!/usr/bin/python3
"""Issue 29's deliberate misfits and their clean controls over noise seeds, through calibrate_bag.

What calibrate_bag makes of each: refused, or written, under which verdict, how far from the sim truth.

    bench/fit_check_study.py [--scenarios a,b,...] [--seeds N] [--first-seed S] [--workdir DIR]
                             [--threads T] [--keep-bags] [--accept-misfit]

For each scenario and seed: scripts/make_sim_bag.py renders the bag (--seed N --quiet, the scenario's
world, plan and faults; make_sim_bag --help says what each fault does) with its truth file, then
`rosrun turntable_calibration calibrate_bag --bag B --config C --output D --no-report` solves it.
Recorded: the exit code, whether D/calibration.yaml or D/calibration_failed.yaml was written, the
images each camera used (the `used` column of calibrate_bag's summary table), the core's fit check
(its first `ERROR: the fit fails` line and the cause in it, or the `WARNING: MISFIT` lines of a result
written with solver.accept_misfit), the `VERDICT:` line, for a written result the cam0 -> cam1 error
against the sim truth (arcsec, mm and the largest per-axis |error| / reported 1-sigma,
calibration_validation.sim_truth's comparison), each camera's model and reprojection RMS, and
calibration.yaml's `model_choices` when it has them. Prints one line per run and a table per
scenario; writes every record to WORKDIR/records_*.json.

Scenarios:
  fisheye_auto              config/sim_world_wide_fisheye.yaml (the paper's cam0 beside a 157° fisheye
                            turned 50°), camera_info without K, config/solver_wide_fisheye.yaml
                            (model: auto for both). A grid per camera (WIDE_GRID), each around the
                            camera's own centred pose on config/rig_wide_fisheye.yaml (sweep_planner's
                            centred_pose): cam0 7x5 at the rig's 6° step; cam1 7x5 at 13.5° outer x 13°
                            inner (outer -88.5..-7.5°, inner ±26°, inside the driver's soft limits), whose
                            corners reach ~634 px from the fisheye's centre (35 of 35 detected, seeds 1 and 2),
                            short of its image corners (822 px) as in issue 29 (629 px). The rig's own
                            coverage plan models the fisheye as a pinhole and reaches only ~363 px. Its
                            poses go to `rosrun rig_sim make_sim_bag --poses` directly.
  fisheye_forced_plumb_bob  the same, cam1 forced to model: plumb_bob (a copy of the config in the run's folder)
  board_moved               config/sim_world.yaml, paper plan (cam0's 16 images, then cam1's), the board
                            shifted 5 mm along its x axis from image 8 of the bag on (after cam0's 8th image)
  camera_knocked            the same sweep, cam0 rotated by 360" (0.1°) about its x axis from its image 8
                            on (half-way through its images: the paper plan has one segment per camera)
  encoder_scale             the same sweep, the outer encoder reading 1 % large (make_sim_bag
                            --encoder-scale outer:0.01); config/solver.yaml as is (scale not estimated)
  clean_paper               the paper sweep, config/solver.yaml
  clean_coverage            the coverage plan of config/rig_nominal.yaml, every 8th pose (as
                            bench/seed_study.py --every 8), config/solver.yaml
  clean_planned             the planner's best 32 poses (make_sim_bag.py --plan planned --max-poses 32)
  clean_charuco_near        config/sim_world_charuco.yaml: the paper sweep on the checkerboard, then 2x2
                            poses per camera at 1.5° around each camera's centred pose on its near A0
                            ChArUco placement near_charuco (scripts/sim_rig.py --board charuco's segment,
                            planned here with sweep_planner on the nominal rig with that placement at
                            0.5 m); config/solver.yaml with the placement's board keys. Its poses are
                            not a plan make_sim_bag.py makes, so this one renders through
                            `rosrun rig_sim make_sim_bag --poses` directly.

Each run is one of: "refused" (calibrate_bag exits 1 and wrote calibration_failed.yaml; the cause is
the text of the first `ERROR: the fit fails` line after the camera's figures, e.g. "its lens model
does not fit the lens ... try model: equidistant", "its images up to ... disagree ...", "its misfit
grows with the outer angle ..."; a refusal without such a line is a refusal for another reason),
"misfit" (written, with a `WARNING: MISFIT` line: --accept-misfit), or "clean" (written without one;
its verdict may still be NOT TRUSTED for other reasons). On the clean_* controls every refusal and
every misfit warning is a false alarm. --accept-misfit writes `solver: {accept_misfit: true}` into a
copy of every config used. Every run works in its own temporary folder under --workdir (several
studies may share one); its bag is deleted after the solve unless --keep-bags.
"""
import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(ROOT, "config")
MAKE_SIM_BAG = os.path.join(ROOT, "scripts", "make_sim_bag.py")
PY = "/usr/bin/python3"

# The fisheye rig's grid, per camera: (poses along outer, inner) and the steps in degrees (None: the
# rig's lattice step), around the camera's own centred pose. cam1's wide steps bring the board out to
# ~600-650 px from the fisheye's centre (about 60° off its axis), not into its image corners
# (13.5° x 13°: the board's corners at most ~634 px out, every pose's board inside the image by 30 px
# on the true lens; 16° x 14° reached 714 px, touched the image's side edges and went to -96° outer.)
WIDE_GRID = {"cam0": ((7, 5), None), "cam1": ((7, 5), (13.5, 13.0))}
WIDE = dict(world="sim_world_wide_fisheye.yaml", rig="rig_wide_fisheye.yaml", grid=WIDE_GRID,
            config="solver_wide_fisheye.yaml", bag_args=["--camera-info", "zeros"])
PAPER = dict(world="sim_world.yaml", plan="paper", rig="rig_nominal.yaml", config="solver.yaml", bag_args=[])
SCENARIOS = {
    "fisheye_auto": dict(WIDE, fault="none (the right models are available: auto must choose them)"),
    "fisheye_forced_plumb_bob": dict(WIDE, cam_models={"cam1": "plumb_bob"}, fault="plumb_bob forced on the fisheye"),
    "board_moved": dict(PAPER, bag_args=["--move-board", "8:0,0,0,5,0,0"],
                        fault="board +5 mm along its x from bag image 8 (cam0's 9th) on"),
    "camera_knocked": dict(PAPER, bag_args=["--knock-camera", "cam0:8:360,0,0,0,0,0"],
                           fault="cam0 +360\" about its x from its image 8 on"),
    "encoder_scale": dict(PAPER, bag_args=["--encoder-scale", "outer:0.01"],
                          fault="outer encoder reads 1 % large, scale not estimated"),
    "clean_paper": dict(PAPER, fault="none"),
    "clean_coverage": dict(PAPER, plan="coverage", every=8, fault="none"),
    "clean_planned": dict(PAPER, plan="planned", max_poses=32, fault="none"),
    "clean_charuco_near": dict(PAPER, world="sim_world_charuco.yaml", near="near_charuco", fault="none"),
}
FIT_FAILS = "ERROR: the fit fails"
# The core's fit check (fit_check.cpp): "<camera>: residual ... (... % of the noise); <cause>; <cause>".
FIGURES_END = re.compile(r"% of the noise\)(?:; )?")
# Its causes, by their first words, for the table.
CAUSE_KINDS = (("lens", "its lens is not "), ("lens", "its lens model does not fit"),
               ("camera or board moved", "the camera or the board"), ("board moved", "the board moved"),
               ("camera moved", "the camera moved"), ("encoder scale", "encoder's scale is off"),
               ("collateral", "its misfit goes with"), ("turntable model", "its images do not fit the turntable"))


def env():
    e = dict(os.environ)
    e["PATH"] = "/usr/bin:/bin:" + e.get("PATH", "")
    return e


def run(cmd, log):
    """Runs cmd; returns (exit code, its stdout then its stderr, seconds). The two are read apart: in one
    pipe calibrate_bag's unbuffered stderr cuts into a line of its buffered stdout (an ERROR line)."""
    t0 = time.time()
    p = subprocess.run([str(c) for c in cmd], env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    out = p.stdout.decode("utf-8", "replace")
    err = p.stderr.decode("utf-8", "replace")
    out = out + ("" if not out or out.endswith("\n") else "\n") + err
    with open(log, "w") as f:
        f.write(" ".join(str(c) for c in cmd) + "\n" + out)
    return p.returncode, out, time.time() - t0


def solver_config(sc, folder, accept_misfit=False):
    """The scenario's solver config: the file as is, or a copy in `folder` with cameras' models forced,
    the near placement's board added or solver.accept_misfit set."""
    path = os.path.join(CONFIG, sc["config"])
    if not sc.get("cam_models") and not sc.get("near") and not accept_misfit:
        return path
    with open(path) as f:
        doc = yaml.safe_load(f)
    note = []
    if accept_misfit:
        doc["solver"] = dict(doc.get("solver") or {}, accept_misfit=True)
        note.append("solver: {accept_misfit: true}")
    for cam in doc["cameras"]:
        m = sc.get("cam_models", {}).get(cam["name"])
        if m:
            cam["model"] = m
            note.append("%s model: %s" % (cam["name"], m))
    if sc.get("near"):
        with open(os.path.join(CONFIG, sc["world"])) as f:
            world = yaml.safe_load(f)
        board = next(p for p in world["placements"] if p["name"] == sc["near"])
        doc["placements"] = (doc.get("placements") or []) + [
            {k: v for k, v in board.items() if k not in ("T_base_board", "margin")}]
        note.append("placements: + %s (its board keys from %s)" % (sc["near"], sc["world"]))
    out = os.path.join(folder, "solver.yaml")
    with open(out, "w") as f:
        f.write("# %s with %s (bench/fit_check_study.py)\n" % (path, "; ".join(note)))
        yaml.safe_dump(doc, f, sort_keys=False)
    return out


def near_poses(sc, folder, near_distance=0.5, grid=(2, 2), step_deg=1.5):
    """The paper plan on the nominal rig, then grid poses per camera around each camera's centred pose
    on the near placement (the nominal rig with it at near_distance m), written as a make_sim_bag poses
    file. Returns its path."""
    from sweep_planner import planning
    from sweep_planner.rig import load_rig
    rig_path = os.path.join(CONFIG, sc["rig"])
    with open(rig_path) as f:
        doc = yaml.safe_load(f)
    doc["board"]["placements"].append({"name": sc["near"], "distance_m": near_distance})
    near_rig = os.path.join(folder, "rig_near.yaml")
    with open(near_rig, "w") as f:
        yaml.safe_dump(doc, f, sort_keys=False)
    rig = load_rig(near_rig)
    first = rig.placements[0].name
    poses = [(p.camera, p.outer, p.inner, p.segment)
             for p in planning.make_plan(load_rig(rig_path), "paper").poses()]
    placement = next(p for p in rig.placements if p.name == sc["near"])
    step = math.radians(step_deg)
    for cam in rig.cameras:
        bc, ac = planning.centred_pose(rig, cam, placement)
        for i in range(grid[0]):
            for j in range(grid[1]):
                b, a = bc + (i - (grid[0] - 1) / 2.0) * step, ac + (j - (grid[1] - 1) / 2.0) * step
                poses.append((cam, b, a, sc["near"]))
    path = os.path.join(folder, "poses.txt")
    with open(path, "w") as f:
        f.write("# paper plan on %s (segment %s), then %dx%d poses per camera on %s\n"
                % (sc["rig"], first, grid[0], grid[1], sc["near"]))
        for cam, b, a, seg in poses:
            f.write("%s %.12f %.12f %s\n" % (cam, b, a, seg))
    return path


def grid_poses(sc, folder):
    """Per camera of the nominal rig a grid of sc["grid"][camera] = ((n_outer, n_inner), steps_deg or None
    for the rig's lattice step) around the camera's centred pose on the first placement (sweep_planner's
    centred_pose: the core's centredPose), each block serpentine (sweep_planner's serpentine) from where
    the previous one ended, written as a make_sim_bag poses file. Returns its path."""
    from sweep_planner import planning
    from sweep_planner.rig import load_rig
    rig = load_rig(os.path.join(CONFIG, sc["rig"]))
    placement = rig.placements[0]
    poses, here, notes = [], (0.0, 0.0), []
    for cam in rig.cameras:
        (no, ni), steps = sc["grid"][cam]
        so, si = (rig.step, rig.step) if steps is None else (math.radians(steps[0]), math.radians(steps[1]))
        bc, ac = planning.centred_pose(rig, cam, placement)
        block = [(i, j, bc + (i - (no - 1) / 2.0) * so, ac + (j - (ni - 1) / 2.0) * si)
                 for i in range(no) for j in range(ni)]
        for (_, _, b, a) in planning.serpentine(block, here):
            poses.append((cam, b, a, placement.name))
        here = poses[-1][1:3]
        notes.append("%s %dx%d at %.1f° x %.1f° around (%.3f°, %.3f°)" % (
            cam, no, ni, math.degrees(so), math.degrees(si), math.degrees(bc), math.degrees(ac)))
    path = os.path.join(folder, "poses.txt")
    with open(path, "w") as f:
        f.write("# make_sim_bag poses (bench/fit_check_study.py, %s on %s): camera outer_rad inner_rad segment\n"
                % ("; ".join(notes), sc["rig"]))
        for cam, b, a, seg in poses:
            f.write("%s %.12f %.12f %s\n" % (cam, b, a, seg))
    return path


def verdict_of(text):
    lines = [ln for ln in text.splitlines() if ln.startswith("VERDICT:")]
    return lines[-1][len("VERDICT:"):].strip() if lines else ""


def fit_cause(error_line):
    """The cause in an `ERROR: the fit fails ...` (or `WARNING: MISFIT ...`) line: the text after the
    camera's figures; the whole line after its camera's name when the figures' end is not found."""
    m = FIGURES_END.search(error_line)
    if m:
        return error_line[m.end():].strip() or "(no cause named after the figures)"
    return error_line.split(": ", 2)[-1].strip()


def fit_camera(error_line):
    """The camera an `ERROR: the fit fails` / `WARNING: MISFIT` line is about ("?" when not found)."""
    m = re.search(r"(\S+): residual ", error_line)
    return m.group(1) if m else "?"


def cause_kind(cause):
    kinds = [k for k, start in CAUSE_KINDS if start in cause]
    return kinds[0] if kinds else "other"  # the first listed that matches


def used_images(text):
    """{camera: images used} from calibrate_bag's summary table (its `used` column)."""
    lines = text.splitlines()
    out = {}
    for i, ln in enumerate(lines):
        if ln.split()[:1] == ["camera"] and "used" in ln.split():
            col = ln.split().index("used")
            for row in lines[i + 1:]:
                f = row.split()
                if not f or row.startswith("==="):
                    break
                if f[0] in ("1-sigma:",) or len(f) <= col:
                    continue
                try:
                    out[f[0]] = int(f[col])
                except ValueError:
                    pass
            break
    return out


def outcome(rec):
    """refused (exit 1, calibration_failed.yaml; with or without the fit check's cause) / misfit / clean /
    nothing (neither file, or a refusal with another exit code), from a record."""
    if rec["exit_code"] == 1 and rec["refused"]:
        return "refused"
    if rec["written"]:
        return "misfit" if rec["misfit_warnings"] else "clean"
    return "nothing"


def one_run(name, sc, seed, args, compare):
    folder = tempfile.mkdtemp(prefix="%s_s%d_" % (name, seed), dir=args.workdir)
    bag, truth, out = (os.path.join(folder, x) for x in ("sweep.bag", "truth.yaml", "result"))
    rec = {"scenario": name, "seed": seed, "folder": folder, "fault": sc["fault"]}
    common = ["--output", bag, "--truth", truth, "--seed", seed, "--quiet", "--threads", args.threads] + sc["bag_args"]
    if sc.get("near") or sc.get("grid"):
        world = os.path.join(CONFIG, sc["world"])
        poses = near_poses(sc, folder) if sc.get("near") else grid_poses(sc, folder)
        kind = "paper+" + sc["near"] if sc.get("near") else "grid per camera"
        cmd = ["rosrun", "rig_sim", "make_sim_bag", "--world", world, "--poses", poses, "--plan-kind", kind] + common
    else:
        cmd = [PY, MAKE_SIM_BAG, "--plan", sc["plan"], "--rig", os.path.join(CONFIG, sc["rig"]),
               "--world", os.path.join(CONFIG, sc["world"]), "--poses", os.path.join(folder, "poses.txt")] + common
        if sc.get("every"):
            cmd += ["--every", sc["every"]]
        if sc.get("max_poses"):
            cmd += ["--max-poses", sc["max_poses"]]
    code, text, rec["render_s"] = run(cmd, os.path.join(folder, "render.log"))
    if code != 0:
        rec.update(error="make_sim_bag failed (%d): %s" % (code, text.strip().splitlines()[-1:]))
        return rec
    config = solver_config(sc, folder, args.accept_misfit)
    code, text, rec["solve_s"] = run(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", bag, "--config",
                                      config, "--output", out, "--no-report"], os.path.join(folder, "calibrate.log"))
    if not args.keep_bags:
        os.remove(bag)
    rec["exit_code"] = code
    rec["written"] = os.path.isfile(os.path.join(out, "calibration.yaml"))
    rec["refused"] = os.path.isfile(os.path.join(out, "calibration_failed.yaml"))
    rec["verdict"] = verdict_of(text)
    rec["used"] = used_images(text)
    # Why calibrate_bag stopped when it wrote neither file (e.g. a configuration error).
    stops = [ln.strip() for ln in text.splitlines() if ln.startswith("calibrate_bag: ")]
    rec["stopped"] = stops[-1] if stops else (text.strip().splitlines() or [""])[-1]
    fails = [ln for ln in text.splitlines() if ln.startswith(FIT_FAILS)]
    rec["fit_errors"] = fails
    rec["misfit_warnings"] = [ln for ln in text.splitlines() if ln.startswith("WARNING: MISFIT")]
    # Every failing camera's cause, in the order printed.
    rec["fit_causes"] = [(fit_camera(ln), fit_cause(ln)) for ln in fails + rec["misfit_warnings"]]
    # Refused with cause: exit 1, calibration_failed.yaml, and the fit check's ERROR line (its first).
    rec["refused_with_cause"] = "%s: %s" % rec["fit_causes"][0] if code == 1 and rec["refused"] and fails else None
    if rec["misfit_warnings"]:
        rec["misfit_cause"] = "%s: %s" % rec["fit_causes"][0]
    if rec["refused"]:
        with open(os.path.join(out, "calibration_failed.yaml")) as f:
            rec["errors"] = (yaml.safe_load(f) or {}).get("errors") or []
    if rec["written"]:
        cal_path = os.path.join(out, "calibration.yaml")
        with open(cal_path) as f:
            raw = yaml.safe_load(f)
        rec["models"] = {n: c.get("model", c.get("distortion_model")) for n, c in raw["cameras"].items()}
        rec["rms_px"] = {n: c.get("rms_px") for n, c in raw["cameras"].items()}
        if "model_choices" in raw:
            rec["model_choices"] = raw["model_choices"]
        err = compare.compare(compare.load_calibration(cal_path), compare.load_truth(truth))
        for p in err["pairs"]:
            z = np.concatenate([p.get("rot_z", [np.nan] * 3), p.get("trans_z", [np.nan] * 3)])
            rec.setdefault("pairs", []).append({
                "from": p["from"], "to": p["to"], "rot_arcsec": p["rot_arcsec"], "trans_mm": p["trans_mm"],
                "rot_sigma_arcsec": p.get("rot_sigma_arcsec"), "trans_sigma_mm": p.get("trans_sigma_mm"),
                "max_sigmas": float(np.nanmax(z)) if np.isfinite(z).any() else None})
    return rec


def line(rec):
    head = "%-25s seed %3d" % (rec["scenario"], rec["seed"])
    if "error" in rec:
        return head + "  ERROR " + rec["error"]
    what = outcome(rec)
    s = "%s  exit %d %-7s used %s  render %5.1f s solve %5.1f s" % (
        head, rec["exit_code"], what, ",".join("%s=%d" % kv for kv in rec["used"].items()) or "-",
        rec["render_s"], rec["solve_s"])
    others = "".join("  [+ %s: %s]" % (cam, cause_kind(c)) for cam, c in rec["fit_causes"][1:])
    if what == "refused":
        s += "  | cause (%s): %s%s" % (cause_kind(rec["refused_with_cause"]), rec["refused_with_cause"], others) \
            if rec["refused_with_cause"] else "  | refused WITHOUT a fit-check cause"
    if what == "nothing":
        s += "  | %s" % rec["stopped"][:400]
    if rec["written"]:
        s += "  | MISFIT warning: %s" % ("yes (%s): %s%s" % (cause_kind(rec["misfit_cause"]), rec["misfit_cause"],
                                                             others) if rec["misfit_warnings"] else "no")
        s += "  | NOT TRUSTED: %s" % ("yes" if rec["verdict"].startswith("NOT TRUSTED") else "no")
    for p in rec.get("pairs", []):
        s += "  %s->%s %7.1f\" %7.3f mm (1σ %s\" %s mm) max %5.1fσ" % (
            p["from"], p["to"], p["rot_arcsec"], p["trans_mm"],
            "%.1f" % p["rot_sigma_arcsec"] if p["rot_sigma_arcsec"] else "-",
            "%.3f" % p["trans_sigma_mm"] if p["trans_sigma_mm"] else "-",
            p["max_sigmas"] if p["max_sigmas"] is not None else float("nan"))
    if rec.get("models"):
        s += "  models " + ",".join("%s=%s" % kv for kv in rec["models"].items())
    if rec.get("rms_px"):
        s += "  rms " + ",".join("%s=%.3f" % (n, v) for n, v in rec["rms_px"].items() if v is not None) + " px"
    if "model_choices" in rec:
        s += "  model_choices " + json.dumps(rec["model_choices"], default=str)
    v = rec["verdict"] or "(none printed)"
    if what == "refused" and rec["refused_with_cause"] and len(v) > 100:
        v = v[:100] + " ..."  # it repeats the ERROR line
    s += "  | VERDICT: %s" % v
    if rec.get("errors") and not rec.get("refused_with_cause"):
        s += "  | calibration_failed.yaml: " + " / ".join(e[:240] for e in rec["errors"])
    return s


def summary(records):
    rows = ["", "%-25s %5s %7s %7s %6s %11s %6s %12s %21s %8s %8s  %s" % (
        "scenario", "runs", "refused", "misfit", "clean", "NOT TRUSTED", "false", "max σ median",
        "max σ (each written)", "render s", "solve s", "causes (every failing camera)"),
        "%-25s %5s %7s %7s %6s %11s %6s" % ("", "", "", "warning", "", "(written)", "alarms")]
    for name in dict.fromkeys(r["scenario"] for r in records):
        rs = [r for r in records if r["scenario"] == name and "error" not in r]
        bad = sum(1 for r in records if r["scenario"] == name and "error" in r)
        kinds = [outcome(r) for r in rs]
        written = [r for r in rs if r["written"]]
        nt = sum(1 for r in written if r["verdict"].startswith("NOT TRUSTED"))
        causes = {}  # "camera kind" over every failing camera of every run
        for r in rs:
            keys = ["%s %s" % (cam, cause_kind(c)) for cam, c in r["fit_causes"]]
            if outcome(r) == "refused" and not r.get("refused_with_cause"):
                keys = ["(no fit-check cause)"]
            for k in keys:
                causes[k] = causes.get(k, 0) + 1
        zs = [max(p["max_sigmas"] for p in r["pairs"] if p["max_sigmas"] is not None) for r in written
              if r.get("pairs") and any(p["max_sigmas"] is not None for p in r["pairs"])]
        false = str(kinds.count("refused") + kinds.count("misfit")) if name.startswith("clean") else "-"
        other = len(rs) - kinds.count("refused") - kinds.count("misfit") - kinds.count("clean")
        rows.append("%-25s %5d %7d %7d %6d %11d %6s %12s %21s %8.1f %8.1f  %s%s%s" % (
            name, len(rs), kinds.count("refused"), kinds.count("misfit"), kinds.count("clean"), nt, false,
            "%.1f" % float(np.median(zs)) if zs else "-", ",".join("%.1f" % z for z in zs) or "-",
            np.mean([r["render_s"] for r in rs]) if rs else 0, np.mean([r["solve_s"] for r in rs]) if rs else 0,
            ", ".join("%s x%d" % kv for kv in causes.items()) or "-",
            "  (%d not written and not refused)" % other if other else "", "  (%d errors)" % bad if bad else ""))
    rows.append("")
    for name in dict.fromkeys(r["scenario"] for r in records):
        chosen = {}
        for r in records:
            if r["scenario"] == name and r.get("models"):
                for cam, m in r["models"].items():
                    chosen.setdefault(cam, {}).setdefault(m, 0)
                    chosen[cam][m] += 1
        used = {}
        for r in records:
            if r["scenario"] == name and r.get("used"):
                for cam, n in r["used"].items():
                    used.setdefault(cam, []).append(n)
        rows.append("%-25s models of the written results: %s; images used: %s" % (name, "; ".join(
            "%s %s" % (cam, ", ".join("%s x%d" % kv for kv in ms.items())) for cam, ms in chosen.items()) or "-",
            "; ".join("%s %d-%d" % (cam, min(ns), max(ns)) for cam, ns in used.items()) or "-"))
    rows.append("(refused: exit 1 with calibration_failed.yaml; misfit warning: written with WARNING: MISFIT; "
                "clean: written without it; false alarms: refused + misfit on a clean_* control; causes: the fit "
                "check's per failing camera (the first ERROR line's is the run's cause), lens / step / angle trend / "
                "turntable model; max σ: the largest per-axis |error| / "
                "reported 1-sigma of cam0 -> cam1 against the sim truth; render/solve: mean seconds per run)")
    return "\n".join(rows)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0], epilog=__doc__.split("\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenarios", default=",".join(SCENARIOS),
                    help="comma-separated, of: %s (default: all)" % ", ".join(SCENARIOS))
    ap.add_argument("--seeds", type=int, default=10, help="seeds per scenario (default 10)")
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--workdir", default="", help="folder for the runs (default: a new temporary folder)")
    ap.add_argument("--threads", type=int, default=1, help="make_sim_bag's render threads (default 1)")
    ap.add_argument("--keep-bags", action="store_true", help="keep each run's bag")
    ap.add_argument("--accept-misfit", action="store_true",
                    help="write solver: {accept_misfit: true} into (a copy of) every config used: a misfit is "
                         "written with a MISFIT warning instead of refused")
    args = ap.parse_args(argv)
    names = [s for s in args.scenarios.split(",") if s]
    unknown = [s for s in names if s not in SCENARIOS]
    if unknown:
        ap.error("unknown scenario(s) %s (known: %s)" % (", ".join(unknown), ", ".join(SCENARIOS)))
    if args.seeds < 1:
        ap.error("--seeds must be at least 1")
    if args.workdir:
        os.makedirs(args.workdir, exist_ok=True)
    else:
        args.workdir = tempfile.mkdtemp(prefix="fit_check_study_")
    from calibration_validation import sim_truth as compare
    print("fit_check_study: %s, seeds %d..%d, work in %s" % (", ".join(names), args.first_seed,
                                                              args.first_seed + args.seeds - 1, args.workdir),
          flush=True)
    records = []
    for name in names:
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            rec = one_run(name, SCENARIOS[name], seed, args, compare)
            records.append(rec)
            print(line(rec), flush=True)
    print(summary(records))
    # A name of its own: several studies may share the workdir.
    fd, path = tempfile.mkstemp(prefix="records_", suffix=".json", dir=args.workdir)
    with os.fdopen(fd, "w") as f:
        json.dump(records, f, indent=1, default=str)
    print("records: %s" % path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
