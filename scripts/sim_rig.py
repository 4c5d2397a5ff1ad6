#!/usr/bin/python3
"""The main job: the simulated rig end to end, launch-free.

Starts a roscore on a free port, the sim turntable driver, one sim camera node per camera of the
sim world, the calibration node and the sequencer; runs the sweep; waits for the calibration; then
prints per camera the intrinsics and the camera-to-camera extrinsics beside the sim truth, with the
errors and the reported 1-sigma, and checks the tf lookup cam0 -> cam1 against calibration.yaml.

    scripts/sim_rig.py [--plan paper|coverage|planned] [--max-poses N | --target-rotation-arcsec A
                       --target-translation-mm T] [--plan-file FILE] [--output DIR] [--limit N]
                       [--board charuco | --near-placement NAME [--near-grid OxI] [--near-step-deg D]]

--board charuco (issue 15): the sim world config/sim_world_charuco.yaml, and after the plan's poses
on the checkerboard a second segment on its near, A0-size ChArUco board (placement near_charuco,
2x2 poses per camera at 1.5 deg around each camera's centred pose): the sequencer pauses between the
segments and the sim operator (rig_camera sim_board_operator) puts the near board up; the calibration
node detects its partial views with ids. --near-placement NAME does the same with any placement of
the sim world given (--sim-world). With --board charuco the driver settles with a 0.6 s dwell
(--settle-dwell-s). --board aprilgrid: the sim world config/sim_world_aprilgrid.yaml, whose board is
a Kalibr target YAML as is. The nominal rig (with the near placement added), the plan file, the
solver configuration (with the sim world's board keys) and the turntable configuration are written
to the output folder.

The plan options are the sequencer's own (capture_sequencer.plan_options), forwarded to it as given.

With --rig-config/--turntable-config/--solver-config the same runs on other files; the real
rig has scripts/real_rig.py.
"""
import argparse
import math
import os
import subprocess
import sys
import time

import numpy as np
import yaml
from calibration_report.finish import print_verdict, write_report
from calibration_validation.sim_truth import report
from capture_sequencer import plan_options
from rig_bringup.processes import RosMaster
from rig_preflight import files as preflight_files
from sweep_planner import best_plan_setup as best_plan

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_WORLD = os.path.join(ROOT, "config", "sim_world.yaml")
CHARUCO_WORLD = os.path.join(ROOT, "config", "sim_world_charuco.yaml")
APRILGRID_WORLD = os.path.join(ROOT, "config", "sim_world_aprilgrid.yaml")
# The sim turntable rings after a move (config/turntable.yaml sim: 30" decaying with 0.15 s at 5 Hz): at the
# config's 0.2 s dwell a quarter of the frames are taken while it still rings by arcseconds, their angles
# get sigmas of 2-2.5" and the angles' expected share exceeds the residuals (a warning that the sigmas
# are pessimistic). The main job waits until the sim's own ringing is gone.
SIM_SETTLE_DWELL_S = 0.6


def plan_report(bag, predicted, results):
    """The plan the sequencer drove (the bag's /sequencer/plan record) and, per camera pair, its predicted
    1-sigma (the sequencer's <bag>.predicted.yaml) beside the solve's reported 1-sigma and the error
    against the truth (results: report()'s list)."""
    from capture_sequencer import bagio
    lines = ["\n=== The plan ==="]
    try:
        rec, captures, _ = bagio.read_capture_log(bag)
    except Exception as e:  # the calibration's report stands without this section
        return "\n".join(lines + ["the plan record of %s cannot be read: %s" % (bag, e)])
    rec = rec or {}
    per_cam = {}
    for seg in rec.get("plan", {}).get("segments", []):
        for q in seg.get("poses", []):
            per_cam[q["camera"]] = per_cam.get(q["camera"], 0) + 1
    rows = rec.get("plan", {}).get("rows") or []
    if rows:  # a continuous plan: its poses are the frames expected along the rows
        used = {}
        try:
            with open(os.path.join(os.path.dirname(bag), "results", "calibration.yaml")) as f:
                used = {n: c.get("num_images", 0) for n, c in (yaml.safe_load(f).get("cameras") or {}).items()}
        except (OSError, yaml.YAMLError, AttributeError):
            pass
        lines.append("continuous plan: %d rows, %d frames expected (%s), images used %s" % (
            len(rows), sum(per_cam.values()), ", ".join("%s %d" % kv for kv in sorted(per_cam.items())),
            ", ".join("%s %d" % kv for kv in sorted(used.items())) or "?"))
    else:
        lines.append("%s plan: %d poses (%s), %d captured" % (
            rec.get("plan", {}).get("kind", "?"), sum(per_cam.values()),
            ", ".join("%s %d" % kv for kv in sorted(per_cam.items())), len(captures)))
    lines.append("sequencer arguments: %s" % " ".join(rec.get("arguments", [])))
    try:
        with open(predicted) as f:
            doc = yaml.safe_load(f) or {}
        pred = {(p["from"], p["to"]): p for p in doc.get("camera_to_camera") or []}
        assumed = "; predicted from the nominal rig at %g px corner noise" % doc["corner_sigma_px"]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as e:
        lines.append("no predicted 1-sigma (%s: %s)" % (predicted, e))
        pred, assumed = {}, ""
    ARC = 180 / math.pi * 3600
    lines.append("%-14s %-11s %12s %12s %12s" % ("", "", "predicted", "reported", "error"))
    for a, b, _, dR, dt, rs, ts in results:
        p = pred.get((a, b))
        pr = "%11.2f\"" % np.linalg.norm(p["rotation_sigma_arcsec"]) if p else "%12s" % "-"
        pt = "%9.4f mm" % np.linalg.norm(p["translation_sigma_mm"]) if p else "%12s" % "-"
        lines.append("%-14s %-11s %s %11.2f\" %11.2f\"" % ("%s -> %s" % (a, b), "rotation", pr,
                                                          np.linalg.norm(rs) * ARC, np.linalg.norm(dR) * ARC))
        lines.append("%-14s %-11s %s %9.4f mm %9.4f mm" % ("", "translation", pt, np.linalg.norm(ts) * 1e3,
                                                         np.linalg.norm(dt) * 1e3))
    lines.append("(1-sigma and error: norm over the three axes%s)" % assumed)
    return "\n".join(lines)


def print_camera_times(calibration, clock_offsets):
    """Each camera's clock offset (and line delay) the solve estimated, beside what the sim camera was
    given (--camera-clock-offset): nothing when the calibration modelled no camera's time."""
    with open(calibration) as f:
        cams = (yaml.safe_load(f) or {}).get("cameras") or {}
    lines = []
    for name, c in cams.items():
        if "time_offset_s" not in c:
            continue
        given = 1e3 * clock_offsets.get(name, 0.0)
        est, sig = 1e3 * float(c["time_offset_s"]), 1e3 * float(c.get("time_offset_sigma_s", 0.0))
        lines.append("%s: clock offset %s %.3f ms +- %.3f ms; the sim camera's clock is %.3f ms ahead (error %+.3f ms)"
                     % (name, "estimated" if c.get("time_offset_estimated") else "held at", est, sig, given,
                        est - given))
    if lines:
        print("\n=== Camera clocks against the turntable's ===\n" + "\n".join(lines))


def finish_results(results_dir, env):
    """The report of the result folder (calibration_report.finish); its index.html, or None."""
    return write_report(results_dir, env, log=lambda t: print("[sim_rig] " + t, flush=True))


EXTENDED_BOARD_KEYS = ("type", "kalibr_target", "target_type")
SIM_ONLY_KEYS = ("T_base_board", "margin")


def marker_board(entry):
    """True when a sim world's board map is not the original checkerboard (core board_yaml.h)."""
    return any(k in entry for k in EXTENDED_BOARD_KEYS)


def allow_sim_delivery_latency(solver):
    """The sim camera stamps its exposure before it renders, and renders a frame full of markers in
    about half a second (the A0 ChArUco and the AprilGrid 0.3-0.6 s a frame on one core,
    board_render_benchmark; several seconds on a loaded 2-core machine): delivery that late is the
    sim's, on one host with one clock, not a camera clock behind the turntable's. The allowance is
    wide so that a loaded test machine does not refuse a sim frame."""
    clock = solver.get("clock") or {}
    clock["max_latency_s"] = max(float(clock.get("max_latency_s", 0.5)), 30.0)
    solver["clock"] = clock


def sim_delivery_latency(config, output):
    """`config` with allow_sim_delivery_latency, as a copy in `output` (the file itself when it is
    already there: written by this run). Returns its path."""
    with open(config) as f:
        text = f.read()
    solver = yaml.safe_load(text) or {}
    allow_sim_delivery_latency(solver)
    preflight_files.absolute_board_files(solver, os.path.dirname(os.path.abspath(config)))
    path = config if os.path.dirname(os.path.abspath(config)) == os.path.abspath(output) else \
        os.path.join(output, "solver.yaml")
    with open(path, "w") as f:
        f.write("# %s with clock.max_latency_s %g for the sim camera's rendering (scripts/sim_rig.py)\n"
                % (config, solver["clock"]["max_latency_s"]))
        yaml.safe_dump(solver, f, sort_keys=False)
    return path


def solver_config_for_world(args, world, near):
    """The solver configuration for the sim world's boards: args.calibration_config as is when the first
    board is a checkerboard and there is no near placement; otherwise a copy in args.output whose
    `board:` takes the keys of the world's first board when that is a marker board (a Kalibr target
    file as is) and whose `placements:` gets the near board's keys (as a user copies them from the
    board's print). Returns its path."""
    first = world.get("board") or (world.get("placements") or [{}])[0]
    if not marker_board(first) and not near:
        return args.calibration_config
    with open(args.calibration_config) as f:
        solver = yaml.safe_load(f)
    base = os.path.dirname(os.path.abspath(args.calibration_config))
    wbase = os.path.dirname(os.path.abspath(args.sim_world))

    def board_keys(entry, where):
        out = {k: v for k, v in entry.items() if k not in SIM_ONLY_KEYS}
        if "kalibr_target" in out:
            out["kalibr_target"] = os.path.join(where, out["kalibr_target"])
        return out
    board = solver.get("board") or {}
    if marker_board(first):
        keep = {k: board[k] for k in ("name", "square_size_sigma") if k in board}
        board = dict(board_keys(first, wbase), **keep)
    elif "kalibr_target" in board:
        board["kalibr_target"] = os.path.join(base, board["kalibr_target"])
    solver["board"] = board
    allow_sim_delivery_latency(solver)
    if near:
        wp = {p.get("name"): p for p in world.get("placements") or []}
        pls = solver.get("placements") or []
        if not any(p.get("name") == near for p in pls):
            pls.append(board_keys(wp[near], wbase))
        solver["placements"] = pls
    path = os.path.join(args.output, "solver.yaml")
    with open(path, "w") as f:
        f.write("# %s with the boards of the sim world %s (scripts/sim_rig.py; the board keys as in the "
                "sim world)\n" % (args.calibration_config, args.sim_world))
        yaml.safe_dump(solver, f, sort_keys=False)
    return path


def near_segment_setup(args, world, cams):
    """--near-placement: the nominal rig with the near placement added (where the operator is asked to
    put it) and the plan file (the plan's poses, then args.near_grid poses per camera around each
    camera's centred pose on the near placement, sweep_planner's rule). Written to args.output;
    returns (rig path, plan path)."""
    from sweep_planner import accuracy, planning
    from sweep_planner.plan_choice import plan_from_options
    from sweep_planner.rig import load_rig
    near = args.near_placement
    wp = {p.get("name"): p for p in world.get("placements") or []}
    if near not in wp:
        raise SystemExit("sim_rig: --near-placement %s: no placement of that name in %s (it has: %s)"
                         % (near, args.sim_world, ", ".join(str(k) for k in wp) or "none"))
    try:
        no, ni = [int(x) for x in args.near_grid.lower().split("x")]
    except ValueError:
        raise SystemExit("sim_rig: --near-grid expects OxI, e.g. 2x2, got %r" % args.near_grid)
    if no < 1 or ni < 1 or not args.near_step_deg > 0 or not args.near_distance_m > 0:
        raise SystemExit("sim_rig: --near-grid needs at least 1x1, --near-step-deg and --near-distance-m > 0")
    if not args.plan_file and args.plan not in ("paper", "coverage", "planned"):
        raise SystemExit("sim_rig: --near-placement takes --plan paper, coverage, planned or --plan-file")
    plan = plan_from_options(load_rig(args.rig_config), args, cams).plan
    with open(args.rig_config) as f:
        rig_doc = yaml.safe_load(f)
    if any(p.get("name") == near for p in rig_doc["board"]["placements"]):
        raise SystemExit("sim_rig: %s already has a placement %s" % (args.rig_config, near))
    rig_doc["board"]["placements"].append({
        "name": near, "distance_m": float(args.near_distance_m),
        "prompt": "put the near board (%s) up, its centre %.2f m in front of the turntable on its axis, "
                  "facing the rig" % (near, args.near_distance_m)})
    rig_path = os.path.join(args.output, "rig_nominal.yaml")
    with open(rig_path, "w") as f:
        f.write("# %s with the near placement %s (scripts/sim_rig.py --near-placement)\n" % (args.rig_config, near))
        yaml.safe_dump(rig_doc, f, sort_keys=False)
    rig1 = load_rig(rig_path)
    placement = next(p for p in rig1.placements if p.name == near)
    step = math.radians(args.near_step_deg)
    chosen = [(p.segment, p.camera, p.grid[0], p.grid[1], p.outer, p.inner) for p in plan.poses()]
    for cam in cams:
        bc, ac = planning.centred_pose(rig1, cam, placement)
        for i in range(no):
            for j in range(ni):
                b, a = bc + (i - (no - 1) / 2.0) * step, ac + (j - (ni - 1) / 2.0) * step
                if not planning.within_limits(rig1, b, a):
                    raise SystemExit("sim_rig: %s on %s: outer %.2f inner %.2f deg is beyond the soft limits"
                                     % (cam, near, math.degrees(b), math.degrees(a)))
                chosen.append((near, cam, i, j, b, a))
    full = accuracy.plan_from_poses(rig1, plan.kind + "+" + near, chosen)
    plan_path = os.path.join(args.output, "plan.yaml")
    accuracy.write_plan_file(plan_path, rig1, full, corner_sigma_px=accuracy.corner_sigma(rig1, args.corner_sigma_px),
                             messages=["the plan's poses, then %s poses per camera on %s at %g deg"
                                       % (args.near_grid, near, args.near_step_deg)])
    return rig_path, plan_path


def setup_best_plan(args):
    """--plan best: the plan (planned once, best_plan_setup.plan_files), the sim world with its boards
    where the sim operator puts them (the planned poses, off by the rig's planning.best.placement_*)
    and the solver configuration with every placement. Returns (world, solver config, plan file)."""
    if not args.minutes:
        raise SystemExit("sim_rig: --plan best needs --minutes M")
    rig, bp, plan_file, solver_file = best_plan.plan_files(args.rig_config, args.calibration_config, args.output,
                                                                 args, log=lambda t: print(t, flush=True))
    with open(args.sim_world) as f:
        world = yaml.safe_load(f)
    placed = best_plan.operator_poses(bp.placements, world.get("seed", 1), rig.best["placement_shift_m"],
                                            rig.best["placement_tilt_deg"])
    world_file = os.path.join(args.output, "sim_world_best.yaml")
    with open(world_file, "w") as f:
        f.write("# %s with the best plan's board placements (scripts/sim_rig.py --plan best)\n" % args.sim_world)
        yaml.safe_dump(best_plan.world_with_placements(world, placed), f, sort_keys=False)
    print("[sim_rig] best plan: %s; sim world %s; solver configuration %s" % (plan_file, world_file, solver_file),
          flush=True)
    return world_file, solver_file, plan_file


def world_for_run(args):
    """The sim world of this run: args.sim_world, or a copy in the output folder with --seed,
    --encoder-noise-arcsec and --image-noise applied. Returns its path."""
    if args.seed is None and args.encoder_noise_arcsec is None and args.image_noise is None:
        return args.sim_world
    with open(args.sim_world) as f:
        world = yaml.safe_load(f)
    changed = []
    if args.seed is not None:
        world["seed"] = int(args.seed)
        changed.append("seed %d" % args.seed)
    if args.encoder_noise_arcsec is not None:
        world["turntable"]["encoder_noise_arcsec"] = float(args.encoder_noise_arcsec)
        changed.append("turntable.encoder_noise_arcsec %g" % args.encoder_noise_arcsec)
    if args.image_noise is not None:
        for c in world["cameras"]:
            c.setdefault("image", {})["noise_sigma"] = float(args.image_noise)
        changed.append("cameras[].image.noise_sigma %g" % args.image_noise)
    preflight_files.absolute_board_files(world, os.path.dirname(os.path.abspath(args.sim_world)))
    return write_run_copy(os.path.join(args.output, "sim_world_run.yaml"), args.sim_world, world, changed, "sim world")


def write_run_copy(path, source, doc, changed, what):
    """Writes `doc` (a configuration file `source` with the `changed` keys) to `path`; returns it."""
    with open(path, "w") as f:
        f.write("# %s with %s (scripts/sim_rig.py)\n" % (source, ", ".join(changed)))
        yaml.safe_dump(doc, f, sort_keys=False)
    print("[sim_rig] %s with %s: %s" % (what, ", ".join(changed), path), flush=True)
    return path


def turntable_for_run(args):
    """The turntable configuration of this run: --turntable-config, or a copy in the output folder
    with --settle-dwell-s and --ringing applied. Returns its path."""
    if args.settle_dwell_s is None and not args.ringing:
        return args.turntable_config
    with open(args.turntable_config) as f:
        tt = yaml.safe_load(f)
    changed = []
    if args.settle_dwell_s is not None:
        tt.setdefault("settle", {})["dwell_s"] = float(args.settle_dwell_s)
        changed.append("settle.dwell_s %g" % args.settle_dwell_s)
    if args.ringing:
        a, f_hz, tau = [float(v) for v in args.ringing.split(",")]
        tt["sim"].update(ring_amplitude_arcsec=a, ring_frequency_hz=f_hz, ring_time_constant_s=tau)
        changed.append("sim ringing %g\" at %g Hz, %g s" % (a, f_hz, tau))
    return write_run_copy(os.path.join(args.output, "turntable.yaml"), args.turntable_config, tt, changed,
                          "turntable config")


def is_continuous(args):
    """True when the run drives a continuous sweep: --plan continuous, or a plan file with rows."""
    if args.plan_file:
        with open(args.plan_file) as f:
            return bool((yaml.safe_load(f) or {}).get("rows"))
    return args.plan == "continuous"


def continuous_setup(args, rig_config, solver_config, cams):
    """A continuous sweep (issue 32) on the sim: the sim cameras stream at the rig description's
    planning.continuous.frame_rate_hz with its exposure_s (a copy of the sim world when its cameras
    expose in an instant), and a copy of the solver configuration whose cameras are free-running with
    that exposure, paired in pairing.mode moving, each camera's clock offset estimated in the solve.
    Returns (sim world, solver configuration, frame rate)."""
    from sweep_planner import continuous
    from sweep_planner.rig import load_rig
    st = continuous.settings(load_rig(rig_config))
    rate, exposure = float(st["frame_rate_hz"]), float(st["exposure_s"])
    with open(args.sim_world) as f:
        world = yaml.safe_load(f)
    changed = []
    for c in world["cameras"]:
        img = c.setdefault("image", {})
        if float(img.get("exposure_s", 0.0)) <= 0.0:
            img["exposure_s"] = exposure
            changed.append("%s image.exposure_s %g" % (c["name"], exposure))
    if changed:
        preflight_files.absolute_board_files(world, os.path.dirname(os.path.abspath(args.sim_world)))
        world_path = write_run_copy(os.path.join(args.output, "sim_world_continuous.yaml"), args.sim_world, world,
                                    changed, "sim world")
    else:
        world_path = args.sim_world
    with open(solver_config) as f:
        solver = yaml.safe_load(f)
    exposures = {c["name"]: float((c.get("image") or {}).get("exposure_s", exposure)) for c in world["cameras"]}
    for c in solver.get("cameras") or []:
        if c.get("name") in cams:
            c["free_running"] = True
            c["exposure_s"] = exposures.get(c["name"], exposure)
    solver.setdefault("pairing", {})["mode"] = "moving"
    solver.setdefault("solver", {})["estimate_time_offset"] = True
    allow_sim_delivery_latency(solver)
    preflight_files.absolute_board_files(solver, os.path.dirname(os.path.abspath(solver_config)))
    solver_path = write_run_copy(os.path.join(args.output, "solver_continuous.yaml"), solver_config, solver,
                                 ["cameras free-running, their exposure_s", "pairing.mode moving",
                                  "solver.estimate_time_offset true"], "solver config")
    return world_path, solver_path, rate


def use_preflight(args):
    """The preflight.yaml of --use-preflight, or SystemExit while it cannot be used (2) or has
    findings that its proposals do not fix (5)."""
    try:
        return preflight_files.for_run(args.use_preflight, args.preflight)
    except preflight_files.PreflightFileError as e:
        print("sim_rig: --use-preflight: %s" % e, file=sys.stderr)
        raise SystemExit(2)
    except preflight_files.PreflightRefused as e:
        print("sim_rig: %s" % e, file=sys.stderr)
        raise SystemExit(5)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    plan_options.add_plan_arguments(ap)  # the sequencer's plan options, forwarded to it (plan_argv)
    ap.add_argument("--output", default=os.path.join(ROOT, "output", time.strftime("sim_%Y%m%d_%H%M%S")))
    ap.add_argument("--limit", type=int, default=0, help="only the first N poses (short runs)")
    ap.add_argument("--cameras", default="", help="comma-separated subset of the rig's cameras")
    ap.add_argument("--sim-world", default=None, help="the sim world (default config/sim_world.yaml; with "
                    "--board charuco %s)" % os.path.relpath(CHARUCO_WORLD, ROOT))
    ap.add_argument("--rig-config", default=os.path.join(ROOT, "config", "rig_nominal.yaml"))
    ap.add_argument("--turntable-config", default=os.path.join(ROOT, "config", "turntable.yaml"))
    ap.add_argument("--solver-config", dest="calibration_config", metavar="FILE",
                    default=os.path.join(ROOT, "config", "solver.yaml"),
                    help="the calibration node's solver configuration")
    ap.add_argument("--solve-timeout", type=float, default=120.0)
    ap.add_argument("--board", choices=("checkerboard", "charuco", "aprilgrid"), default="checkerboard",
                    help="charuco: the sim world %s and a near segment on its A0 ChArUco placement "
                         "near_charuco; aprilgrid: the sim world %s (a Kalibr AprilGrid target file as "
                         "is); default: the checkerboard alone" % (os.path.relpath(CHARUCO_WORLD, ROOT),
                                                                  os.path.relpath(APRILGRID_WORLD, ROOT)))
    ap.add_argument("--near-placement", metavar="NAME",
                    help="a second segment on this placement of the sim world (a near board seen in part)")
    ap.add_argument("--near-grid", default="2x2", metavar="OxI", help="poses per camera on the near placement")
    ap.add_argument("--near-step-deg", type=float, default=1.5, help="their step (deg)")
    ap.add_argument("--near-distance-m", type=float, default=0.5,
                    help="where the operator is asked to put the near board (its centre on the turntable's "
                         "axis at this distance; the nominal rig's placement)")
    ap.add_argument("--settle-dwell-s", type=float, default=None,
                    help="the turntable's settle dwell (s; config settle.dwell_s) for this run, written into a "
                         "copy of --turntable-config in the output folder (default %g s: the sim turntable's "
                         "ringing after a move, 30\" decaying with 0.15 s, is then down to a fraction of an "
                         "arcsecond, as the pairing's angle sigmas and the near board's corners need)"
                         % SIM_SETTLE_DWELL_S)
    ap.add_argument("--preflight", action="store_true",
                    help="the preflight only (rig_preflight): a few short moves and exposures measure the sim's encoder "
                         "noise, ringing, each camera's clock and corner noise; the table on screen, "
                         "DIR/preflight/preflight.yaml; exit 0 go, 5 fix this first")
    ap.add_argument("--use-preflight", metavar="FILE",
                    help="run with the values a preflight.yaml proposes (turntable, solver and rig files, copied to "
                         "the output folder); refused while it has findings its proposals do not fix")
    ap.add_argument("--seed", type=int, help="the sim world's seed (encoder and image noise) for this run")
    ap.add_argument("--encoder-noise-arcsec", type=float, help="the sim turntable's encoder noise for this run")
    ap.add_argument("--image-noise", type=float, metavar="DN", help="every sim camera's image noise for this run")
    ap.add_argument("--ringing", metavar="A,F,TAU",
                    help="the sim turntable's ringing after a move for this run: amplitude (arcsec), frequency (Hz), "
                         "time constant (s)")
    ap.add_argument("--camera-clock-offset", metavar="CAM:S", action="append", default=[],
                    help="a sim camera whose clock is S seconds off the turntable host's (repeatable)")
    ap.add_argument("--camera-netns", metavar="NAME",
                    help="run the camera nodes in this network namespace (a second host: a veth pair, "
                         "its own ROS_IP); needs --host-ip and --netns-ip, the two ends' addresses")
    ap.add_argument("--host-ip", help="with --camera-netns: this side's address (master, driver, calibration)")
    ap.add_argument("--netns-ip", help="with --camera-netns: the camera namespace's address")
    args = ap.parse_args()
    if args.board == "charuco":
        args.sim_world = args.sim_world or CHARUCO_WORLD
        args.near_placement = args.near_placement or "near_charuco"
    elif args.board == "aprilgrid":
        args.sim_world = args.sim_world or APRILGRID_WORLD
    args.sim_world = os.path.abspath(args.sim_world or DEFAULT_WORLD)
    if args.settle_dwell_s is None:   # a preflight's proposed dwell, if any, goes over it
        args.settle_dwell_s = SIM_SETTLE_DWELL_S
    try:
        clock_offsets = {c: float(v) for c, v in (x.split(":", 1) for x in args.camera_clock_offset)}
        ringing = [float(v) for v in args.ringing.split(",")] if args.ringing else None
        if ringing is not None and (len(ringing) != 3 or ringing[0] < 0 or ringing[1] <= 0 or ringing[2] <= 0):
            raise ValueError("--ringing expects A,F,TAU with A >= 0, F > 0, TAU > 0")
    except ValueError as e:
        ap.error("%s (--camera-clock-offset CAM:SECONDS, --ringing A,F,TAU)" % e)
    if args.plan_file:
        if not os.path.isfile(args.plan_file):
            ap.error("--plan-file %s: no such file" % args.plan_file)
        args.plan_file = os.path.abspath(args.plan_file)
    plan_name = plan_options.describe(args)
    if args.camera_netns and not (args.host_ip and args.netns_ip):
        ap.error("--camera-netns needs --host-ip and --netns-ip")

    os.makedirs(args.output, exist_ok=True)
    args.sim_world = world_for_run(args)
    preflight = None
    if args.use_preflight:
        preflight = use_preflight(args)
    multi_placement = False
    if args.plan == "best" and not args.plan_file:
        # The best plan within --minutes: planned once here (its placements make the sim world and
        # the solver configuration), then driven by the sequencer from its plan file.
        multi_placement = True
        if preflight is not None:
            # chosen on what the preflight measured (the corner noise, the encoders' window noise),
            # as real_rig.py does, not on the data sheet's values it corrected
            args.rig_config = preflight_files.apply(preflight, args.rig_config, "rig", args.output,
                                                    args.use_preflight)
        args.sim_world, args.calibration_config, args.plan_file = setup_best_plan(args)
    elif args.plan_file:
        with open(args.plan_file) as f:
            multi_placement = bool((yaml.safe_load(f) or {}).get("placements"))
    log_dir = os.path.join(args.output, "logs")
    os.makedirs(log_dir, exist_ok=True)
    results_dir = os.path.join(args.output, "results")
    host_ip = args.host_ip if args.camera_netns else "127.0.0.1"
    t0 = time.time()
    master = RosMaster(host=host_ip, home=os.path.join(args.output, "ros_home"), log_dir=log_dir)
    env, port = master.env, master.port
    os.environ.update({k: env[k] for k in ("ROS_MASTER_URI", "ROS_IP", "ROS_HOME")})
    start = master.start

    try:
        print("[sim_rig] roscore on port %d; logs in %s" % (port, log_dir), flush=True)
        with open(args.sim_world) as f:
            world = yaml.safe_load(f)
        cams = [c["name"] for c in world["cameras"]]
        if args.cameras:
            cams = [c for c in cams if c in args.cameras.split(",")]
        plan_argv = plan_options.plan_argv(args)
        rig_config = args.rig_config
        if args.near_placement:
            rig_config, plan_path = near_segment_setup(args, world, cams)
            plan_argv = ["--plan-file", plan_path]
            plan_name += " + %s poses per camera on %s" % (args.near_grid, args.near_placement)
            print("[sim_rig] near placement %s: nominal rig %s, plan %s"
                  % (args.near_placement, rig_config, plan_path), flush=True)
        if multi_placement:
            # the best plan's (or a plan file's) own solver configuration, with every placement
            solver_config = sim_delivery_latency(args.calibration_config, args.output)
        else:
            solver_config = solver_config_for_world(args, world, args.near_placement)
        if solver_config != args.calibration_config:
            print("[sim_rig] solver config for the sim world's boards: %s" % solver_config, flush=True)
        turntable_config = turntable_for_run(args)
        frame_rate = None
        if is_continuous(args) and not args.preflight:
            args.sim_world, solver_config, frame_rate = continuous_setup(args, rig_config, solver_config, cams)
            print("[sim_rig] continuous sweep: the sim cameras stream at %g Hz (each frame rendered over its "
                  "exposure's motion, as fast as this machine renders)" % frame_rate, flush=True)
        if preflight is not None:  # the preflight's values over the run's files
            turntable_config, solver_config, rig_config = preflight_files.apply_all(
                preflight, args.use_preflight, args.output, turntable_config, solver_config, rig_config)
            print("[sim_rig] with the preflight %s: %s, %s, %s" % (args.use_preflight, turntable_config, solver_config,
                                                                   rig_config), flush=True)
        start("turntable_driver", ["rosrun", "turntable_driver", "turntable_driver_node",
                                   "_config:=" + turntable_config, "_backend:=sim",
                                   "_sim_world:=" + args.sim_world])
        for c in cams:
            cmd = ["rosrun", "rig_camera", "camera_node", "_camera_name:=" + c, "_backend:=sim",
                   "_sim_world:=" + args.sim_world,
                   "_camera_info_url:=file://" + os.path.join(args.output, "camera_info", c + ".yaml")]
            if c in clock_offsets:
                cmd.append("_clock_offset_s:=%r" % clock_offsets[c])
            if frame_rate:
                cmd.append("_rate:=%r" % frame_rate)
            if args.camera_netns:   # the second host: its own interface and ROS_IP
                cmd = ["ip", "netns", "exec", args.camera_netns, "env", "ROS_IP=" + args.netns_ip] + cmd
            start("camera_" + c, cmd)
        if args.preflight:
            cmd = ["rosrun", "rig_preflight", "preflight", "--rig", rig_config, "--solver-config", solver_config,
                   "--turntable-config", turntable_config, "--output", os.path.join(args.output, "preflight")] + plan_argv
            if args.use_preflight:   # the files carry its proposals: they stay in this run's
                cmd += ["--previous", os.path.abspath(args.use_preflight)]
            if args.cameras:
                cmd += ["--cameras", args.cameras]
            print("[sim_rig] preflight: " + " ".join(cmd), flush=True)
            return subprocess.run(cmd, env=env).returncode
        calib = start("calibration_node", ["rosrun", "turntable_calibration", "calibration_node",
                                           "_config:=" + solver_config, "_output_dir:=" + results_dir,
                                           "_resume:=false"])
        import rospy
        from turntable_calibration_msgs.msg import CalibrationStatus
        rospy.init_node("sim_rig", anonymous=True, disable_signals=True)
        status = {}

        def on_status(m):
            status["state"], status["message"] = m.state, m.message
        rospy.Subscriber("/calibration/status", CalibrationStatus, on_status)
        seq_cmd = ["rosrun", "capture_sequencer", "sequencer"] + plan_argv + [
                   "--rig", rig_config, "--bag", os.path.join(args.output, "sweep.bag"), "--predict"]
        if solver_config != args.calibration_config or multi_placement:
            # Marker boards: the sim camera renders a board that fills the frame with markers in
            # about half a second, several seconds on a loaded 2-core machine (the capture answers
            # after it): a margin above the default 10 s.
            seq_cmd += ["--capture-timeout", "60"]
        if args.near_placement or multi_placement:
            # the sim operator puts up each placement's board when the sequencer pauses
            start("sim_board_operator", ["rosrun", "rig_camera", "sim_board_operator",
                                         "--cameras", str(len(cams)), "--timeout", "60"])
        else:
            seq_cmd.append("--no-pause")
        if args.limit:
            seq_cmd += ["--limit", str(args.limit)]
        if frame_rate:
            seq_cmd += ["--no-trigger", ",".join(cams)]
        if args.cameras:
            seq_cmd += ["--cameras", args.cameras]
        print("[sim_rig] sweep: " + " ".join(seq_cmd), flush=True)
        t_seq = time.time()
        seq = subprocess.run(seq_cmd, env=env)
        sweep_s = time.time() - t_seq
        if seq.returncode != 0:
            print("[sim_rig] the sequencer stopped with exit code %d" % seq.returncode, file=sys.stderr)
            return seq.returncode
        deadline = time.time() + args.solve_timeout
        while status.get("state") not in ("solved", "failed"):
            if time.time() > deadline or not calib.alive():
                print("[sim_rig] no calibration result (state %s):\n%s" % (status.get("state"), calib.tail()),
                      file=sys.stderr)
                return 1
            time.sleep(0.2)
        if status["state"] == "failed":
            print("[sim_rig] %s\n%s" % (status.get("message"), calib.tail(60)), file=sys.stderr)
            if os.path.exists(os.path.join(results_dir, "calibration_failed.yaml")):  # refused: say why
                print_verdict(results_dir, finish_results(results_dir, env))
            return 1
        # tf: the camera transforms as a positioning node would see them.
        import tf2_ros
        buf = tf2_ros.Buffer()
        tf2_ros.TransformListener(buf)
        tf_T = None
        if len(cams) > 1:
            tr = buf.lookup_transform(cams[0], cams[1], rospy.Time(0), rospy.Duration(10.0))
            q = tr.transform.rotation
            x, y, z, w = q.x, q.y, q.z, q.w
            tf_T = np.eye(4)
            tf_T[:3, :3] = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
            tf_T[:3, 3] = [tr.transform.translation.x, tr.transform.translation.y, tr.transform.translation.z]
        text, rel = report(os.path.join(results_dir, "calibration.yaml"), args.sim_world, tf_T)
        print(text)
        print_camera_times(os.path.join(results_dir, "calibration.yaml"), clock_offsets)
        print(plan_report(os.path.join(args.output, "sweep.bag"), os.path.join(args.output, "sweep.predicted.yaml"),
                          rel))
        print("sweep (turntable) time: %.1f s, the sequencer's run from its start to its last capture (wall clock)"
              % sweep_s)
        summary = {"plan": plan_name, "plan_arguments": plan_argv,
                   "results": results_dir, "seconds": time.time() - t0, "sweep_seconds": sweep_s,
                   "tf_max_difference": None if tf_T is None or not rel else float(np.abs(tf_T - rel[0][2]).max()),
                   "camera_to_camera": [{"from": a, "to": b, "rotation_error_rad": dR.tolist(),
                                         "translation_error_m": dt.tolist(), "rotation_sigma_rad": rs.tolist(),
                                         "translation_sigma_m": ts.tolist()} for a, b, _, dR, dt, rs, ts in rel]}
        with open(os.path.join(args.output, "summary.json"), "w") as f:
            import json
            json.dump(summary, f, indent=1)
        report_path = finish_results(results_dir, env)
        print("\n[sim_rig] %s plan done in %.1f s; results in %s" % (plan_name, time.time() - t0, results_dir))
        print_verdict(results_dir, report_path)
        return 0
    finally:
        master.shutdown()


if __name__ == "__main__":
    sys.exit(main())
