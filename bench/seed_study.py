#!/usr/bin/python3
"""Camera-to-camera errors against the sim truth over several noise seeds, beside the reported
sigmas (issue "live pipeline" acceptance). For each seed the sweep is rendered into a bag
(scripts/make_sim_bag.py, the sim world's true rig) and calibrated with calibrate_bag.

    bench/seed_study.py [--plan paper|coverage] [--seeds 10] [--every N] [--workdir DIR]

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
    args = ap.parse_args()
    work = args.workdir or tempfile.mkdtemp(prefix="seed_study_")
    os.makedirs(work, exist_ok=True)
    ARC = 180 / np.pi * 3600
    errs, sigs = [], []
    grid = [0, 0]  # projection-uncertainty grid points within 3 sigma of the truth, all
    print("plan %s, %d seeds, work in %s" % (args.plan, args.seeds, work))
    print("%4s %28s %28s %28s %28s" % ("seed", "rot err (arcsec) x y z", "rot sigma", "trans err (mm) x y z", "trans sigma"))
    for seed in range(1, args.seeds + 1):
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
        f = lambda v: " ".join("%8.3f" % x for x in v)  # noqa: E731
        print("%4d %28s %28s %28s %28s" % (seed, f(dR * ARC), f(rs * ARC), f(dt * 1e3), f(ts * 1e3)))
    if not errs:
        return 1
    E, S = np.array(errs), np.array(sigs)
    rms_e = np.sqrt((E ** 2).mean(axis=0))
    rms_s = np.sqrt((S ** 2).mean(axis=0))
    names = ["rot x", "rot y", "rot z", "t x", "t y", "t z"]
    print("\n%-6s %12s %12s %8s" % ("axis", "RMS error", "RMS sigma", "ratio"))
    for i, n in enumerate(names):
        u = "arcsec" if i < 3 else "mm"
        print("%-6s %9.4f %s %9.4f %s %8.2f" % (n, rms_e[i], u[:2], rms_s[i], u[:2], rms_e[i] / rms_s[i]))
    within = (np.abs(E) < 3 * S).mean()
    print("axes within 3 sigma: %.0f %% of %d; overall RMS(error/sigma) = %.2f" % (
        100 * within, E.size, np.sqrt(((E / S) ** 2).mean())))
    if grid[1]:
        print("lens model against the truth within 3 sigma of the projection uncertainty: %.1f %% of %d grid points "
              "(every camera and seed, the whole image, corners included)" % (100.0 * grid[0] / grid[1], grid[1]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
