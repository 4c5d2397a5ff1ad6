#!/usr/bin/python3
"""Benchmark of calibrate_bag on compressed bags (issue 14): prints figures, asserts nothing.

    source install/setup.bash
    bench/benchmark_bag_compression.py [--work DIR] [--repeats 3] \
        [--baseline OTHER/install/lib/turntable_calibration/calibrate_bag]

The paper's sweep (32 images 1920x1080, 2 cameras) rendered by make_sim_bag three times from one
seed: uncompressed, bz2 (what `rosbag record --bz2` writes) and lz4 chunks. calibrate_bag on each
(--no-report), `--repeats` runs (the programs taking turns): wall time (least and median), CPU time,
peak RSS (/usr/bin/time -v) of the median run, the time calibrate_bag reports for reading the
compressed bag ("decompressed over N threads in S s": this build's includes the detection that
overlaps it), and whether the observations equal the uncompressed bag's.
--baseline times another calibrate_bag (e.g. one built before the parallel decompression) on the
same bags, for the before/after figure. The machine's load average is printed: the machine is
shared, and wall times scale with it.
"""
import argparse
import os
import re
import shutil
import sys
import tempfile
import time

import benchmark_offline  # bench/: the folder of this script is on sys.path

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def sh(cmd):
    _, so, se = benchmark_offline.sh(cmd)
    return so, se


def timed(cmd):
    """benchmark_offline.timed (/usr/bin/time -v) as a dict: rc, wall, cpu (user + sys), rss (MB), stderr."""
    rc, _, se, wall, user, system, rss = benchmark_offline.timed(cmd)
    m = re.search(r"decompressed over (\d+) threads in ([0-9.]+) s", se)
    return {"rc": rc, "wall": wall, "cpu": user + system, "rss": rss,
            "decompress": float(m.group(2)) if m else float("nan"), "stderr": se}


def observations_body(path):
    """observations.yaml without the lines that name the bag or the time of writing."""
    with open(path) as f:
        return [ln for ln in f if not ln.lstrip().startswith(("created", "source"))]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--work", help="folder for bags and results (default: a temporary one, removed)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--baseline", help="another calibrate_bag executable to time on the same bags")
    ap.add_argument("--seed", type=int, default=11)
    args = ap.parse_args(argv)
    work = args.work or tempfile.mkdtemp(prefix="benchmark_bag_compression_")
    os.makedirs(work, exist_ok=True)
    print("work folder %s; %d cores; load average %s" % (work, os.cpu_count(),
                                                         " ".join("%.2f" % x for x in os.getloadavg())))
    poses = benchmark_offline.plan_poses(os.path.join(ROOT, "config", "rig_nominal.yaml"), "paper")
    pp = os.path.join(work, "paper.poses.txt")
    benchmark_offline.write_poses(pp, poses)
    world = os.path.join(ROOT, "config", "sim_world.yaml")
    cfg = os.path.join(work, "config.yaml")
    with open(cfg, "w") as f:
        f.write("board:\n  inner_corners: [9, 6]\n  square_size: 0.05\ncameras:\n")
        for c in ("cam0", "cam1"):
            f.write("  - name: %s\n    image_topic: /%s/image_raw\n    fixed: [k3]\n" % (c, c))
    programs = [("this build", "calibrate_bag")]
    if args.baseline:
        programs.append(("baseline", args.baseline))
    bags = {}
    for comp in ("none", "bz2", "lz4"):
        bag = os.path.join(work, "paper_%s.bag" % comp)
        t0 = time.time()
        sh(["rosrun", "rig_sim", "make_sim_bag", "--world", world, "--poses", pp, "--output", bag, "--seed", args.seed,
            "--compression", comp, "--quiet"])
        bags[comp] = bag
        print("bag %-4s: %d images, %5.1f MB, written in %.1f s" % (comp, len(poses), os.path.getsize(bag) / 1e6,
                                                                     time.time() - t0))
        sh(["cat", bag])  # in the page cache, as a second run would find it
    print("\n%-11s %-5s %-40s %6s %7s %7s %9s %9s %s" % ("program", "bag", "wall s (runs)", "least", "median",
                                                           "CPU s", "read s", "peak RSS", "observations"))
    # The programs take turns run by run, so that a change of the machine's load falls on both.
    results = {}
    for comp in ("none", "bz2", "lz4"):
        for i in range(args.repeats):
            for label, prog in programs:
                out = os.path.join(work, "out_%s_%s_%d" % (label.replace(" ", "_"), comp, i))
                cmd = ([prog] if os.path.sep in prog else ["rosrun", "turntable_calibration", prog])
                r = timed(cmd + ["--bag", bags[comp], "--config", cfg, "--output", out, "--no-report"])
                r["obs"] = os.path.join(out, "observations.yaml")
                results.setdefault((label, comp), []).append(r)
    for label, _ in programs:
        reference = None
        for comp in ("none", "bz2", "lz4"):
            runs = results[(label, comp)]
            by_wall = sorted(runs, key=lambda r: r["wall"])
            med = by_wall[len(runs) // 2]
            same = "-"
            if os.path.exists(med["obs"]):
                body = observations_body(med["obs"])
                if comp == "none":
                    reference = body
                    same = "reference (%d lines)" % len(body)
                elif reference is not None:
                    same = "equal to the uncompressed bag's" if body == reference else "DIFFERENT"
            print("%-11s %-5s %-40s %6.2f %7.2f %7.2f %9.2f %6.0f MB %s%s" % (
                label, comp, ", ".join("%.2f" % r["wall"] for r in runs), by_wall[0]["wall"], med["wall"], med["cpu"],
                med["decompress"], med["rss"], same, "" if med["rc"] == 0 else "  (exit %d)" % med["rc"]))
    print("load average after: %s" % " ".join("%.2f" % x for x in os.getloadavg()))
    if not args.work:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
