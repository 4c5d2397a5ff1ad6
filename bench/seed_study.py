#!/usr/bin/python3
"""Camera-to-camera errors against the sim truth over several noise seeds, beside the reported
sigmas (issue "live pipeline" acceptance). For each seed the sweep is rendered into a bag
(scripts/make_sim_bag.py, the sim world's true rig) and calibrated with calibrate_bag.

    bench/seed_study.py [--plan paper|coverage] [--seeds 10] [--every N] [--workdir DIR]
                        [--world W.yaml] [--config SOLVER.yaml] [--json FILE]

Prints per seed the rotation / translation errors and sigmas, then the RMS of the errors against
the RMS of the sigmas per axis, the share of axes within 3 sigma, and the share of the
projection-uncertainty grid points whose truth lies within 3 sigma (calibration_validation.sim_truth.projection_grid_within).
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
from calibration_validation import sim_truth  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plan", default="paper", choices=["paper", "coverage"])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--every", type=int, default=1, help="keep every N-th pose of the plan")
    ap.add_argument("--world", default=os.path.join(ROOT, "config", "sim_world.yaml"))
    ap.add_argument("--config", default=os.path.join(ROOT, "config", "solver.yaml"))
    ap.add_argument("--workdir", default="")
    ap.add_argument("--first-seed", type=int, default=1, help="seeds first-seed .. first-seed + seeds - 1")
    ap.add_argument("--json", metavar="FILE", help="also write the per-seed errors and sigmas (arcsec, mm) and the "
                    "per-axis figures to FILE (bench/preflight_study.py reads it)")
    args = ap.parse_args()
    work = args.workdir or tempfile.mkdtemp(prefix="seed_study_")
    os.makedirs(work, exist_ok=True)
    ARC = 180 / np.pi * 3600
    errs, sigs, used = [], [], []
    grid = [0, 0]  # projection-uncertainty grid points within 3 sigma of the truth, all
    print("plan %s, %d seeds, work in %s" % (args.plan, args.seeds, work))
    print("%4s %28s %28s %28s %28s" % ("seed", "rot err (arcsec) x y z", "rot sigma", "trans err (mm) x y z", "trans sigma"))
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        bag = os.path.join(work, "%s_%d.bag" % (args.plan, seed))
        out = os.path.join(work, "%s_%d" % (args.plan, seed))
        cmd = [sys.executable, os.path.join(ROOT, "scripts", "make_sim_bag.py"), "--plan", args.plan, "--output", bag,
               "--seed", str(seed), "--world", args.world, "--quiet"]
        if args.every > 1:
            cmd += ["--every", str(args.every)]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        r = subprocess.run(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", bag, "--config", args.config,
                            "--output", out, "--no-report"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        os.remove(bag)
        if r.returncode != 0:
            print("%4d calibrate_bag failed:\n%s" % (seed, r.stdout.decode()[-2000:]))
            continue
        _, rel = sim_truth.report(os.path.join(out, "calibration.yaml"), args.world)
        # The lens model's error against the truth beside the projection uncertainty (issue 16).
        cal = yaml.safe_load(open(os.path.join(out, "calibration.yaml")))
        truth, world = sim_truth.truth_from_world(args.world)
        for name, cam in cal["cameras"].items():
            if name in truth["cameras"]:
                w, n = sim_truth.projection_grid_within(cam, truth["cameras"][name], cal["turntable"], world.get("turntable", {}))
                grid[0] += w
                grid[1] += n
        a, b, T, dR, dt, rs, ts = rel[0]
        errs.append(np.concatenate([dR * ARC, dt * 1e3]))
        sigs.append(np.concatenate([rs * ARC, ts * 1e3]))
        used.append(seed)
        f = lambda v: " ".join("%8.3f" % x for x in v)  # noqa: E731
        print("%4d %28s %28s %28s %28s" % (seed, f(dR * ARC), f(rs * ARC), f(dt * 1e3), f(ts * 1e3)))
    if not errs:
        return 1
    E, S = np.array(errs), np.array(sigs)
    rms_e = np.sqrt((E ** 2).mean(axis=0))
    rms_s = np.sqrt((S ** 2).mean(axis=0))
    names = ["rot x", "rot y", "rot z", "t x", "t y", "t z"]
    rms_es = np.sqrt(((E / S) ** 2).mean(axis=0))
    print("\n%-6s %12s %12s %8s %14s" % ("axis", "RMS error", "RMS sigma", "ratio", "RMS(err/sig)"))
    for i, n in enumerate(names):
        u = "arcsec" if i < 3 else "mm"
        print("%-6s %9.4f %s %9.4f %s %8.2f %14.2f" % (n, rms_e[i], u[:2], rms_s[i], u[:2], rms_e[i] / rms_s[i],
                                                      rms_es[i]))
    within = (np.abs(E) < 3 * S).mean()
    print("axes within 3 sigma: %.0f %% of %d; overall RMS(error/sigma) = %.2f" % (
        100 * within, E.size, np.sqrt(((E / S) ** 2).mean())))
    if args.json:
        import json
        with open(args.json, "w") as f:
            json.dump({"plan": args.plan, "world": os.path.abspath(args.world), "config": os.path.abspath(args.config),
                       "seeds": used, "axes": names, "errors": E.tolist(), "sigmas": S.tolist(),
                       "rms_error": rms_e.tolist(), "rms_sigma": rms_s.tolist(), "rms_error_over_sigma": rms_es.tolist(),
                       "within_3_sigma": float(within), "grid_within": grid}, f, indent=1)
    if grid[1]:
        print("lens model against the truth within 3 sigma of the projection uncertainty: %.1f %% of %d grid points "
              "(every camera and seed, the whole image, corners included)" % (100.0 * grid[0] / grid[1], grid[1]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
