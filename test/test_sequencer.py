"""Node tests of the capture sequencer (real roscore, launch-free harness).

Against small fake turntable / camera nodes (test/sequencer_fakes.py), and, once they are in the
workspace, against the real sim turntable driver and sim cameras. Needs the workspace built and
sourced (capture_sequencer and turntable_calibration_msgs on the ROS package path).
"""
import json
import os
import signal
import subprocess
import time

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
import harness  # noqa: E402

RIG = os.path.join(ROOT, "config", "rig_nominal.yaml")
FAKES = os.path.join(HERE, "sequencer_fakes.py")
PY = "/usr/bin/python3"


def start_fakes(nodes, rospy_client, *args, services=("cam0", "cam1")):
    p = nodes.start("sequencer_fakes", [PY, FAKES] + list(args))
    for cam in services:
        try:
            rospy_client.wait_for_service("/%s/capture" % cam, timeout=20.0)
        except Exception:
            raise AssertionError("fake nodes did not come up:\n%s" % p.output())
    return p


def run_sequencer(nodes, *args, timeout=90.0, name="sequencer"):
    """Runs the sequencer to its end; (exit code, console output). Reaped here, not by `nodes`,
    since its non-zero exit codes are expected."""
    p = nodes.master.rosrun(name, "capture_sequencer", "sequencer", *args)
    try:
        p.proc.wait(timeout)
    except subprocess.TimeoutExpired:
        out = p.output()
        p.stop()
        raise AssertionError("sequencer still running after %.0f s:\n%s" % (timeout, out))
    out = p.output()
    p.stop()
    return p.proc.returncode, out


def kill_sequencer_after(nodes, rospy_client, args, captures, timeout):
    """Starts the sequencer with `args`, SIGKILLs it once `captures` poses are logged (a crash mid
    run: no clean-up of its own) and reaps it; the pose indices logged before the kill."""
    from turntable_calibration_msgs.msg import CaptureRecord
    logged = []
    sub = rospy_client.Subscriber("/sequencer/capture_log", CaptureRecord, lambda m: logged.append(m.pose_index))
    # started outside the `nodes` fixture: this process is killed on purpose and reaped here
    p = nodes.master.rosrun("sequencer", "capture_sequencer", "sequencer", *args)
    try:
        harness.wait_for(lambda: len(logged) >= captures or not p.alive(), timeout,
                         "%d captures before the kill" % captures)
        assert p.alive(), p.output()
        os.killpg(p.proc.pid, signal.SIGKILL)
        p.proc.wait(10)
    finally:
        p.stop()
        sub.unregister()
    return logged


def read_bag(path):
    import rosbag
    topics = {}
    logs, plan, progress = [], None, []
    with rosbag.Bag(path) as bag:
        for topic, msg, t in bag.read_messages():
            topics[topic] = topics.get(topic, 0) + 1
            if topic == "/sequencer/capture_log":
                assert msg._type == "turntable_calibration_msgs/CaptureRecord", msg._type
                from capture_sequencer import bagio
                d = bagio.capture_record(msg)
                d.update(stamp=msg.header.stamp.to_nsec(), frame_id=msg.header.frame_id)
                logs.append(d)
            elif topic == "/sequencer/plan":
                plan = json.loads(msg.data)
            elif topic == "/sequencer/progress":
                progress.append(msg.state)
    return topics, logs, plan, progress


def image_stamps(path, cam):
    import rosbag
    with rosbag.Bag(path) as bag:
        return [m.header.stamp.to_nsec() for _, m, _ in bag.read_messages(topics=["/%s/image_raw" % cam])]


def test_dry_run_prints_the_plan(ros_master):
    env = dict(ros_master.env)
    out = subprocess.run(["rosrun", "capture_sequencer", "sequencer", "--plan", "paper", "--rig", RIG, "--dry-run"],
                         env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "plan paper: 32 poses" in out.stdout
    lines = [l for l in out.stdout.splitlines() if "outer" in l and "inner" in l and "coverage" not in l]
    assert len(lines) == 32
    assert sum("cam0" in l for l in lines) == 16 and sum("cam1" in l for l in lines) == 16
    assert "-4.500°" in lines[0]
    cov = subprocess.run(["rosrun", "capture_sequencer", "sequencer", "--plan", "coverage", "--rig", RIG,
                          "--dry-run"], env=env, capture_output=True, text=True, timeout=60)
    assert cov.returncode == 0, cov.stderr
    assert "image corners covered" in cov.stdout and "NOT covered" not in cov.stdout


def test_bad_rig_is_refused_with_the_key(ros_master, tmp_path):
    bad = tmp_path / "rig.yaml"
    bad.write_text(open(RIG).read().replace("pixel_size_um: 3.0", "pixel_size_um: three", 1))
    out = subprocess.run(["rosrun", "capture_sequencer", "sequencer", "--rig", str(bad), "--dry-run"],
                         env=dict(ros_master.env), capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "cameras.cam0.pixel_size_um" in out.stderr


def test_short_grid_with_fakes_records_everything(nodes, rospy_client, tmp_path):
    from turntable_calibration_msgs.msg import SequencerProgress
    states = []
    sub = rospy_client.Subscriber("/sequencer/progress", SequencerProgress, lambda m: states.append(m.state))
    tags = tmp_path / "tags.txt"
    start_fakes(nodes, rospy_client, "--tag-log", str(tags))
    bag = str(tmp_path / "run.bag")
    code, out = run_sequencer(nodes, "--plan", "paper", "--rig", RIG, "--bag", bag, "--limit", "20", "--predict")
    assert code == 0, out
    assert "DONE" in out and "pose 20 of 20" in out and "left" in out and "elapsed" in out
    topics, logs, plan, progress = read_bag(bag)
    # The plan's prediction travels in the bag: the text of <bag>.predicted.yaml.
    import rosbag
    with rosbag.Bag(bag) as b:
        predicted = [m.data for _, m, _ in b.read_messages(topics=["/sequencer/predicted"])]
    assert predicted == [open(str(tmp_path / "run.predicted.yaml")).read()]
    assert len(logs) == 20
    assert [l["pose_index"] for l in logs] == list(range(1, 21))
    assert set(l["camera"] for l in logs) == {"cam0", "cam1"}   # 16 cam0 poses, then cam1
    assert all(l["segment"] == "board0" and l["frame_id"] == l["camera"] for l in logs)
    for cam in ("cam0", "cam1"):
        stamps = set(image_stamps(bag, cam))
        for l in logs:
            if l["camera"] == cam:
                assert l["stamp"] in stamps
    # the typed log reads back through bagio as the old JSON log did
    from capture_sequencer import bagio
    _, records, reindexed = bagio.read_capture_log(bag)
    assert not reindexed and [r["key"] for r in records] == [l["key"] for l in logs]
    assert all(r["image_stamp_ns"] == l["stamp"] and r["triggered"] for r, l in zip(records, logs))
    for t in ("/turntable/joint_states", "/cam0/image_raw", "/cam0/camera_info", "/cam1/image_raw",
              "/sequencer/progress", "/sequencer/capture_log", "/sequencer/plan"):
        assert topics.get(t, 0) > 0, (t, topics)
    assert plan["plan"]["kind"] == "paper" and len(plan["plan"]["segments"][0]["poses"]) == 20
    assert progress[-1] == "done"
    harness.wait_for(lambda: "done" in states, 5.0, "progress 'done' on /sequencer/progress")
    sub.unregister()
    assert len(tags.read_text().splitlines()) == 20     # one trigger per pose, no repeats


def test_camera_that_never_answers_stops_cleanly(nodes, rospy_client, tmp_path):
    start_fakes(nodes, rospy_client, "--hang", "cam0")
    bag = str(tmp_path / "run.bag")
    t0 = time.time()
    code, out = run_sequencer(nodes, "--rig", RIG, "--bag", bag, "--retries", "2", "--retry-delay", "0.2",
                              "--capture-timeout", "1.0", timeout=60)
    assert code == 1, out
    assert time.time() - t0 < 40
    assert "capture attempt 1 of 2 failed" in out and "capture attempt 2 of 2 failed" in out
    assert "/cam0/capture did not answer" in out
    assert "STOPPED at pose 1 of 32 (board0, camera cam0, outer -4.500°, inner -4.500°)" in out
    assert "to resume:" in out and "--resume %s" % bag in out
    topics, logs, plan, progress = read_bag(bag)         # closed cleanly: indexed and readable
    assert logs == [] and plan is not None and progress[-1] == "failed"


def test_failing_camera_is_retried_then_succeeds(nodes, rospy_client, tmp_path):
    start_fakes(nodes, rospy_client, "--fail-first", "2")
    bag = str(tmp_path / "run.bag")
    code, out = run_sequencer(nodes, "--rig", RIG, "--bag", bag, "--limit", "3", "--retries", "3",
                              "--retry-delay", "0.1")
    assert code == 0, out
    assert "fake failure 1" in out and "fake failure 2" in out
    _, logs, _, _ = read_bag(bag)
    assert len(logs) == 3 and logs[0]["attempts"] == 3


def test_kill_mid_run_then_resume_without_recapturing(nodes, rospy_client, tmp_path):
    tags = tmp_path / "tags.txt"
    start_fakes(nodes, rospy_client, "--move-time", "0.3", "--tag-log", str(tags))
    bag = str(tmp_path / "run.bag")
    logged = kill_sequencer_after(nodes, rospy_client, ["--rig", RIG, "--bag", bag, "--limit", "12"], 4, 60.0)
    killed_tags = tags.read_text().splitlines()
    assert 4 <= len(killed_tags) < 12

    code, out = run_sequencer(nodes, "--rig", RIG, "--limit", "12", "--resume", bag, name="sequencer_resumed")
    assert code == 0, out
    assert "reindexed" in out
    resumed = os.path.join(str(tmp_path), "run.resume1.bag")
    assert os.path.exists(resumed) and os.path.exists(os.path.join(str(tmp_path), "run.orig.bag"))
    _, first, _, _ = read_bag(bag)                      # the killed run's bag is readable now
    _, second, plan2, progress2 = read_bag(resumed)
    assert len(first) >= 3
    k1, k2 = [l["key"] for l in first], [l["key"] for l in second]
    assert not set(k1) & set(k2), "a pose was captured twice"
    assert len(set(k1) | set(k2)) == 12
    assert sorted(l["pose_index"] for l in first + second) == list(range(1, 13))
    assert plan2["resumed_from"] == [os.path.abspath(bag)] and set(plan2["already_captured"]) == set(k1)
    assert progress2[-1] == "done"
    # every pose the first bag logged was triggered exactly once over both runs
    all_tags = [l.split()[1] for l in tags.read_text().splitlines()]
    for l in first:
        assert all_tags.count(l["pose_id"]) == 1
    # resuming the finished run again captures nothing more
    code, out = run_sequencer(nodes, "--rig", RIG, "--limit", "12", "--resume", resumed, name="sequencer_again")
    assert code == 0, out
    assert "12 of 12 poses already captured" in out
    assert len(tags.read_text().splitlines()) == len(all_tags)


def test_ctrl_c_closes_the_bag_and_prints_the_resume_command(nodes, rospy_client, tmp_path):
    from turntable_calibration_msgs.msg import CaptureRecord
    logged = []
    sub = rospy_client.Subscriber("/sequencer/capture_log", CaptureRecord, lambda m: logged.append(m.pose_index))
    start_fakes(nodes, rospy_client, "--move-time", "0.3")
    bag = str(tmp_path / "run.bag")
    p = nodes.master.rosrun("sequencer", "capture_sequencer", "sequencer", "--rig", RIG, "--bag", bag)
    try:
        harness.wait_for(lambda: len(logged) >= 2 or not p.alive(), 60.0, "2 captures before Ctrl-C")
        os.killpg(p.proc.pid, signal.SIGINT)
        p.proc.wait(20)
        out = p.output()
    finally:
        p.stop()
        sub.unregister()
    assert p.proc.returncode == 130, out
    assert "interrupted" in out and "--resume %s" % bag in out
    topics, logs, _, progress = read_bag(bag)           # indexed: opened without reindexing
    assert len(logs) >= 2 and progress[-1] == "failed"


def test_resume_refuses_a_corrupt_bag(ros_master, tmp_path):
    bad = tmp_path / "bad.bag"
    bad.write_bytes(b"not a bag at all")
    out = subprocess.run(["rosrun", "capture_sequencer", "sequencer", "--rig", RIG, "--resume", str(bad)],
                         env=dict(ros_master.env), capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "bad.bag" in out.stderr, out.stderr


def test_free_running_camera_under_sim_time(nodes, rospy_client, tmp_path):
    rospy_client.set_param("/use_sim_time", True)
    try:
        start_fakes(nodes, rospy_client, "--clock", "--stream", "cam0", services=("cam1",))
        bag = str(tmp_path / "run.bag")
        code, out = run_sequencer(nodes, "--rig", RIG, "--bag", bag, "--limit", "3", "--no-trigger", "cam0")
    finally:
        rospy_client.set_param("/use_sim_time", False)
    assert code == 0, out
    _, logs, _, _ = read_bag(bag)
    assert len(logs) == 3
    for l in logs:
        assert l["triggered"] is False
        assert l["image_stamp_ns"] > l["settle_stamp_ns"] > 1000 * 10**9   # sim time stamps


def test_no_turntable_server_exits_non_zero(nodes, tmp_path):
    code, out = run_sequencer(nodes, "--rig", RIG, "--bag", str(tmp_path / "x.bag"), "--wait-servers", "1",
                              timeout=40)
    assert code == 3, out
    assert "/turntable/move is not available" in out


def _start_driver(nodes, rospy_client):
    drv = nodes.rosrun("turntable_driver", "turntable_driver", "turntable_driver_node",
                       "_config:=%s" % os.path.join(ROOT, "config", "turntable.yaml"),
                       "_sim_world:=%s" % os.path.join(ROOT, "config", "sim_world.yaml"))
    import actionlib
    from turntable_calibration_msgs.msg import MoveTurntableAction
    client = actionlib.SimpleActionClient("/turntable/move", MoveTurntableAction)
    if not client.wait_for_server(rospy_client.Duration(30.0)):
        raise AssertionError("turntable driver did not come up:\n%s" % drv.output())
    return drv


def test_short_grid_with_real_sim_driver(nodes, rospy_client, tmp_path):
    """The real sim turntable driver (settle supervision, soft limits) with fake cameras: the
    recorded settled angles are the driver's measurements, near the planned ones."""
    import math
    harness.require_built("turntable_driver")
    _start_driver(nodes, rospy_client)
    start_fakes(nodes, rospy_client, "--no-turntable")
    bag = str(tmp_path / "run.bag")
    # the 16 cam0 poses and the first of cam1 (a 22° move between the two blocks)
    code, out = run_sequencer(nodes, "--rig", RIG, "--bag", bag, "--limit", "17", "--move-timeout", "60",
                              timeout=150)
    assert code == 0, out
    # The goals, each followed by its own handle: no actionlib ERROR (issue 20).
    assert "[ERROR]" not in out, out
    topics, logs, _, progress = read_bag(bag)
    assert len(logs) == 17 and progress[-1] == "done"
    for l in logs:
        assert abs(l["measured_outer"] - l["outer"]) < math.radians(0.01)
        assert abs(l["measured_inner"] - l["inner"]) < math.radians(0.01)
        assert l["image_stamp_ns"] >= l["settle_stamp_ns"]
    assert topics["/turntable/joint_states"] > 50


def test_short_grid_with_real_sim_nodes(nodes, rospy_client, tmp_path):
    """The real sim turntable driver and the real sim cameras (rendered frames): a short grid of
    each camera; every logged capture pairs with a recorded image of that stamp."""
    harness.require_built("turntable_driver", "rig_camera")
    _start_driver(nodes, rospy_client)
    world = os.path.join(ROOT, "config", "sim_world.yaml")
    for cam in ("cam0", "cam1"):
        nodes.rosrun("camera_%s" % cam, "rig_camera", "camera_node", "__name:=camera_%s" % cam,
                     "_camera_name:=%s" % cam, "_backend:=sim", "_sim_world:=%s" % world)
    for cam in ("cam0", "cam1"):
        rospy_client.wait_for_service("/%s/capture" % cam, timeout=60.0)
    bag = str(tmp_path / "run.bag")
    code, out = run_sequencer(nodes, "--rig", RIG, "--bag", bag, "--cameras", "cam1", "--limit", "3",
                              timeout=240)
    assert code == 0, out
    topics, logs, _, progress = read_bag(bag)
    assert len(logs) == 3 and progress[-1] == "done"
    stamps = set(image_stamps(bag, "cam1"))
    assert all(l["stamp"] in stamps for l in logs)
    import rosbag
    with rosbag.Bag(bag) as b:
        img = next(m for _, m, _ in b.read_messages(topics=["/cam1/image_raw"]))
    assert (img.width, img.height) == (1920, 1080)
