#!/usr/bin/python3
"""Predicted and obtained camera-to-camera accuracy of the best plan against the time budget and
the boards available (issue 19). A study that prints figures, not a test.

    bench/budget_study.py [--rig config/rig_nominal.yaml] [--world config/sim_world.yaml]
        [--minutes 5,10,20,30,60] [--boards checker_9x6 --boards charuco_a0 --boards checker_9x6,charuco_a0]
        [--seeds 10] [--obtained-boards checker_9x6,charuco_a0] [--corner-sigma-px S]

For every board set and budget: the best plan (sweep_planner.budget.plan_best, what `plan_sweep
--minutes M` prints) with its placements, poses, turntable and operator time, the predicted 1-sigma
(the core's covariance on the nominal rig, worst axis of cam0 -> cam1) and the lens models'
projection 1-sigma over the whole frame. For the board sets of --obtained-boards, the obtained
errors over --seeds noise seeds: SYNTHETIC corners (the predictor's simulate mode: rig_sim's
generator of noisy observations) from the sim world's TRUE rig (intrinsics, lens distortion,
mounts, turntable errors) with every board where a sim operator put it (the planned pose off by
1 cm and 1 deg per axis, best_plan_setup.operator_poses), corner noise = the planner's corner sigma,
encoder noise from the sim world; each seed solved by the calibration core from data-sheet values,
and the RMS of its errors per axis beside the predicted 1-sigma (ratio RMS / predicted).
"""
import argparse
import math
import os
import sys
import time

import numpy as np
import yaml

from sweep_planner import accuracy, best_plan_setup, budget
from sweep_planner.budget import select_boards
from sweep_planner.rig import load_rig

HERE = os.path.dirname(os.path.abspath(__file__))


def obtained(rig, world, bp, seeds, sigma):
    """RMS over the seeds of the cam0 -> cam1 errors per axis (arcsec, mm), failed solves."""
    placed = best_plan_setup.operator_poses(bp.placements, world.get("seed", 1), rig.best["placement_shift_m"],
                                          rig.best["placement_tilt_deg"])
    poses = [{"camera": p.camera, "placement": p.segment, "outer": p.outer, "inner": p.inner} for p in bp.plan.poses()]
    initial = [{"width": c.width, "height": c.height, "fx": c.f_px, "fy": c.f_px, "cx": c.cx, "cy": c.cy}
               for c in rig.cameras.values()]
    req = {"mode": "simulate", "rig": best_plan_setup.truth_request(world, placed, sigma, rig.best["min_corners"]),
           "poses": poses,
           "simulate": {"corner_noise_px": sigma, "encoder_noise_arcsec": world["turntable"]["encoder_noise_arcsec"],
                        "seeds": list(seeds), "initial_intrinsics": initial,
                        "initial_mounts": [[float(x) for x in c.T_platform_camera.reshape(16)]
                                           for c in rig.cameras.values()]}}
    ans = accuracy.run_predictor(req)
    rot, tr, failed = [], [], []
    for r in ans["runs"]:
        if not r["ok"] or not r["pairs"]:
            failed.append("seed %d: %s" % (r["seed"], r.get("error") or "not usable"))
            continue
        rot.append(r["pairs"][0]["rotation_error_arcsec"])
        tr.append(r["pairs"][0]["translation_error_mm"])
    if not rot:
        return None, None, failed
    return np.sqrt((np.array(rot) ** 2).mean(axis=0)), np.sqrt((np.array(tr) ** 2).mean(axis=0)), failed


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rig", default=os.path.join(HERE, "..", "config", "rig_nominal.yaml"))
    ap.add_argument("--world", default=os.path.join(HERE, "..", "config", "sim_world.yaml"))
    ap.add_argument("--minutes", default="5,10,20,30,60")
    ap.add_argument("--boards", action="append",
                    help="a board set (comma-separated board names of the rig's boards:); repeat for several "
                         "(default: each board alone, then all together)")
    ap.add_argument("--obtained-boards", action="append",
                    help="board sets whose plans are also solved over the seeds (default: all the boards together)")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--corner-sigma-px", type=float)
    a = ap.parse_args()
    rig = load_rig(os.path.abspath(a.rig))
    with open(a.world) as f:
        world = yaml.safe_load(f)
    sigma = accuracy.corner_sigma(rig, a.corner_sigma_px)
    all_boards = [b.name for b in budget.boards_of(rig)]
    sets = a.boards or ([[b] for b in all_boards] + ([all_boards] if len(all_boards) > 1 else []))
    sets = [s.split(",") if isinstance(s, str) else s for s in sets]
    obt = [s.split(",") for s in a.obtained_boards] if a.obtained_boards else [all_boards]
    minutes = [float(x) for x in a.minutes.split(",")]
    seeds = list(range(1, a.seeds + 1))
    print("rig %s, truth %s, corner noise %.3g px (planned and simulated), encoder noise %.2g arcsec, %d seeds; "
          "goal %.3g arcsec / %.3g mm (1-sigma per axis)" % (a.rig, a.world, sigma,
                                                            world["turntable"]["encoder_noise_arcsec"], len(seeds),
                                                            rig.best["target_rotation_arcsec"],
                                                            rig.best["target_translation_mm"]))
    rows = []
    for bs in sets:
        boards = select_boards(rig, ",".join(bs))
        for m in minutes:
            t0 = time.time()
            try:
                bp = budget.plan_best(rig, m, boards, sigma)
            except Exception as e:  # noqa: BLE001 - a budget too small for these boards: say so, go on
                print("\n== boards %s, %g min: no plan (%s)" % ("+".join(bs), m, e))
                continue
            t_plan = time.time() - t0
            pr = bp.prediction["camera_to_camera"][0]
            prot, ptr = np.array(pr["rotation_sigma_arcsec"], float), np.array(pr["translation_sigma_mm"], float)
            lens = {c["name"]: (c.get("projection_sigma_rms_px"), c.get("projection_sigma_max_px"))
                    for c in bp.prediction.get("cameras") or []}
            print("\n== boards %s, %g min: %d poses in %s; turntable %.1f min, operator %.1f min (planned in %.0f s)"
                  % ("+".join(bs), m, len(bp.plan.poses()),
                     ", ".join("%s %d" % (s.name, len(s.poses)) for s in bp.plan.segments),
                     bp.trial.turntable_s / 60, bp.trial.operator_s / 60, t_plan))
            print("   predicted cam0->cam1 1-sigma: rotation %s arcsec, translation %s mm"
                  % (np.array2string(prot, precision=2), np.array2string(ptr, precision=4)))
            print("   lens model over the frame (projection 1-sigma RMS / max px): %s"
                  % ", ".join("%s %.4f / %.4f" % (n, v[0], v[1]) for n, v in lens.items() if v[0] is not None))
            for msg in bp.messages[2:]:
                print("   " + msg)
            row = {"boards": "+".join(bs), "minutes": m, "poses": len(bp.plan.poses()),
                   "placements": len(bp.placements), "turntable_min": bp.trial.turntable_s / 60,
                   "operator_min": bp.trial.operator_s / 60, "pred_rot": prot.max(), "pred_tr": ptr.max(),
                   "lens_max": max(v[1] for v in lens.values() if v[1] is not None)}
            if bs in obt and seeds:
                t0 = time.time()
                orot, otr, failed = obtained(rig, world, bp, seeds, sigma)
                if orot is not None:
                    print("   obtained over %d seeds (RMS per axis): rotation %s arcsec, translation %s mm (%.0f s)"
                          % (len(seeds) - len(failed), np.array2string(orot, precision=2),
                             np.array2string(otr, precision=4), time.time() - t0))
                    print("   ratio obtained RMS / predicted: rotation %s, translation %s"
                          % (np.array2string(orot / prot, precision=2), np.array2string(otr / ptr, precision=2)))
                    row.update(obt_rot=orot.max(), obt_tr=otr.max(),
                               ratio=max(np.max(orot / prot), np.max(otr / ptr)),
                               ratio_rms=float(np.sqrt(np.mean(np.concatenate([(orot / prot) ** 2, (otr / ptr) ** 2])))))
                for f in failed:
                    print("   FAILED %s" % f)
            rows.append(row)
            sys.stdout.flush()
    print("\n| boards | minutes | placements | poses | turntable + operator min | predicted rot / trans (worst axis) "
          "| obtained RMS rot / trans (worst axis) | obtained / predicted (worst, RMS of 6 axes) | lens 1-sigma max px |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        ob = ("%.2f\" / %.4f mm" % (r["obt_rot"], r["obt_tr"])) if "obt_rot" in r else "-"
        ra = ("%.2f, %.2f" % (r["ratio"], r["ratio_rms"])) if "ratio" in r else "-"
        print("| %s | %g | %d | %d | %.1f + %.1f | %.2f\" / %.4f mm | %s | %s | %.3f |"
              % (r["boards"], r["minutes"], r["placements"], r["poses"], r["turntable_min"], r["operator_min"],
                 r["pred_rot"], r["pred_tr"], ob, ra, r["lens_max"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
