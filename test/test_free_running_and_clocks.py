"""Cameras run by their own drivers, and cameras on other hosts (issue 18), with a real roscore.

Free-running: the sim camera streams at 30 Hz (exposure stamps, no capture service) through a
short sweep of the real sim driver and the sequencer; the calibration node and calibrate_bag use
exactly the frames the sequencer's capture log names (the first exposed after each settle),
never a frame taken while the turntable moved.
Clocks: a camera node whose clock runs 50 ms ahead is measured and named in the status; 1 s
ahead is refused by the solve, naming the camera and pointing at chrony/PTP.
"""
import math
import os
import subprocess
import time

import pytest
import yaml

import harness

ROOT = harness.ROOT
HERE = os.path.dirname(os.path.abspath(__file__))
PY = "/usr/bin/python3"
# Two hosts against one, the same plan: |difference| of each cam0 -> cam1 parameter, in sigmas of the
# difference of two estimates, sqrt(sigma_one² + sigma_two²). The images are the same (checked
# corner by corner), but each run draws its own encoder noise and the sim turntable settles a few
# microradians differently, and the paired angles are now most of each sigma (the covariance's
# angle term): the two results differ as two estimates do (measured 1.35 sigma of the difference in
# tx once, 0.05-0.5 in most axes); corner errors, shared by both, do not add to the difference.
TWO_HOSTS_AGREEMENT = 3.0
RIG = os.path.join(ROOT, "config", "rig_nominal.yaml")
SIM_WORLD = os.path.join(ROOT, "config", "sim_world.yaml")
SOLVER = os.path.join(ROOT, "config", "solver.yaml")
TURNTABLE = os.path.join(ROOT, "config", "turntable.yaml")


def small_world(path):
    """The sim world with cam0 rendered at a third of its size (30 Hz streaming on a loaded machine)."""
    w = yaml.safe_load(open(SIM_WORLD))
    for c in w["cameras"]:
        for k in ("width", "height"):
            c[k] = int(c[k]) // 3
        for k in ("fx", "fy", "cx", "cy"):
            c[k] = c[k] / 3.0
        c["image"]["supersampling"] = 2
    yaml.safe_dump(w, open(path, "w"))
    return path


def solver_config(path, cameras, free_running):
    cfg = yaml.safe_load(open(SOLVER))
    cfg["cameras"] = [dict(c, free_running=free_running) for c in cfg["cameras"] if c["name"] in cameras]
    yaml.safe_dump(cfg, open(path, "w"))
    return path


def status_recorder(rospy):
    from turntable_calibration_msgs.msg import CalibrationStatus
    box = {}
    sub = rospy.Subscriber("/calibration/status", CalibrationStatus, lambda m: box.__setitem__("last", m))
    return box, sub


def read_bag(path):
    import rosbag
    from capture_sequencer import bagio
    logs, images, joints = [], [], []
    with rosbag.Bag(path) as bag:
        for topic, msg, t in bag.read_messages():
            if topic == "/sequencer/capture_log":
                logs.append(bagio.capture_record(msg))
            elif topic == "/cam0/image_raw":
                images.append(msg.header.stamp.to_nsec())
            elif topic == "/turntable/joint_states":
                joints.append((msg.header.stamp.to_sec(), list(msg.velocity)))
    return logs, images, joints


def velocity_at(joints, t):
    """The turntable's largest joint speed at t, from the nearest joint state of the bag; None when
    the bag has none within 50 ms (a frame recorded before the first or after the last joint state)."""
    best = min(joints, key=lambda j: abs(j[0] - t))
    if abs(best[0] - t) >= 0.05:
        return None
    return max(abs(v) for v in best[1])


def observation_stamps(path):
    """The used stamps of cam0 (ns; observations.yaml keeps 16 significant digits, ~1 us)."""
    obs = yaml.safe_load(open(path))["observations"]
    return sorted(int(round(o["stamp"] * 1e9)) for o in obs if o["camera"] == "cam0")


def same_frames(a, b, tol_ns=20000):
    """Frame stamps equal up to the file's precision (frames are 33 ms apart)."""
    return len(a) == len(b) and all(abs(x - y) <= tol_ns for x, y in zip(sorted(a), sorted(b)))


def among(stamps, frames, tol_ns=20000):
    return all(any(abs(s - f) <= tol_ns for f in frames) for s in stamps)


def test_free_running_camera_at_30_hz_through_a_short_sweep(nodes, rospy_client, tmp_path):
    harness.require_built("turntable_driver", "rig_camera", "turntable_calibration", "capture_sequencer")
    world = small_world(str(tmp_path / "world.yaml"))
    cfg = solver_config(str(tmp_path / "solver.yaml"), ["cam0"], True)
    out = str(tmp_path / "live")
    nodes.rosrun("turntable_driver", "turntable_driver", "turntable_driver_node", "_config:=" + TURNTABLE,
                 "_backend:=sim", "_sim_world:=" + world)
    cam = nodes.rosrun("camera_cam0", "rig_camera", "camera_node", "_camera_name:=cam0", "_backend:=sim",
                       "_sim_world:=" + world, "_rate:=30.0",
                       "_camera_info_url:=file://" + str(tmp_path / "cam0_info.yaml"))
    calib = nodes.rosrun("calibration_node", "turntable_calibration", "calibration_node", "_config:=" + cfg,
                         "_output_dir:=" + out, "_resume:=false", "_auto_solve:=false")
    status, sub = status_recorder(rospy_client)
    bag = str(tmp_path / "sweep.bag")
    seq = nodes.master.rosrun("sequencer", "capture_sequencer", "sequencer", "--rig", RIG, "--bag", bag,
                              "--cameras", "cam0", "--no-trigger", "cam0", "--limit", "5", "--no-pause",
                              "--wait-servers", "60")
    try:
        seq.proc.wait(240)
    except subprocess.TimeoutExpired:
        seq.stop()
        raise AssertionError("sequencer did not finish:\n" + seq.output()[-3000:])
    assert seq.proc.returncode == 0, seq.output()[-3000:] + "\n" + cam.output()[-2000:]
    seq.stop()
    logs, images, joints = read_bag(bag)
    assert len(logs) == 5
    # the camera streamed the whole time (set to 30 Hz; a loaded machine renders fewer, the issue's
    # range of free-running drivers is 10-60 Hz), exposure stamps in the bag
    span = (images[-1] - images[0]) * 1e-9
    assert 10.0 < (len(images) - 1) / span < 36.0, "camera rate %.1f Hz" % ((len(images) - 1) / span)
    chosen = []
    for log in logs:
        assert log["triggered"] is False
        after = [s for s in images if s > log["settle_stamp_ns"]]
        assert log["image_stamp_ns"] == after[0], "not the first frame exposed after the settle"
        chosen.append(log["image_stamp_ns"])
        v = velocity_at(joints, log["image_stamp_ns"] * 1e-9)
        assert v is not None and v < 1e-3, "chosen frame %d: joint speed %s" % (log["image_stamp_ns"], v)
    moving = [s for s in images if (velocity_at(joints, s * 1e-9) or 0.0) > 0.01]
    assert moving, "the sweep had no frame during motion: the test proves nothing"
    # the live node used exactly the named frames (its status saves observations.yaml every second)
    obs_path = os.path.join(out, "observations.yaml")
    harness.wait_for(lambda: os.path.exists(obs_path) and len(observation_stamps(obs_path)) >= 4, 30.0,
                     "the node's observations (%s)" % calib.output()[-2000:])
    time.sleep(2.0)
    used = observation_stamps(obs_path)
    assert among(used, chosen) and len(used) >= 4, (used, chosen)
    assert not [s for s in used if among([s], moving)]
    harness.wait_for(lambda: "last" in status and status["last"].frames_not_chosen, 10.0, "the status")
    assert status["last"].frames_not_chosen[0] > len(images) / 2
    sub.unregister()
    # calibrate_bag reads the same choice from the bag's capture log
    out2 = str(tmp_path / "offline")
    p = subprocess.run(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", bag, "--config", cfg,
                        "--output", out2], env=nodes.master.env, capture_output=True, text=True, timeout=180)
    assert os.path.exists(os.path.join(out2, "observations.yaml")), p.stdout + p.stderr
    assert same_frames(observation_stamps(os.path.join(out2, "observations.yaml")), used), p.stderr
    assert "cam0 (free-running): 5 frames named by the capture log used, %d other frames not used" \
        % (len(images) - 5) in p.stderr, p.stderr


def test_camera_clock_offset_is_measured_named_and_refused(nodes, rospy_client, tmp_path):
    harness.require_built("turntable_driver", "turntable_calibration")
    from turntable_calibration_msgs.srv import Solve
    cfg = solver_config(str(tmp_path / "solver.yaml"), ["cam0"], False)
    nodes.rosrun("turntable_driver", "turntable_driver", "turntable_driver_node", "_config:=" + TURNTABLE,
                 "_backend:=sim", "_sim_world:=" + SIM_WORLD)
    calib = nodes.rosrun("calibration_node", "turntable_calibration", "calibration_node", "_config:=" + cfg,
                         "_output_dir:=" + str(tmp_path / "out"), "_resume:=false", "_auto_solve:=false")
    status, sub = status_recorder(rospy_client)
    cam = nodes.start("offset_camera", [PY, os.path.join(HERE, "offset_clock_camera.py"), "--offset", "0.05"])

    def offset():
        m = status.get("last")
        return m.clock_offset_s[0] if m is not None and m.clock_offset_s else float("nan")

    harness.wait_for(lambda: not math.isnan(offset()), 30.0, "a measured clock offset (%s)" % calib.output()[-1500:])
    time.sleep(2.0)
    # 50 ms ahead, less the camera's own delivery time (a lower bound): measured, named, not refused
    # (exact up to the difference of the two streams' minimum delivery times, a few ms here)
    print("a camera clock 50 ms ahead measured %.1f ms ahead" % (offset() * 1e3))
    assert 0.02 < offset() < 0.06, offset()
    warnings = list(status["last"].clock_warnings)
    assert any("camera 'cam0'" in w and "ahead" in w for w in warnings), warnings
    assert not any("AHEAD" in w for w in warnings), warnings
    cam.stop()
    cam = nodes.start("offset_camera_1s", [PY, os.path.join(HERE, "offset_clock_camera.py"), "--offset", "1.0"])
    harness.wait_for(lambda: offset() > 0.9, 20.0, "the 1 s offset in the status")
    rospy_client.wait_for_service("/calibration/solve", 20.0)
    res = rospy_client.ServiceProxy("/calibration/solve", Solve)()
    assert not res.success
    for needle in ("camera 'cam0'", "AHEAD of the turntable host's", "chrony", "PTP"):
        assert needle in res.message, res.message
    assert "ms AHEAD" in res.message
    sub.unregister()


def test_vendor_trigger_service_is_configured_not_coded(nodes, rospy_client, tmp_path):
    """A camera whose driver has its own std_srvs/Trigger service: the rig file names it
    (trigger: false, trigger_service); the sequencer fires it at each pose and logs the first
    frame after the settle, marked triggered."""
    rig = yaml.safe_load(open(RIG))
    rig["cameras"]["cam0"].update(trigger=False, trigger_service="/cam0/trigger")
    rig_path = str(tmp_path / "rig.yaml")
    yaml.safe_dump(rig, open(rig_path, "w"))
    nodes.start("sequencer_fakes", [PY, os.path.join(HERE, "sequencer_fakes.py"), "--cameras", "cam1"])
    cam = nodes.start("vendor_camera", [PY, os.path.join(HERE, "offset_clock_camera.py"),
                                        "--trigger-service", "/cam0/trigger"])
    rospy_client.wait_for_service("/cam0/trigger", 20.0)
    bag = str(tmp_path / "run.bag")
    seq = nodes.master.rosrun("sequencer", "capture_sequencer", "sequencer", "--rig", rig_path, "--bag", bag,
                              "--cameras", "cam0", "--limit", "3", "--no-pause")
    seq.proc.wait(120)
    assert seq.proc.returncode == 0, seq.output()[-3000:] + cam.output()[-1000:]
    seq.stop()
    logs, images, _ = read_bag(bag)
    assert len(logs) == 3 and len(images) == 3          # one exposure per trigger, nothing else
    for log in logs:
        assert log["triggered"] is True
        assert log["image_stamp_ns"] == min(s for s in images if s > log["settle_stamp_ns"])
    bad = dict(rig)
    bad["cameras"]["cam0"]["trigger"] = True
    yaml.safe_dump(bad, open(rig_path, "w"))
    p = subprocess.run(["rosrun", "capture_sequencer", "sequencer", "--rig", rig_path, "--dry-run"],
                       env=nodes.master.env, capture_output=True, text=True, timeout=60)
    assert p.returncode != 0 and "cameras.cam0.trigger" in p.stdout + p.stderr, p.stdout + p.stderr


# -- two hosts: the cameras behind their own network interface --------------------------------------

@pytest.fixture
def camera_netns():
    """A network namespace joined to this one by a veth pair: (name, host address, namespace address)."""
    name = "tc18_%d" % os.getpid()
    host_if, ns_if = "tch%d" % (os.getpid() % 100000), "tcn%d" % (os.getpid() % 100000)
    host_ip, ns_ip = "10.218.%d.1" % (os.getpid() % 250), "10.218.%d.2" % (os.getpid() % 250)
    steps = [["ip", "netns", "add", name],
             ["ip", "link", "add", host_if, "type", "veth", "peer", "name", ns_if],
             ["ip", "link", "set", ns_if, "netns", name],
             ["ip", "addr", "add", host_ip + "/30", "dev", host_if],
             ["ip", "link", "set", host_if, "up"],
             ["ip", "netns", "exec", name, "ip", "addr", "add", ns_ip + "/30", "dev", ns_if],
             ["ip", "netns", "exec", name, "ip", "link", "set", ns_if, "up"],
             ["ip", "netns", "exec", name, "ip", "link", "set", "lo", "up"]]
    try:
        for cmd in steps:
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                pytest.fail("cannot set up the camera host's network namespace (%s: %s); `ip netns` needs root and "
                            "mount namespaces, with / a mount point (in a plain chroot it is not: bind-mount the "
                            "root onto itself)" % (" ".join(cmd), r.stderr.strip()), pytrace=False)
        yield name, host_if, host_ip, ns_ip
    finally:
        subprocess.run(["ip", "link", "del", host_if], capture_output=True)
        subprocess.run(["ip", "netns", "del", name], capture_output=True)


def test_two_hosts_cameras_in_their_own_network_namespace(camera_netns, small_plan_main_job, tmp_path):
    """The main job with the camera nodes in a network namespace of their own (a veth pair, their
    own ROS_IP): the images cross a real network interface; the calibration is the one-host run's of
    the same plan (conftest's small_plan_main_job) and matches the sim truth, and the clocks (one
    kernel clock) read near zero."""
    import json
    name, host_if, host_ip, ns_ip = camera_netns
    out = str(tmp_path / "two_hosts")
    env = dict(os.environ)
    env["PATH"] = "/usr/bin:/bin:/usr/sbin:/sbin:" + env.get("PATH", "")
    # the paper's poses thinned to 3x3 per camera (18): the network path is the point here, the
    # accuracy of the full sweep is test_end_to_end's
    plan_file = small_plan_main_job["plan_file"]
    proc = subprocess.run([PY, os.path.join(ROOT, "scripts", "sim_rig.py"), "--plan-file", plan_file, "--output", out,
                           "--camera-netns", name, "--host-ip", host_ip, "--netns-ip", ns_ip],
                          env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=480)
    text = proc.stdout.decode("utf-8", "replace")
    assert proc.returncode == 0, text[-4000:]
    s = json.load(open(os.path.join(out, "summary.json")))
    rel = s["camera_to_camera"][0]
    for i in range(3):
        assert abs(rel["rotation_error_rad"][i]) < 3.5 * rel["rotation_sigma_rad"][i], (i, rel)
        assert abs(rel["translation_error_m"][i]) < 3.5 * rel["translation_sigma_m"][i], (i, rel)
    assert max(rel["translation_sigma_m"]) < 5e-3
    # the same result as one host: the same images paired with the same settled poses (the sim's
    # noise follows each camera's sequence of exposures; the settle differs by microradians), and
    # estimates that differ as two estimates of one plan may (within 3 sigma of their difference)
    assert small_plan_main_job["returncode"] == 0, small_plan_main_job["stdout"][-4000:]
    here = yaml.safe_load(open(os.path.join(out, "results", "observations.yaml")))["observations"]
    there = yaml.safe_load(open(os.path.join(small_plan_main_job["out"], "results", "observations.yaml")))["observations"]
    assert len(here) == len(there) == 18
    for a, b in zip(here, there):
        assert a["camera"] == b["camera"] and a["ids"] == b["ids"], (a["image"], b["image"])
        assert abs(a["outer"] - b["outer"]) < 2e-5 and abs(a["inner"] - b["inner"]) < 2e-5, (a["image"], b["image"])
        assert max(abs(u - v) for u, v in zip(a["corners"], b["corners"])) < 0.25, (a["image"], b["image"])
    one = json.load(open(os.path.join(small_plan_main_job["out"], "summary.json")))["camera_to_camera"][0]
    for key, sigma in (("rotation_error_rad", "rotation_sigma_rad"), ("translation_error_m", "translation_sigma_m")):
        for i in range(3):
            bound = TWO_HOSTS_AGREEMENT * math.hypot(one[sigma][i], rel[sigma][i])
            assert abs(rel[key][i] - one[key][i]) < bound, (key, i, rel, one)
    cal = yaml.safe_load(open(os.path.join(out, "results", "calibration.yaml")))
    assert cal["rms_px"] < 0.15
    # the images crossed the veth pair: 36 rendered 1920x1080 frames at least, byte for byte
    rx = int(open("/sys/class/net/%s/statistics/rx_bytes" % host_if).read())
    assert rx > 36 * 1920 * 1080, "only %d bytes came in over %s" % (rx, host_if)
    assert not [w for w in cal.get("warnings", []) if "clock is" in w], cal.get("warnings")
