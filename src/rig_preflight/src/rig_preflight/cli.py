"""rosrun rig_preflight preflight: the preflight of a rig whose driver and cameras run (real_rig.py
--preflight and sim_rig.py --preflight start them): drive and record (drive.py), measure
(turntable_calibration's preflight_bag), judge (judge.py), print the table, write preflight.yaml
(files.py). Exit 0: go; 5: fix this first; 2: bad options or files; 3: the rig did not respond.

    rosrun rig_preflight preflight --rig RIG.yaml --solver-config SOLVER.yaml --turntable-config TT.yaml \\
        --output DIR [plan options as the sequencer's] [--analyse DIR/preflight.bag]
"""
import argparse
import copy
import math
import os
import subprocess
import sys

import yaml
from capture_sequencer import plan_options
from capture_sequencer.node import StepFailed

from . import drive, files, judge

EXIT_FIX = 5


def build_parser():
    ap = argparse.ArgumentParser(prog="preflight", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rig", required=True, help="the nominal rig the plan is made from (config/rig_nominal.yaml)")
    ap.add_argument("--solver-config", required=True, help="the calibration's solver configuration (board, cameras, "
                    "pairing, clock)")
    ap.add_argument("--turntable-config", required=True, help="the driver's configuration (settle, joints)")
    ap.add_argument("--output", required=True, help="folder of preflight.bag, preflight_measured.yaml, preflight.yaml")
    plan_options.add_plan_arguments(ap)
    ap.add_argument("--cameras", default="", help="comma-separated subset of the rig's cameras")
    ap.add_argument("--captures", type=int, default=8, help="exposures per camera at its first pose (>= 2)")
    ap.add_argument("--step-deg", type=float, default=3.0, help="the short moves of each axis (deg)")
    ap.add_argument("--hold-s", type=float, default=6.0, help="the standstill the encoder noise is measured over (s)")
    ap.add_argument("--trace-s", type=float, default=2.5, help="recorded after each short move (s): its ringing")
    ap.add_argument("--steps-per-axis", type=int, default=3, help="short moves (and back) of each axis")
    ap.add_argument("--analyse", metavar="BAG", help="judge this preflight bag again; drive nothing")
    ap.add_argument("--previous", metavar="FILE", help="the preflight.yaml whose proposals the configuration files "
                    "given already carry: its proposals are kept under this run's")
    return ap


def first_poses(plan, cameras):
    """{camera: (outer, inner)}: each camera's first pose in the plan, in the cameras' order."""
    out = {}
    for p in plan.poses():
        if p.camera in cameras and p.camera not in out:
            out[p.camera] = (p.outer, p.inner)
    return {c: out[c] for c in cameras if c in out}


def record(args, rig, poses, bag):
    import rospy
    from .drive import Drive, Options
    rospy.init_node("preflight", anonymous=True, disable_signals=True)
    opt = Options(captures=args.captures, step_deg=args.step_deg, hold_s=args.hold_s, trace_s=args.trace_s,
                  steps_per_axis=args.steps_per_axis)
    d = Drive(rospy, rig, list(poses), bag, opt)
    from sweep_planner import planning
    try:
        d.connect()
        d.run(poses, lambda o, i: planning.within_limits(rig, o, i))
    finally:
        d.close()


def measure(args, bag):
    out = os.path.join(args.output, "preflight_measured.yaml")
    r = subprocess.run(["rosrun", "turntable_calibration", "preflight_bag", "--bag", bag, "--config",
                        args.solver_config, "--output", out], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       universal_newlines=True)
    if r.returncode != 0:
        raise RuntimeError("preflight_bag failed (exit %d):\n%s" % (r.returncode, r.stdout))
    with open(out) as f:
        return out, yaml.safe_load(f)["preflight_measured"]


def pair_sigmas(pred):
    pairs = pred.get("camera_to_camera") or []
    if not pred.get("usable") or not pairs:
        return None
    return [{"from": p["from"], "to": p["to"],
             "rotation_sigma_arcsec": math.sqrt(sum(v * v for v in p["rotation_sigma_arcsec"])),
             "translation_sigma_mm": math.sqrt(sum(v * v for v in p["translation_sigma_mm"]))} for p in pairs]


def predict(rig, plan, cams, corner_sigma, proposed):
    """The plan's predicted 1-sigma with the assumed noise and with the measured (proposed) noise."""
    from sweep_planner import accuracy
    out = {"poses": len(plan.poses())}
    measured_rig = copy.copy(rig)
    enc = ((proposed.get("rig") or {}).get("turntable") or {}).get("encoder_sigma_arcsec")
    if enc is not None:
        measured_rig.encoder_sigma_arcsec = enc
    cs = ((proposed.get("rig") or {}).get("planning") or {}).get("corner_sigma_px", corner_sigma)
    for key, r, s in (("assumed", rig, corner_sigma), ("measured", measured_rig, cs)):
        try:
            pred = accuracy.predict_plan(r, plan, s, cams)
            out[key] = {"corner_sigma_px": s, "encoder_sigma_arcsec": getattr(r, "encoder_sigma_arcsec", 0.0),
                        "camera_to_camera": pair_sigmas(pred), "errors": pred.get("errors") or []}
        except Exception as e:  # noqa: BLE001 - the predictor's words
            out[key] = {"corner_sigma_px": s, "camera_to_camera": None, "errors": [str(e)]}
    return out


def plan_lines(plan):
    lines = ["", "The plan's predicted 1-sigma (%d poses):" % plan["poses"]]
    for key in ("assumed", "measured"):
        p = plan.get(key) or {}
        pairs = p.get("camera_to_camera")
        head = "  with the %s noise (corners %.3g px, encoders %.2g\"): " % (
            key, p.get("corner_sigma_px", float("nan")), p.get("encoder_sigma_arcsec") or 0.0)
        if not pairs:
            lines.append(head + "not predictable: %s" % "; ".join(p.get("errors") or ["?"]))
            continue
        lines.append(head + ", ".join("%s -> %s %.2f\" / %.4f mm" % (q["from"], q["to"], q["rotation_sigma_arcsec"],
                                                                      q["translation_sigma_mm"]) for q in pairs))
    return lines


def main(argv=None):
    args = build_parser().parse_args(argv)
    from sweep_planner.plan_choice import plan_from_options
    from sweep_planner.rig import load_rig
    from sweep_planner import accuracy
    from turntable_driver import config as tt_config
    try:
        rig = load_rig(args.rig)
        tt = tt_config.load(args.turntable_config)
        cams = [c for c in rig.cameras if not args.cameras or c in args.cameras.split(",")]
        plan = plan_from_options(rig, args, cams).plan
        if args.captures < 2:
            raise ValueError("--captures must be at least 2 (the corner noise is their spread)")
        if args.steps_per_axis < 1 or not (args.hold_s > 0 and args.trace_s > 0 and args.step_deg > 0):
            raise ValueError("--steps-per-axis must be at least 1 and --hold-s, --trace-s, --step-deg > 0")
    except Exception as e:  # noqa: BLE001 - ConfigError, PlanningError, ValueError: their words name the file/key
        print("preflight: %s" % e, file=sys.stderr)
        return 2
    poses = first_poses(plan, cams)
    if not poses:
        print("preflight: the plan has no pose for %s" % ", ".join(cams), file=sys.stderr)
        return 2
    os.makedirs(args.output, exist_ok=True)
    bag = args.analyse or os.path.join(args.output, "preflight.bag")
    if not args.analyse:
        try:
            record(args, rig, poses, bag)
        except StepFailed as e:
            print("preflight: %s (what was recorded is in %s)" % (e, bag), file=sys.stderr)
            return 3
    try:
        measured_path, measured = measure(args, bag)
    except (RuntimeError, OSError, yaml.YAMLError, KeyError) as e:
        print("preflight: %s" % e, file=sys.stderr)
        return 3
    corner_sigma = accuracy.corner_sigma(rig, args.corner_sigma_px)
    findings, proposed = judge.judge(measured, tt["settle"], {c: rig.cameras[c].f_px for c in rig.cameras},
                                     corner_sigma)
    if args.previous:
        try:
            proposed = judge.merge_proposals(files.read(args.previous).get("proposed"), proposed)
        except files.PreflightFileError as e:
            print("preflight: --previous: %s" % e, file=sys.stderr)
            return 2
    later = sorted(set(p.segment for p in plan.poses()) - {plan.poses()[0].segment})
    if later:
        findings.append(judge.Finding("later placements", "plan", ", ".join(later), "", judge.NOTE,
                                      "the preflight looks at each camera's first pose on the first board only: "
                                      "the boards of the plan's later segments (%s) are not checked" % ", ".join(later)))
    plan_doc = predict(rig, plan, list(poses), corner_sigma, proposed)
    plan_doc["description"] = plan_options.describe(args)
    verdict = judge.verdict(findings)
    doc = files.document(findings, verdict, proposed, plan_doc,
                         {"bag": os.path.abspath(bag), "measured": os.path.abspath(measured_path),
                          "turntable_config": os.path.abspath(args.turntable_config),
                          "solver_config": os.path.abspath(args.solver_config), "rig": os.path.abspath(args.rig)},
                         measured)
    out = os.path.join(args.output, "preflight.yaml")
    files.write(out, doc)
    print("\n=== Preflight ===")
    print("\n".join(judge.table(findings) + plan_lines(plan_doc)))
    if proposed:
        print("\nproposed: " + "; ".join(files.leaves(proposed)))
    print("\nPREFLIGHT: %s (%s)" % (verdict.upper(), out))
    return 0 if verdict == judge.GO else EXIT_FIX


if __name__ == "__main__":
    sys.exit(main())
