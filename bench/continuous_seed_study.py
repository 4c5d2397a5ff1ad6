#!/usr/bin/python3
"""Stop-and-go against the continuous sweep on renders, over noise seeds (issue 32's acceptance).
A study that prints figures, not a test.

    bench/continuous_seed_study.py [--seeds 10] [--first-seed 1] [--modes stop-and-go,continuous]
        [--lattice paper] [--passes 2] [--clock-offset cam1:0.02] [--line-delay-us 15]
        [--estimate-rolling-shutter] [--no-estimate-time-offset] [--workdir DIR] [--json FILE]

Per seed and mode the sweep is rendered into a bag by rig_sim's make_sim_bag from the sim world
(--world, default config/sim_world.yaml) and calibrated by calibrate_bag:
  stop-and-go  the lattice's stop-and-go plan (scripts/make_sim_bag.py --plan LATTICE), solver
               configuration --config as is;
  continuous   the lattice's continuous plan (sweep_planner.continuous, --passes passes: each pass
               sweeps every row again, the other way), rendered by `make_sim_bag --sweep` with the
               cameras' exposure (planning.continuous.exposure_s) over the motion, --frame-rate;
               a copy of --config with pairing.mode moving, the cameras' exposure_s, and each
               camera's clock offset estimated (solver.estimate_time_offset, unless
               --no-estimate-time-offset) and, with --line-delay-us, the rolling shutter's line delay
               given or estimated (--estimate-rolling-shutter), or left out of the configuration
               (--unmodelled-rolling-shutter: what the fit check must catch).
Prints per run the turntable time (the bag's span less make_sim_bag's one-second rest), the images
used, the camera-to-camera errors against the truth beside the reported 1-sigma, and for the
continuous runs each camera's estimated clock offset and line delay against the truth; then per
mode the RMS of error / sigma per axis, the share within 3 sigma, usable images per minute of
turntable time and the mean 1-sigma scaled to one minute of turntable time (sigma x sqrt(time):
the figure two plans of different lengths compare at equal time).
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
from calibration_validation import sim_truth  # noqa: E402

ARC = 180 / math.pi * 3600
REST_S = 1.0  # make_sim_bag: the turntable rests at (0, 0) for a second before the first move


def run(cmd, log):
    with open(log, "w") as f:
        r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        with open(log) as f:
            tail = f.read()[-3000:]
        raise RuntimeError("%s failed (exit %d), log %s:\n%s" % (" ".join(cmd), r.returncode, log, tail))


def bag_seconds(bag):
    import rosbag
    with rosbag.Bag(bag) as b:
        return b.get_end_time() - b.get_start_time() - REST_S


def continuous_files(args, work, seed):
    """(sweep file, sim world, solver configuration) of a continuous run."""
    from sweep_planner import continuous
    from sweep_planner.rig import load_rig
    rig = load_rig(args.rig)
    st = continuous.settings(rig)
    plan = continuous.make_continuous_plan(rig, args.lattice, passes=args.passes)
    sweep = os.path.join(work, "continuous.sweep.txt")
    with open(sweep, "w") as f:
        f.write("# %s lattice swept continuously, %d pass(es) (bench/continuous_seed_study.py)\n"
                % (args.lattice, args.passes))
        for r in plan.rows:
            f.write(r.to_line() + "\n")
    with open(args.world) as f:
        world = yaml.safe_load(f)
    for c in world["cameras"]:
        img = c.setdefault("image", {})
        img["exposure_s"] = float(st["exposure_s"])
        if args.line_delay_us:
            img["rolling_shutter_line_delay_us"] = float(args.line_delay_us)
    wbase = os.path.dirname(os.path.abspath(args.world))
    for key in ("board",):
        b = world.get(key) or {}
        if "kalibr_target" in b:
            b["kalibr_target"] = os.path.join(wbase, b["kalibr_target"])
    world_path = os.path.join(work, "world_continuous.yaml")
    with open(world_path, "w") as f:
        yaml.safe_dump(world, f, sort_keys=False)
    with open(args.config) as f:
        solver = yaml.safe_load(f)
    for c in solver["cameras"]:
        c["exposure_s"] = float(st["exposure_s"])
        if args.line_delay_us and not args.estimate_rolling_shutter and not args.unmodelled_rolling_shutter:
            c["rolling_shutter_line_delay_us"] = float(args.line_delay_us)
    solver.setdefault("pairing", {})["mode"] = "moving"
    solver.setdefault("solver", {})["estimate_time_offset"] = not args.no_estimate_time_offset
    solver["solver"]["estimate_rolling_shutter"] = bool(args.estimate_rolling_shutter)
    cbase = os.path.dirname(os.path.abspath(args.config))
    b = solver.get("board") or {}
    if "kalibr_target" in b:
        b["kalibr_target"] = os.path.join(cbase, b["kalibr_target"])
    solver_path = os.path.join(work, "solver_continuous.yaml")
    with open(solver_path, "w") as f:
        yaml.safe_dump(solver, f, sort_keys=False)
    return sweep, world_path, solver_path, plan


def one_run(args, work, mode, seed, files):
    bag = os.path.join(work, "%s_%d.bag" % (mode, seed))
    out = os.path.join(work, "%s_%d" % (mode, seed))
    truth = os.path.join(work, "%s_%d.truth.yaml" % (mode, seed))
    if mode == "stop-and-go":
        world, config = args.world, args.config
        cmd = [sys.executable, os.path.join(ROOT, "scripts", "make_sim_bag.py"), "--plan", args.lattice,
               "--world", world, "--output", bag]
    else:
        sweep, world, config, _ = files
        cmd = ["rosrun", "rig_sim", "make_sim_bag", "--world", world, "--sweep", sweep, "--output", bag,
               "--plan-kind", "continuous", "--frame-rate", str(args.frame_rate)]
        for c in args.clock_offset:
            cmd += ["--camera-clock-offset", c]
    cmd += ["--seed", str(seed), "--truth", truth, "--quiet"]
    run(cmd, out + ".render.log")
    seconds = bag_seconds(bag)
    try:
        run(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", bag, "--config", config, "--output", out,
             "--no-report"], out + ".calibrate.log")
    finally:
        if not args.keep_bags and os.path.exists(bag) and not os.path.exists(os.path.join(out, "calibration.yaml")):
            os.remove(bag)
    if not args.keep_bags:
        os.remove(bag)
    _, rel = sim_truth.report(os.path.join(out, "calibration.yaml"), world)
    cal = yaml.safe_load(open(os.path.join(out, "calibration.yaml")))
    used = sum(int(c.get("num_images", 0)) for c in cal["cameras"].values())
    a, b, T, dR, dt, rs, ts = rel[0]
    timing = {}
    tt = yaml.safe_load(open(truth)).get("camera_timing") or {}
    for name, c in cal["cameras"].items():
        if "time_offset_s" in c or "rolling_shutter_line_delay_us" in c:
            t = tt.get(name, {})
            timing[name] = {
                "offset_ms": 1e3 * float(c.get("time_offset_s", 0.0)),
                "offset_sigma_ms": 1e3 * float(c.get("time_offset_sigma_s", 0.0)),
                "offset_true_ms": 1e3 * float(t.get("clock_offset_s", 0.0)),
                "line_delay_us": float(c.get("rolling_shutter_line_delay_us", 0.0)),
                "line_delay_sigma_us": float(c.get("rolling_shutter_line_delay_sigma_us", 0.0)),
                "line_delay_true_us": float(t.get("rolling_shutter_line_delay_us", 0.0))}
    return {"seed": seed, "mode": mode, "turntable_s": seconds, "images_used": used,
            "errors": np.concatenate([dR * ARC, dt * 1e3]).tolist(),
            "sigmas": np.concatenate([rs * ARC, ts * 1e3]).tolist(), "timing": timing}


def summarize(mode, runs):
    E = np.array([r["errors"] for r in runs])
    S = np.array([r["sigmas"] for r in runs])
    secs = np.array([r["turntable_s"] for r in runs])
    used = np.array([r["images_used"] for r in runs])
    names = ["rot x", "rot y", "rot z", "t x", "t y", "t z"]
    print("\n%s: %d seeds, turntable time %.1f s, %d images used (%.0f per minute of turntable time)"
          % (mode, len(runs), secs.mean(), used.mean(), 60.0 * used.mean() / secs.mean()))
    print("%-6s %14s %14s %14s %10s %22s" % ("axis", "RMS error", "RMS sigma", "RMS(err/sig)", "max|z|",
                                              "sigma x sqrt(min)"))
    for i, n in enumerate(names):
        u = "\"" if i < 3 else "mm"
        z = E[:, i] / S[:, i]
        print("%-6s %12.4f%-2s %12.4f%-2s %14.2f %10.2f %20.4f%-2s" % (
            n, np.sqrt((E[:, i] ** 2).mean()), u, np.sqrt((S[:, i] ** 2).mean()), u, np.sqrt((z ** 2).mean()),
            np.abs(z).max(), np.sqrt((S[:, i] ** 2).mean()) * math.sqrt(secs.mean() / 60.0), u))
    print("axes within 3 sigma: %.0f %% of %d; overall RMS(error/sigma) %.2f"
          % (100 * (np.abs(E) < 3 * S).mean(), E.size, np.sqrt(((E / S) ** 2).mean())))
    cams = sorted(set(c for r in runs for c in r["timing"]))
    for c in cams:
        t = [r["timing"][c] for r in runs if c in r["timing"]]
        zo = np.array([(x["offset_ms"] - x["offset_true_ms"]) / x["offset_sigma_ms"] for x in t
                       if x["offset_sigma_ms"] > 0])
        eo = np.array([x["offset_ms"] - x["offset_true_ms"] for x in t])
        line = "%s clock offset: true %.3f ms, error RMS %.4f ms (max %.4f), sigma %.4f ms" % (
            c, t[0]["offset_true_ms"], np.sqrt((eo ** 2).mean()), np.abs(eo).max(),
            np.mean([x["offset_sigma_ms"] for x in t]))
        if zo.size:
            line += ", RMS(err/sig) %.2f, max|z| %.2f" % (np.sqrt((zo ** 2).mean()), np.abs(zo).max())
        print(line)
        if any(x["line_delay_true_us"] or x["line_delay_sigma_us"] for x in t):
            el = np.array([x["line_delay_us"] - x["line_delay_true_us"] for x in t])
            zl = np.array([(x["line_delay_us"] - x["line_delay_true_us"]) / x["line_delay_sigma_us"] for x in t
                           if x["line_delay_sigma_us"] > 0])
            line = "%s line delay: true %.2f us, error RMS %.3f us (max %.3f), sigma %.3f us" % (
                c, t[0]["line_delay_true_us"], np.sqrt((el ** 2).mean()), np.abs(el).max(),
                np.mean([x["line_delay_sigma_us"] for x in t]))
            if zl.size:
                line += ", RMS(err/sig) %.2f, max|z| %.2f" % (np.sqrt((zl ** 2).mean()), np.abs(zl).max())
            print(line)
    return {"mode": mode, "seeds": [r["seed"] for r in runs], "turntable_s": float(secs.mean()),
            "images_used": float(used.mean()), "rms_sigma": np.sqrt((S ** 2).mean(axis=0)).tolist(),
            "rms_z": np.sqrt(((E / S) ** 2).mean(axis=0)).tolist()}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--modes", default="stop-and-go,continuous")
    ap.add_argument("--lattice", default="paper", choices=("paper", "coverage"))
    ap.add_argument("--passes", type=int, default=2, help="continuous: passes over the lattice (default 2: about "
                    "the stop-and-go plan's turntable time)")
    ap.add_argument("--frame-rate", type=float, default=30.0)
    ap.add_argument("--clock-offset", action="append", default=[], metavar="CAM:S",
                    help="continuous: a camera's clock ahead of the turntable's by S seconds (repeatable)")
    ap.add_argument("--line-delay-us", type=float, default=0.0, help="continuous: every camera a rolling shutter")
    ap.add_argument("--estimate-rolling-shutter", action="store_true")
    ap.add_argument("--unmodelled-rolling-shutter", action="store_true",
                    help="with --line-delay-us: the solver configuration knows no rolling shutter (the fit check's case)")
    ap.add_argument("--no-estimate-time-offset", action="store_true")
    ap.add_argument("--rig", default=os.path.join(ROOT, "config", "rig_nominal.yaml"))
    ap.add_argument("--world", default=os.path.join(ROOT, "config", "sim_world.yaml"))
    ap.add_argument("--config", default=os.path.join(ROOT, "config", "solver.yaml"))
    ap.add_argument("--workdir", default="")
    ap.add_argument("--keep-bags", action="store_true")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args()
    args.world, args.config, args.rig = (os.path.abspath(p) for p in (args.world, args.config, args.rig))
    work = args.workdir or tempfile.mkdtemp(prefix="continuous_seed_study_")
    os.makedirs(work, exist_ok=True)
    modes = args.modes.split(",")
    files = continuous_files(args, work, 0) if "continuous" in modes else None
    if files:
        plan = files[3]
        print("continuous plan: %d rows (%d pass(es) of the %s lattice), speeds %s deg/s; sweep file %s"
              % (len(plan.rows), args.passes, args.lattice,
                 ", ".join("%.2f" % math.degrees(s) for s in sorted(set(r.speed for r in plan.rows))), files[0]))
    print("work in %s" % work)
    results = {m: [] for m in modes}
    f = lambda v: " ".join("%7.3f" % x for x in v)  # noqa: E731
    print("%-12s %4s %7s %6s %24s %24s %24s %24s" % ("mode", "seed", "time s", "images", "rot err \" x y z",
                                                    "rot sigma", "trans err mm", "trans sigma"))
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        for mode in modes:
            try:
                r = one_run(args, work, mode, seed, files)
            except RuntimeError as e:
                print("%-12s %4d FAILED: %s" % (mode, seed, e), flush=True)
                continue
            results[mode].append(r)
            E, S = r["errors"], r["sigmas"]
            print("%-12s %4d %7.1f %6d %24s %24s %24s %24s" % (mode, seed, r["turntable_s"], r["images_used"],
                                                             f(E[:3]), f(S[:3]), f(E[3:]), f(S[3:])), flush=True)
            for c, t in sorted(r["timing"].items()):
                print("%17s %s: offset %.4f ms (true %.4f, sigma %.4f); line delay %.3f us (true %.2f, sigma %.3f)"
                      % ("", c, t["offset_ms"], t["offset_true_ms"], t["offset_sigma_ms"], t["line_delay_us"],
                         t["line_delay_true_us"], t["line_delay_sigma_us"]), flush=True)
    summary = [summarize(m, results[m]) for m in modes if results[m]]
    if len(summary) == 2:
        a, b = summary
        ratio = [sb * math.sqrt(b["turntable_s"]) / (sa * math.sqrt(a["turntable_s"]))
                 for sa, sb in zip(a["rms_sigma"], b["rms_sigma"])]
        print("\n%s / %s: usable images per minute %.1fx; 1-sigma at equal turntable time (sigma x sqrt(time)) "
              "rot %s, trans %s" % (b["mode"], a["mode"], (b["images_used"] / b["turntable_s"])
                                    / (a["images_used"] / a["turntable_s"]),
                                    " ".join("%.2f" % x for x in ratio[:3]), " ".join("%.2f" % x for x in ratio[3:])))
    if args.json:
        with open(args.json, "w") as fjs:
            json.dump({"runs": results, "summary": summary}, fjs, indent=1)
    return 0 if all(results[m] for m in modes) else 1


if __name__ == "__main__":
    sys.exit(main())
