#!/usr/bin/python3
"""Plans a sweep and writes the bag the simulated rig would record (no ROS master).

    scripts/make_sim_bag.py --plan paper --output /tmp/paper.bag [--encoding bgr8] [--seed 3]
    scripts/make_sim_bag.py --plan coverage --world W.yaml --rig R.yaml --output big.bag --limit 2000
    scripts/make_sim_bag.py --plan verify --calibration DIR/calibration.yaml --output verify.bag \
        [--change-camera cam1:30,0,0,0,0,0]     # the re-verification plan, cam1 knocked by 30"
    scripts/make_sim_bag.py --plan continuous --output /tmp/sweep.bag [--continuous-lattice coverage]

The plan comes from sweep_planner.planning (the sequencer's own planner) on the NOMINAL rig
(--rig, default config/rig_nominal.yaml); the poses are written to a text file (--poses, default
<bag>.poses.txt: `camera outer_rad inner_rad segment`), then `rosrun rig_sim make_sim_bag`
renders them with the TRUE sim world (--world, default config/sim_world.yaml) into the bag.
`--plan continuous` (issue 32): the rows of the continuous plan (sweep_planner.continuous) are
written to a sweep file instead (--sweep, default <bag>.sweep.txt: one SweepRow.to_line() per row,
`segment camera axis start_outer start_inner end_outer end_inner speed run_up cams`, rad, rad/s),
rendered by `rosrun rig_sim make_sim_bag --sweep FILE` (the turntable sweeping, the cameras streaming).
Every option this script does not know (e.g. --encoding, --seed, --camera-info, --truth,
--no-capture-log, --threads, --quiet) goes to make_sim_bag unchanged; see `rosrun rig_sim
make_sim_bag --help`. Needs the workspace sourced (source install/setup.bash).
"""
import argparse
import dataclasses
import math
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def plan_poses(rig_path, kind, cameras=None, step_deg=None, limit=0, every=1, calibration=None, max_poses=None):
    """[(camera, outer, inner, segment)] of the sequencer's plan `kind` on the nominal rig (verify:
    the re-verification plan of `calibration`), made as the sequencer makes it (sweep_planner.plan_choice)."""
    from sweep_planner.plan_choice import plan_from_options
    from sweep_planner.rig import load_rig
    rig = load_rig(rig_path)
    if step_deg:
        rig = dataclasses.replace(rig, step=math.radians(step_deg))
    chosen = plan_from_options(rig, argparse.Namespace(plan=kind, calibration=calibration, max_poses=max_poses),
                               cameras)
    for line in chosen.preamble:
        print(line, file=sys.stderr)
    plan = chosen.plan
    poses = [(p.camera, p.outer, p.inner, p.segment) for p in plan.poses()]
    if every > 1:
        poses = poses[::every]
    if limit:
        poses = poses[:limit]
    return poses


def plan_rows(rig_path, cameras=None, step_deg=None, lattice=None, limit=0):
    """The rows of the continuous plan on the nominal rig (sweep_planner.plan_choice, as the sequencer
    makes it): [SweepRow]."""
    from sweep_planner.plan_choice import plan_from_options
    from sweep_planner.rig import load_rig
    rig = load_rig(rig_path)
    if step_deg:
        rig = dataclasses.replace(rig, step=math.radians(step_deg))
    chosen = plan_from_options(rig, argparse.Namespace(plan="continuous", continuous_lattice=lattice), cameras)
    for line in chosen.preamble:
        print(line, file=sys.stderr)
    rows = list(chosen.plan.rows)
    return rows[:limit] if limit else rows


def write_sweep(path, rows, header=""):
    with open(path, "w") as f:
        f.write("# make_sim_bag sweep%s: segment camera axis start_outer start_inner end_outer end_inner speed "
                "run_up cams (rad, rad/s)\n" % header)
        for r in rows:
            f.write(r.to_line() + "\n")


def write_poses(path, poses, header=""):
    with open(path, "w") as f:
        f.write("# make_sim_bag poses%s: camera outer_rad inner_rad segment [moving]\n" % header)
        for p in poses:
            cam, outer, inner, seg = p[:4]
            flags = " " + " ".join(p[4:]) if len(p) > 4 else ""
            f.write("%s %.12f %.12f %s%s\n" % (cam, outer, inner, seg, flags))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 epilog="Other options are passed to make_sim_bag.")
    ap.add_argument("--plan", choices=("paper", "coverage", "planned", "verify", "continuous"), default="paper")
    ap.add_argument("--continuous-lattice", choices=("paper", "coverage"),
                    help="--plan continuous: the lattice swept (default the rig's planning.continuous.lattice)")
    ap.add_argument("--sweep", help="--plan continuous: sweep file to write (default <output>.sweep.txt)")
    ap.add_argument("--max-poses", type=int, help="--plan planned: the planner's best N poses")
    ap.add_argument("--calibration", help="--plan verify: the calibration.yaml to verify")
    ap.add_argument("--rig", default=os.path.join(ROOT, "config", "rig_nominal.yaml"),
                    help="nominal rig description for planning")
    ap.add_argument("--world", default=os.path.join(ROOT, "config", "sim_world.yaml"),
                    help="sim world (truth) to render")
    ap.add_argument("--output", required=True, help="bag to write")
    ap.add_argument("--poses", help="poses file to write (default <output>.poses.txt)")
    ap.add_argument("--cameras", help="comma-separated subset of the rig's cameras")
    ap.add_argument("--step-deg", type=float, help="override the rig's lattice step")
    ap.add_argument("--limit", type=int, default=0, help="only the first N poses (--plan continuous: rows)")
    ap.add_argument("--every", type=int, default=1, help="only every k-th pose")
    ap.add_argument("--dry-run", action="store_true", help="write the poses file only")
    args, rest = ap.parse_known_args(argv)
    cams = args.cameras.split(",") if args.cameras else None
    if args.plan == "verify" and not args.calibration:
        ap.error("--plan verify needs --calibration FILE")
    env = dict(os.environ)
    env["PATH"] = "/usr/bin:/bin:" + env.get("PATH", "")
    if args.plan == "continuous":
        if args.every > 1:
            ap.error("--every does not apply to --plan continuous (its rows are swept whole)")
        rows = plan_rows(args.rig, cams, args.step_deg, args.continuous_lattice, args.limit)
        sweep_path = args.sweep or args.output + ".sweep.txt"
        write_sweep(sweep_path, rows, " (continuous plan of %s)" % os.path.basename(args.rig))
        print("%d rows (continuous plan) written to %s" % (len(rows), sweep_path), file=sys.stderr)
        if args.dry_run:
            return 0
        cmd = ["rosrun", "rig_sim", "make_sim_bag", "--world", args.world, "--sweep", sweep_path,
               "--output", args.output, "--plan-kind", "continuous"] + rest
        return subprocess.call(cmd, env=env)
    poses = plan_poses(args.rig, args.plan, cams, args.step_deg, args.limit, args.every, args.calibration,
                       args.max_poses)
    poses_path = args.poses or args.output + ".poses.txt"
    write_poses(poses_path, poses, " (%s plan of %s)" % (args.plan, os.path.basename(args.rig)))
    print("%d poses (%s plan) written to %s" % (len(poses), args.plan, poses_path), file=sys.stderr)
    if args.dry_run:
        return 0
    cmd = ["rosrun", "rig_sim", "make_sim_bag", "--world", args.world, "--poses", poses_path,
           "--output", args.output, "--plan-kind", args.plan] + rest
    return subprocess.call(cmd, env=env)


if __name__ == "__main__":
    sys.exit(main())
