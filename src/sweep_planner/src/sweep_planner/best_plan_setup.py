"""The files of a best plan (issue 19), shared by scripts/sim_rig.py and scripts/real_rig.py
(--plan best) and bench/budget_study.py:

    plan_files(rig_file, solver_file, output, options)   the plan (planned once), its plan file and
                                            the solver configuration with its placements

    operator_poses(placements, seed)        where the sim operator really puts each board: the
                                            planned (nominal) pose, off by a hand's precision
    world_with_placements(world, placed)    the sim world file with those boards (their true poses)
    solver_with_placements(solver, plan)    the solver configuration with every placement of the plan
                                            (one solve over all of them)
    truth_request(world, placed, sigma)     the predictor's rig description of the truth (simulate mode)
"""
import copy
import math
import os

import numpy as np
import turntable_calibration_py as tcp

ARCSEC = math.pi / (180.0 * 3600.0)


def plan_files(rig_file, solver_file, output, options, log=print):
    """--plan best: plans once (sweep_planner.budget.plan_best with the plan options' --minutes,
    --boards, --corner-sigma-px, --operator-seconds, --cameras), writes OUTPUT/best_plan.yaml (the
    sequencer's --plan-file: poses and placements) and OUTPUT/solver_best.yaml (solver_file with
    every placement of the plan). Returns (rig, BestPlan, plan file, solver file)."""
    import argparse
    import yaml
    from sweep_planner import accuracy, budget
    from sweep_planner.plan_choice import plan_from_options
    from sweep_planner.rig import load_rig
    rig = load_rig(rig_file)
    cams = [c for c in (getattr(options, "cameras", "") or "").split(",") if c] or None
    chosen = plan_from_options(rig, argparse.Namespace(**dict(vars(options), plan="best", plan_file=None)), cams)
    bp = chosen.best
    log("\n".join(chosen.messages))
    plan_file = os.path.join(output, "best_plan.yaml")
    accuracy.write_plan_file(plan_file, budget.rig_with(rig, bp.placements), bp.plan, bp.prediction,
                             bp.corner_sigma_px, bp.messages, placements=bp.placements)
    with open(solver_file) as f:
        solver = yaml.safe_load(f)
    out = os.path.join(output, "solver_best.yaml")
    with open(out, "w") as f:
        f.write("# %s with the best plan's placements (%s)\n" % (solver_file, plan_file))
        yaml.safe_dump(solver_with_placements(solver, bp.placements), f, sort_keys=False)
    return rig, bp, plan_file, out
# How far from the instruction an operator puts a board (1-sigma per axis): a tape measure and a
# square by eye (the defaults of the rig's planning.best.placement_shift_m and placement_tilt_deg).
OPERATOR_SHIFT_M = 0.01
OPERATOR_TILT_DEG = 1.0


def operator_poses(placements, seed=1, shift_m=OPERATOR_SHIFT_M, tilt_deg=OPERATOR_TILT_DEG):
    """[(placement, T_base_board true)]: each planned placement as the sim operator puts it (the
    rig's planning.best.placement_shift_m / placement_tilt_deg, 1-sigma per axis)."""
    rng = np.random.default_rng(seed)
    out = []
    for p in placements:
        d = tcp.poseFromRpy(rng.normal(0.0, shift_m, 3), *np.radians(rng.normal(0.0, tilt_deg, 3)))
        # about the board centre: T = T_nominal · C · d · C⁻¹
        c = np.eye(4)
        c[:3, 3] = p.board.centre() if p.board is not None else 0.0
        out.append((p, p.T_base_board @ c @ d @ np.linalg.inv(c)))
    return out


def _pose_keys(T):
    roll, pitch, yaw = tcp.rpyFromRotation(T[:3, :3])
    return {"translation": [float(x) for x in T[:3, 3]],
            "rpy_deg": [math.degrees(roll), math.degrees(pitch), math.degrees(yaw)]}


def world_with_placements(world, placed):
    """A copy of the sim world document whose board placements are the plan's, at their true
    poses; the first stands at the start."""
    w = copy.deepcopy(world)
    w.pop("board", None)
    w["placements"] = []
    for p, T in placed:
        d = {"name": p.name}
        d.update(p.board.keys)
        d["T_base_board"] = _pose_keys(T)
        w["placements"].append(d)
    w["placements_up"] = [placed[0][0].name]
    return w


def solver_with_placements(solver, placements):
    """A copy of the solver configuration whose placements are the plan's (the first is `board:`)."""
    s = copy.deepcopy(solver)
    first = placements[0]
    keep = {k: v for k, v in (s.get("board") or {}).items() if k in ("square_size_sigma",)}
    s["board"] = dict(first.board.keys, name=first.name, **keep)
    s["placements"] = [dict(p.board.keys, name=p.name) for p in placements[1:]]
    if not s["placements"]:
        s.pop("placements")
    return s


def truth_request(world, placed, sigma, min_corners=8):
    """The predictor's rig description of the truth: the sim world's cameras (intrinsics, lens,
    mounts), its turntable error model, the boards where the operator put them."""
    cams = []
    for c in world["cameras"]:
        t = c["T_platform_camera"]
        T = tcp.poseFromRpy(t["translation"], *np.radians(t["rpy_deg"]))
        cams.append({"name": c["name"], "width": c["width"], "height": c["height"], "fx": c["fx"], "fy": c["fy"],
                     "cx": c["cx"], "cy": c["cy"], "distortion": c["distortion"],
                     "T_platform_camera": [float(x) for x in T.reshape(16)]})
    tt = world["turntable"]
    return {"cameras": cams,
            "placements": [dict(p.board.keys, name=p.name, T_base_board=[float(x) for x in T.reshape(16)])
                           for p, T in placed],
            "turntable": {"non_orthogonality": tt["non_orthogonality_arcsec"] * ARCSEC,
                          "axis_offset": tt["axis_offset_mm"] * 1e-3,
                          "outer_scale": tt.get("outer_scale", 0.0), "inner_scale": tt.get("inner_scale", 0.0)},
            "corner_sigma_px": sigma, "margin_px": 0.0, "require_full_board": True, "min_corners": min_corners}
