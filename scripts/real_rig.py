#!/usr/bin/python3
"""The live pipeline on a real rig, launch-free: roscore (or an existing master), the turntable
driver with the serial backend, one OpenCV camera node per camera, the calibration node and the
sequencer, from one configuration file (config/real_rig.yaml documents it).

    scripts/real_rig.py --config config/real_rig.yaml --output DIR [--dry-run] [--resume BAG] [--no-report]
                        [--plan paper|coverage|planned [--max-poses N | --target-...] | --plan-file FILE]
                        [--preflight | --use-preflight DIR/preflight/preflight.yaml] [--record-only]

A camera with `rate:` (Hz, > 0) in the configuration streams free-running (its node's ~rate) and
the sequencer treats it so (--no-trigger): a continuous plan (a plan file with `rows`, issue 32)
needs such cameras; the solver configuration's `free_running` says the same to the calibration.
--record-only: the sweep and its bag only, no calibration node (calibrate_bag it later).

--preflight: before any sweep, a few short moves of each axis and a few exposures of each camera at
its first pose measure what the configuration assumes (encoder noise, ringing, settle, clocks,
delivery, the board's view, corner noise); a table on screen and DIR/preflight/preflight.yaml with
each verdict and the values it proposes; exit 0 go, 5 fix this first. --use-preflight FILE: the
sweep with those values (copies of the turntable, solver and rig files in DIR), refused while the
preflight has findings its proposals do not fix (a clock, a camera, the board's place).

The bag of the sweep, the calibration results and the logs of every node go to DIR. The plan is the
configuration's `plan:` (the sequencer's plan options as on its command line); plan options given
here replace it. Both are the sequencer's own options (capture_sequencer.plan_options).
"""
import argparse
import os
import subprocess
import sys
import time

import yaml
from calibration_report.finish import write_report
from capture_sequencer import plan_options
from rig_bringup.processes import Process, free_port, wait_for_master
from sweep_planner import best_plan_setup


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", required=True)
    ap.add_argument("--output", required=True)
    ap.add_argument("--dry-run", action="store_true", help="print the plan and exit")
    ap.add_argument("--resume", default="", help="continue the sweep recorded in this bag")
    ap.add_argument("--solve-timeout", type=float, default=600.0)
    ap.add_argument("--no-report", action="store_true", help="do not write the HTML report of the result")
    ap.add_argument("--preflight", action="store_true", help="the preflight only (see above); with --use-preflight "
                    "on the last preflight's proposals")
    ap.add_argument("--use-preflight", metavar="FILE", help="the sweep with a preflight.yaml's proposed values")
    ap.add_argument("--record-only", action="store_true",
                    help="record the sweep's bag only (no calibration node; calibrate_bag it later)")
    plan_options.add_plan_arguments(ap, defaults=False)  # given here: they replace the config's plan
    args = ap.parse_args()
    if args.preflight and (args.resume or args.dry_run):
        ap.error("--preflight runs alone (not with --resume or --dry-run)")
    cfg_dir = os.path.dirname(os.path.abspath(args.config))
    try:
        cfg = yaml.safe_load(open(args.config))
        rel = lambda p: p if os.path.isabs(p) else os.path.join(cfg_dir, p)  # noqa: E731
        turntable, cameras = cfg["turntable"], cfg["cameras"]
        calibration, rig = rel(cfg["calibration"]), rel(cfg["rig"])
        if plan_options.given(args):
            plan, where = args, "the command line"
        else:
            plan, where = plan_options.parse_plan_options(cfg.get("plan", "coverage"), "%s: plan" % args.config), \
                args.config
            if plan.plan_file:
                plan.plan_file = rel(plan.plan_file)
        if plan.plan_file and not os.path.isfile(plan.plan_file):
            raise plan_options.PlanOptionsError("%s: --plan-file %s: no such file" % (where, plan.plan_file))
    except plan_options.PlanOptionsError as e:
        print("real_rig: %s" % e, file=sys.stderr)
        return 2
    except (OSError, KeyError, TypeError, yaml.YAMLError) as e:
        print("real_rig: %s: %s" % (args.config, e), file=sys.stderr)
        return 2
    turntable_config = rel(turntable["config"])
    if args.use_preflight:
        from rig_preflight import files as preflight_files
        try:
            pre = preflight_files.for_run(args.use_preflight, args.preflight)
            turntable_config, calibration, rig = preflight_files.apply_all(pre, args.use_preflight, args.output,
                                                                           turntable_config, calibration, rig)
        except preflight_files.PreflightFileError as e:
            print("real_rig: --use-preflight: %s" % e, file=sys.stderr)
            return 2
        except preflight_files.PreflightRefused as e:
            print("real_rig: %s" % e, file=sys.stderr)
            return 5
        print("real_rig: with the preflight %s: %s, %s, %s" % (args.use_preflight, turntable_config, calibration, rig))
    if plan.plan_file:
        plan.plan_file = os.path.abspath(plan.plan_file)
    elif plan.plan == "best" and not args.dry_run and not args.preflight:
        # The best plan within --minutes: planned once here; its placements go into the solver
        # configuration the calibration node reads, and the sequencer drives its plan file (a
        # resumed run takes the files the first run wrote into DIR).
        done = [os.path.join(args.output, f) for f in ("best_plan.yaml", "solver_best.yaml")]
        if args.resume and all(os.path.isfile(f) for f in done):
            plan.plan_file, calibration = done
        else:
            if not plan.minutes:
                print("real_rig: --plan best needs --minutes M", file=sys.stderr)
                return 2
            os.makedirs(args.output, exist_ok=True)
            try:
                _, _, plan.plan_file, calibration = best_plan_setup.plan_files(rig, calibration, args.output, plan)
            except Exception as e:  # noqa: BLE001 - the planner's words (no plan fits, bad boards, ...)
                print("real_rig: best plan: %s" % e, file=sys.stderr)
                return 2
    try:
        streaming = [c["name"] for c in cameras if float(c.get("rate", 0) or 0) > 0]
    except (TypeError, ValueError) as e:
        print("real_rig: %s: cameras: rate: %s" % (args.config, e), file=sys.stderr)
        return 2
    seq_cmd = (["rosrun", "capture_sequencer", "sequencer"] + plan_options.plan_argv(plan)
               + ["--rig", rig, "--predict"] + (["--no-trigger", ",".join(streaming)] if streaming else []))
    if args.dry_run:
        return subprocess.call(seq_cmd + ["--dry-run"])
    os.makedirs(os.path.join(args.output, "logs"), exist_ok=True)
    env = dict(os.environ)
    env["PATH"] = "/usr/bin:/bin:/usr/sbin:/sbin:" + env.get("PATH", "")
    procs = []

    def start(name, cmd):
        p = Process(name, cmd, env, log_path=os.path.join(args.output, "logs", name + ".log"))
        procs.append(p)
        return p
    try:
        if cfg.get("use_master"):
            env["ROS_MASTER_URI"] = cfg["use_master"]
        else:
            port = cfg.get("master_port") or free_port()
            env["ROS_MASTER_URI"] = "http://127.0.0.1:%d" % port
            start("roscore", ["roscore", "-p", str(port)])
        if not wait_for_master(env["ROS_MASTER_URI"], 30.0):
            print("real_rig: no ROS master at %s" % env["ROS_MASTER_URI"], file=sys.stderr)
            return 3
        os.environ["ROS_MASTER_URI"] = env["ROS_MASTER_URI"]
        backend = turntable.get("backend", "serial")
        driver_cmd = ["rosrun", "turntable_driver", "turntable_driver_node",
                      "_config:=" + turntable_config, "_backend:=" + backend]
        if backend in ("serial", "pi_gcs"):   # trajectory: the turntable's own ros_control driver runs already
            driver_cmd.append("_port:=" + str(turntable.get("port", "/dev/ttyUSB0")))
        start("turntable_driver", driver_cmd)
        for c in cameras:
            if c.get("driver", "rig_camera") == "external":   # the camera's own (vendor) ROS driver runs already
                continue
            cmd = ["rosrun", "rig_camera", "camera_node", "_camera_name:=" + c["name"], "_backend:=opencv",
                   "_device:=" + str(c["device"])]
            for k in ("width", "height", "exposure"):
                if k in c:
                    cmd.append("_%s:=%s" % (k, c[k]))
            if c["name"] in streaming:
                cmd.append("_rate:=%r" % float(c["rate"]))
            start("camera_" + c["name"], cmd)
        if args.preflight:
            # the configuration's `preflight:` keys are the preflight's options (captures: 8 -> --captures 8)
            extra = []
            for k, v in (cfg.get("preflight") or {}).items():
                extra += ["--" + str(k).replace("_", "-"), str(v)]
            return subprocess.call(["rosrun", "rig_preflight", "preflight", "--rig", rig, "--solver-config",
                                    calibration, "--turntable-config", turntable_config, "--output",
                                    os.path.join(args.output, "preflight")] + plan_options.plan_argv(plan) + extra
                                   + (["--previous", os.path.abspath(args.use_preflight)] if args.use_preflight else []),
                                   env=env)
        if not args.record_only:
            calib = start("calibration_node", ["rosrun", "turntable_calibration", "calibration_node",
                                               "_config:=" + calibration,
                                               "_output_dir:=" + os.path.join(args.output, "results")])
        bag = args.resume or os.path.join(args.output, "sweep.bag")
        code = subprocess.call(seq_cmd + (["--resume", bag] if args.resume else ["--bag", bag]), env=env)
        if code != 0:
            print("real_rig: the sequencer stopped (exit %d); the bag so far is %s" % (code, bag), file=sys.stderr)
            return code
        if args.record_only:
            print("real_rig: the sweep is recorded in %s; calibrate it with: rosrun turntable_calibration "
                  "calibrate_bag --bag %s --config %s --output DIR" % (bag, bag, calibration))
            return 0
        import rospy
        from turntable_calibration_msgs.msg import CalibrationStatus
        rospy.init_node("real_rig", anonymous=True, disable_signals=True)
        status = {}
        rospy.Subscriber("/calibration/status", CalibrationStatus,
                         lambda m: status.update(state=m.state, message=m.message))
        deadline = time.time() + args.solve_timeout
        while status.get("state") not in ("solved", "failed"):
            if time.time() > deadline or not calib.alive():
                print("real_rig: no calibration result:\n" + calib.tail(), file=sys.stderr)
                return 1
            time.sleep(0.5)
        print(status.get("message", ""))
        print(calib.tail(40))
        if status["state"] == "solved" and not args.no_report:
            write_report(os.path.join(args.output, "results"), env, log=lambda t: print("[real_rig] " + t))
        return 0 if status["state"] == "solved" else 1
    finally:
        for p in reversed(procs):
            p.stop()


if __name__ == "__main__":
    sys.exit(main())
