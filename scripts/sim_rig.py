#!/usr/bin/python3
"""The main job: the simulated rig end to end, launch-free.

Starts a roscore on a free port, the sim turntable driver, one sim camera node per camera of the
sim world, the calibration node and the sequencer; runs the sweep; waits for the calibration; then
prints per camera the intrinsics and the camera-to-camera extrinsics beside the sim truth, with the
errors and the reported 1-sigma, and checks the tf lookup cam0 -> cam1 against calibration.yaml.

    scripts/sim_rig.py [--plan paper|coverage|planned] [--max-poses N | --target-rotation-arcsec A
                       --target-translation-mm T] [--plan-file FILE] [--output DIR] [--limit N]

The plan options are the sequencer's own (capture_sequencer.plan_options), forwarded to it as given.

With --rig-config/--turntable-config/--solver-config the same runs on other files; the real
rig has scripts/real_rig.py.
"""
import argparse
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import xmlrpc.client

import numpy as np
import turntable_calibration_files
import yaml
from capture_sequencer import plan_options

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
import turntable_calibration_py as tcp  # noqa: E402


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Proc:
    def __init__(self, name, cmd, env, log_dir, echo=False):
        self.name = name
        self.log_path = os.path.join(log_dir, name + ".log")
        self.log = open(self.log_path, "wb")
        self.proc = subprocess.Popen(cmd, env=env, stdout=None if echo else self.log,
                                     stderr=None if echo else subprocess.STDOUT, start_new_session=True)

    def alive(self):
        return self.proc.poll() is None

    def stop(self, timeout=10):
        if self.alive():
            try:
                os.killpg(self.proc.pid, signal.SIGINT)
                self.proc.wait(timeout)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        self.log.close()

    def tail(self, n=30):
        try:
            with open(self.log_path, "rb") as f:
                return "\n".join(f.read().decode("utf-8", "replace").splitlines()[-n:])
        except OSError:
            return ""


def truth_from_world(path):
    w = yaml.safe_load(open(path))
    cams = {}
    for c in w["cameras"]:
        roll, pitch, yaw = [math.radians(a) for a in c["T_platform_camera"]["rpy_deg"]]
        T = tcp.poseFromRpy(c["T_platform_camera"]["translation"], roll, pitch, yaw)
        cams[c["name"]] = {"fx": c["fx"], "fy": c["fy"], "cx": c["cx"], "cy": c["cy"],
                           "dist": c["distortion"], "T": T,
                           "distortion_model": c.get("distortion_model", "plumb_bob")}
    return cams, w


def euler_zyx_deg(R):
    """Yaw, pitch, roll (deg) of R = Rz(yaw) Ry(pitch) Rx(roll) (the core's rpyFromRotation)."""
    roll, pitch, yaw = tcp.rpyFromRotation(R)
    return [math.degrees(yaw), math.degrees(pitch), math.degrees(roll)]


def model_error_px(cal_cam, t):
    """Pixel distance between where the estimated and the true lens model put the same ray, for rays
    through the true image's corners, edge midpoints and central region (the camera pose cancels:
    the intrinsics alone are compared)."""
    K = cal_cam["camera_matrix"]
    D = cal_cam["distortion_coefficients"]
    W, H = cal_cam["image_width"], cal_cam["image_height"]
    pts = {"corners": [(0, 0), (W - 1, 0), (0, H - 1), (W - 1, H - 1)],
           "edges": [(W / 2, 0), (W / 2, H - 1), (0, H / 2), (W - 1, H / 2)],
           "centre": [(W / 2 + dx, H / 2 + dy) for dx in (-W / 6, W / 6) for dy in (-H / 6, H / 6)]}
    est = tcp.CameraIntrinsics(width=W, height=H, fx=K[0], fy=K[4], cx=K[2], cy=K[5], dist=D,
                               distortion_model=cal_cam.get("distortion_model", "plumb_bob"))
    true = tcp.CameraIntrinsics(width=W, height=H, fx=t["fx"], fy=t["fy"], cx=t["cx"], cy=t["cy"], dist=t["dist"],
                                distortion_model=t.get("distortion_model", "plumb_bob"))
    out = {}
    for key, pp in pts.items():
        uv = np.array(pp, dtype=float)
        rays, _ = true.unproject(uv)
        est_uv, _ = est.project(rays)
        out[key] = [float(e) for e in np.linalg.norm(est_uv - uv, axis=1)]
    return out


def report(calib_path, world_path, tf_T=None):
    cal = turntable_calibration_files.load_calibration(calib_path).raw  # every camera, or an error
    truth, _ = truth_from_world(world_path)
    lines = []
    ARC = 180 / math.pi * 3600
    lines.append("\n=== Intrinsics: estimate vs sim truth ===")
    lines.append("%-5s %-4s %14s %14s %11s %10s %7s" % ("cam", "par", "estimate", "truth", "error", "1-sigma", "err/sig"))
    names = sorted(cal["cameras"].keys())
    for n in names:
        c = cal["cameras"][n]
        if n not in truth:
            continue
        t = truth[n]
        K = c["camera_matrix"]
        D = c["distortion_coefficients"]
        est = {"fx": K[0], "fy": K[4], "cx": K[2], "cy": K[5], "k1": D[0], "k2": D[1], "p1": D[2], "p2": D[3], "k3": D[4]}
        tru = {"fx": t["fx"], "fy": t["fy"], "cx": t["cx"], "cy": t["cy"], "k1": t["dist"][0], "k2": t["dist"][1],
               "p1": t["dist"][2], "p2": t["dist"][3], "k3": t["dist"][4]}
        for p in ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"]:
            sig = c.get("intrinsics", {}).get(p, {}).get("sigma", float("nan"))
            err = est[p] - tru[p]
            lines.append("%-5s %-4s %14.6f %14.6f %+11.6f %10.6f %7.2f" % (n, p, est[p], tru[p], err, sig,
                                                                         err / sig if sig and sig == sig else float("nan")))
    lines.append("\n=== Model error at the image corners and edges (estimate vs truth, px) ===")
    for n in names:
        if n not in truth:
            continue
        c = cal["cameras"][n]
        err = model_error_px(c, truth[n])
        lines.append("%-5s corners: max %.3f px, mean %.3f px; edge midpoints: max %.3f px; centre region: max %.3f px"
                     % (n, max(err["corners"]), np.mean(err["corners"]), max(err["edges"]), max(err["centre"])))
    lines.append("\n=== Camera-to-camera extrinsics (T_cam0_camN): estimate vs sim truth ===")
    results = []
    for rel in cal.get("camera_to_camera", []):
        a, b = rel["from"], rel["to"]
        if a not in truth or b not in truth:
            continue
        T_est = np.array(rel["T_from_to"]).reshape(4, 4)
        T_true = np.linalg.inv(truth[a]["T"]) @ truth[b]["T"]
        dR = tcp.rotationVector(T_est[:3, :3] @ T_true[:3, :3].T)
        dt = T_est[:3, 3] - T_true[:3, 3]
        rs = np.array(rel["rotation_sigma_rad"])
        ts = np.array(rel["translation_sigma_m"])
        ye, yt = euler_zyx_deg(T_est[:3, :3]), euler_zyx_deg(T_true[:3, :3])
        lines.append("%s -> %s" % (a, b))
        lines.append("  %-12s %14s %14s %12s %10s" % ("", "estimate", "truth", "error", "1-sigma"))
        for i, nm in enumerate(["yaw (deg)", "pitch (deg)", "roll (deg)"]):
            lines.append("  %-12s %14.6f %14.6f %+9.2f\"" % (nm, ye[i], yt[i], (ye[i] - yt[i]) * 3600))
        for i, ax in enumerate("xyz"):
            lines.append("  %-12s %14.4f %14.4f %+9.4f mm %7.4f mm" % ("t%s (mm)" % ax, T_est[i, 3] * 1e3,
                                                                     T_true[i, 3] * 1e3, dt[i] * 1e3, ts[i] * 1e3))
        lines.append("  rotation error %.2f arcsec (1-sigma %.2f arcsec), translation error %.4f mm (1-sigma %.4f mm)"
                     % (np.linalg.norm(dR) * ARC, np.linalg.norm(rs) * ARC, np.linalg.norm(dt) * 1e3,
                        np.linalg.norm(ts) * 1e3))
        lines.append("  per axis error/sigma: rotation %s, translation %s" % (
            np.array2string(dR / rs, precision=2), np.array2string(dt / ts, precision=2)))
        results.append((a, b, T_est, dR, dt, rs, ts))
    lines.append("\nreprojection RMS %.4f px (sigma0 %.4f px), %d observations" % (
        cal.get("rms_px", float("nan")), cal.get("sigma0_px", float("nan")), cal.get("num_observations", 0)))
    for w in cal.get("warnings", []) or []:
        lines.append("WARNING: " + w)
    if tf_T is not None and results:
        T_est = results[0][2]
        d = np.abs(tf_T - T_est).max()
        lines.append("tf lookup %s -> %s matches calibration.yaml: max element difference %.2e" % (
            results[0][0], results[0][1], d))
    return "\n".join(lines), results


def plan_report(bag, predicted, results):
    """The plan the sequencer drove (the bag's /sequencer/plan record) and, per camera pair, its predicted
    1-sigma (the sequencer's <bag>.predicted.yaml) beside the solve's reported 1-sigma and the error
    against the truth (results: report()'s list)."""
    from capture_sequencer import bagio
    lines = ["\n=== The plan ==="]
    try:
        rec, captures, _ = bagio.read_capture_log(bag)
    except Exception as e:  # the calibration's report stands without this section
        return "\n".join(lines + ["the plan record of %s cannot be read: %s" % (bag, e)])
    rec = rec or {}
    per_cam = {}
    for seg in rec.get("plan", {}).get("segments", []):
        for q in seg.get("poses", []):
            per_cam[q["camera"]] = per_cam.get(q["camera"], 0) + 1
    lines.append("%s plan: %d poses (%s), %d captured" % (
        rec.get("plan", {}).get("kind", "?"), sum(per_cam.values()),
        ", ".join("%s %d" % kv for kv in sorted(per_cam.items())), len(captures)))
    lines.append("sequencer arguments: %s" % " ".join(rec.get("arguments", [])))
    try:
        with open(predicted) as f:
            doc = yaml.safe_load(f) or {}
        pred = {(p["from"], p["to"]): p for p in doc.get("camera_to_camera") or []}
        assumed = "; predicted from the nominal rig at %g px corner noise" % doc["corner_sigma_px"]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as e:
        lines.append("no predicted 1-sigma (%s: %s)" % (predicted, e))
        pred, assumed = {}, ""
    ARC = 180 / math.pi * 3600
    lines.append("%-14s %-11s %12s %12s %12s" % ("", "", "predicted", "reported", "error"))
    for a, b, _, dR, dt, rs, ts in results:
        p = pred.get((a, b))
        pr = "%11.2f\"" % np.linalg.norm(p["rotation_sigma_arcsec"]) if p else "%12s" % "-"
        pt = "%9.4f mm" % np.linalg.norm(p["translation_sigma_mm"]) if p else "%12s" % "-"
        lines.append("%-14s %-11s %s %11.2f\" %11.2f\"" % ("%s -> %s" % (a, b), "rotation", pr,
                                                          np.linalg.norm(rs) * ARC, np.linalg.norm(dR) * ARC))
        lines.append("%-14s %-11s %s %9.4f mm %9.4f mm" % ("", "translation", pt, np.linalg.norm(ts) * 1e3,
                                                         np.linalg.norm(dt) * 1e3))
    lines.append("(1-sigma and error: norm over the three axes%s)" % assumed)
    return "\n".join(lines)


def finish_results(output, results_dir, env):
    """The report (HTML + PNG) of the result folder; returns its index.html, or None. (The
    sequencer's predicted.yaml is already there: the calibration node writes it from
    /sequencer/predicted.)"""
    r = subprocess.run(["rosrun", "calibration_report", "calibration_report", results_dir], env=env,
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    if r.returncode == 0:
        path = os.path.join(results_dir, "report", "index.html")
        print("[sim_rig] report: %s" % path)
        return path
    print("[sim_rig] the report could not be written:\n%s" % r.stdout.decode("utf-8", "replace")[-2000:])
    return None


def print_verdict(results_dir, report):
    """The last line: the one-sentence verdict (calibration_report's verdict, its one home)."""
    from calibration_report import verdict
    sys.stderr.flush()
    print(verdict.verdict(results_dir).line(report), flush=True)


def best_plan_setup(args):
    """--plan best: the plan (planned once, best_plan_setup.plan_files), the sim world with its boards
    where the sim operator puts them (the planned poses, off by the rig's planning.best.placement_*)
    and the solver configuration with every placement. Returns (world, solver config, plan file)."""
    sys.path.insert(0, os.path.join(ROOT, "scripts"))
    import best_plan_setup
    if not args.minutes:
        raise SystemExit("sim_rig: --plan best needs --minutes M")
    rig, bp, plan_file, solver_file = best_plan_setup.plan_files(args.rig_config, args.calibration_config, args.output,
                                                                 args, log=lambda t: print(t, flush=True))
    with open(args.sim_world) as f:
        world = yaml.safe_load(f)
    placed = best_plan_setup.operator_poses(bp.placements, world.get("seed", 1), rig.best["placement_shift_m"],
                                            rig.best["placement_tilt_deg"])
    world_file = os.path.join(args.output, "sim_world_best.yaml")
    with open(world_file, "w") as f:
        f.write("# %s with the best plan's board placements (scripts/sim_rig.py --plan best)\n" % args.sim_world)
        yaml.safe_dump(best_plan_setup.world_with_placements(world, placed), f, sort_keys=False)
    print("[sim_rig] best plan: %s; sim world %s; solver configuration %s" % (plan_file, world_file, solver_file),
          flush=True)
    return world_file, solver_file, plan_file


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    plan_options.add_plan_arguments(ap)  # the sequencer's plan options, forwarded to it (plan_argv)
    ap.add_argument("--output", default=os.path.join(ROOT, "output", time.strftime("sim_%Y%m%d_%H%M%S")))
    ap.add_argument("--limit", type=int, default=0, help="only the first N poses (short runs)")
    ap.add_argument("--cameras", default="", help="comma-separated subset of the rig's cameras")
    ap.add_argument("--sim-world", default=os.path.join(ROOT, "config", "sim_world.yaml"))
    ap.add_argument("--rig-config", default=os.path.join(ROOT, "config", "rig_nominal.yaml"))
    ap.add_argument("--turntable-config", default=os.path.join(ROOT, "config", "turntable.yaml"))
    ap.add_argument("--solver-config", "--calibration-config", dest="calibration_config", metavar="FILE",
                    default=os.path.join(ROOT, "config", "solver.yaml"),
                    help="the calibration node's solver configuration (--calibration-config: its old name)")
    ap.add_argument("--solve-timeout", type=float, default=120.0)
    ap.add_argument("--camera-netns", metavar="NAME",
                    help="run the camera nodes in this network namespace (a second host: a veth pair, "
                         "its own ROS_IP); needs --host-ip and --netns-ip, the two ends' addresses")
    ap.add_argument("--host-ip", help="with --camera-netns: this side's address (master, driver, calibration)")
    ap.add_argument("--netns-ip", help="with --camera-netns: the camera namespace's address")
    args = ap.parse_args()
    if args.plan_file:
        if not os.path.isfile(args.plan_file):
            ap.error("--plan-file %s: no such file" % args.plan_file)
        args.plan_file = os.path.abspath(args.plan_file)
    plan_name = plan_options.describe(args)
    if args.camera_netns and not (args.host_ip and args.netns_ip):
        ap.error("--camera-netns needs --host-ip and --netns-ip")

    os.makedirs(args.output, exist_ok=True)
    multi_placement = False
    if args.plan == "best" and not args.plan_file:
        # The best plan within --minutes: planned once here (its placements make the sim world and
        # the solver configuration), then driven by the sequencer from its plan file.
        multi_placement = True
        args.sim_world, args.calibration_config, args.plan_file = best_plan_setup(args)
    elif args.plan_file:
        with open(args.plan_file) as f:
            multi_placement = bool((yaml.safe_load(f) or {}).get("placements"))
    log_dir = os.path.join(args.output, "logs")
    os.makedirs(log_dir, exist_ok=True)
    results_dir = os.path.join(args.output, "results")
    port = free_port()
    env = dict(os.environ)
    env["PATH"] = "/usr/bin:/bin:/usr/sbin:/sbin:" + env.get("PATH", "")
    host_ip = args.host_ip if args.camera_netns else "127.0.0.1"
    env["ROS_MASTER_URI"] = "http://%s:%d" % (host_ip, port)
    env["ROS_IP"] = host_ip
    env.pop("ROS_HOSTNAME", None)
    env["ROS_HOME"] = os.path.join(args.output, "ros_home")
    env["PYTHONUNBUFFERED"] = "1"
    os.environ.update({k: env[k] for k in ("ROS_MASTER_URI", "ROS_IP", "ROS_HOME")})
    procs = []
    t0 = time.time()

    def start(name, cmd, echo=False):
        p = Proc(name, cmd, env, log_dir, echo)
        procs.append(p)
        return p

    def shutdown():
        for p in reversed(procs):
            p.stop()

    try:
        core = start("roscore", ["roscore", "-p", str(port)])
        deadline = time.time() + 30
        while True:
            try:
                xmlrpc.client.ServerProxy(env["ROS_MASTER_URI"]).getSystemState("/sim_rig")
                break
            except OSError:
                if time.time() > deadline:
                    raise RuntimeError("roscore did not start:\n" + core.tail())
                time.sleep(0.2)
        print("[sim_rig] roscore on port %d; logs in %s" % (port, log_dir), flush=True)
        _, world = truth_from_world(args.sim_world)
        cams = [c["name"] for c in world["cameras"]]
        if args.cameras:
            cams = [c for c in cams if c in args.cameras.split(",")]
        start("turntable_driver", ["rosrun", "turntable_driver", "turntable_driver_node",
                                   "_config:=" + args.turntable_config, "_backend:=sim",
                                   "_sim_world:=" + args.sim_world])
        for c in cams:
            cmd = ["rosrun", "rig_camera", "camera_node", "_camera_name:=" + c, "_backend:=sim",
                   "_sim_world:=" + args.sim_world,
                   "_camera_info_url:=file://" + os.path.join(args.output, "camera_info", c + ".yaml")]
            if args.camera_netns:   # the second host: its own interface and ROS_IP
                cmd = ["ip", "netns", "exec", args.camera_netns, "env", "ROS_IP=" + args.netns_ip] + cmd
            start("camera_" + c, cmd)
        calib = start("calibration_node", ["rosrun", "turntable_calibration", "calibration_node",
                                           "_config:=" + args.calibration_config, "_output_dir:=" + results_dir,
                                           "_resume:=false"])
        import rospy
        from turntable_calibration_msgs.msg import CalibrationStatus
        rospy.init_node("sim_rig", anonymous=True, disable_signals=True)
        status = {}

        def on_status(m):
            status["state"], status["message"] = m.state, m.message
        rospy.Subscriber("/calibration/status", CalibrationStatus, on_status)
        seq_cmd = ["rosrun", "capture_sequencer", "sequencer"] + plan_options.plan_argv(args) + [
                   "--rig", args.rig_config,
                   "--bag", os.path.join(args.output, "sweep.bag"), "--predict"]
        if multi_placement:  # the sim operator puts up each placement's board when the sequencer pauses
            start("sim_board_operator", ["rosrun", "rig_camera", "sim_board_operator", "--cameras", str(len(cams)),
                                         "--timeout", "60"])
            # a large board (the A0 ChArUco: 368 squares and their markers) takes the sim camera up
            # to ~15 s a frame on a loaded 2-core machine (measured): more than the default 10 s
            seq_cmd += ["--capture-timeout", "60"]
        else:
            seq_cmd.append("--no-pause")
        if args.limit:
            seq_cmd += ["--limit", str(args.limit)]
        if args.cameras:
            seq_cmd += ["--cameras", args.cameras]
        print("[sim_rig] sweep: " + " ".join(seq_cmd), flush=True)
        seq = subprocess.run(seq_cmd, env=env)
        if seq.returncode != 0:
            print("[sim_rig] the sequencer stopped with exit code %d" % seq.returncode, file=sys.stderr)
            return seq.returncode
        deadline = time.time() + args.solve_timeout
        while status.get("state") not in ("solved", "failed"):
            if time.time() > deadline or not calib.alive():
                print("[sim_rig] no calibration result (state %s):\n%s" % (status.get("state"), calib.tail()),
                      file=sys.stderr)
                return 1
            time.sleep(0.2)
        if status["state"] == "failed":
            print("[sim_rig] %s\n%s" % (status.get("message"), calib.tail(60)), file=sys.stderr)
            if os.path.exists(os.path.join(results_dir, "calibration_failed.yaml")):  # refused: say why
                print_verdict(results_dir, finish_results(args.output, results_dir, env))
            return 1
        # tf: the camera transforms as a positioning node would see them.
        import tf2_ros
        buf = tf2_ros.Buffer()
        tf2_ros.TransformListener(buf)
        tf_T = None
        if len(cams) > 1:
            tr = buf.lookup_transform(cams[0], cams[1], rospy.Time(0), rospy.Duration(10.0))
            q = tr.transform.rotation
            x, y, z, w = q.x, q.y, q.z, q.w
            tf_T = np.eye(4)
            tf_T[:3, :3] = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
            tf_T[:3, 3] = [tr.transform.translation.x, tr.transform.translation.y, tr.transform.translation.z]
        text, rel = report(os.path.join(results_dir, "calibration.yaml"), args.sim_world, tf_T)
        print(text)
        print(plan_report(os.path.join(args.output, "sweep.bag"), os.path.join(args.output, "sweep.predicted.yaml"),
                          rel))
        summary = {"plan": plan_name, "plan_arguments": plan_options.plan_argv(args),
                   "results": results_dir, "seconds": time.time() - t0,
                   "tf_max_difference": None if tf_T is None or not rel else float(np.abs(tf_T - rel[0][2]).max()),
                   "camera_to_camera": [{"from": a, "to": b, "rotation_error_rad": dR.tolist(),
                                         "translation_error_m": dt.tolist(), "rotation_sigma_rad": rs.tolist(),
                                         "translation_sigma_m": ts.tolist()} for a, b, _, dR, dt, rs, ts in rel]}
        with open(os.path.join(args.output, "summary.json"), "w") as f:
            import json
            json.dump(summary, f, indent=1)
        report_path = finish_results(args.output, results_dir, env)
        print("\n[sim_rig] %s plan done in %.1f s; results in %s" % (plan_name, time.time() - t0, results_dir))
        print_verdict(results_dir, report_path)
        return 0
    finally:
        shutdown()


if __name__ == "__main__":
    sys.exit(main())
