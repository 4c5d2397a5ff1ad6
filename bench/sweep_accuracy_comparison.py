#!/usr/bin/python3
"""Planned grid against the paper's plan and the coverage plan (issue 9): prints figures.

    source install/setup.bash   # the core's binding (the predictor in-process) and sweep_planner
    bench/sweep_accuracy_comparison.py [--rig config/rig_nominal.yaml]
        [--world config/sim_world.yaml] [--seeds 10] [--noise-px 0.05]

Planning uses only the nominal rig (config/rig_nominal.yaml: data-sheet intrinsics, no distortion,
rough mounts, the board's rough distance). The evaluation uses the sim world's truth
(config/sim_world.yaml): the corners every planned pose gives with the TRUE camera (true
projections, whole board inside the image), plus Gaussian noise (--noise-px) and the sim world's
encoder noise, solved by the calibration core from data-sheet values, over --seeds seeds.

Per plan: poses, predicted worst-axis 1-sigma (camera-to-camera rotation arcsec, translation mm),
obtained RMS error over the seeds (worst axis) and the mean reported 1-sigma (worst axis).
The coverage plan ("all") is every valid lattice pose, so the planned grid with its number of poses
is the same set; the rows with the greedy coverage plan's size and the paper's size show what the
selection does when it has to choose.
"""
import argparse
import copy
import math
import os
import sys

import numpy as np
import yaml

from sweep_planner import accuracy
from sweep_planner.planning import make_plan
from sweep_planner.rig import load_rig, transform

HERE = os.path.dirname(os.path.abspath(__file__))
ARCSEC = math.pi / (180.0 * 3600.0)


def truth_request(world, noise_sigma):
    """The predictor's rig description of the sim world's truth."""
    cams = []
    for c in world["cameras"]:
        T = transform(c["T_platform_camera"]["translation"], c["T_platform_camera"]["rpy_deg"])
        cams.append({"name": c["name"], "width": c["width"], "height": c["height"], "fx": c["fx"], "fy": c["fy"],
                     "cx": c["cx"], "cy": c["cy"], "distortion": c["distortion"],
                     "T_platform_camera": [float(x) for x in T.reshape(16)]})
    b = world["board"]
    T = transform(b["T_base_board"]["translation"], b["T_base_board"]["rpy_deg"])
    tt = world["turntable"]
    return {"cameras": cams,
            "placements": [{"name": "board0", "inner_corners": b["inner_corners"], "square_size": b["square_size"],
                            "T_base_board": [float(x) for x in T.reshape(16)]}],
            "turntable": {"non_orthogonality": tt["non_orthogonality_arcsec"] * ARCSEC,
                          "axis_offset": tt["axis_offset_mm"] * 1e-3,
                          "outer_scale": tt.get("outer_scale", 0.0), "inner_scale": tt.get("inner_scale", 0.0)},
            "corner_sigma_px": noise_sigma, "margin_px": 0.0, "require_full_board": True}


def evaluate(rig, world, plan, seeds, noise):
    """Obtained errors of a plan over the seeds: (rms rot per axis arcsec, rms trans per axis mm,
    mean reported rot, mean reported trans, number of failed solves, images used)."""
    poses = [{"camera": p.camera, "placement": "board0", "outer": p.outer, "inner": p.inner} for p in plan.poses()]
    initial = [{"width": c.width, "height": c.height, "fx": c.f_px, "fy": c.f_px, "cx": c.cx, "cy": c.cy}
               for c in rig.cameras.values()]
    req = {"mode": "simulate", "rig": truth_request(world, noise), "poses": poses,
           "simulate": {"corner_noise_px": noise, "encoder_noise_arcsec": world["turntable"]["encoder_noise_arcsec"],
                        "seeds": list(seeds), "initial_intrinsics": initial}}
    ans = accuracy.run_predictor(req)
    rot, tr, srot, str_, failed = [], [], [], [], 0
    for r in ans["runs"]:
        if not r["ok"] or not r["pairs"]:
            failed += 1
            continue
        p = r["pairs"][0]
        rot.append(p["rotation_error_arcsec"])
        tr.append(p["translation_error_mm"])
        srot.append(p["reported"]["rotation_sigma_arcsec"])
        str_.append(p["reported"]["translation_sigma_mm"])
    if not rot:
        return None, failed
    rot, tr = np.array(rot), np.array(tr)
    return {"rms_rot": np.sqrt((rot ** 2).mean(axis=0)), "rms_tr": np.sqrt((tr ** 2).mean(axis=0)),
            "sig_rot": np.array(srot, dtype=float).mean(axis=0), "sig_tr": np.array(str_, dtype=float).mean(axis=0),
            "n": len(rot)}, failed


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rig", default=os.path.join(HERE, "..", "config", "rig_nominal.yaml"))
    ap.add_argument("--world", default=os.path.join(HERE, "..", "config", "sim_world.yaml"))
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--noise-px", type=float, default=0.05)
    a = ap.parse_args()
    rig = load_rig(os.path.abspath(a.rig))
    with open(a.world) as f:
        world = yaml.safe_load(f)
    sigma = a.noise_px
    seeds = list(range(1, a.seeds + 1))

    paper = make_plan(rig, "paper")
    coverage = make_plan(rig, "coverage")
    rig_g = copy.deepcopy(rig)
    rig_g.coverage_select = "greedy"
    coverage_g = make_plan(rig_g, "coverage")
    rows = [("paper 4x4 per camera", paper), ("coverage (all valid lattice poses)", coverage)]
    planned_all = accuracy.plan_for_accuracy(rig, max_poses=len(coverage.poses()), corner_sigma_px=sigma).plan
    rows.append(("planned, %d poses (= coverage size)" % len(coverage.poses()), planned_all))
    rows.append(("coverage greedy (fewest poses covering every cell)", coverage_g))
    rows.append(("planned, %d poses (= greedy coverage size)" % len(coverage_g.poses()),
                 accuracy.plan_for_accuracy(rig, max_poses=len(coverage_g.poses()), corner_sigma_px=sigma).plan))
    rows.append(("planned, %d poses (= paper size)" % len(paper.poses()),
                 accuracy.plan_for_accuracy(rig, max_poses=len(paper.poses()), corner_sigma_px=sigma).plan))
    cov_r, cov_t = accuracy._worst(accuracy.predict_plan(rig, coverage, sigma, method="information"))
    tgt = accuracy.plan_for_accuracy(rig, 1.25 * cov_r, 1.25 * cov_t, corner_sigma_px=sigma, with_advice=False)
    rows.append(("planned for 1.25x coverage's sigmas (%.1f\", %.3f mm)" % (1.25 * cov_r, 1.25 * cov_t), tgt.plan))
    same = set(p.key for p in planned_all.poses()) == set(p.key for p in coverage.poses())

    print("Sweep accuracy: predicted (nominal rig %s, corner noise %.3g px) vs obtained (sim truth %s, %d seeds,"
          " %.3g px corner noise + %.1f arcsec encoder noise)" % (os.path.basename(a.rig), sigma,
                                                                 os.path.basename(a.world), len(seeds), a.noise_px,
                                                                 world["turntable"]["encoder_noise_arcsec"]))
    print("camera-to-camera cam0 -> cam1, worst axis; rotation arcsec / translation mm")
    hdr = "%-52s %5s | %9s %9s | %9s %9s | %9s %9s | %s" % ("plan", "poses", "pred rot", "pred tr", "RMS rot",
                                                           "RMS tr", "rep rot", "rep tr", "per-axis RMS err rot (x,y,z) / tr (x,y,z)")
    print(hdr)
    print("-" * len(hdr))
    for name, plan in rows:
        pred = accuracy.predict_plan(rig, plan, sigma)
        pr, pt = accuracy._worst(pred)
        ev, failed = evaluate(rig, world, plan, seeds, a.noise_px)
        if ev is None:
            print("%-52s %5d | %9.2f %9.4f | all %d solves failed" % (name, len(plan.poses()), pr, pt, failed))
            continue
        print("%-52s %5d | %9.2f %9.4f | %9.2f %9.4f | %9.2f %9.4f | (%s) / (%s)%s"
              % (name, len(plan.poses()), pr, pt, ev["rms_rot"].max(), ev["rms_tr"].max(), ev["sig_rot"].max(),
                 ev["sig_tr"].max(), ", ".join("%.1f" % v for v in ev["rms_rot"]),
                 ", ".join("%.3f" % v for v in ev["rms_tr"]), ("  [%d failed]" % failed) if failed else ""))
        sys.stdout.flush()
    if same:
        print("note: the planned grid with the coverage plan's %d poses is the same set of poses as the coverage plan "
              "(it is every valid lattice pose), so their figures agree; the planned grid reaches a given accuracy "
              "with fewer poses (rows below it)." % len(coverage.poses()))


if __name__ == "__main__":
    main()
