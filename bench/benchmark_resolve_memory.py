#!/usr/bin/python3
"""Peak memory of a large re-solve (issue 14): prints figures, asserts nothing.

    source install/setup.bash
    bench/benchmark_resolve_memory.py [--work DIR] [--images 2000] [--cameras 8] \
        [--baseline OTHER/install/lib/turntable_calibration/calibrate_bag]

An 8-camera world (bench/make_sim_world.py), the coverage plan at 2.25 deg, --images poses picked
evenly from it; their observations.yaml from synthetic corners (`rosrun rig_sim
make_sim_observations`: the true projections + 0.05 px noise, no rendering), then
`calibrate_bag --observations` (--no-report) under /usr/bin/time -v: peak RSS, wall and CPU time,
and the core's time split (from calibration.yaml). --baseline runs another calibrate_bag on the
same file and prints the largest difference of the reported sigmas between the two.
"""
import argparse
import os
import shutil
import sys
import tempfile

import numpy as np
import yaml

import benchmark_offline  # bench/: the folder of this script is on sys.path

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def sh(cmd):
    _, so, se = benchmark_offline.sh(cmd)
    return so, se


def timed(cmd):
    """benchmark_offline.timed (/usr/bin/time -v) as a dict: rc, wall, cpu (user + sys), rss (MB), stderr."""
    rc, _, se, wall, user, system, rss = benchmark_offline.timed(cmd)
    return {"rc": rc, "wall": wall, "cpu": user + system, "rss": rss, "stderr": se}


def sigmas(calibration_yaml):
    """{name: sigma} of every estimate in calibration.yaml (cameras, turntable, placements)."""
    with open(calibration_yaml) as f:
        c = yaml.safe_load(f)
    out = {}

    def walk(node, path):
        if isinstance(node, dict):
            if "sigma" in node and "value" in node:
                out[path] = node["sigma"]
            for k, v in node.items():
                walk(v, path + "." + str(k) if path else str(k))
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, "%s[%d]" % (path, i))
    walk(c, "")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--work", help="folder for the files (default: a temporary one, removed)")
    ap.add_argument("--images", type=int, default=2000)
    ap.add_argument("--cameras", type=int, default=8)
    ap.add_argument("--baseline", help="another calibrate_bag executable to run on the same observations")
    args = ap.parse_args(argv)
    work = args.work or tempfile.mkdtemp(prefix="benchmark_resolve_memory_")
    os.makedirs(work, exist_ok=True)
    print("work folder %s; %d cores; load average %s" % (work, os.cpu_count(),
                                                         " ".join("%.2f" % x for x in os.getloadavg())))
    world, rig = os.path.join(work, "world.yaml"), os.path.join(work, "rig.yaml")
    sh([sys.executable, os.path.join(HERE, "make_sim_world.py"), "--cameras", args.cameras, "--world", world,
        "--rig", rig])
    plan = benchmark_offline.plan_poses(rig, "coverage", step_deg=2.25)
    idx = np.unique(np.round(np.linspace(0, len(plan) - 1, min(args.images, len(plan)))).astype(int))
    poses = os.path.join(work, "poses.txt")
    benchmark_offline.write_poses(poses, [plan[i] for i in idx])
    obs = os.path.join(work, "observations.yaml")
    _, se = sh(["rosrun", "rig_sim", "make_sim_observations", "--world", world, "--poses", poses, "--output", obs])
    print(se.strip())
    names = ["cam%d" % i for i in range(args.cameras)]
    cfg = os.path.join(work, "config.yaml")
    with open(cfg, "w") as f:
        f.write("board:\n  inner_corners: [9, 6]\n  square_size: 0.05\ncameras:\n")
        for n in names:
            f.write("  - name: %s\n    image_topic: /%s/image_raw\n" % (n, n))
    programs = [("this build", ["rosrun", "turntable_calibration", "calibrate_bag"])]
    if args.baseline:
        programs.append(("baseline", [args.baseline]))
    results = {}
    print("\n%-11s %9s %9s %10s %s" % ("program", "wall s", "CPU s", "peak RSS", "exit"))
    for label, cmd in programs:
        out = os.path.join(work, "out_" + label.replace(" ", "_"))
        r = timed(cmd + ["--observations", obs, "--config", cfg, "--output", out, "--no-report"])
        print("%-11s %9.1f %9.1f %7.0f MB %d" % (label, r["wall"], r["cpu"], r["rss"], r["rc"]))
        if r["rc"] != 0:
            print(r["stderr"][-2000:])
            continue
        results[label] = sigmas(os.path.join(out, "calibration.yaml"))
    if len(results) == 2:
        a, b = results["this build"], results["baseline"]
        common = [k for k in a if k in b and a[k] and b[k] and np.isfinite(a[k]) and np.isfinite(b[k])]
        rel = [abs(a[k] - b[k]) / abs(b[k]) for k in common]
        worst = int(np.argmax(rel)) if rel else -1
        print("reported sigmas: %d compared, largest relative difference %.2e (%s)" % (
            len(common), max(rel) if rel else float("nan"), common[worst] if rel else "-"))
    if not args.work:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
