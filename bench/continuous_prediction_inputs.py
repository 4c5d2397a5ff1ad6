#!/usr/bin/python3
"""What the continuous prediction owes to its inputs (issue 32): prints figures.

    source scripts/env.sh
    bench/continuous_prediction_inputs.py [--lattice paper] [--passes 2] [--corner-sigma-px 0.0042 0.0036]
        [--rig config/rig_nominal.yaml] [--world config/sim_world.yaml]

The planner predicts a continuous plan (sweep_planner.accuracy.predict_continuous: the core's
information model with the moving pairing's correlated angle errors) on the rig file's nominal
values: data-sheet lenses without distortion, the mounts and board placements the file gives
(the default rig puts cam0 at the platform's origin). The sim world the renders come from has its
true lenses (distortion), mounts (cam0 5.8 cm from the origin) and board pose. This script predicts
the same frames (continuous.used_frames of the lattice swept --passes times) with the nominal and
the true lens and geometry, each at the given corner noises, so that a rendered seed study
(bench/continuous_seed_study.py: the solve's 1-sigma and errors) can be compared with a
prediction on the same inputs: which input makes the prediction differ from the solve.
"""
import argparse
import copy
import os

import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def world_pose(p):
    """4x4 of a sim world pose {translation, rpy_deg} (the core's poseFromRpy, through the planner)."""
    from sweep_planner.rig import transform
    return transform(p["translation"], p["rpy_deg"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rig", default=os.path.join(ROOT, "config", "rig_nominal.yaml"))
    ap.add_argument("--world", default=os.path.join(ROOT, "config", "sim_world.yaml"))
    ap.add_argument("--lattice", default="paper")
    ap.add_argument("--passes", type=int, default=2)
    ap.add_argument("--corner-sigma-px", type=float, nargs="+", default=[0.0042, 0.0036])
    a = ap.parse_args()
    from sweep_planner import accuracy, continuous
    from sweep_planner.rig import load_rig
    rig = load_rig(a.rig)
    world = yaml.safe_load(open(a.world))
    plan = continuous.make_continuous_plan(rig, a.lattice, passes=a.passes)
    used = continuous.used_frames(rig, plan)
    cams = sorted(set(p.camera for p, _ in used), key=list(rig.cameras).index)
    by_name = {c["name"]: c for c in world["cameras"]}
    poses = [dict(d, time_s=float(t)) for d, (_, t) in zip(accuracy._pose_dicts([p for p, _ in used]), used)]
    print("%s lattice swept continuously, %d pass(es): %d frames of %s; rig %s, world %s" %
          (a.lattice, a.passes, len(used), ", ".join(cams), os.path.relpath(a.rig), os.path.relpath(a.world)))
    for sigma in a.corner_sigma_px:
        for lens, geometry in ((False, False), (True, False), (False, True), (True, True)):
            rq = accuracy.rig_request(rig, sigma, cams)
            rq["moving_pairing"] = accuracy.moving_pairing_request(rig)
            for c in rq["cameras"]:
                wc = by_name.get(c["name"])
                if wc is None:
                    continue
                if lens:
                    for k in ("fx", "fy", "cx", "cy"):
                        c[k] = float(wc[k])
                    c["distortion"] = [float(x) for x in wc["distortion"]]
                if geometry:
                    c["T_platform_camera"] = accuracy._flat(world_pose(wc["T_platform_camera"]))
            if geometry and len(rq["placements"]) == 1 and "T_base_board" in (world.get("board") or {}):
                rq["placements"][0]["T_base_board"] = accuracy._flat(world_pose(world["board"]["T_base_board"]))
            pred = accuracy.run_predictor({"mode": "predict", "method": "information", "rig": rq, "poses": poses})
            tag = "corner %.4f px, lens %-7s, mounts and board %-7s" % (
                sigma, "true" if lens else "nominal", "true" if geometry else "nominal")
            if not pred.get("camera_to_camera"):
                print("%s: not usable: %s" % (tag, "; ".join(pred.get("errors") or [])))
                continue
            for p in pred["camera_to_camera"]:
                print("%s: %s -> %s rotation (%s) arcsec, translation (%s) mm" % (
                    tag, p["from"], p["to"], ", ".join("%.3f" % v for v in p["rotation_sigma_arcsec"]),
                    ", ".join("%.4f" % v for v in p["translation_sigma_mm"])), flush=True)


if __name__ == "__main__":
    main()
