#!/usr/bin/python3
"""The live calibration node under a continuous sweep's load (issue 32): prints figures.

    source scripts/env.sh
    bench/sweep_load_study.py [--minutes 1] [--cameras 8] [--rate 30] [--scale 3]
        [--max-fps 0] [--workdir DIR] [--keep]

Feeds the real calibration node (rosrun turntable_calibration calibration_node, a real roscore)
what a continuous sweep gives it: --cameras free-running cameras at --rate Hz each, the turntable's
joint states at 200 Hz and the sequencer's sweep log (/sequencer/sweep_log, SweepRecord "start" /
"end" per row), for --minutes of wall time; then calls /calibration/solve and reports:

  - the node's peak memory (VmHWM of /proc/PID/status, sampled every 0.5 s, before and during the
    solve) and its resident memory over time;
  - per camera the frames sent, received, detected, skipped by the load rule, outside the rows,
    not chosen, undecodable and waiting, and whether every frame is accounted for (the node's
    CalibrationStatus; the frames sent against those received: frames lost in transport);
  - the detection throughput the load rule measured and the rate it kept per camera;
  - the solve's result against the sim world's truth (camera-to-camera errors and 1-sigma).

Rendering 240 frames/s live is impossible on this machine, so the frames are rendered once by
rig_sim (`rosrun rig_sim make_sim_bag` on a poses file: each frame at its true angles, instant
exposure) for one period of a periodic motion, and replayed in a loop with fresh stamps. The motion
(PERIOD_S = 4 s): row A sweeps the outer axis from -3 to +3 deg at 4 deg/s at inner -2 deg, then
the inner axis moves to +2 deg at 8 deg/s, row B sweeps the outer axis back at inner +2 deg, the
inner axis returns; each row's useful span is its constant-speed part less 0.15 s at each end
(where the velocity turns). Camera c's frames are exposed at c/(cameras x rate) s past the whole
frame periods; its frame k of a period is rendered at the path's angles at that instant, and
published with the stamp of its exposure in the loop, the joint states (encoder noise of the sim
world) consistent with it: the node's pairing (moving), detection and solve run for real.

What the repetition means for the result: the images repeat every period, with the SAME image noise
each time, so the solve sees each distinct image (at most rate x PERIOD_S x --periods per camera) many times
and its reported 1-sigma falls as 1/sqrt(images used) although the information is that of the
distinct images only. The fit check's test 5 (fit_check.h: images that repeat each other's
errors) finds such images from their residuals and inflates each camera's share of the covariance,
so the solve's own sigma is the one to judge the errors against. The study also prints the
distinct images used and the 1-sigma scaled by sqrt(used / distinct), the rough stand-in it used
before test 5 (with test 5 the scaling counts the repetition twice).

The rendered frames are cached in --workdir (default /tmp/sweep_load_study) and reused.
"""
import argparse
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SIM_WORLD = os.path.join(ROOT, "config", "sim_world.yaml")
SOLVER = os.path.join(ROOT, "config", "solver.yaml")
DEG = math.pi / 180.0
ARCSEC = DEG / 3600.0

PERIOD_S = 4.0
ROW_SPEED = 4.0 * DEG      # rad/s, outer along a row
TURN_SPEED = 8.0 * DEG     # rad/s, inner between rows
OUTER_HALF = 3.0 * DEG
INNER_ROW = 2.0 * DEG
ROW_S = 2 * OUTER_HALF / ROW_SPEED        # 1.5 s
TURN_S = 2 * INNER_ROW / TURN_SPEED       # 0.5 s
MARGIN_S = 0.15                           # the useful span: the row less this at each end
JOINT_RATE = 200.0


def path(t):
    """True controller angles (outer, inner) and rates at t s of the periodic motion."""
    u = t % PERIOD_S
    if u < ROW_S:                                   # row A: outer -3 -> +3, inner -2
        return (-OUTER_HALF + ROW_SPEED * u, -INNER_ROW, ROW_SPEED, 0.0)
    u -= ROW_S
    if u < TURN_S:                                  # inner -2 -> +2 at outer +3
        return (OUTER_HALF, -INNER_ROW + TURN_SPEED * u, 0.0, TURN_SPEED)
    u -= TURN_S
    if u < ROW_S:                                   # row B: outer +3 -> -3, inner +2
        return (OUTER_HALF - ROW_SPEED * u, INNER_ROW, -ROW_SPEED, 0.0)
    u -= ROW_S                                      # inner +2 -> -2 at outer -3
    return (-OUTER_HALF, INNER_ROW - TURN_SPEED * u, 0.0, -TURN_SPEED)


ROWS = [("A", MARGIN_S, ROW_S - MARGIN_S), ("B", ROW_S + TURN_S + MARGIN_S, 2 * ROW_S + TURN_S - MARGIN_S)]


def study_world(n_cameras, scale, path_out):
    """The sim world with n cameras made from cam0 at 1/scale of its size, mounted side by side
    (turned -6..+6 deg about y and -3/+3 deg about x, 2 cm apart) so that every camera sees the
    whole board along both rows; instant exposure."""
    w = yaml.safe_load(open(SIM_WORLD))
    base = w["cameras"][0]
    cams = []
    for c in range(n_cameras):
        cam = yaml.safe_load(yaml.safe_dump(base))
        cam["name"] = "cam%d" % c
        for k in ("width", "height"):
            cam[k] = int(base[k]) // scale
        for k in ("fx", "fy", "cx", "cy"):
            cam[k] = base[k] / scale
        cam["cx"] += 0.003 * c   # not all alike
        cols = max(1, (n_cameras + 1) // 2)
        i, j = c % cols, c // cols
        yaw = -6.0 + 12.0 * i / max(1, cols - 1) if cols > 1 else 0.0
        roll = -3.0 + 6.0 * j if n_cameras > 1 else 0.0
        cam["T_platform_camera"] = {"translation": [0.02 * i - 0.03, 0.02 * j - 0.01, 0.045],
                                    "rpy_deg": [0.4 + roll, -0.3 + yaw, 0.2]}
        cam["image"]["supersampling"] = 4
        cam["image"]["exposure_s"] = 0.0
        cam["image"]["rolling_shutter_line_delay_us"] = 0.0
        cams.append(cam)
    w["cameras"] = cams
    yaml.safe_dump(w, open(path_out, "w"))
    return w


def frame_offset(c, n_cameras, rate):
    """Camera c's exposures are this far (s) past the whole frame periods (free-running, unsynced)."""
    return c / (n_cameras * rate)


def render(workdir, n_cameras, rate, scale, periods=1):
    """The frames of `periods` periods per camera, rendered by rig_sim's make_sim_bag (cached): a
    list per camera of (width, height, mono8 bytes), frame k at path(k / rate + offset). The periods
    repeat the path's poses, each frame with its own image noise (--periods: distinct frames)."""
    per = int(round(PERIOD_S * rate)) * periods
    tag = "c%d_r%g_s%d%s" % (n_cameras, rate, scale, "" if periods == 1 else "_p%d" % periods)
    world_path = os.path.join(workdir, "world_%s.yaml" % tag)
    bag = os.path.join(workdir, "frames_%s.bag" % tag)
    truth = os.path.join(workdir, "truth_%s.yaml" % tag)
    study_world(n_cameras, scale, world_path)
    if not os.path.exists(bag):
        poses = os.path.join(workdir, "poses_%s.txt" % tag)
        with open(poses, "w") as f:
            for c in range(n_cameras):
                for k in range(per):
                    o, i, _, _ = path(k / rate + frame_offset(c, n_cameras, rate))
                    f.write("cam%d %.12f %.12f\n" % (c, o, i))
        t0 = time.time()
        cmd = ["rosrun", "rig_sim", "make_sim_bag", "--world", world_path, "--poses", poses, "--output", bag + ".tmp",
               "--truth", truth, "--settle", "1.0", "--hold", "0.05", "--camera-info", "none", "--quiet"]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            sys.exit("make_sim_bag failed:\n" + p.stdout + p.stderr)
        os.rename(bag + ".tmp", bag)
        print("rendered %d frames (%d cameras x %d) with rig_sim in %.0f s: %s" %
              (n_cameras * per, n_cameras, per, time.time() - t0, bag), flush=True)
    import rosbag
    frames = [[] for _ in range(n_cameras)]
    with rosbag.Bag(bag) as b:
        for topic, msg, _ in b.read_messages():
            if topic.endswith("/image_raw"):
                c = int(topic.split("/")[1][3:])
                frames[c].append((msg.width, msg.height, bytes(msg.data)))
    for c in range(n_cameras):
        if len(frames[c]) != per:
            sys.exit("%s: cam%d has %d frames, expected %d" % (bag, c, len(frames[c]), per))
    return frames, world_path, truth


def solver_config(path_out, n_cameras, scale, max_fps):
    cfg = yaml.safe_load(open(SOLVER))
    cam = cfg["cameras"][0]
    cfg["cameras"] = [{"name": "cam%d" % c, "image_topic": "/cam%d/image_raw" % c, "free_running": True,
                       "focal_length_mm": cam["focal_length_mm"], "pixel_size_um": cam["pixel_size_um"] * scale}
                      for c in range(n_cameras)]
    cfg["pairing"]["mode"] = "moving"
    cfg["pairing"]["exposure_s"] = 0.0
    cfg["sweep"]["max_frames_per_second"] = max_fps
    yaml.safe_dump(cfg, open(path_out, "w"))


class MemorySampler(threading.Thread):
    """VmHWM / VmRSS of a process, every `period` s."""

    def __init__(self, pid, period=0.5):
        super().__init__(daemon=True)
        self.pid, self.period = pid, period
        self.samples = []  # (wall time, rss kB, hwm kB)
        self.stop = False

    def read(self):
        vals = {}
        try:
            with open("/proc/%d/status" % self.pid) as f:
                for line in f:
                    k, _, v = line.partition(":")
                    if k in ("VmHWM", "VmRSS"):
                        vals[k] = int(v.split()[0])
        except OSError:
            return None
        return vals.get("VmRSS", 0), vals.get("VmHWM", 0)

    def run(self):
        while not self.stop:
            v = self.read()
            if v:
                self.samples.append((time.time(), v[0], v[1]))
            time.sleep(self.period)


def node_pid(proc):
    """The calibration_node's own pid (rosrun execs it; else its child)."""
    pid = proc.proc.pid
    for _ in range(50):
        try:
            exe = os.readlink("/proc/%d/exe" % pid)
        except OSError:
            exe = ""
        if exe.endswith("calibration_node"):
            return pid
        kids = subprocess.run(["pgrep", "-P", str(proc.proc.pid)], capture_output=True, text=True).stdout.split()
        for k in kids:
            try:
                if os.readlink("/proc/%s/exe" % k).endswith("calibration_node"):
                    return int(k)
            except OSError:
                pass
        time.sleep(0.1)
    return pid


def feed(rospy, frames, n_cameras, rate, seconds, encoder_noise, status_box):
    """Publishes the loop for `seconds`: images, joint states, sweep records. Returns frames sent
    per camera and the feeder's lateness figures."""
    from sensor_msgs.msg import Image, JointState
    from turntable_calibration_msgs.msg import SweepRecord
    pubs = [rospy.Publisher("/cam%d/image_raw" % c, Image, queue_size=30) for c in range(n_cameras)]
    js_pub = rospy.Publisher("/turntable/joint_states", JointState, queue_size=200)
    sweep_pub = rospy.Publisher("/sequencer/sweep_log", SweepRecord, queue_size=50, latch=False)
    time.sleep(3.0)  # connections
    msgs = []
    for c in range(n_cameras):
        row = []
        for (w, h, data) in frames[c]:
            m = Image()
            m.header.frame_id = "cam%d" % c
            m.width, m.height, m.encoding, m.step, m.data = w, h, "mono8", w, data
            row.append(m)
        msgs.append(row)
    per = len(frames[0])
    rng = np.random.default_rng(5)
    t0 = math.ceil(rospy.Time.now().to_sec()) + 1.0   # the loop's time origin: a whole period there
    end = t0 + seconds
    sent = [0] * n_cameras
    stop = threading.Event()

    def joint_states():
        k = 0
        js = JointState()
        js.name = ["turntable_outer", "turntable_inner"]
        while not stop.is_set():
            t = t0 - 0.5 + k / JOINT_RATE
            if t > end + 0.5:
                break
            delay = t - time.time()
            if delay > 0:
                time.sleep(delay)
            o, i, vo, vi = path(t - t0)
            js.header.stamp = rospy.Time.from_sec(t)
            js.position = [o + encoder_noise * rng.standard_normal(), i + encoder_noise * rng.standard_normal()]
            js.velocity = [vo, vi]
            js_pub.publish(js)
            k += 1

    def sweep_records():
        row_index = 0
        n = 0
        names = ["cam%d" % c for c in range(n_cameras)]
        while not stop.is_set():
            for key, s0, s1 in ROWS:
                for state, t in (("start", t0 + n * PERIOD_S + s0), ("end", t0 + n * PERIOD_S + s1 + 0.02)):
                    if t > end:
                        return
                    delay = t - time.time()
                    if delay > 0:
                        time.sleep(delay)
                    r = SweepRecord()
                    r.header.stamp = rospy.Time.from_sec(time.time())
                    r.state = state
                    r.segment = "board0"
                    r.cameras = names
                    r.row_index = row_index % 2 + 1
                    r.row_count = 2
                    r.key = key
                    r.axis = "outer"
                    a, b = path(s0), path(s1)
                    r.from_outer, r.from_inner, r.to_outer, r.to_inner = a[0], a[1], b[0], b[1]
                    r.speed = ROW_SPEED
                    r.start = rospy.Time.from_sec(t0 + n * PERIOD_S + s0)
                    if state == "end":
                        r.end = rospy.Time.from_sec(t0 + n * PERIOD_S + s1)
                    r.elapsed = t - t0
                    r.remaining = end - t
                    sweep_pub.publish(r)
                row_index += 1
            n += 1

    threads = [threading.Thread(target=joint_states, daemon=True), threading.Thread(target=sweep_records, daemon=True)]
    for th in threads:
        th.start()
    # Images: every camera's frame k of the loop at t0 + k / rate + offset (stamp = exposure start),
    # published a few ms after (a driver's delivery).
    events = []
    for c in range(n_cameras):
        events.append((frame_offset(c, n_cameras, rate), c))
    events.sort()
    late = []
    k = 0
    last_print = time.time()
    while True:
        base = t0 + k / rate
        if base > end:
            break
        for off, c in events:
            t = base + off
            delay = t + 0.004 - time.time()
            if delay > 0:
                time.sleep(delay)
            else:
                late.append(-delay)
            m = msgs[c][k % per]
            m.header.stamp = rospy.Time.from_sec(t)
            m.header.seq = k
            pubs[c].publish(m)
            sent[c] += 1
        k += 1
        if time.time() - last_print > 30.0:
            last_print = time.time()
            st = status_box.get("last")
            print("  %.0f s: sent %d frames; node: detected %s, skipped %s, rate %.1f frames/s" %
                  (time.time() - t0, sum(sent), sum(st.frames_detected) if st else "-",
                   sum(st.frames_skipped_load) if st else "-", st.detection_rate if st else 0.0), flush=True)
    stop.set()
    for th in threads:
        th.join(5.0)
    return sent, late


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--minutes", type=float, default=1.0, help="wall time fed to the node (default 1)")
    ap.add_argument("--cameras", type=int, default=8, help="free-running cameras (default 8)")
    ap.add_argument("--rate", type=float, default=30.0, help="frames per second of each camera (default 30)")
    ap.add_argument("--scale", type=int, default=3, help="the sim camera's size divided by this (default 3: 640x360)")
    ap.add_argument("--max-fps", type=float, default=0.0, help="sweep.max_frames_per_second (default 0: adaptive)")
    ap.add_argument("--workdir", default="/tmp/sweep_load_study", help="cache of the rendered frames, the run's files")
    ap.add_argument("--threads", type=int, default=0, help="the node's detection threads (0: all cores)")
    ap.add_argument("--keep", action="store_true", help="keep the run's output folder")
    ap.add_argument("--periods", type=int, default=1,
                    help="periods of the path rendered (default 1): the same poses again, each frame with its "
                         "own image noise, so fewer frames repeat in the solve")
    a = ap.parse_args()
    if a.cameras < 1 or a.rate <= 0 or a.minutes <= 0 or a.scale < 1:
        ap.error("--cameras >= 1, --rate > 0, --minutes > 0, --scale >= 1")
    os.makedirs(a.workdir, exist_ok=True)
    frames, world_path, truth_path = render(a.workdir, a.cameras, a.rate, a.scale, a.periods)
    world = yaml.safe_load(open(world_path))
    w, h = frames[0][0][0], frames[0][0][1]
    run = tempfile.mkdtemp(prefix="run_", dir=a.workdir)
    cfg = os.path.join(run, "solver.yaml")
    solver_config(cfg, a.cameras, a.scale, a.max_fps)
    out = os.path.join(run, "out")

    from rig_bringup.processes import RosMaster
    for sig in (signal.SIGINT, signal.SIGTERM):  # stopped: the node and the roscore stopped too
        signal.signal(sig, lambda *_: sys.exit("stopped"))
    master = RosMaster(log_dir=run)
    try:
        os.environ.update(master.env)
        import rospy
        from turntable_calibration_msgs.msg import CalibrationStatus
        from turntable_calibration_msgs.srv import Solve
        node = master.rosrun("calibration_node", "turntable_calibration", "calibration_node", "_config:=" + cfg,
                             "_output_dir:=" + out, "_resume:=false", "_auto_solve:=false",
                             "_publish_debug_image:=false", "_detection_threads:=%d" % a.threads)
        rospy.init_node("sweep_load_study", anonymous=True, disable_signals=True)
        status = {}
        rospy.Subscriber("/calibration/status", CalibrationStatus, lambda m: status.__setitem__("last", m))
        rospy.wait_for_service("/calibration/solve", 60.0)
        pid = node_pid(node)
        mem = MemorySampler(pid)
        mem.start()
        print("feeding %d cameras x %g Hz (%dx%d mono8, %d distinct frames each) for %g min into calibration_node "
              "(pid %d)" % (a.cameras, a.rate, w, h, len(frames[0]), a.minutes, pid), flush=True)
        t_feed = time.time()
        sent, late = feed(rospy, frames, a.cameras, a.rate, a.minutes * 60.0,
                          world["turntable"]["encoder_noise_arcsec"] * ARCSEC, status)
        feed_s = time.time() - t_feed
        time.sleep(3.0)  # the last frames, the status
        hwm_feed = max(s[2] for s in mem.samples)
        rss = [s[1] for s in mem.samples if s[0] <= t_feed + feed_s]  # while fed
        st = status.get("last")
        t_solve = time.time()
        res = rospy.ServiceProxy("/calibration/solve", Solve)(output_dir="")
        solve_s = time.time() - t_solve
        time.sleep(1.5)
        st_after = status.get("last")
        mem.stop = True
        mem.join(2.0)
        final = mem.read()
        hwm = max([s[2] for s in mem.samples] + ([final[1]] if final else []))
        n = len(rss)
        print("\n=== sweep load study: %d cameras x %g Hz, %dx%d, %.1f min fed (%.0f s), detection threads %s ===" %
              (a.cameras, a.rate, w, h, a.minutes, feed_s, a.threads or "all"))
        lat = np.array(late) if late else np.zeros(1)
        print("feeder: %d frames sent (%.1f frames/s); %d of them published late (median %.1f ms, max %.0f ms)" %
              (sum(sent), sum(sent) / feed_s, len(late), np.median(lat) * 1e3, lat.max() * 1e3))
        print("node memory: peak VmHWM %.0f MB while fed, %.0f MB with the solve; VmRSS at 10/50/90/100 %% of the "
              "feed: %s MB" % (hwm_feed / 1024, hwm / 1024,
                               " / ".join("%.0f" % (rss[min(n - 1, int(q * n))] / 1024) for q in (0.1, 0.5, 0.9, 0.999))))
        row_s = feed_s * sum(b - a for _, a, b in ROWS) / PERIOD_S
        print("detection: %.1f frames/s measured by the load rule at the end; along the rows (%.0f s of the feed) it "
              "kept %.2f frames/s per camera on average (of %g), %.1f frames/s in all" %
              (st.detection_rate, row_s, np.mean(st.frames_detected) / row_s, a.rate, sum(st.frames_detected) / row_s))
        print("%-6s %7s %8s %8s %8s %8s %8s %8s %8s %8s  %s" % ("camera", "sent", "received", "detected", "skip_ld",
                                                               "outside", "unchosen", "undecod", "waiting", "board",
                                                               "accounted"))
        all_ok = True
        for c in range(a.cameras):
            acc = (st.frames_detected[c] + st.frames_skipped_load[c] + st.frames_outside_sweep[c] +
                   st.frames_not_chosen[c] + st.frames_undecodable[c] + st.frames_pending[c])
            ok = acc == st.images_received[c]
            lost = sent[c] - st.images_received[c]
            all_ok = all_ok and ok
            print("%-6s %7d %8d %8d %8d %8d %8d %8d %8d %8d  %s%s" %
                  (st.cameras[c], sent[c], st.images_received[c], st.frames_detected[c], st.frames_skipped_load[c],
                   st.frames_outside_sweep[c], st.frames_not_chosen[c], st.frames_undecodable[c],
                   st.frames_pending[c], st.images_detected[c], "yes" if ok else "NO (%d)" % (st.images_received[c] - acc),
                   "" if lost == 0 else ", %d lost in transport (before the node's callback)" % lost))
        print("every received frame accounted for: %s; sent = received: %s" %
              ("yes" if all_ok else "NO", "yes" if sent == list(st.images_received) else "NO"))
        # Which of the distinct frames were used.
        obs_path = os.path.join(out, "observations.yaml")
        distinct, used = {}, {}
        if os.path.exists(obs_path):
            obs = yaml.safe_load(open(obs_path))
            per = len(frames[0])
            for o in obs["observations"]:
                c = int(o["camera"][3:])
                k = int(round((o["stamp"] - frame_offset(c, a.cameras, a.rate)) * a.rate)) % per
                distinct.setdefault(c, set()).add(k)
                used[c] = used.get(c, 0) + 1
            print("images used per camera: %s; distinct frames among them: %s (of %d per camera)" %
                  (" ".join(str(used.get(c, 0)) for c in range(a.cameras)),
                   " ".join(str(len(distinct.get(c, ()))) for c in range(a.cameras)), per))
        print("solve: %s in %.0f s: %s" % ("ok" if res.success else "FAILED", solve_s, res.message[:400]))
        cal = os.path.join(out, "calibration.yaml")
        if res.success and os.path.exists(cal):
            from calibration_validation import sim_truth
            err = sim_truth.compare(sim_truth.load_calibration(cal), sim_truth.load_truth(truth_path))
            worst_z, worst_zd = 0.0, 0.0
            for p in err["pairs"]:
                c = int(p["to"][3:])
                infl = math.sqrt(used.get(c, 1) / max(1, len(distinct.get(c, ())))) if used else 1.0
                z = max(np.max(p.get("rot_z", [np.nan])), np.max(p.get("trans_z", [np.nan])))
                worst_z = max(worst_z, z)
                worst_zd = max(worst_zd, z / infl)
                print("  %s->%s: rotation error %.2f arcsec (1-sigma %.2f), translation error %.4f mm (1-sigma %.4f); "
                      "worst axis %.1f sigma, %.1f sigma of the distinct frames' (sigma x %.1f)" %
                      (p["from"], p["to"], p["rot_arcsec"], p.get("rot_sigma_arcsec", float("nan")), p["trans_mm"],
                       p.get("trans_sigma_mm", float("nan")), z, z / infl, infl))
            print("result: worst axis %.1f sigma of the solve's own sigma; %.1f sigma of the distinct frames' sigma" %
                  (worst_z, worst_zd))
        if st_after is not None and st_after.state:
            print("node state after the solve: %s" % st_after.state)
    finally:
        master.shutdown()
        if not a.keep:
            shutil.rmtree(run, ignore_errors=True)
        else:
            print("run folder kept: %s" % run)


if __name__ == "__main__":
    main()
