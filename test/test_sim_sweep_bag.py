"""make_sim_bag --sweep (issue 32: a continuous sweep) in the bag it writes, read back with rosbag.
No roscore; one row of 0.4 deg at 2 deg/s, two 320x240 cameras streaming at 30 Hz: about 25
frames a bag, a second or two in all.

    source install/setup.bash
    /usr/bin/python3 -m pytest -p no:cacheprovider -v test/test_sim_sweep_bag.py

The row's timeline itself (speeds, frame grid, clock offsets, errors) is the gtest
src/rig_sim/test/test_sweep_timeline.cpp; here: what reaches the bag (the joint states at the row's
speed, the frames at the frame rate within the row's records, a clock offset on the stamps only,
the same pixels whatever the thread count, the plan and the truth).
"""
import json
import math
import os
import subprocess

import numpy as np
import pytest
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WORLD = os.path.join(ROOT, "config", "sim_world.yaml")
SPEED = math.radians(2.0)
RATE = 30.0


def env():
    e = dict(os.environ)
    e["PATH"] = "/usr/bin:/bin:" + e.get("PATH", "")
    e.pop("ROS_MASTER_URI", None)
    return e


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """The small world (both cameras cut to 320x240 about their principal points, a 2 ms exposure,
    cam1 a 15 us rolling shutter) and the one-row sweep file of sweep_planner's SweepRow."""
    from sweep_planner.planning import SweepRow
    d = tmp_path_factory.mktemp("sweep")
    w = yaml.safe_load(open(WORLD))
    for c in w["cameras"]:
        c["cx"] -= (c["width"] - 320) / 2.0
        c["cy"] -= (c["height"] - 240) / 2.0
        c["width"], c["height"] = 320, 240
        c["image"]["exposure_s"] = 0.002
    w["cameras"][1]["image"]["rolling_shutter_line_delay_us"] = 15.0
    world = d / "world.yaml"
    world.write_text(yaml.safe_dump(w))
    row = SweepRow(0, "board0", "cam0", "outer", (math.radians(0.2), 0.0), (math.radians(-0.2), 0.0), SPEED,
                   math.radians(0.15), ("cam0", "cam1"))
    sweep = d / "one.sweep"
    sweep.write_text("# one row, backwards along the outer axis\n" + row.to_line() + "\n")
    return d, world, sweep, row


def make_bag(setup, name, extra=()):
    import rosbag
    from cv_bridge import CvBridge
    d, world, sweep, _ = setup
    bag, truth = d / (name + ".bag"), d / (name + ".truth.yaml")
    cmd = ["rosrun", "rig_sim", "make_sim_bag", "--world", str(world), "--sweep", str(sweep), "--output", str(bag),
           "--truth", str(truth), "--seed", "3", "--quiet"] + list(extra)
    p = subprocess.run(cmd, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=120)
    assert p.returncode == 0, p.stderr.decode()
    out = {"images": {"cam0": [], "cam1": []}, "stamps": {"cam0": [], "cam1": []}, "js": [], "records": [],
           "topics": set()}
    bridge = CvBridge()
    with rosbag.Bag(str(bag)) as b:
        for topic, msg, t in b.read_messages():
            out["topics"].add(topic)
            if topic.endswith("/image_raw"):
                cam = topic.split("/")[1]
                out["images"][cam].append(bridge.imgmsg_to_cv2(msg, "mono8"))
                out["stamps"][cam].append(msg.header.stamp.to_sec())
            elif topic == "/turntable/joint_states":
                out["js"].append((msg.header.stamp.to_sec(), msg.position[0], msg.position[1], msg.velocity[0],
                                  msg.velocity[1]))
            elif topic == "/sequencer/sweep_log":
                out["records"].append(msg)
            elif topic == "/sequencer/plan":
                out["plan"] = json.loads(msg.data)
    out["js"] = np.array(out["js"])
    out["truth"] = yaml.safe_load(open(str(truth)))
    from turntable_calibration_files import load_truth
    out["timing"] = load_truth(str(truth)).camera_timing
    return out


@pytest.fixture(scope="module")
def plain(setup):
    return make_bag(setup, "plain", ["--threads", "1"])


@pytest.fixture(scope="module")
def offset(setup):
    return make_bag(setup, "offset", ["--threads", "2", "--camera-clock-offset", "cam1:0.02"])


def test_the_sweep_log_brackets_the_row_and_the_plan_is_continuous(setup, plain):
    row = setup[3]
    assert "/sequencer/capture_log" not in plain["topics"]
    start, end = plain["records"]
    assert (start.state, end.state) == ("start", "end")
    for r in (start, end):
        assert r.key == row.key and r.segment == "board0" and list(r.cameras) == ["cam0", "cam1"]
        assert (r.row_index, r.row_count, r.axis) == (1, 1, "outer")
        assert r.speed == pytest.approx(SPEED) and r.from_outer == pytest.approx(row.start[0])
        assert r.to_outer == pytest.approx(row.end[0]) and r.to_inner == 0.0
        assert r.start == start.header.stamp
    assert end.end.to_sec() > start.start.to_sec() and end.header.stamp == end.end
    assert start.end.is_zero()
    # The move: accelerate to 2 deg/s, cruise over 0.4 + 2 x 0.15 deg, brake (20 deg/s²).
    accel = SPEED / math.radians(20.0)
    assert (end.end - start.start).to_sec() == pytest.approx(accel + math.radians(0.7) / SPEED, abs=1e-5)
    plan = plain["plan"]["plan"]
    assert plan["kind"] == "continuous"
    (r0,) = plan["rows"]
    expected = row.to_dict()
    assert set(r0) == set(expected) and r0["key"] == expected["key"] and r0["cameras"] == expected["cameras"]
    for k in ("start", "end"):
        assert r0[k] == pytest.approx(expected[k], abs=1e-12)


def test_the_joint_states_run_the_row_at_its_speed(plain):
    start, end = plain["records"]
    js = plain["js"]
    t0, t1 = start.start.to_sec(), end.end.to_sec()
    accel = SPEED / math.radians(20.0)
    cruise = js[(js[:, 0] > t0 + accel + 0.01) & (js[:, 0] < t1 - accel - 0.01)]
    assert len(cruise) > 20  # 100 Hz over the 0.25 s at constant speed
    assert np.allclose(cruise[:, 3], -SPEED, atol=1e-5) and np.allclose(cruise[:, 4], 0.0, atol=1e-5)
    # The encoder readings (1" noise) along the line of the row's speed.
    slope = np.polyfit(cruise[:, 0] - t0, cruise[:, 1], 1)[0]
    assert slope == pytest.approx(-SPEED, rel=0.01)
    # At rest outside the move, on the approach before it and the depart after it.
    before, after = js[js[:, 0] < t0 - 0.05], js[js[:, 0] > t1 + 0.3]
    assert np.allclose(before[-5:, 1], math.radians(0.35), atol=2e-5)
    assert np.allclose(after[:5, 1], math.radians(-0.35), atol=2e-5)
    assert np.median(np.diff(js[:, 0])) == pytest.approx(0.01, abs=1e-6)


def test_both_cameras_stream_at_the_frame_rate_within_the_row(plain):
    start, end = plain["records"]
    t0, t1 = start.start.to_sec(), end.end.to_sec()
    for cam in ("cam0", "cam1"):
        s = np.array(plain["stamps"][cam])
        assert len(s) == pytest.approx((t1 - t0) * RATE, abs=1)
        assert np.allclose(np.diff(s), 1 / RATE, atol=1e-6)
        assert s[0] >= t0 - 1e-6 and s[0] < t0 + 1 / RATE and s[-1] <= t1 + 1e-6
        assert all(img.shape == (240, 320) for img in plain["images"][cam])
    # Not in step: cam1's grid half a period after cam0's.
    lag = (plain["stamps"]["cam1"][0] - plain["stamps"]["cam0"][0]) % (1 / RATE)
    assert lag == pytest.approx(0.5 / RATE, abs=2e-6)
    # The board moves through the images (the outer axis turns): consecutive frames differ.
    a, b = plain["images"]["cam0"][0], plain["images"]["cam0"][-1]
    assert (np.abs(a.astype(int) - b.astype(int)) > 40).sum() > 100


def test_a_clock_offset_moves_the_stamps_only_and_threads_change_nothing(plain, offset):
    assert len(offset["stamps"]["cam1"]) == len(plain["stamps"]["cam1"])
    assert np.allclose(np.array(offset["stamps"]["cam1"]) - plain["stamps"]["cam1"], 0.02, atol=1e-8)
    assert offset["stamps"]["cam0"] == plain["stamps"]["cam0"]
    for cam in ("cam0", "cam1"):  # the same pixels: rendered at the true times, seeded per image
        for a, b in zip(plain["images"][cam], offset["images"][cam]):
            assert np.array_equal(a, b)
    assert np.array_equal(plain["js"], offset["js"])
    # The truth: each camera's clock offset, line delay and exposure.
    t = offset["timing"]
    assert (t["cam0"].clock_offset_s, t["cam1"].clock_offset_s) == (0.0, 0.02)
    assert (t["cam0"].rolling_shutter_line_delay_us, t["cam1"].rolling_shutter_line_delay_us) == (0.0, 15.0)
    assert t["cam1"].line_delay_s == pytest.approx(15e-6) and t["cam0"].exposure_s == 0.002
    assert offset["truth"]["camera_timing"]["cam1"]["clock_offset_s"] == 0.02
    assert plain["timing"]["cam1"].clock_offset_s == 0.0


def test_bad_sweep_input_is_refused_with_the_line(setup, tmp_path):
    d, world, _, _ = setup
    bad = tmp_path / "bad.sweep"
    bad.write_text("board0 cam0 outer 0 0 0.01 0 0.03 0.01 cam0,cam5\n")
    p = subprocess.run(["rosrun", "rig_sim", "make_sim_bag", "--world", str(world), "--sweep", str(bad), "--output",
                        str(tmp_path / "x.bag"), "--quiet"], env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       timeout=60)
    assert p.returncode != 0 and "bad.sweep:1:" in p.stderr.decode() and "cam5" in p.stderr.decode()
    p = subprocess.run(["rosrun", "rig_sim", "make_sim_bag", "--world", str(world), "--sweep", str(bad), "--poses",
                        str(bad), "--output", str(tmp_path / "x.bag")], env=env(), stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, timeout=60)
    assert p.returncode == 2 and "one of --poses or --sweep" in p.stderr.decode()
    p = subprocess.run(["rosrun", "rig_sim", "make_sim_bag", "--world", str(world), "--sweep", str(setup[2]),
                        "--camera-clock-offset", "cam1=0.02", "--output", str(tmp_path / "x.bag")], env=env(),
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=60)
    assert p.returncode == 2 and "expected CAM:S" in p.stderr.decode()


def test_a_truth_file_without_camera_timing_reads_as_zeros_and_a_bad_one_is_refused(plain, tmp_path):
    import turntable_calibration_files as tcf
    d = dict(plain["truth"])
    del d["camera_timing"]
    old = tmp_path / "old_truth.yaml"
    old.write_text(yaml.safe_dump(d))
    t = tcf.load_truth(str(old)).camera_timing
    assert sorted(t) == ["cam0", "cam1"]
    assert all(c.clock_offset_s == 0.0 and c.rolling_shutter_line_delay_us == 0.0 and c.exposure_s == 0.0
               for c in t.values())
    for bad, message in (({"cam7": {"clock_offset_s": 0.0}}, "cam7 not among the cameras"),
                         ({"cam0": {"clock_offset_s": "soon"}}, "camera_timing.cam0.clock_offset_s")):
        d["camera_timing"] = bad
        old.write_text(yaml.safe_dump(d))
        with pytest.raises(tcf.ResultFolderError, match=message):
            tcf.load_truth(str(old))
