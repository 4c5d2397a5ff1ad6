"""Plan the sweep for accuracy (issue 9): predicted uncertainty before the first capture.

The numbers come from the C++ predictor (turntable_calibration_prediction, run in-process through the core's binding
turntable_calibration_py.predictUncertainty), which runs the calibration core's own covariance on the exact corners a grid would produce with the NOMINAL rig
(config/rig_nominal.yaml: data-sheet intrinsics, rough mounts, the board's rough pose), an assumed
corner noise, and the same visibility rule as the plans here (every inner corner inside the image by
planning.margin_px, board facing the camera, within the soft limits).

    predict_plan(rig, plan)             the 1-sigma a plan would give (core covariance)
    plan_for_accuracy(rig, ...)         the grid that reaches a target with the fewest poses, or the
                                        best within a pose budget; advice when it cannot be met
    format_prediction(pred)             the lines the dry run prints
    write_predicted(path, ...)          predicted.yaml (the report compares it with the result)

Sigmas are per axis; a target holds when the largest axis of every camera pair is within it.
"""
import copy
import json
import math
import os

import numpy as np
import yaml

from .planning import Plan, PlanningError, Pose, Segment, _lattice_candidates, coverage_stats, serpentine

ARCSEC = math.pi / (180.0 * 3600.0)
DEFAULT_CORNER_SIGMA_PX = 0.05


def corner_sigma(rig, given=None):
    """The assumed corner noise: the option given, else the rig's planning.corner_sigma_px (the
    detection's measured noise), else DEFAULT_CORNER_SIGMA_PX."""
    if given is not None:
        return float(given)
    if getattr(rig, "corner_sigma_px", None) is not None:
        return float(rig.corner_sigma_px)
    return DEFAULT_CORNER_SIGMA_PX


class PredictorError(RuntimeError):
    """The predictor is missing or failed; the message says what to do."""


def run_predictor(request):
    """Runs the predictor on a request dict in-process (the calibration core's binding,
    turntable_calibration_py.predictUncertainty: the code of turntable_calibration_prediction's predict_uncertainty);
    returns its JSON answer as a dict."""
    try:
        import turntable_calibration_py as tcp
    except ImportError as e:
        raise PredictorError("the predictor's binding turntable_calibration_py cannot be imported (%s): build it "
                             "(colcon build --packages-up-to turntable_calibration_py) and source the workspace's "
                             "setup.bash" % e)
    try:
        return json.loads(tcp.predictUncertainty(json.dumps(request)))
    except tcp.CalibrationError as e:
        raise PredictorError("the predictor failed: %s" % e)


# ---------------------------------------------------------------------------------------------
# The request


def _flat(T):
    return [float(x) for x in np.asarray(T, dtype=float).reshape(16)]


def rig_request(rig, corner_sigma_px=DEFAULT_CORNER_SIGMA_PX, cameras=None, distortion=None,
                estimate_scales=False):
    """The predictor's rig description from a nominal Rig (planning's model: data-sheet focal length,
    principal point at the centre; `distortion` {camera: [k1, k2, p1, p2, k3]} if known)."""
    names = list(rig.cameras) if cameras is None else list(cameras)
    cams = []
    for n in names:
        c = rig.cameras[n]
        d = (distortion or {}).get(n, [0.0] * 5)
        cams.append({"name": n, "width": c.width, "height": c.height, "fx": c.f_px, "fy": c.f_px,
                     "cx": c.cx, "cy": c.cy, "distortion": [float(x) for x in d],
                     "T_platform_camera": _flat(c.T_platform_camera)})
    pls = [dict(rig.placement_board(p).keys, name=p.name, T_base_board=_flat(p.T_base_board))
           for p in rig.placements]
    return {"cameras": cams, "placements": pls,
            "turntable": {"estimate_non_orthogonality": True, "estimate_axis_offset": True,
                          "estimate_outer_scale": bool(estimate_scales), "estimate_inner_scale": bool(estimate_scales)},
            "shared_board_pose": True, "corner_sigma_px": float(corner_sigma_px),
            "margin_px": float(rig.margin_px), "require_full_board": True,
            "min_corners": int(rig.best.get("min_corners", 8)),
            "encoder_sigma_arcsec": float(getattr(rig, "encoder_sigma_arcsec", 0.0))}


def _pose_dicts(poses):
    return [{"camera": p.camera, "placement": p.segment, "outer": p.outer, "inner": p.inner} for p in poses]


def candidates(rig, cameras=None):
    """Every lattice pose (step, soft limits, full board inside the image by the margin) per
    placement and camera: [(placement, camera, i, j, outer, inner)]."""
    names = list(rig.cameras) if cameras is None else list(cameras)
    out = []
    for pl in rig.placements:
        for cam in names:
            try:
                for (i, j, b, a) in _lattice_candidates(rig, cam, pl):
                    out.append((pl.name, cam, i, j, b, a))
            except PlanningError:
                continue  # this camera never sees this placement
    return out


# ---------------------------------------------------------------------------------------------
# Prediction of a plan


def predict_plan(rig, plan, corner_sigma_px=DEFAULT_CORNER_SIGMA_PX, cameras=None, method="core"):
    """The predicted 1-sigma of a Plan (dict: cameras, camera_to_camera, warnings, errors). A
    continuous plan: predict_continuous."""
    if plan.continuous:
        return predict_continuous(rig, plan, corner_sigma_px, cameras)
    cams = cameras or sorted(set(p.camera for p in plan.poses()), key=list(rig.cameras).index)
    req = {"mode": "predict", "method": method, "rig": rig_request(rig, corner_sigma_px, cams),
           "poses": _pose_dicts(plan.poses())}
    return run_predictor(req)


def moving_pairing_request(rig):
    """The predictor's moving pairing (rig.moving_pairing) from planning.continuous: the joint-state
    rate, the fit window, the exposure, the noise of one joint state."""
    c = rig.continuous
    return {"joint_state_rate_hz": float(c["joint_state_rate_hz"]), "window_s": float(c["moving_window_s"]),
            "exposure_s": float(c["exposure_s"]), "encoder_noise_arcsec": float(c["encoder_noise_arcsec"])}


def predict_continuous(rig, plan, corner_sigma_px=DEFAULT_CORNER_SIGMA_PX, cameras=None, frames=None):
    """The predicted 1-sigma of a continuous plan: the frames the live node will use
    (continuous.used_frames: planning.continuous.detect_fps), each with the angles of its exposure's
    midpoint and their error from the moving pairing's fit (per image the encoder noise through the
    fit's weights, correlated between images whose windows share joint states): the information
    model (the core's Jacobians and covariance at the nominal values) with that correlated angle
    term. `frames` [(pose, exposure start s)] replaces the used frames."""
    from . import continuous
    used = continuous.used_frames(rig, plan) if frames is None else frames
    cams = cameras or sorted(set(p.camera for p, _ in used), key=list(rig.cameras).index)
    rq = rig_request(rig, corner_sigma_px, cams)
    rq["moving_pairing"] = moving_pairing_request(rig)
    poses = [dict(d, time_s=float(t)) for d, (_, t) in zip(_pose_dicts([p for p, _ in used]), used)]
    return run_predictor({"mode": "predict", "method": "information", "rig": rq, "poses": poses})


def _worst(pred):
    pairs = pred.get("camera_to_camera") or []
    if not pairs or not pred.get("usable"):
        return float("inf"), float("inf")
    r = max((p["rotation_sigma_max_arcsec"] if p["rotation_sigma_max_arcsec"] is not None else float("inf"))
            for p in pairs)
    t = max((p["translation_sigma_max_mm"] if p["translation_sigma_max_mm"] is not None else float("inf"))
            for p in pairs)
    return r, t


def format_prediction(pred, corner_sigma_px, title="predicted 1-sigma"):
    """Human-readable prediction (the dry run prints it under the plan)."""
    how = ("the information model: the core's Jacobians and covariance at the nominal values"
           if pred.get("method") == "information" else "calibration core's covariance on the nominal rig")
    lines = ["%s (corner noise %.3g px, %s; %d images, %d corners):"
             % (title, corner_sigma_px, how, pred.get("num_images", 0), pred.get("num_corners", 0))]

    def f(v, fmt):
        return "   n/a" if v is None else fmt % v
    for p in pred.get("camera_to_camera") or []:
        lines.append("  %s -> %s: rotation (%s, %s, %s) arcsec, translation (%s, %s, %s) mm"
                     % ((p["from"], p["to"]) + tuple(f(v, "%.2f") for v in p["rotation_sigma_arcsec"])
                        + tuple(f(v, "%.4f") for v in p["translation_sigma_mm"])))
    for c in pred.get("cameras") or []:
        s = c["intrinsics_sigma"]
        parts = []
        for k, v in s.items():
            parts.append("%s %s" % (k, f(v, "%.3f" if k[0] in "fc" else "%.2e")))
        lines.append("  %s intrinsics: %s" % (c["name"], ", ".join(parts)))
    for w in pred.get("warnings") or []:
        lines.append("  warning: %s" % w)
    for e in pred.get("errors") or []:
        lines.append("  NOT USABLE: %s" % e)
    return "\n".join(lines)


def write_predicted(path, rig, plan, pred, corner_sigma_px, target=None, extra=None):
    """predicted.yaml: what the plan was predicted to give (read by calibration_report)."""
    doc = {"predicted_by": "sweep_planner.accuracy (turntable_calibration_prediction, core covariance)",
           "rig": os.path.abspath(rig.source) if rig.source else "",
           "plan": {"kind": plan.kind, "digest": plan.digest(), "num_poses": len(plan.poses())},
           "corner_sigma_px": float(corner_sigma_px),
           "usable": bool(pred.get("usable")),
           "cameras": {c["name"]: {"intrinsics_sigma": c["intrinsics_sigma"]} for c in pred.get("cameras") or []},
           "camera_to_camera": [{"from": p["from"], "to": p["to"],
                                 "rotation_sigma_arcsec": p["rotation_sigma_arcsec"],
                                 "translation_sigma_mm": p["translation_sigma_mm"]}
                                for p in pred.get("camera_to_camera") or []],
           "warnings": list(pred.get("warnings") or []), "errors": list(pred.get("errors") or [])}
    if target:
        doc["target"] = target
    if extra:
        doc.update(extra)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write("# Predicted 1-sigma of the planned sweep (before the first capture). Rotation sigmas are\n"
                "# per axis of a small rotation vector in the first camera's frame (arcsec); translation per\n"
                "# axis (mm); intrinsics in the model's units (px, dimensionless).\n")
        yaml.safe_dump(doc, f, sort_keys=False)
    os.replace(tmp, path)
    return path


# ---------------------------------------------------------------------------------------------
# Planning for accuracy


def plan_from_poses(rig, kind, chosen, with_coverage=True):
    """A Plan from [(placement, camera, i, j, outer, inner)], ordered like make_plan (per placement,
    camera blocks serpentine, each starting next to where the last one ended); with_coverage=False
    leaves the coverage figures out (faster, for timing candidates)."""
    segments, coverage, index, here = [], {}, 0, (0.0, 0.0)
    by_pl = {p.name: p for p in rig.placements}
    for pl in rig.placements:
        blocks = {}
        for (pn, cam, i, j, b, a) in chosen:
            if pn == pl.name:
                blocks.setdefault(cam, []).append((i, j, b, a))
        for cam, blk in (blocks.items() if with_coverage else ()):
            coverage[(pl.name, cam)] = coverage_stats(rig, cam, by_pl[pl.name], [(b, a) for (_, _, b, a) in blk])
        poses, remaining = [], [c for c in rig.cameras if c in blocks]
        while remaining:
            ordered = {c: serpentine(blocks[c], here) for c in remaining}
            cam = min(remaining, key=lambda c: max(abs(ordered[c][0][2] - here[0]), abs(ordered[c][0][3] - here[1])))
            remaining.remove(cam)
            for (i, j, b, a) in ordered[cam]:
                poses.append(Pose(index, pl.name, cam, b, a, (i, j)))
                index += 1
            here = (poses[-1].outer, poses[-1].inner)
        if poses:
            segments.append(Segment(pl.name, pl.prompt, poses))
    return Plan(kind, segments, coverage)


def _select(rig, cand, target_rot, target_trans, max_poses, sigma, cams, verify):
    req = {"mode": "select", "rig": rig_request(rig, sigma, cams),
           "poses": [{"camera": c, "placement": pn, "outer": b, "inner": a} for (pn, c, _, _, b, a) in cand],
           "select": {"target_rotation_arcsec": target_rot or 0.0, "target_translation_mm": target_trans or 0.0,
                      "max_poses": int(max_poses or 0), "verify": bool(verify)}}
    return run_predictor(req)


def _moved_board(rig, scale):
    """The rig with every placement's board centre at `scale` times its distance from the base
    origin (same direction and orientation)."""
    r = copy.deepcopy(rig)
    c = r.board_centre()
    for p in r.placements:
        centre = p.T_base_board[:3, :3] @ c + p.T_base_board[:3, 3]
        p.T_base_board[:3, 3] = scale * centre - p.T_base_board[:3, :3] @ c
    return r


def _with_second_board(rig, scale, name="board_extra"):
    """The rig with one more placement: the first board moved to `scale` times its distance."""
    r = copy.deepcopy(rig)
    extra = copy.deepcopy(_moved_board(rig, scale).placements[0])
    extra.name = name
    extra.prompt = "move the board to %.2f m" % (scale * np.linalg.norm(
        rig.placements[0].T_base_board[:3, :3] @ rig.board_centre() + rig.placements[0].T_base_board[:3, 3]))
    r.placements.append(extra)
    return r


def _distance(rig, k=0):
    p = rig.placements[k]
    return float(np.linalg.norm(p.T_base_board[:3, :3] @ rig.board_centre() + p.T_base_board[:3, 3]))


def _meets(r, t, target_rot, target_trans):
    return (not target_rot or r <= target_rot) and (not target_trans or t <= target_trans)


def advise(rig, target_rot, target_trans, sigma, cams, log=None):
    """What would meet an unreachable target, each re-predicted: a closer board, a second board
    position, more range (wider soft limits, a smaller image margin). Returns lines of text."""
    out = []

    def trial(r):
        cand = candidates(r, cams)
        if not cand:
            return None
        ans = _select(r, cand, target_rot, target_trans, 0, sigma, cams, verify=False)
        best = _worst(ans["best_possible"])
        n = len(ans["chosen"]) if ans["reachable"] else None
        return best, n, len(cand)

    d0 = _distance(rig)
    best = None  # (score, distance, rot, trans)
    for scale in (0.85, 0.7, 0.55, 0.45):
        r = _moved_board(rig, scale)
        t = trial(r)
        if t is None:
            continue
        (br, bt), n, nc = t
        if log:
            log("  advice: board at %.2f m: best %.1f arcsec / %.3f mm" % (scale * d0, br, bt))
        if n is not None:
            out.append("a closer board: at %.2f m (instead of %.2f m) the target is met with %d poses "
                       "(best possible there %.1f arcsec, %.3f mm with all %d lattice poses)"
                       % (scale * d0, d0, n, br, bt, nc))
            best = None
            break
        sc = max(br / (target_rot or br or 1.0), bt / (target_trans or bt or 1.0))
        if math.isfinite(sc) and (best is None or sc < best[0]):
            best = (sc, scale * d0, br, bt)
    else:
        if best is not None:
            out.append("a closer board alone does not reach it: the best distance tried, %.2f m, gives %.1f arcsec, "
                       "%.3f mm with every lattice pose" % best[1:])
    for scale in (0.6, 1.6):
        r = _with_second_board(rig, scale)
        t = trial(r)
        if t is None:
            continue
        (br, bt), n, nc = t
        if n is not None:
            out.append("a second board position at %.2f m (besides %.2f m): the target is met with %d poses "
                       "(best possible %.1f arcsec, %.3f mm)" % (scale * d0, d0, n, br, bt))
        else:
            out.append("a second board position at %.2f m: best possible %.1f arcsec, %.3f mm with all %d poses "
                       "(not enough alone)" % (scale * d0, br, bt, nc))
    r = copy.deepcopy(rig)
    r.outer_limits = (-math.pi, math.pi)
    r.inner_limits = (-math.pi / 2, math.pi / 2)
    r.search_range = math.radians(90.0)
    r.margin_px = min(rig.margin_px, 20.0)
    t = trial(r)
    if t is not None:
        (br, bt), n, nc = t
        out.append("more range (soft limits opened to the full turn, image margin %.0f px instead of %.0f px, "
                   "%d lattice poses): %s" % (r.margin_px, rig.margin_px, nc,
                                             ("the target is met with %d poses" % n) if n is not None else
                                             "best possible %.1f arcsec, %.3f mm, not enough" % (br, bt)))
    return out


class AccuracyPlan:
    """The outcome of plan_for_accuracy: the plan, its prediction (core), and the words."""

    def __init__(self, plan, prediction, selection, met, reachable, messages, target):
        self.plan, self.prediction, self.selection = plan, prediction, selection
        self.met, self.reachable, self.messages, self.target = met, reachable, messages, target


def plan_for_accuracy(rig, target_rotation_arcsec=None, target_translation_mm=None, max_poses=None,
                      corner_sigma_px=DEFAULT_CORNER_SIGMA_PX, cameras=None, with_advice=True, log=None):
    """Chooses the grid (from the lattice within limits and visibility) that reaches the target with
    the fewest poses, or the best within max_poses. Raises PlanningError when nothing is possible."""
    if not target_rotation_arcsec and not target_translation_mm and not max_poses:
        raise PlanningError("planned plan: give --target-rotation-arcsec and/or --target-translation-mm, "
                            "or --max-poses")
    cams = list(rig.cameras) if cameras is None else list(cameras)
    if len(cams) < 2 and (target_rotation_arcsec or target_translation_mm):
        raise PlanningError("planned plan: a camera-to-camera target needs at least two cameras")
    cand = candidates(rig, cams)
    if not cand:
        raise PlanningError("planned plan: no lattice pose sees the whole board within the soft limits")
    ans = _select(rig, cand, target_rotation_arcsec, target_translation_mm, max_poses, corner_sigma_px, cams, True)
    chosen = [cand[k] for k in ans["chosen"]]
    plan = plan_from_poses(rig, "planned", chosen)
    pred = ans.get("verified") or ans["selected"]
    r, t = _worst(pred)
    br, bt = _worst(ans["best_possible"])
    has_target = bool(target_rotation_arcsec or target_translation_mm)
    met = has_target and _meets(r, t, target_rotation_arcsec, target_translation_mm)
    target = {"rotation_arcsec": target_rotation_arcsec, "translation_mm": target_translation_mm,
              "max_poses": max_poses}
    msgs = []
    tgt = " and ".join(x for x in ("rotation <= %g arcsec" % target_rotation_arcsec if target_rotation_arcsec else "",
                                    "translation <= %g mm" % target_translation_mm if target_translation_mm else "")
                       if x)
    d0 = _distance(rig)
    if has_target and met:
        msgs.append("target (%s) met with %d poses: predicted %.1f arcsec, %.3f mm (worst axis, every camera pair)"
                    % (tgt, len(chosen), r, t))
    elif has_target and ans["reachable"]:
        msgs.append("target (%s) needs more than the budget of %d poses: with %d poses %.1f arcsec, %.3f mm; "
                    "all %d lattice poses would give %.1f arcsec, %.3f mm"
                    % (tgt, max_poses, len(chosen), r, t, len(cand), br, bt))
    elif has_target:
        msgs.append("target (%s) CANNOT be met with the board at %.2f m and these limits: even all %d valid "
                    "lattice poses give %.1f arcsec, %.3f mm (worst axis). The plan below uses %s and gives "
                    "%.1f arcsec, %.3f mm." % (tgt, d0, len(cand), br, bt,
                                               ("the best %d poses" % len(chosen)) if max_poses else "all of them",
                                               r, t))
        if with_advice:
            msgs.append("what would meet it (re-predicted):")
            msgs.extend("  - " + a for a in advise(rig, target_rotation_arcsec, target_translation_mm,
                                                   corner_sigma_px, cams, log))
    else:
        msgs.append("best grid within %d poses: predicted %.1f arcsec, %.3f mm (all %d lattice poses: %.1f arcsec, "
                    "%.3f mm)" % (len(chosen), r, t, len(cand), br, bt))
    return AccuracyPlan(plan, pred, ans, met, bool(ans["reachable"]), msgs, target)


# ---------------------------------------------------------------------------------------------
# Plan files


def placement_dict(p):
    """A placement as the plan file keeps it: name, board keys, nominal T_base_board, prompt."""
    d = {"name": p.name, "prompt": p.prompt, "T_base_board": _flat(p.T_base_board)}
    if p.board is not None:
        d["board"] = dict(p.board.keys, name=p.board.name)
    return d


def placements_from_file(doc, path, rig):
    """The placements a plan file brings (a best plan's), validated; [] when it brings none."""
    from .rig import Placement, _Checker, parse_board
    out = []
    ck = _Checker(path)
    for i, d in enumerate(doc.get("placements") or []):
        where = "placements[%d]" % i
        ck.mapping(d, where, ("name", "T_base_board"), ("prompt", "board"))
        T = np.array([ck.number(x, where + ".T_base_board") for x in d["T_base_board"]]
                     if isinstance(d["T_base_board"], list) and len(d["T_base_board"]) == 16
                     else ck.fail(where + ".T_base_board", "expected 16 numbers (row-major 4x4)")).reshape(4, 4)
        board = parse_board(ck, d["board"], where + ".board") if "board" in d else None
        out.append(Placement(ck.string(d["name"], where + ".name"), T, ck.string(d.get("prompt", ""), where + ".prompt"),
                             board))
    return out


def write_plan_file(path, rig, plan, pred=None, corner_sigma_px=DEFAULT_CORNER_SIGMA_PX, messages=(),
                    placements=None):
    """A plan file the sequencer takes with --plan-file: the poses (degrees) and the prediction; a
    best plan's placements (board, nominal pose, the operator's instruction) too; a continuous plan's
    rows (`rows: [{segment, camera, axis, start_outer_deg, start_inner_deg, end_outer_deg,
    end_inner_deg, speed_deg_s, run_up_deg, cameras}]`)."""
    doc = {"kind": plan.kind, "rig": os.path.abspath(rig.source) if rig.source else "",
           "digest": plan.digest(), "corner_sigma_px": float(corner_sigma_px),
           "messages": list(messages),
           "poses": [{"segment": p.segment, "camera": p.camera, "outer_deg": math.degrees(p.outer),
                      "inner_deg": math.degrees(p.inner)} for p in plan.poses()]}
    if plan.rows:
        doc["rows"] = [{"segment": r.segment, "camera": r.camera, "axis": r.axis,
                        "start_outer_deg": math.degrees(r.start[0]), "start_inner_deg": math.degrees(r.start[1]),
                        "end_outer_deg": math.degrees(r.end[0]), "end_inner_deg": math.degrees(r.end[1]),
                        "speed_deg_s": math.degrees(r.speed), "run_up_deg": math.degrees(r.run_up),
                        "cameras": list(r.wanted)} for r in plan.rows]
    if placements:
        doc["placements"] = [placement_dict(p) for p in placements]
    if pred is not None:
        doc["predicted"] = {"camera_to_camera": pred.get("camera_to_camera"), "usable": pred.get("usable")}
    with open(path, "w") as f:
        f.write("# Planned sweep (sweep_planner plan_sweep); rosrun capture_sequencer sequencer --plan-file %s\n"
                % os.path.basename(path))
        yaml.safe_dump(doc, f, sort_keys=False)
    return path


def _rows_from_file(doc, path, rig):
    """The SweepRows of a plan file's `rows` (degrees, as write_plan_file writes them); PlanningError
    naming the row and the field."""
    from .planning import SweepRow
    names = [p.name for p in rig.placements]
    if not isinstance(doc["rows"], list) or not doc["rows"]:
        raise PlanningError("%s: rows: expected a non-empty list of {segment, camera, axis, start_outer_deg, "
                            "start_inner_deg, end_outer_deg, end_inner_deg, speed_deg_s, run_up_deg, cameras}" % path)
    rows = []
    for k, r in enumerate(doc["rows"]):
        where = "%s: rows[%d]" % (path, k)
        try:
            seg, cam, axis = r.get("segment", names[0]), r["camera"], r["axis"]
            start = (math.radians(float(r["start_outer_deg"])), math.radians(float(r["start_inner_deg"])))
            end = (math.radians(float(r["end_outer_deg"])), math.radians(float(r["end_inner_deg"])))
            speed, run_up = math.radians(float(r["speed_deg_s"])), math.radians(float(r["run_up_deg"]))
            cams = r.get("cameras") or [cam]
            if not isinstance(cams, list) or not all(isinstance(c, str) for c in cams):
                raise TypeError("cameras: expected a list of camera names, got %r" % (cams,))
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise PlanningError("%s: expected segment, camera, axis, start_outer_deg, start_inner_deg, end_outer_deg, "
                                "end_inner_deg, speed_deg_s, run_up_deg, cameras (%s)" % (where, e))
        if axis not in ("outer", "inner"):
            raise PlanningError("%s: axis %r: expected outer or inner" % (where, axis))
        i = 0 if axis == "outer" else 1
        if not all(math.isfinite(v) for v in start + end + (speed, run_up)):
            raise PlanningError("%s: every angle and the speed must be finite" % where)
        if start[1 - i] != end[1 - i] or start[i] == end[i]:
            raise PlanningError("%s: a row moves along its axis (%s) only: start and end must differ there and "
                                "nowhere else" % (where, axis))
        if not (speed > 0 and run_up >= 0):
            raise PlanningError("%s: speed_deg_s must be > 0 and run_up_deg >= 0" % where)
        rows.append(SweepRow(k, seg, cam, axis, start, end, speed, run_up, tuple(cams)))
    return rows


def load_plan_file(path, rig):
    """The Plan of a plan file; poses must use the rig's cameras and placements and stay within limits.
    A file with `rows` is a continuous plan (kind "continuous"; its poses may be empty): each row's
    span and its run-up beyond it within the limits, moving along its axis only."""
    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as e:
        raise PlanningError("%s: cannot read the plan file: %s" % (path, e))
    has_rows = isinstance(doc, dict) and doc.get("rows") is not None
    if not isinstance(doc, dict) or not isinstance(doc.get("poses", [] if has_rows else None), list) \
            or not (doc.get("poses") or has_rows):
        raise PlanningError("%s: poses: expected a non-empty list of {segment, camera, outer_deg, inner_deg}" % path)
    from .planning import clamp_to_limits, within_limits
    chosen = []
    extra = placements_from_file(doc, path, rig)
    if extra:  # a best plan: its own placements replace the rig's
        rig.placements = extra
    if doc.get("rows") is not None:  # a continuous plan: the rows, their exposures made again from them
        from . import continuous
        return continuous.plan_from_rows(rig, _rows_from_file(doc, path, rig), "%s: rows" % path)
    names = [p.name for p in rig.placements]
    for k, p in enumerate(doc.get("poses") or []):
        where = "%s: poses[%d]" % (path, k)
        try:
            seg, cam = p.get("segment", names[0]), p["camera"]
            b, a = math.radians(float(p["outer_deg"])), math.radians(float(p["inner_deg"]))
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise PlanningError("%s: expected segment, camera, outer_deg, inner_deg (%s)" % (where, e))
        if cam not in rig.cameras:
            raise PlanningError("%s: camera %r is not in %s" % (where, cam, rig.source))
        if seg not in names:
            raise PlanningError("%s: segment %r is not a placement of %s (%s)" % (where, seg, rig.source,
                                                                                 ", ".join(names)))
        if not within_limits(rig, b, a):
            raise PlanningError("%s: outer %.3f° inner %.3f° is beyond the soft limits" % (where, math.degrees(b),
                                                                                           math.degrees(a)))
        b, a = clamp_to_limits(rig, b, a)
        chosen.append((seg, cam, k, 0, b, a))
    plan = plan_from_poses(rig, "file", chosen)
    # keep the file's order (the planner already ordered it)
    order = {(c[0], c[1], round(c[4], 9), round(c[5], 9)): i for i, c in enumerate(chosen)}
    for s in plan.segments:
        s.poses.sort(key=lambda q: order[(q.segment, q.camera, round(q.outer, 9), round(q.inner, 9))])
    idx = 0
    for s in plan.segments:
        for q in s.poses:
            q.index = idx
            idx += 1
    return plan
