"""Node tests of rig_camera's camera_node (issue 3), each node alone with a real roscore.

Needs the workspace built and sourced (scripts/env.sh). The sim camera is fed its true joint states
by the test itself; the opencv backend reads an image sequence / a video file generated here.
"""
import math
import os
import threading
import time

import pytest

import harness

CONFIG = os.path.join(harness.ROOT, "config", "sim_world.yaml")


class Collector:
    """Collects the messages of one topic."""

    def __init__(self, rospy, topic, msg_type):
        self.msgs = []
        self.lock = threading.Lock()
        self.sub = rospy.Subscriber(topic, msg_type, self._cb, queue_size=20)

    def _cb(self, msg):
        with self.lock:
            self.msgs.append(msg)

    def snapshot(self):
        with self.lock:
            return list(self.msgs)

    def count(self):
        with self.lock:
            return len(self.msgs)

    def close(self):
        self.sub.unregister()


def joint_state(rospy, outer, inner):
    from sensor_msgs.msg import JointState
    msg = JointState()
    msg.header.stamp = rospy.Time.now()
    msg.name = ["turntable_outer", "turntable_inner"]
    msg.position = [outer, inner]
    msg.velocity = [0.0, 0.0]
    return msg


def start_sim_camera(nodes, name, topic, *extra):
    return nodes.rosrun(name, "rig_camera", "camera_node", "_camera_name:=%s" % name,
                        "_backend:=sim", "_sim_world:=%s" % CONFIG,
                        "_true_joint_states_topic:=%s" % topic, *extra)


def capture_proxy(rospy, proc, name, timeout=30.0):
    from turntable_calibration_msgs.srv import Capture
    service = "/%s/capture" % name
    deadline = time.time() + timeout
    while True:
        try:
            rospy.wait_for_service(service, timeout=1.0)
            break
        except rospy.ROSException:
            assert proc.alive(), "camera node died:\n" + proc.output()
            assert time.time() < deadline, "no %s; node log:\n%s" % (service, proc.output())
    return rospy.ServiceProxy(service, Capture)


def wait_connected(pub_or_sub, timeout=10.0):
    harness.wait_for(lambda: pub_or_sub.get_num_connections() > 0, timeout, "a connection")


def as_array(img):
    import numpy as np
    channels = {"mono8": 1, "bgr8": 3}[img.encoding]
    a = np.frombuffer(img.data, dtype=np.uint8).reshape(img.height, img.step)
    return a[:, :img.width * channels].reshape(img.height, img.width, channels).squeeze()


def test_capture_before_any_joint_state_fails_clearly(rospy_client, nodes):
    rospy = rospy_client
    proc = start_sim_camera(nodes, "cam0", "/test_nostate/true_joint_states")
    capture = capture_proxy(rospy, proc, "cam0")
    t0 = time.time()
    res = capture("early")
    assert time.time() - t0 < 5.0
    assert not res.success
    assert "no true joint state" in res.message and "/test_nostate/true_joint_states" in res.message, res.message


def test_sim_capture_publishes_one_stamped_image(rospy_client, nodes, tmp_path):
    from sensor_msgs.msg import CameraInfo, Image, JointState
    import cv2
    rospy = rospy_client
    topic = "/test_capture/true_joint_states"
    pub = rospy.Publisher(topic, JointState, queue_size=1, latch=True)
    proc = start_sim_camera(nodes, "cam0", topic,
                            "_camera_info_url:=file://%s" % (tmp_path / "cam0.yaml"))
    capture = capture_proxy(rospy, proc, "cam0")
    images = Collector(rospy, "/cam0/image_raw", Image)
    infos = Collector(rospy, "/cam0/camera_info", CameraInfo)
    wait_connected(images.sub)
    wait_connected(infos.sub)
    pub.publish(joint_state(rospy, 0.0, 0.0))
    wait_connected(pub)

    # The node may not have the state yet: retry until it does, then count from a clean slate.
    res = None
    deadline = time.time() + 10.0
    while time.time() < deadline:
        res = capture("warmup")
        if res.success:
            break
        time.sleep(0.2)
    assert res is not None and res.success, res.message
    harness.wait_for(lambda: images.count() >= 1, 10.0, "the warm-up image")
    time.sleep(0.5)
    n0, i0 = images.count(), infos.count()

    before = rospy.Time.now()
    res = capture("pose_0")
    after = rospy.Time.now()
    assert res.success, res.message
    assert before <= res.stamp <= after
    harness.wait_for(lambda: images.count() > n0 and infos.count() > i0, 10.0, "the image")
    time.sleep(1.0)  # triggered mode: no other frame may follow
    new = images.snapshot()[n0:]
    assert len(new) == 1
    img = new[0]
    assert (img.width, img.height, img.encoding) == (1920, 1080, "mono8")
    assert img.header.stamp == res.stamp
    assert img.header.seq == res.seq
    assert img.header.frame_id == "cam0"
    info = [i for i in infos.snapshot() if i.header.stamp == res.stamp]
    assert len(info) == 1 and (info[0].width, info[0].height) == (1920, 1080)

    # The board is there, detectable, at the pose of the latest true joint state.
    a = as_array(img)
    found, corners = cv2.findChessboardCornersSB(a, (9, 6), flags=cv2.CALIB_CB_ACCURACY)
    assert found
    pub.publish(joint_state(rospy, math.radians(70.0), 0.0))  # turned away from the board
    time.sleep(0.5)
    n1 = images.count()
    res2 = capture("away")
    assert res2.success and res2.seq == res.seq + 1
    harness.wait_for(lambda: images.count() > n1, 10.0, "the second image")
    a2 = as_array(images.snapshot()[n1])
    assert not cv2.findChessboardCornersSB(a2, (9, 6))[0]
    assert a2.std() < 10.0  # only the grey background
    images.close()
    infos.close()


def test_set_camera_info_writes_yaml(rospy_client, nodes, tmp_path):
    from sensor_msgs.msg import CameraInfo, Image, JointState
    from sensor_msgs.srv import SetCameraInfo
    import camera_calibration_parsers
    rospy = rospy_client
    path = tmp_path / "calib" / "cam1.yaml"
    topic = "/test_cinfo/true_joint_states"
    pub = rospy.Publisher(topic, JointState, queue_size=1, latch=True)
    proc = start_sim_camera(nodes, "cam1", topic, "_camera_info_url:=file://%s" % path)
    capture = capture_proxy(rospy, proc, "cam1")
    rospy.wait_for_service("/cam1/set_camera_info", timeout=10.0)
    set_info = rospy.ServiceProxy("/cam1/set_camera_info", SetCameraInfo)

    info = CameraInfo()
    info.width, info.height = 1920, 1080
    info.distortion_model = "plumb_bob"
    info.D = [-0.41, 0.24, 0.0006, -0.0004, -0.05]
    info.K = [1254.3, 0.0, 963.2, 0.0, 1255.1, 538.7, 0.0, 0.0, 1.0]
    info.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    info.P = [1254.3, 0.0, 963.2, 0.0, 0.0, 1255.1, 538.7, 0.0, 0.0, 0.0, 1.0, 0.0]
    res = set_info(info)
    assert res.success, res.status_message
    assert path.exists()
    name, read = camera_calibration_parsers.readCalibration(str(path))
    assert name == "cam1"
    assert (read.width, read.height) == (1920, 1080)
    assert read.distortion_model == "plumb_bob"
    assert list(read.K) == pytest.approx(list(info.K))
    assert list(read.D) == pytest.approx(list(info.D))
    assert list(read.P) == pytest.approx(list(info.P))

    # The next published camera_info carries it.
    infos = Collector(rospy, "/cam1/camera_info", CameraInfo)
    wait_connected(infos.sub)
    pub.publish(joint_state(rospy, math.radians(-31.0), 0.0))
    harness.wait_for(lambda: capture("x").success, 10.0, "a successful capture")
    harness.wait_for(lambda: infos.count() >= 1, 10.0, "camera_info")
    assert list(infos.snapshot()[-1].K) == pytest.approx(list(info.K))
    infos.close()

    # A restarted node loads it from the URL.
    proc.stop()
    proc2 = start_sim_camera(nodes, "cam1", topic, "_camera_info_url:=file://%s" % path)
    capture = capture_proxy(rospy, proc2, "cam1")
    infos = Collector(rospy, "/cam1/camera_info", CameraInfo)
    wait_connected(infos.sub)
    harness.wait_for(lambda: capture("y").success, 10.0, "a successful capture")
    harness.wait_for(lambda: infos.count() >= 1, 10.0, "camera_info")
    assert list(infos.snapshot()[-1].D) == pytest.approx(list(info.D))
    infos.close()


def test_free_running_mode(rospy_client, nodes):
    from sensor_msgs.msg import Image, JointState
    rospy = rospy_client
    topic = "/test_free/true_joint_states"
    pub = rospy.Publisher(topic, JointState, queue_size=1, latch=True)
    pub.publish(joint_state(rospy, 0.0, 0.0))
    proc = start_sim_camera(nodes, "cam0", topic, "_rate:=4.0", "_encoding:=bgr8")
    images = Collector(rospy, "/cam0/image_raw", Image)
    harness.wait_for(lambda: images.count() >= 4, 20.0, "4 free-running frames")
    msgs = images.snapshot()
    assert all(m.encoding == "bgr8" and m.width == 1920 for m in msgs)
    stamps = [m.header.stamp.to_sec() for m in msgs]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert proc.alive()
    images.close()


def test_stamp_is_sim_time_under_use_sim_time(rospy_client, nodes, ros_master):
    """The node's /use_sim_time and /clock are remapped into a private namespace so that the
    shared master's other nodes are not switched to sim time."""
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    rospy = rospy_client
    rospy.set_param("/test_simtime/use_sim_time", True)
    clock_pub = rospy.Publisher("/test_simtime/clock", Clock, queue_size=1, latch=True)
    topic = "/test_simtime/true_joint_states"
    pub = rospy.Publisher(topic, JointState, queue_size=1, latch=True)
    pub.publish(joint_state(rospy, 0.0, 0.0))
    proc = start_sim_camera(nodes, "cam0", topic, "/use_sim_time:=/test_simtime/use_sim_time",
                            "/clock:=/test_simtime/clock")
    capture = capture_proxy(rospy, proc, "cam0")
    res = capture("no clock yet")
    assert not res.success and "/clock" in res.message, res.message
    clock_pub.publish(Clock(clock=rospy.Time(1234, 500000000)))
    harness.wait_for(lambda: capture("sim").success, 10.0, "a capture under sim time")
    res = capture("sim")
    assert res.success
    assert res.stamp == rospy.Time(1234, 500000000)


def test_sim_camera_exposes_over_the_motion(rospy_client, nodes, tmp_path):
    """Issue 32: a sim camera with an exposure time renders the board over the turntable's motion
    during [stamp, stamp + exposure], from the true joint states it received (interpolated): its
    edges are blurred by the motion's length and centred on their place at the exposure's
    midpoint, i.e. where an instantaneous camera sees them at the midpoint's angles. Sim time is
    frozen at T, and the motion's states are published ahead of it."""
    import numpy as np
    import yaml
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Image, JointState
    rospy = rospy_client
    exposure, rate, T = 0.01, math.radians(25.0), 1000.0
    worlds = {}
    for name, e in (("blurred", exposure), ("sharp", 0.0)):
        with open(CONFIG) as f:
            world = yaml.safe_load(f)
        world["cameras"][0]["image"].update({"exposure_s": e, "noise_sigma": 0.0})
        worlds[name] = tmp_path / ("%s.yaml" % name)
        worlds[name].write_text(yaml.safe_dump(world))
    rospy.set_param("/test_motion/use_sim_time", True)
    clock_pub = rospy.Publisher("/test_motion/clock", Clock, queue_size=1, latch=True)
    clock_pub.publish(Clock(clock=rospy.Time.from_sec(T)))
    moving = rospy.Publisher("/test_motion/moving_joint_states", JointState, queue_size=100)
    still = rospy.Publisher("/test_motion/still_joint_states", JointState, queue_size=1, latch=True)
    q0 = math.radians(-1.0)

    def state(t, q, v):
        msg = JointState()
        msg.header.stamp = rospy.Time.from_sec(t)
        msg.name = ["turntable_outer", "turntable_inner"]
        msg.position = [q, 0.0]
        msg.velocity = [v, 0.0]
        return msg

    still.publish(state(T, q0 + rate * 0.5 * exposure, 0.0))  # the midpoint's angles
    procs, captures, images = {}, {}, {}
    for name, topic in (("blurred", "moving"), ("sharp", "still")):
        camera = name + "0"
        procs[name] = nodes.rosrun(camera, "rig_camera", "camera_node", "_camera_name:=%s" % camera,
                                   "_sim_camera:=cam0", "_backend:=sim", "_sim_world:=%s" % worlds[name],
                                   "_true_joint_states_topic:=/test_motion/%s_joint_states" % topic,
                                   "_board_placements_topic:=", "/use_sim_time:=/test_motion/use_sim_time",
                                   "/clock:=/test_motion/clock")
        captures[name] = capture_proxy(rospy, procs[name], camera)
        images[name] = Collector(rospy, "/%s/image_raw" % camera, Image)
        wait_connected(images[name].sub)
    wait_connected(moving)
    for k in range(-10, 11):  # 100 Hz from T - 0.1 s to T + 0.1 s
        t = T + 0.01 * k
        moving.publish(state(t, q0 + rate * (t - T), rate))
    time.sleep(0.5)
    frames = {}
    for name in ("blurred", "sharp"):
        harness.wait_for(lambda: captures[name]("motion").success, 20.0, "a %s capture" % name)
        res = captures[name]("motion")
        assert res.success and res.stamp == rospy.Time.from_sec(T), res.message
        harness.wait_for(lambda: any(m.header.seq == res.seq for m in images[name].snapshot()), 10.0,
                         "the %s image" % name)
        frames[name] = next(as_array(m) for m in images[name].snapshot()
                            if m.header.seq == res.seq).astype(float)
        images[name].close()

    # The vertical edges crossing rows near the image centre, away from any corner: their centroid
    # and width (px). The blur is f·ω·e, 5.5 px, and 5 % more: the camera sits 45 mm before the
    # axis, the board 0.9 m away.
    blur_length = 1.05 * 1254.3 * rate * exposure
    checked = 0
    for row in (500, 540, 580):
        sharp_d = np.abs(np.diff(frames["sharp"][row]))
        blurred_d = np.abs(np.diff(frames["blurred"][row]))
        for u in np.nonzero(sharp_d > 60)[0]:
            if u < 700 or u > 1220 or sharp_d[u] < sharp_d[max(0, u - 3):u + 4].max():
                continue
            w = np.arange(u - 14, u + 15)
            if np.abs(frames["sharp"][row - 4, w] - frames["sharp"][row + 4, w]).max() > 10:
                continue  # a horizontal edge nearby: a corner, smeared along the row by the motion
            moments = []
            for d in (sharp_d, blurred_d):
                m = np.maximum(d[w] - 1.0, 0.0)  # the centroid: a 1 DN step is a level's rounding
                c = float((m * (w + 0.5)).sum() / m.sum())
                m = d[w] / d[w].sum()  # the width: the whole profile, tails and all
                moments.append((c, float((m * (w + 0.5 - (m * (w + 0.5)).sum()) ** 2).sum())))
            (c_s, v_s), (c_b, v_b) = moments
            assert abs(c_b - c_s) < 0.03, "row %d, edge at %d: %.3f px from the midpoint's" % (row, u, c_b - c_s)
            assert math.sqrt(12.0 * (v_b - v_s)) == pytest.approx(blur_length, rel=0.05), (row, u)
            checked += 1
    assert checked >= 6
    for p in procs.values():
        assert p.alive()


def test_sim_camera_rolling_shutter_exposes_each_row_at_its_time(rospy_client, nodes, tmp_path):
    """Issue 32: a rolling-shutter sim camera (the sim world's image.rolling_shutter_line_delay_us)
    in the node: row r is exposed r x line delay after the frame's stamp, at the angles the true
    joint states give there. Two cameras see the same motion (25 deg/s of the outer axis), both
    instantaneous per row, one with a 20 us line delay: in row r the rolling shutter's vertical
    edges are shifted along the row by the image speed x r x 20 us from the global shutter's
    (-4.8 to -7.6 px over rows 420 to 660), in proportion to r. Sim time is frozen at T."""
    import numpy as np
    import yaml
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Image, JointState
    rospy = rospy_client
    rate, T, line_delay = math.radians(25.0), 1000.0, 20e-6
    worlds = {}
    for name, d in (("rolling", line_delay * 1e6), ("global", 0.0)):
        with open(CONFIG) as f:
            world = yaml.safe_load(f)
        world["cameras"][0]["image"].update({"exposure_s": 0.0, "noise_sigma": 0.0,
                                             "rolling_shutter_line_delay_us": d})
        worlds[name] = tmp_path / ("%s.yaml" % name)
        worlds[name].write_text(yaml.safe_dump(world))
    rospy.set_param("/test_rolling/use_sim_time", True)
    clock_pub = rospy.Publisher("/test_rolling/clock", Clock, queue_size=1, latch=True)
    clock_pub.publish(Clock(clock=rospy.Time.from_sec(T)))
    moving = rospy.Publisher("/test_rolling/joint_states", JointState, queue_size=100)
    q0 = math.radians(-1.0)

    def state(t):
        msg = JointState()
        msg.header.stamp = rospy.Time.from_sec(t)
        msg.name = ["turntable_outer", "turntable_inner"]
        msg.position = [q0 + rate * (t - T), 0.0]
        msg.velocity = [rate, 0.0]
        return msg

    procs, captures, images = {}, {}, {}
    for name in ("rolling", "global"):
        camera = name + "0"
        procs[name] = nodes.rosrun(camera, "rig_camera", "camera_node", "_camera_name:=%s" % camera,
                                   "_sim_camera:=cam0", "_backend:=sim", "_sim_world:=%s" % worlds[name],
                                   "_true_joint_states_topic:=/test_rolling/joint_states",
                                   "_board_placements_topic:=", "/use_sim_time:=/test_rolling/use_sim_time",
                                   "/clock:=/test_rolling/clock")
        captures[name] = capture_proxy(rospy, procs[name], camera)
        images[name] = Collector(rospy, "/%s/image_raw" % camera, Image)
        wait_connected(images[name].sub)
    harness.wait_for(lambda: moving.get_num_connections() >= 2, 10.0, "both cameras subscribed")
    for k in range(-10, 11):  # 100 Hz from T - 0.1 s to T + 0.1 s (the frame spans 21.6 ms)
        moving.publish(state(T + 0.01 * k))
    time.sleep(0.5)
    frames = {}
    for name in ("rolling", "global"):
        harness.wait_for(lambda: captures[name]("rolling").success, 20.0, "a %s capture" % name)
        res = captures[name]("rolling")
        assert res.success and res.stamp == rospy.Time.from_sec(T), res.message
        harness.wait_for(lambda: any(m.header.seq == res.seq for m in images[name].snapshot()), 10.0,
                         "the %s image" % name)
        frames[name] = next(as_array(m) for m in images[name].snapshot()
                            if m.header.seq == res.seq).astype(float)
        images[name].close()

    # The image speed of the vertical edges near the centre: f·ω and ~5 % more (the camera sits
    # 45 mm before the axis, the board 0.9 m away), 574 px/s, towards smaller u as the outer
    # angle grows.
    speed = -1.05 * 1254.3 * rate

    def centroid(d, lo, hi):
        w = np.arange(lo, hi)
        m = np.maximum(d[w] - 1.0, 0.0)
        return float((m * (w + 0.5)).sum() / m.sum())

    shifts = {}
    for row in (420, 520, 660):  # rows that cross no horizontal edge of the board
        g = frames["global"]
        gd, rd = np.abs(np.diff(g[row])), np.abs(np.diff(frames["rolling"][row]))
        expected = speed * row * line_delay
        found = []
        for u in np.nonzero(gd > 60)[0]:
            if u < 700 or u > 1200 or gd[u] < gd[max(0, u - 3):u + 4].max():
                continue
            w = np.arange(u - 14, u + 15)
            if np.abs(g[row - 4, w] - g[row + 4, w]).max() > 10:
                continue  # a horizontal edge nearby: a corner
            c_g = centroid(gd, u - 5, u + 6)
            v = int(round(u + expected))
            found.append(centroid(rd, v - 5, v + 6) - c_g)
        assert len(found) >= 2, "row %d: no clean vertical edge" % row
        shifts[row] = float(np.median(found))
        # Each row where the board was r·line_delay after the stamp (the speed known to ~5 %).
        assert shifts[row] == pytest.approx(expected, rel=0.08), (row, found)
    # ... in proportion to the row (the speed's approximation cancels).
    assert shifts[660] / shifts[420] == pytest.approx(660.0 / 420.0, rel=0.03), shifts
    for p in procs.values():
        assert p.alive()


def test_bad_parameters_fail_loudly(rospy_client, nodes):
    p = nodes.rosrun("cam5", "rig_camera", "camera_node", "_camera_name:=cam5", "_backend:=sim")
    harness.wait_for(lambda: not p.alive(), 20.0, "the node to exit")
    assert p.proc.returncode != 0
    assert "~sim_world" in p.output()
    p = nodes.rosrun("cam6", "rig_camera", "camera_node", "_camera_name:=cam6", "_backend:=usb")
    harness.wait_for(lambda: not p.alive(), 20.0, "the node to exit")
    assert "~backend" in p.output() and "usb" in p.output()
    p = nodes.rosrun("cam7", "rig_camera", "camera_node", "_camera_name:=cam7",
                     "_sim_world:=%s" % CONFIG)
    harness.wait_for(lambda: not p.alive(), 20.0, "the node to exit")
    assert "cam7" in p.output() and "cam0, cam1" in p.output()  # no such camera in the world
    p = nodes.rosrun("cam8", "rig_camera", "camera_node", "_camera_name:=cam8", "_backend:=opencv",
                     "_device:=0", "_rate:=fast")
    harness.wait_for(lambda: not p.alive(), 20.0, "the node to exit")
    assert "~rate" in p.output()


def write_frames(directory, n, size=(640, 480)):
    import cv2
    import numpy as np
    os.makedirs(directory, exist_ok=True)
    for i in range(n):
        img = np.full((size[1], size[0], 3), 40, np.uint8)
        cv2.putText(img, str(i), (50, 300), cv2.FONT_HERSHEY_SIMPLEX, 6, (0, 200, 255), 10)
        img[0, 0] = (i, i, i)  # frame number, readable back in mono and bgr
        cv2.imwrite(os.path.join(directory, "frame_%03d.png" % i), img)


def test_opencv_backend_image_sequence_and_reconnection(rospy_client, nodes, tmp_path):
    from sensor_msgs.msg import Image
    rospy = rospy_client
    frames = str(tmp_path / "seq")
    write_frames(frames, 3)
    proc = nodes.rosrun("cvcam", "rig_camera", "camera_node", "_camera_name:=cvcam",
                        "_backend:=opencv", "_device:=%s/frame_%%03d.png" % frames,
                        "_encoding:=bgr8", "_reconnect_interval:=0.5")
    capture = capture_proxy(rospy, proc, "cvcam")
    images = Collector(rospy, "/cvcam/image_raw", Image)
    wait_connected(images.sub)
    results = [capture("f%d" % i) for i in range(5)]  # 3 frames, then the sequence loops
    assert all(r.success for r in results), [r.message for r in results]
    assert [r.seq for r in results] == list(range(results[0].seq, results[0].seq + 5))
    harness.wait_for(lambda: images.count() >= 5, 10.0, "5 images")
    got = images.snapshot()
    assert all((m.width, m.height, m.encoding) == (640, 480, "bgr8") for m in got)
    assert [int(as_array(m)[0, 0, 0]) for m in got[:5]] == [0, 1, 2, 0, 1]
    assert [m.header.stamp for m in got[:5]] == [r.stamp for r in results]

    # The device disappears: captures fail with a message, promptly; then it comes back.
    for name in os.listdir(frames):
        os.remove(os.path.join(frames, name))
    # (a frame or two already buffered by the capture backend may still come through)
    results = [capture("gone") for _ in range(5)]
    assert not results[-1].success and not results[-2].success
    assert "cannot open camera device" in results[-1].message, results[-1].message
    write_frames(frames, 3)
    time.sleep(0.7)
    harness.wait_for(lambda: capture("back").success, 10.0, "the device to come back")
    images.close()


def test_opencv_backend_video_file_mono(rospy_client, nodes, tmp_path):
    from sensor_msgs.msg import Image
    import cv2
    import numpy as np
    rospy = rospy_client
    path = str(tmp_path / "clip.avi")
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (320, 240))
    # OpenCV's own MJPEG-in-AVI writer is built into every OpenCV 4 (no codec library needed), so a
    # writer that does not open is a broken installation: fail, never skip.
    assert writer.isOpened(), "cv2.VideoWriter cannot write MJPG .avi (OpenCV's built-in MJPEG encoder)"
    for i in range(4):
        writer.write(np.full((240, 320, 3), 50 * i, np.uint8))
    writer.release()
    proc = nodes.rosrun("vidcam", "rig_camera", "camera_node", "_camera_name:=vidcam",
                        "_backend:=opencv", "_device:=%s" % path, "_api:=ffmpeg")
    capture = capture_proxy(rospy, proc, "vidcam")
    images = Collector(rospy, "/vidcam/image_raw", Image)
    wait_connected(images.sub)
    res = [capture("v%d" % i) for i in range(6)]  # loops past the end of the clip
    assert all(r.success for r in res), [r.message for r in res]
    harness.wait_for(lambda: images.count() >= 6, 10.0, "6 images")
    got = images.snapshot()
    assert all((m.width, m.height, m.encoding) == (320, 240, "mono8") for m in got)
    levels = [int(round(as_array(m).mean())) for m in got[:6]]
    assert levels[:4] == pytest.approx([0, 50, 100, 150], abs=3)
    images.close()
