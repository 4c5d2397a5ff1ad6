"""Issue 32: the sequencer drives a continuous plan (its rows) against the real sim turntable driver
and two free-running (streaming) fake cameras; a real roscore.

Per row: the move to the row's approach at full speed, the SweepRecord "start", the row's move at
its speed along one axis, "end"; the bag holds the sweep log, every joint state, and each camera's
frames only while a row that wants it is open. A row whose speed the driver refuses is "aborted";
a resumed run skips the rows with an "end" record.

    source scripts/env.sh
    /usr/bin/python3 -m pytest -p no:cacheprovider -v test/test_sweep_sequencer.py
"""
import math
import os

import numpy as np
import pytest

import harness
from test_sequencer import RIG, _start_driver, run_sequencer, start_fakes

D = math.radians
ARCSEC = D(1.0 / 3600.0)


def write_plan(path, rows):
    """A continuous plan file of `rows` [(camera, axis, start, end, speed, run_up, cameras)] (deg)."""
    from sweep_planner import accuracy
    from sweep_planner.planning import Plan, Segment, SweepRow
    from sweep_planner.rig import load_rig
    rig = load_rig(RIG)
    plan = Plan("continuous", [Segment("board0", "", [])], {},
                [SweepRow(k, "board0", cam, axis, (D(s[0]), D(s[1])), (D(e[0]), D(e[1])), D(v), D(r), tuple(cams))
                 for k, (cam, axis, s, e, v, r, cams) in enumerate(rows)])
    accuracy.write_plan_file(str(path), rig, plan)
    return accuracy.load_plan_file(str(path), load_rig(RIG))


def read_sweep_bag(path):
    import rosbag
    from capture_sequencer import bagio
    out = {"records": [], "js": [], "frames": {"cam0": [], "cam1": []}, "progress": []}
    with rosbag.Bag(path) as bag:
        for topic, msg, _ in bag.read_messages():
            if topic == bagio.SWEEP_LOG_TOPIC:
                out["records"].append(bagio.sweep_record(msg))
            elif topic == "/turntable/joint_states":
                out["js"].append((msg.header.stamp.to_sec(), msg.position[0], msg.position[1], msg.velocity[0],
                                  msg.velocity[1]))
            elif topic.endswith("/image_raw"):
                out["frames"][topic.split("/")[1]].append(msg.header.stamp.to_sec())
            elif topic == bagio.PROGRESS_TOPIC:
                out["progress"].append(msg)
    out["js"] = np.array(out["js"])
    return out


@pytest.fixture
def sweep_rig(nodes, rospy_client):
    harness.require_built("turntable_driver", "capture_sequencer")
    _start_driver(nodes, rospy_client)
    start_fakes(nodes, rospy_client, "--no-turntable", "--stream", "cam0,cam1", services=())
    from sensor_msgs.msg import Image
    for cam in ("cam0", "cam1"):
        rospy_client.wait_for_message("/%s/image_raw" % cam, Image, timeout=30.0)
    return nodes


ROWS = [("cam0", "outer", (-3.0, -1.5), (1.0, -1.5), 2.0, 0.5, ["cam0"]),
        ("cam1", "inner", (1.0, -1.5), (1.0, 1.5), 1.5, 0.5, ["cam1"])]


def test_two_row_continuous_plan_with_the_sim_driver(sweep_rig, tmp_path):
    plan = write_plan(tmp_path / "plan.yaml", ROWS)
    bag = str(tmp_path / "sweep.bag")
    code, out = run_sequencer(sweep_rig, "--rig", RIG, "--plan-file", str(tmp_path / "plan.yaml"), "--bag", bag,
                              "--no-trigger", "cam0,cam1", "--move-timeout", "30", timeout=120)
    assert code == 0, out
    assert "row 2 of 2" in out and "DONE: all 2 rows swept" in out, out
    b = read_sweep_bag(bag)
    recs = b["records"]
    assert [(r["state"], r["row_index"]) for r in recs] == [("start", 1), ("end", 1), ("start", 2), ("end", 2)]
    js = b["js"]
    for k, row in enumerate(plan.rows):
        start, end = recs[2 * k], recs[2 * k + 1]
        for r in (start, end):
            assert r["key"] == row.key and r["plan_digest"] == plan.digest() and r["row_count"] == 2
            assert r["axis"] == row.axis and r["cameras"] == list(row.wanted) and r["segment"] == "board0"
            assert r["from"] == pytest.approx(row.start, abs=1e-12) and r["to"] == pytest.approx(row.end, abs=1e-12)
            assert r["speed"] == pytest.approx(row.speed, rel=1e-12)
            assert r["start"] == start["start"] and r["elapsed"] >= 0
        assert start["end"] == 0.0 and end["end"] > end["start"]
        assert end["elapsed"] >= start["elapsed"]
        # The swept axis crosses the useful span at the row's speed, inside [start, end]; the other
        # axis stands still (the encoder noise of the sim: 1 arcsec).
        i = 0 if row.axis == "outer" else 1
        lo, hi = sorted((row.start[i], row.end[i]))
        inside = js[(js[:, 1 + i] > lo) & (js[:, 1 + i] < hi) & (js[:, 0] >= start["start"]) & (js[:, 0] <= end["end"])]
        assert len(inside) > 0.8 * 100 * row.seconds_useful(), len(inside)   # joint states at ~100 Hz
        slope = np.polyfit(inside[:, 0] - inside[0, 0], inside[:, 1 + i], 1)[0]
        assert abs(slope) == pytest.approx(row.speed, rel=2e-3), (math.degrees(slope), math.degrees(row.speed))
        print("sim driver, row %d (%s): planned %.4f deg/s, measured %.4f deg/s over %d joint states"
              % (k + 1, row.axis, math.degrees(row.speed), math.degrees(abs(slope)), len(inside)))
        assert np.all(np.abs(np.abs(inside[:, 3 + i]) - row.speed) < 1e-3 * row.speed)   # reported velocity
        assert np.ptp(inside[:, 2 - i]) < 10 * ARCSEC
        assert inside[0, 0] > start["start"] and inside[-1, 0] < end["end"]
        # the settle at the depart: the end is the driver's settled stamp, past the end of the span
        assert js[js[:, 0] <= end["end"]][-1, 1 + i] == pytest.approx(row.depart[i], abs=10 * ARCSEC)
    # Frames: cam0's only within row 1, cam1's only within row 2 (20 Hz streams); the rest counted.
    for cam, k in (("cam0", 0), ("cam1", 1)):
        f = np.array(b["frames"][cam])
        start, end, closed = recs[2 * k]["start"], recs[2 * k + 1]["end"], recs[2 * k + 1]["stamp"]
        assert len(f) > 0.8 * 20 * (end - start), (cam, len(f), end - start)
        # recorded while the row is open: from its start to the publication of its end record
        assert np.all((f >= start) & (f <= closed)), (cam, f[(f < start) | (f > closed)] - start, end - start)
        assert closed - end < 0.5
    done = b["progress"][-1]
    assert done.state == "done" and "frames not recorded" in done.message
    skipped = dict(w.split() for w in done.message.split(": ")[-1].split(", "))
    assert int(skipped["cam0"]) > 20 and int(skipped["cam1"]) > 20, done.message   # the other row, the moves
    print("frames recorded %s, not recorded %s" % ({c: len(v) for c, v in b["frames"].items()}, skipped))
    # the joint states throughout, at the driver's rate (config/turntable.yaml rate_hz: 100)
    span = js[-1, 0] - js[0, 0]
    assert len(js) > 0.8 * 100 * span, (len(js), span)
    assert np.max(np.diff(js[:, 0])) < 0.1


def test_a_refused_row_is_aborted_and_a_resumed_run_skips_swept_rows(sweep_rig, tmp_path):
    # Row 2 above the driver's max_velocity (10 deg/s): the driver refuses it, no motion.
    write_plan(tmp_path / "plan.yaml", [ROWS[0], ("cam1", "inner", (1.0, -1.5), (1.0, 1.5), 12.0, 0.5, ["cam1"])])
    bag = str(tmp_path / "sweep.bag")
    code, out = run_sequencer(sweep_rig, "--rig", RIG, "--plan-file", str(tmp_path / "plan.yaml"), "--bag", bag,
                              "--no-trigger", "cam0,cam1", "--retries", "1", "--move-timeout", "30", timeout=120)
    assert code == 1, out
    assert "STOPPED at row 2 of 2" in out and "above the configured max_velocity" in out, out
    assert "1 of 2 rows swept" in out and "--resume" in out, out
    recs = read_sweep_bag(bag)["records"]
    assert [(r["state"], r["row_index"]) for r in recs] == [("start", 1), ("end", 1), ("start", 2),
                                                            ("aborted", 2)]
    assert recs[3]["end"] >= recs[3]["start"] > 0
    # The same rows, row 2 at a speed the driver takes: the resumed run sweeps row 2 only.
    plan = write_plan(tmp_path / "plan.yaml", ROWS)
    code, out = run_sequencer(sweep_rig, "--rig", RIG, "--plan-file", str(tmp_path / "plan.yaml"), "--resume", bag,
                              "--no-trigger", "cam0,cam1", "--move-timeout", "30", timeout=120)
    assert code == 0, out
    assert "resume: 1 of 2 rows already swept" in out, out
    resumed = os.path.join(str(tmp_path), "sweep.resume1.bag")
    recs = read_sweep_bag(resumed)["records"]
    assert [(r["state"], r["row_index"]) for r in recs] == [("start", 2), ("end", 2)]
    assert recs[0]["key"] == plan.rows[1].key


def test_continuous_plan_refuses_triggered_cameras_and_dry_run_prints_the_rows(ros_master, tmp_path):
    import subprocess
    write_plan(tmp_path / "plan.yaml", ROWS)
    cmd = ["rosrun", "capture_sequencer", "sequencer", "--rig", RIG, "--plan-file", str(tmp_path / "plan.yaml"),
           "--dry-run"]
    out = subprocess.run(cmd, env=dict(ros_master.env), capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stdout + out.stderr
    assert "camera cam0 is triggered (trigger: true" in out.stderr and "needs free-running cameras" in out.stderr
    out = subprocess.run(cmd + ["--no-trigger", "cam0,cam1"], env=dict(ros_master.env), capture_output=True,
                         text=True, timeout=60)
    # 4: the predictor of the stop-and-go plans does not predict a continuous plan (said on stderr)
    assert out.returncode in (0, 4), out.stdout + out.stderr
    assert "continuous plan continuous: 2 rows" in out.stdout
    lines = [l for l in out.stdout.splitlines() if l.strip().startswith(("1 ", "2 "))]
    assert len(lines) == 2 and "outer" in lines[0] and "inner" in lines[1] and "2.000" in lines[0]
    assert "turntable time" in out.stdout
