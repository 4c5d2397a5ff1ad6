"""The live calibration node under a continuous sweep's load (issue 32), with a real roscore.

Four free-running cameras at 30 Hz (120 frames/s) into a node with one detection thread (which
detects ~10 of them a second): the sweep log's row wants the frames of [start, end]; the node
detects what it keeps up with, spread evenly over the row (frame_selection.h's load rule), skips
the rest, counts the frames outside the row, and every frame it received is in exactly one count;
its memory stays bounded. calibrate_bag on a bag of such a sweep selects the row's frames the same
way (every one by default, sweep.max_frames_per_second when given) and refuses pairing.mode
standstill for it, naming the key.
"""
import os
import subprocess
import time

import numpy as np
import yaml

import harness

ROOT = harness.ROOT
SOLVER = os.path.join(ROOT, "config", "solver.yaml")
W, H, SQUARE = 640, 480, 40


def board_image(shift):
    """A 9x6-inner-corner checkerboard (40 px squares, white margin) shifted by `shift` px."""
    img = np.full((H, W), 200, np.uint8)
    x0, y0 = 100 + int(round(shift)), 90
    img[y0 - 20:y0 + 7 * SQUARE + 20, x0 - 20:x0 + 10 * SQUARE + 20] = 235
    for r in range(7):
        for c in range(10):
            if (r + c) % 2 == 0:
                img[y0 + r * SQUARE:y0 + (r + 1) * SQUARE, x0 + c * SQUARE:x0 + (c + 1) * SQUARE] = 25
    return img


def solver_config(path, cameras, extra=None):
    cfg = yaml.safe_load(open(SOLVER))
    cfg["cameras"] = [{"name": "cam%d" % c, "image_topic": "/cam%d/image_raw" % c, "free_running": True}
                      for c in range(cameras)]
    cfg["pairing"]["mode"] = "moving"
    if extra:
        for k, v in extra.items():
            cfg[k].update(v)
    yaml.safe_dump(cfg, open(path, "w"))
    return path


def node_pid(proc):
    for _ in range(100):
        for pid in [proc.proc.pid] + [int(p) for p in subprocess.run(["pgrep", "-P", str(proc.proc.pid)],
                                                                         capture_output=True, text=True).stdout.split()]:
            try:
                if os.readlink("/proc/%d/exe" % pid).endswith("calibration_node"):
                    return pid
            except OSError:
                pass
        time.sleep(0.05)
    raise AssertionError("calibration_node's process not found")


def vm(pid, key):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    return 0


def sweep_record(rospy, state, start, end=None, cameras=(), key="row1"):
    from turntable_calibration_msgs.msg import SweepRecord
    r = SweepRecord()
    r.header.stamp = rospy.Time.now()
    r.state, r.segment, r.cameras, r.key = state, "board0", list(cameras), key
    r.row_index, r.row_count, r.axis, r.speed = 1, 1, "outer", 0.02
    r.start = rospy.Time.from_sec(start)
    if end is not None:
        r.end = rospy.Time.from_sec(end)
    return r


def feed_a_row(nodes, rospy, tmp_path, cams, rate, seconds, extra=None):
    """The live node (1 detection thread) fed `cams` free-running cameras at `rate` for `seconds`,
    a row of the sweep log over [1, 5] s of it. Returns (last status, frame stamps sent per camera,
    row start, row end, output folder, VmHWM kB at the end, half-way)."""
    from sensor_msgs.msg import Image, JointState
    from turntable_calibration_msgs.msg import CalibrationStatus, SweepRecord
    cfg = solver_config(str(tmp_path / "solver.yaml"), cams, extra)
    out = str(tmp_path / "out")
    calib = nodes.rosrun("calibration_node", "turntable_calibration", "calibration_node", "_config:=" + cfg,
                         "_output_dir:=" + out, "_resume:=false", "_auto_solve:=false", "_detection_threads:=1",
                         "_publish_debug_image:=false")
    status = {}
    sub = rospy.Subscriber("/calibration/status", CalibrationStatus, lambda m: status.__setitem__("last", m))
    pubs = [rospy.Publisher("/cam%d/image_raw" % c, Image, queue_size=50) for c in range(cams)]
    js_pub = rospy.Publisher("/turntable/joint_states", JointState, queue_size=100)
    log_pub = rospy.Publisher("/sequencer/sweep_log", SweepRecord, queue_size=10)
    harness.wait_for(lambda: all(p.get_num_connections() > 0 for p in pubs) and log_pub.get_num_connections() > 0
                     and js_pub.get_num_connections() > 0 and "last" in status, 30.0,
                     "the node's subscriptions (%s)" % calib.output()[-1500:])
    pid = node_pid(calib)
    frames = [board_image(0.25 * k) for k in range(40)]
    msgs = []
    for k, f in enumerate(frames):
        m = Image()
        m.width, m.height, m.encoding, m.step, m.data = W, H, "mono8", W, f.tobytes()
        msgs.append(m)
    t0 = rospy.Time.now().to_sec() + 0.5
    start, end = t0 + 1.0, t0 + 5.0            # the row: [1, 5] s of the 6 s fed
    sent = [[] for _ in range(cams)]
    js = JointState()
    js.name = ["turntable_outer", "turntable_inner"]
    next_js, k, row_state = t0 - 0.5, 0, 0
    hwm_mid = 0
    while True:
        t = t0 + k / rate
        if t > t0 + seconds:
            break
        now = time.time()
        if row_state == 0 and now >= start - 0.05:  # "start" just before the row (frames after it)
            log_pub.publish(sweep_record(rospy, "start", start, cameras=["cam%d" % c for c in range(cams)]))
            row_state = 1
        if row_state == 1 and now >= end + 0.05:    # "end" once the row has ended
            log_pub.publish(sweep_record(rospy, "end", start, end, cameras=["cam%d" % c for c in range(cams)]))
            row_state = 2
        while next_js <= t:
            js.header.stamp = rospy.Time.from_sec(next_js)
            js.position = [0.02 * (next_js - t0), 0.0]
            js.velocity = [0.02, 0.0]
            js_pub.publish(js)
            next_js += 0.01
        delay = t + 0.003 - time.time()
        if delay > 0:
            time.sleep(delay)
        for c in range(cams):
            m = msgs[(k + 7 * c) % len(msgs)]
            m.header.stamp = rospy.Time.from_sec(t + 0.001 * c)
            pubs[c].publish(m)
            sent[c].append(t + 0.001 * c)
        if k == int(seconds * rate / 2):
            hwm_mid = vm(pid, "VmHWM")
        k += 1
    # the last frames and detections, then a status of them all
    time.sleep(1.0)
    harness.wait_for(lambda: status["last"].images_received and
                     sum(status["last"].images_received) >= 0.95 * sum(len(s) for s in sent), 15.0,
                     "the frames in the status (%s)" % calib.output()[-1500:])
    time.sleep(2.5)
    st = status["last"]
    sub.unregister()
    return st, sent, start, end, out, vm(pid, "VmHWM"), hwm_mid


def test_node_under_a_sweeps_load_counts_every_frame_and_spreads_the_kept_ones(nodes, rospy_client, tmp_path):
    harness.require_built("turntable_calibration")
    cams, rate, seconds = 4, 30.0, 6.0
    st, sent, start, end, out, hwm, hwm_mid = feed_a_row(nodes, rospy_client, tmp_path, cams, rate, seconds)
    in_row = [sum(1 for s in sent[c] if start <= s <= end) for c in range(cams)]
    received_all = sum(st.images_received)
    print("sent %d, received %d; per camera detected %s skipped %s outside %s pending %s; detection %.1f frames/s; "
          "VmHWM %d MB (half-way %d MB)" % (sum(len(s) for s in sent), received_all, list(st.frames_detected),
                                            list(st.frames_skipped_load), list(st.frames_outside_sweep),
                                            list(st.frames_pending), st.detection_rate, hwm // 1024, hwm_mid // 1024))
    for c in range(cams):
        # every frame received is in exactly one count
        assert st.images_received[c] == (st.frames_detected[c] + st.frames_skipped_load[c] + st.frames_outside_sweep[c]
                                         + st.frames_not_chosen[c] + st.frames_undecodable[c] + st.frames_pending[c]), st
        assert st.images_received[c] == len(sent[c]), "frames lost before the node's callback: %s" % st
        # the frames outside [start, end] (waiting ones included) and those in it; the frames stamped
        # after the end that arrive before the "end" record (50-85 ms later here: 1-3 frames) are the
        # open row's candidates
        assert 0 <= (st.frames_detected[c] + st.frames_skipped_load[c]) - in_row[c] <= 3, (in_row[c], st)
        # detection could not keep up: frames were skipped, and detection was kept busy
        assert st.frames_skipped_load[c] > in_row[c] // 3, st
        assert st.frames_detected[c] >= 6, st
        assert st.frames_not_chosen[c] == 0 and st.frames_undecodable[c] == 0
    assert st.detection_rate > 2.0, st.detection_rate
    # shared equally among the cameras
    det = np.array(st.frames_detected, dtype=float)
    assert det.max() <= 1.6 * det.min() + 2, det
    # spread evenly over the row: each detected frame is in observations.yaml (board found) or its
    # rejections; in the row's second half (the rate adapted) no gap is far from the mean
    harness.wait_for(lambda: os.path.exists(os.path.join(out, "observations.yaml")), 10.0, "observations.yaml")
    obs = yaml.safe_load(open(os.path.join(out, "observations.yaml")))
    for c in range(cams):
        name = "cam%d" % c
        stamps = sorted([o["stamp"] for o in obs["observations"] if o["camera"] == name] +
                        [r["stamp"] for r in obs.get("rejected") or [] if r["camera"] == name])
        assert all(start - 1e-6 <= s <= end + 0.1 for s in stamps), (name, start, end, stamps[:3], stamps[-3:])
        assert stamps[0] - start < 0.5 and end - stamps[-1] < 1.0, (name, stamps[0] - start, end - stamps[-1])
        late = [s for s in stamps if s > start + 0.5 * (end - start)]
        gaps = np.diff(late)
        assert len(gaps) >= 3, (name, late)
        assert gaps.max() < 2.5 * np.median(gaps) + 1.0 / rate, (name, gaps)
        # not "first come until the queue is full": both halves of the row got frames alike
        first = len(stamps) - len(late)
        assert 0.4 * len(late) <= first + 1 and first <= 2.5 * len(late) + 1, (name, first, len(late))
    # memory bounded: the frames waiting and queued are few (a 640x480 frame is 0.3 MB)
    assert hwm < 400 * 1024, "VmHWM %d kB" % hwm
    assert hwm - hwm_mid < 60 * 1024, "memory grew by %d kB in the second half" % (hwm - hwm_mid)


def sweep_bag(path, rate=30.0, seconds=3.0, start=0.5, end=2.5):
    """A bag of one free-running camera through one row: joint states at 100 Hz, frames at `rate`,
    the sweep log's start and end of the row [t0 + start, t0 + end]. Returns the frame stamps."""
    import rosbag
    import rospy
    from sensor_msgs.msg import Image, JointState
    from turntable_calibration_msgs.msg import SweepRecord
    t0 = 1700000000.0
    stamps = []
    with rosbag.Bag(path, "w") as bag:
        for k in range(int(seconds * 100) + 1):
            js = JointState()
            js.header.stamp = rospy.Time.from_sec(t0 + k * 0.01)
            js.name = ["turntable_outer", "turntable_inner"]
            js.position, js.velocity = [0.02 * k * 0.01, 0.0], [0.02, 0.0]
            bag.write("/turntable/joint_states", js, js.header.stamp + rospy.Duration(0.001))
        for state, when in (("start", start), ("end", end)):
            r = SweepRecord()
            r.state, r.segment, r.cameras, r.key, r.row_index, r.row_count = state, "board0", ["cam0"], "row1", 1, 1
            r.start = rospy.Time.from_sec(t0 + start)
            if state == "end":
                r.end = rospy.Time.from_sec(t0 + end)
            r.header.stamp = rospy.Time.from_sec(t0 + when + 0.01)
            bag.write("/sequencer/sweep_log", r, r.header.stamp)
        for k in range(int(seconds * rate)):
            m = Image()
            t = t0 + 0.01 + k / rate
            m.header.stamp = rospy.Time.from_sec(t)
            m.width, m.height, m.encoding, m.step = W, H, "mono8", W
            m.data = board_image(0.25 * k).tobytes()
            bag.write("/cam0/image_raw", m, m.header.stamp + rospy.Duration(0.02))
            stamps.append(t)
    return [s - t0 for s in stamps]


def test_calibrate_bag_selects_a_sweeps_rows_and_refuses_standstill(tmp_path):
    harness.require_built("turntable_calibration")
    bag = str(tmp_path / "sweep.bag")
    stamps = sweep_bag(bag)
    in_row = sum(1 for s in stamps if 0.5 <= s <= 2.5)
    outside = len(stamps) - in_row

    def run(extra, name):
        cfg = solver_config(str(tmp_path / (name + ".yaml")), 1, extra)
        rc, out, err = harness.run_offline(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", bag,
                                            "--config", cfg, "--output", str(tmp_path / name), "--no-report"], 120)
        return rc, out, err

    # every frame of the row by default
    rc, out, err = run(None, "all")
    line = ("cam0 (free-running, continuous sweep): %d frames in the rows detected, 0 skipped by "
            "sweep.max_frames_per_second, %d outside the rows; 0 named by the capture log, 0 not chosen"
            % (in_row, outside))
    assert line in err, err
    obs = yaml.safe_load(open(str(tmp_path / "all" / "observations.yaml")))
    cam = obs["cameras"][0]
    assert cam["stats"]["images"] == len(stamps)
    assert cam["frames"]["outside_sweep"] == outside and cam["frames"]["skipped_load"] == 0, cam
    detected = sorted([o["stamp"] for o in obs["observations"]] + [r["stamp"] for r in obs.get("rejected") or []])
    assert len(detected) == in_row, (len(detected), in_row)
    # the cap: 5 frames/s of the 2 s row, spread evenly (every 6th frame of 30 Hz)
    rc, out, err = run({"sweep": {"max_frames_per_second": 5.0}}, "capped")
    obs = yaml.safe_load(open(str(tmp_path / "capped" / "observations.yaml")))
    detected = sorted([o["stamp"] for o in obs["observations"]] + [r["stamp"] for r in obs.get("rejected") or []])
    assert 10 <= len(detected) <= 11, (len(detected), err)
    assert np.allclose(np.diff(detected), 0.2, atol=1e-3), np.diff(detected)
    assert obs["cameras"][0]["frames"]["skipped_load"] == in_row - len(detected)
    assert ("%d frames in the rows detected, %d skipped by sweep.max_frames_per_second"
            % (len(detected), in_row - len(detected))) in err, err
    # the detection budget (sweep.max_images 20, one camera): at most 20 of the row's frames, the
    # first of each slot of the sweep's time (the gaps within a frame period of each other; the row's
    # first frame may lie anywhere in its slot, so the first gap can be shorter)
    rc, out, err = run({"sweep": {"max_images": 20}}, "budget")
    obs = yaml.safe_load(open(str(tmp_path / "budget" / "observations.yaml")))
    detected = sorted([o["stamp"] for o in obs["observations"]] + [r["stamp"] for r in obs.get("rejected") or []])
    assert 10 <= len(detected) <= 20, (len(detected), err)
    gaps = np.diff(detected)
    assert gaps[1:].max() - gaps[1:].min() <= 2.0 / 30 + 1e-6 and gaps[0] <= gaps.max(), gaps
    assert detected[0] - (1700000000.0 + 0.5) < gaps.max() and (1700000000.0 + 2.5) - detected[-1] < 2 * gaps.max()
    assert obs["cameras"][0]["frames"]["skipped_load"] == in_row - len(detected)
    assert ("%d of them to keep sweep.max_images, 20 a camera" % (in_row - len(detected))) in err, err
    # the frames were taken at speed: pairing.mode standstill is refused, naming the key
    rc, out, err = run({"pairing": {"mode": "standstill"}}, "standstill")
    assert rc == 2, (rc, err)
    assert "pairing.mode" in err and "/sequencer/sweep_log" in err and "moving" in err, err


def test_the_detection_budget_keeps_the_rows_frames_evenly_and_accounts_the_rest(nodes, rospy_client, tmp_path):
    """sweep.max_images 32 for 4 cameras (8 each): the live node drops stored detections and discards
    queued ones as the row goes on; what is left is at most the budget, spread over the whole row
    (not its first frames), and every frame is still in one count (the drops as skipped by the load)."""
    harness.require_built("turntable_calibration")
    cams, rate, seconds = 4, 30.0, 6.0
    st, sent, start, end, out, _, _ = feed_a_row(nodes, rospy_client, tmp_path, cams, rate, seconds,
                                                 {"sweep": {"max_images": 32}})
    in_row = [sum(1 for s in sent[c] if start <= s <= end) for c in range(cams)]
    print("budget 8 a camera: detected %s skipped %s of %s in the row" % (list(st.frames_detected),
                                                                        list(st.frames_skipped_load), in_row))
    harness.wait_for(lambda: os.path.exists(os.path.join(out, "observations.yaml")), 10.0, "observations.yaml")
    obs = yaml.safe_load(open(os.path.join(out, "observations.yaml")))
    for c in range(cams):
        assert st.images_received[c] == (st.frames_detected[c] + st.frames_skipped_load[c] + st.frames_outside_sweep[c]
                                         + st.frames_not_chosen[c] + st.frames_undecodable[c] + st.frames_pending[c]), st
        assert 4 <= st.frames_detected[c] <= 8, st
        name = "cam%d" % c
        stamps = sorted([o["stamp"] for o in obs["observations"] if o["camera"] == name] +
                        [r["stamp"] for r in obs.get("rejected") or [] if r["camera"] == name])
        assert len(stamps) == st.frames_detected[c], (name, stamps, st.frames_detected[c])
        # over the whole row: the first and the last quarter both hold kept frames
        q = 0.25 * (end - start)
        assert any(s < start + q for s in stamps) and any(s > end - q for s in stamps), (name, start, end, stamps)
