#!/usr/bin/python3
"""Benchmark of the offline calibration (issue 5): prints figures, asserts nothing.

    source install/setup.bash
    bench/benchmark_offline.py [--work DIR] [--sizes 250,500,1000,2000] [--seeds 10]

1. The paper's sweep (32 images, 1920x1080, 2 cameras): calibrate_bag end to end, bag to results
   (wall time, where it goes, peak RSS), and how often the core refuses the paper sweep's result
   with k3 free (the 4x4 grid leaves k3 loose, the fitted distortion may fold back) over --seeds
   bags of different noise.
2. Scaling: an 8-camera world (bench/make_sim_world.py), coverage plan at 2.25 deg, bags of
   --sizes images picked evenly from the plan: time and peak RSS of calibrate_bag per size.
3. The OpenCV-only peer a user would assemble (cv2.calibrateCamera per camera, then
   cv2.calibrateRobotWorldHandEye with the ideal turntable kinematics, then composition), on the
   same detections and paired angles (calibrate_bag's observations.yaml), beside calibrate_bag:
   errors against the sim truth (camera-to-camera rotation arcsec / translation mm, fx, cx, cy).
Bags are large (2000 images ~ 4 GB); they are deleted unless --keep.
"""
import argparse
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
import turntable_calibration_py as tcp
import yaml
import turntable_calibration_files

from calibration_validation import sim_truth

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
MAKE_SIM_BAG = os.path.join(ROOT, "scripts", "make_sim_bag.py")


def plan_poses(rig, plan, step_deg=None):
    """The poses of the sequencer's `plan` on the nominal `rig`, as the lines of make_sim_bag's poses
    file: planned and written by the sim entry point (scripts/make_sim_bag.py --dry-run)."""
    fd, path = tempfile.mkstemp(suffix=".poses.txt")
    os.close(fd)
    cmd = [sys.executable, MAKE_SIM_BAG, "--plan", plan, "--rig", rig, "--output", path + ".bag", "--poses", path,
           "--dry-run"] + (["--step-deg", str(step_deg)] if step_deg else [])
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(path) as f:
        lines = [line for line in f if line.strip() and not line.startswith("#")]
    os.remove(path)
    return lines


def write_poses(path, lines):
    """A poses file for `rosrun rig_sim make_sim_bag --poses` of plan_poses() lines."""
    with open(path, "w") as f:
        f.write("# make_sim_bag poses: camera outer_rad inner_rad segment [moving]\n")
        f.writelines(lines)

ARCSEC = math.pi / (180.0 * 3600.0)


def env():
    e = dict(os.environ)
    e["PATH"] = "/usr/bin:/bin:" + e.get("PATH", "")
    return e


def sh(cmd, check=True):
    p = subprocess.run([str(c) for c in cmd], env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    if check and p.returncode != 0:
        raise RuntimeError("%s failed (%d):\n%s" % (" ".join(map(str, cmd)), p.returncode, p.stderr.decode()[-3000:]))
    return p.returncode, p.stdout.decode("utf-8", "replace"), p.stderr.decode("utf-8", "replace")


def timed(cmd):
    """Runs cmd under /usr/bin/time -v: (rc, stdout, stderr, wall s, user s, sys s, peak RSS MB)."""
    t0 = time.time()
    rc, so, se = sh(["/usr/bin/time", "-v"] + list(cmd), check=False)
    wall = time.time() - t0

    def field(name):
        m = re.search(r"%s: ([0-9.]+)" % re.escape(name), se)
        return float(m.group(1)) if m else float("nan")
    return (rc, so, se, wall, field("User time (seconds)"), field("System time (seconds)"),
            field("Maximum resident set size (kbytes)") / 1024.0)


def write_config(path, cameras, fixed=()):
    lines = ["board:", "  inner_corners: [9, 6]", "  square_size: 0.05", "cameras:"]
    for c in cameras:
        lines += ["  - name: %s" % c, "    image_topic: /%s/image_raw" % c]
        if fixed:
            lines.append("    fixed: [%s]" % ", ".join(fixed))
    open(path, "w").write("\n".join(lines) + "\n")
    return path


def render(world, poses_path, bag, truth=None, seed=1):
    cmd = ["rosrun", "rig_sim", "make_sim_bag", "--world", world, "--poses", poses_path, "--output", bag,
           "--seed", seed, "--quiet"]
    if truth:
        cmd += ["--truth", truth]
    t0 = time.time()
    sh(cmd)
    return time.time() - t0


def calibrate(bag, config, out):
    r = timed(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", bag, "--config", config, "--output", out,
                "--no-report"])
    rc, so, se = r[:3]
    m = re.findall(r"detecting \[#+\] \d+/\d+, (?:(\d+) min )?([0-9.]+) s elapsed \| \d+ detection threads", se)
    detect = 60.0 * float(m[-1][0] or 0) + float(m[-1][1]) if m else float("nan")
    m = re.search(r"solve ([0-9.]+) s", so)
    solve = float(m.group(1)) if m else float("nan")
    return {"rc": rc, "stdout": so, "stderr": se, "wall": r[3], "user": r[4], "sys": r[5], "rss_mb": r[6],
            "detect": detect, "solve": solve}


# ------------------------------------------------------------------------ the OpenCV-only peer
def opencv_peer(observations_path):
    """cv2.calibrateCamera per camera, cv2.calibrateRobotWorldHandEye (platform = gripper, board =
    world, ideal kinematics RotY(outer)·RotX(inner)), composition. Returns the calibration in
    sim_truth.load_calibration's form and the time it took."""
    import cv2
    obs = turntable_calibration_files.load_observations(observations_path)
    obs["observations"] = obs["raw_observations"]
    pl = {p["name"]: p for p in obs["placements"]}
    t0 = time.time()
    cams = {}
    for cam in obs["cameras"]:
        name = cam["name"]
        mine = [o for o in obs["observations"] if o["camera"] == name]
        objp, imgp, R_b2g, t_b2g = [], [], [], []
        for o in mine:
            board = pl[o["placement"]]
            cols, s = board["inner_corners"][0], board["square_size"]
            ids = np.asarray(o["ids"], dtype=int)
            objp.append(np.stack([(ids % cols) * s, (ids // cols) * s, np.zeros(len(ids))], 1).astype(np.float32))
            imgp.append(np.asarray(o["corners"], dtype=np.float32).reshape(-1, 1, 2))
            R_BP = tcp.platformPose(o["outer"], o["inner"])[:3, :3]
            R_b2g.append(R_BP.T)            # T_P_B: base -> gripper (platform)
            t_b2g.append(np.zeros((3, 1)))  # ideal table: the axes meet at the base origin
        K0 = np.array(cam["initial_camera_matrix"], dtype=float).reshape(3, 3)
        D0 = np.zeros(5)
        size = (cam["image_width"], cam["image_height"])
        flags = cv2.CALIB_USE_INTRINSIC_GUESS | (cv2.CALIB_FIX_K3 if "k3" in (cam.get("fixed") or []) else 0)
        rms, K, D, rvecs, tvecs = cv2.calibrateCamera(objp, imgp, size, K0, D0, flags=flags)
        R_w2c = [cv2.Rodrigues(r)[0] for r in rvecs]
        R_b2w, t_b2w, R_g2c, t_g2c = cv2.calibrateRobotWorldHandEye(R_w2c, list(tvecs), R_b2g, t_b2g)
        T_C_P = np.eye(4)
        T_C_P[:3, :3], T_C_P[:3, 3] = R_g2c, np.asarray(t_g2c).ravel()
        cams[name] = {"fx": K[0, 0], "fy": K[1, 1], "cx": K[0, 2], "cy": K[1, 2], "dist": list(np.ravel(D)[:5]),
                      "T": np.linalg.inv(T_C_P), "sigma": {}, "rms_px": rms, "num_images": len(mine)}
    return {"cameras": cams, "pairs": []}, time.time() - t0


def side_by_side(ours, peer, truth):
    eo, ep = sim_truth.compare(ours, truth), sim_truth.compare(peer, truth)
    lines = ["  %-12s %22s %22s" % ("", "calibrate_bag", "OpenCV-only peer")]
    for a, b in zip(eo["pairs"], ep["pairs"]):
        lines.append("  %-12s %9.1f\" %9.3f mm  %9.1f\" %9.3f mm" % (
            "%s->%s" % (a["from"], a["to"]), a["rot_arcsec"], a["trans_mm"], b["rot_arcsec"], b["trans_mm"]))
    for n in eo["cameras"]:
        a, b = eo["cameras"][n], ep["cameras"][n]
        lines.append("  %-12s fx %+7.2f cx %+6.2f cy %+6.2f | fx %+7.2f cx %+6.2f cy %+6.2f px" % (
            n, a["fx"], a["cx"], a["cy"], b["fx"], b["cx"], b["cy"]))
    rot = lambda e: np.sqrt(np.mean([p["rot_arcsec"] ** 2 for p in e["pairs"]])) if e["pairs"] else float("nan")
    tr = lambda e: np.sqrt(np.mean([p["trans_mm"] ** 2 for p in e["pairs"]])) if e["pairs"] else float("nan")
    fx = lambda e: np.sqrt(np.mean([c["fx"] ** 2 for c in e["cameras"].values()]))
    ctr = lambda e: np.sqrt(np.mean([c["cx"] ** 2 + c["cy"] ** 2 for c in e["cameras"].values()]))
    lines.append("  RMS          camera-to-camera %.1f\" %.3f mm, fx %.2f px, (cx, cy) %.2f px | %.1f\" %.3f mm, fx %.2f px, (cx, cy) %.2f px"
                 % (rot(eo), tr(eo), fx(eo), ctr(eo), rot(ep), tr(ep), fx(ep), ctr(ep)))
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--work", help="folder for bags and results (default: a temporary one)")
    ap.add_argument("--sizes", default="250,500,1000,2000", help="scaling: images per bag")
    ap.add_argument("--seeds", type=int, default=10, help="paper sweeps for the refusal rate")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs of the paper sweep")
    ap.add_argument("--skip-scaling", action="store_true")
    ap.add_argument("--keep", action="store_true", help="keep the bags")
    args = ap.parse_args(argv)
    work = args.work or tempfile.mkdtemp(prefix="benchmark_offline_")
    os.makedirs(work, exist_ok=True)
    world2 = os.path.join(ROOT, "config", "sim_world.yaml")
    print("work folder %s; %d cores; load average %s" % (work, os.cpu_count(), " ".join("%.2f" % x for x in os.getloadavg())))

    # ---------------------------------------------------------------- 1. the paper's sweep
    print("\n== 1. The paper's sweep: 32 images 1920x1080, 2 cameras ==")
    poses = plan_poses(os.path.join(ROOT, "config", "rig_nominal.yaml"), "paper")
    pp = os.path.join(work, "paper.poses.txt")
    write_poses(pp, poses)
    bag, truth_path = os.path.join(work, "paper.bag"), os.path.join(work, "truth2.yaml")
    t = render(world2, pp, bag, truth_path, seed=1)
    print("bag: %d images, %.0f MB, rendered in %.1f s" % (len(poses), os.path.getsize(bag) / 1e6, t))
    truth2 = sim_truth.load_truth(truth_path)
    cfg_free = write_config(os.path.join(work, "paper_free.yaml"), ["cam0", "cam1"])
    cfg_k3 = write_config(os.path.join(work, "paper_k3.yaml"), ["cam0", "cam1"], fixed=("k3",))
    sh(["cat", bag], check=False)  # warm the page cache like a second run would find it
    for label, cfg in (("k3 free (default config)", cfg_free), ("k3 fixed", cfg_k3)):
        runs = [calibrate(bag, cfg, os.path.join(work, "out_paper_%d" % i)) for i in range(args.repeats)]
        best = sorted(runs, key=lambda r: r["wall"])[len(runs) // 2]
        print("calibrate_bag, %s: exit %d; wall %s s (median %.2f s): detection %.2f s, solve+covariance %.2f s, "
              "rest (bag reading, initialisation, files) %.2f s; CPU user %.2f s sys %.2f s; peak RSS %.0f MB"
              % (label, best["rc"], ", ".join("%.2f" % r["wall"] for r in runs), best["wall"], best["detect"],
                 best["solve"], best["wall"] - best["detect"] - best["solve"], best["user"], best["sys"], best["rss_mb"]))
        last = runs[-1]
    out_k3 = os.path.join(work, "out_paper_%d" % (args.repeats - 1))
    ours2 = sim_truth.load_calibration(os.path.join(out_k3, "calibration.yaml"))
    peer2, tpeer = opencv_peer(os.path.join(out_k3, "observations.yaml"))
    print("errors against the sim truth (paper sweep, k3 fixed for both; the peer took %.2f s on the same detections):"
          % tpeer)
    print(side_by_side(ours2, peer2, truth2))
    del last

    # refusal rate of the paper sweep with k3 free
    # How often the paper sweep's k3 folds back: the core refits that camera with k3 held at 0
    # (a warning in calibration.yaml) or, if that does not help, refuses the result (exit 1).
    refused, refits, reasons = 0, 0, []
    for seed in range(1, args.seeds + 1):
        b = os.path.join(work, "paper_seed%d.bag" % seed)
        render(world2, pp, b, seed=100 + seed)
        out = os.path.join(work, "out_seed%d" % seed)
        r = calibrate(b, cfg_free, out)
        if r["rc"] != 0:
            refused += 1
            m = re.search(r"- (cam\d: the fitted distortion folds back \d+ px)", r["stderr"])
            reasons.append(m.group(1) if m else r["stderr"].strip().splitlines()[-1][:120])
        else:
            warns = turntable_calibration_files.load_calibration(os.path.join(out, "calibration.yaml")).warnings
            held = [w.split(" ")[0] for w in warns if "folds back" in w and "held at 0" in w]
            refits += bool(held)
            reasons += ["seed %d: %s k3 held" % (seed, ",".join(held))] if held else []
        os.remove(b)
    if args.seeds:
        print("paper sweep with k3 free, %d seeds: %d refused by the core, %d with a camera whose k3 folded back "
              "and was refitted held at 0%s" % (args.seeds, refused, refits,
                                               (" (" + "; ".join(reasons) + ")") if reasons else ""))

    # ---------------------------------------------------------------- 2. scaling
    if args.skip_scaling:
        return 0
    sizes = [int(s) for s in args.sizes.split(",")]
    print("\n== 2. Scaling: 8 cameras, coverage plan at 2.25 deg ==")
    w8, r8 = os.path.join(work, "world8.yaml"), os.path.join(work, "rig8.yaml")
    sh([sys.executable, os.path.join(HERE, "make_sim_world.py"), "--cameras", 8, "--world", w8, "--rig", r8])
    plan8 = plan_poses(r8, "coverage", step_deg=2.25)
    names8 = ["cam%d" % i for i in range(8)]
    cfg8 = write_config(os.path.join(work, "cfg8.yaml"), names8)
    truth8_path = os.path.join(work, "truth8.yaml")
    print("plan: %d poses; bags of %s images picked evenly from it" % (len(plan8), sizes))
    print("%7s %9s %9s %9s %9s %9s %9s %9s %10s %9s" % ("images", "bag GB", "render s", "wall s", "CPU s", "detect s",
                                                         "solve s", "ms/image", "peak RSS", "exit"))
    rows = []
    for n in sizes:
        idx = np.unique(np.round(np.linspace(0, len(plan8) - 1, min(n, len(plan8)))).astype(int))
        pth = os.path.join(work, "scale%d.poses.txt" % n)
        write_poses(pth, [plan8[i] for i in idx])
        b = os.path.join(work, "scale%d.bag" % n)
        tr = render(w8, pth, b, truth8_path, seed=7)
        gb = os.path.getsize(b) / 1e9
        out = os.path.join(work, "out_scale%d" % n)
        r = calibrate(b, cfg8, out)
        rows.append((len(idx), r))
        print("%7d %9.2f %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %7.0f MB %9d   (load %.1f)" % (
            len(idx), gb, tr, r["wall"], r["user"] + r["sys"], r["detect"], r["solve"], 1000 * r["wall"] / len(idx),
            r["rss_mb"], r["rc"], os.getloadavg()[0]))
        if r["rc"] != 0:
            print(r["stderr"][-1500:])
        if not args.keep:
            os.remove(b)
    if len(rows) >= 2:
        x = np.array([n for n, _ in rows], dtype=float)
        A = np.stack([x, np.ones_like(x)], 1)
        for label, y in (("wall", np.array([r["wall"] for _, r in rows])),
                         ("CPU", np.array([r["user"] + r["sys"] for _, r in rows]))):
            (k, c), res, _, _ = np.linalg.lstsq(A, y, rcond=None)
            pred = A @ np.array([k, c])
            r2 = 1 - np.sum((y - pred) ** 2) / np.sum((y - y.mean()) ** 2)
            print("linear fit: %s = %.1f ms/image x N + %.1f s (R² %.4f)" % (label, 1000 * k, c, r2))
        print("peak RSS %s MB" % ", ".join("%.0f" % r["rss_mb"] for _, r in rows))
    n, r = rows[-1]
    out = os.path.join(work, "out_scale%d" % n)
    if r["rc"] == 0:
        truth8 = sim_truth.load_truth(truth8_path)
        ours8 = sim_truth.load_calibration(os.path.join(out, "calibration.yaml"))
        peer8, tpeer = opencv_peer(os.path.join(out, "observations.yaml"))
        print("\n== 3. %d images of 8 cameras: errors against the sim truth (peer: %.1f s on the same detections) =="
              % (n, tpeer))
        print(side_by_side(ours8, peer8, truth8))
    if not args.keep and not args.work:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
