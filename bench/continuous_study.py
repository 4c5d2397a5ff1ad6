#!/usr/bin/python3
"""The continuous sweep against stop-and-go on the same lattice (issue 32). A study that prints
figures, not a test.

    bench/continuous_study.py [--rig config/rig_nominal.yaml] [--lattice paper|coverage]
        [--passes 1,2,4] [--corner-sigma-px S]

For the lattice's stop-and-go plan (sweep_planner.planning.make_plan, timed by budget.plan_seconds:
trapezoidal moves, planning.best settle and exposure per pose) and its continuous version
(sweep_planner.continuous, swept 1, 2, ... passes, each pass backwards): turntable time, usable
images (those with corners) per minute of turntable time, the predicted worst-axis camera-to-camera
1-sigma (stop-and-go: the core's covariance with turntable.encoder_sigma_arcsec per image; also with
the standstill window's mean noise, 0.32 x planning.continuous.encoder_noise_arcsec, for fairness;
continuous: the information model with the moving pairing's correlated angle errors), and the
stop-and-go 1-sigma scaled to the continuous plan's turntable time (1/sqrt(time), more of the same
poses) to compare at equal turntable time. Also the continuous prediction with the angle errors
taken as independent (each image its own 0.34" error), which is what the correlation changes.
"""
import argparse
import copy
import math
import os
import sys

from sweep_planner import accuracy, budget, continuous
from sweep_planner.planning import make_plan
from sweep_planner.rig import load_rig

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rig", default=os.path.join(ROOT, "config", "rig_nominal.yaml"))
    ap.add_argument("--lattice", choices=continuous.LATTICES, default="paper")
    ap.add_argument("--passes", default="1,2,4")
    ap.add_argument("--corner-sigma-px", type=float)
    a = ap.parse_args(argv)
    rig = load_rig(a.rig)
    sigma = accuracy.corner_sigma(rig, a.corner_sigma_px)
    stop = make_plan(rig, a.lattice)
    t_stop = budget.plan_seconds(rig, stop)[0]
    p_stop = accuracy.predict_plan(rig, stop, sigma)
    r_stop, tr_stop = accuracy._worst(p_stop)
    fair = copy.deepcopy(rig)
    fair.encoder_sigma_arcsec = 0.32 * rig.continuous["encoder_noise_arcsec"]
    r_fair, tr_fair = accuracy._worst(accuracy.predict_plan(fair, stop, sigma))
    n_stop = p_stop.get("num_images", len(stop.poses()))
    print("lattice %s, corner noise %.3g px, rig %s" % (a.lattice, sigma, a.rig))
    print("stop-and-go: %d poses, turntable %.1f s, %.1f usable images per minute; worst 1-sigma %.2f arcsec, "
          "%.4f mm (encoder %.2g arcsec per image; %.2f arcsec, %.4f mm with the standstill mean's %.2g arcsec)"
          % (len(stop.poses()), t_stop, 60 * n_stop / t_stop, r_stop, tr_stop, rig.encoder_sigma_arcsec,
             r_fair, tr_fair, fair.encoder_sigma_arcsec))
    for passes in [int(x) for x in a.passes.split(",") if x]:
        plan = continuous.make_continuous_plan(rig, a.lattice, passes=passes)
        s = continuous.summary(rig, plan)
        pc = accuracy.predict_plan(rig, plan, sigma)
        rc, tc = accuracy._worst(pc)
        # the same frames with independent angle errors (each image its own, the fit's per-image sigma)
        used = continuous.used_frames(rig, plan)
        rq = accuracy.rig_request(rig, sigma)
        rq["encoder_sigma_arcsec"] = 0.336 * rig.continuous["encoder_noise_arcsec"]
        ind = accuracy.run_predictor({"mode": "predict", "method": "information", "rig": rq,
                                      "poses": accuracy._pose_dicts([p for p, _ in used])})
        ri, ti = accuracy._worst(ind)
        scale = math.sqrt(t_stop / s["turntable_s"])
        print("continuous x%d: %d rows, %d frames (%d usable), turntable %.1f s, %.0f usable images per minute "
              "(%.1f x stop-and-go); worst 1-sigma %.2f arcsec, %.4f mm; stop-and-go at this turntable time %.2f "
              "arcsec, %.4f mm (%.2f arcsec, %.4f mm with the standstill mean): ratio %.2f, %.2f (%.2f, %.2f); "
              "with independent angle errors it would predict %.2f arcsec, %.4f mm"
              % (passes, s["rows"], s["frames"], pc["num_images"], s["turntable_s"],
                 60 * pc["num_images"] / s["turntable_s"],
                 (pc["num_images"] / s["turntable_s"]) / (n_stop / t_stop), rc, tc, r_stop * scale, tr_stop * scale,
                 r_fair * scale, tr_fair * scale, rc / (r_stop * scale), tc / (tr_stop * scale),
                 rc / (r_fair * scale), tc / (tr_fair * scale), ri, ti))
    return 0


if __name__ == "__main__":
    sys.exit(main())
