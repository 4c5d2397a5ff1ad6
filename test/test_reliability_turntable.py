"""Reliability with the real turntable driver on its serial backend (issue 8), real roscore.

The ESP301 emulator runs on a pty (turntable_driver's esp301_emulator script); faults are injected
through its control socket. Two groups:

- the sequencer against a controller that drops the line, answers with errors or never settles:
  it stops cleanly (exit 1), the bag so far is indexed and readable, the message prints the
  command that resumes; that very command then completes the grid, each pose logged once;
- hardware safety: a fuzz of random / NaN / infinite / huge goals with preemptions and cancels
  sent through the action from two clients; the emulator's log of received commands shows no
  position beyond the soft limits and no speed beyond the maximum, ever.

Cameras are the small fakes of test/sequencer_fakes.py (--no-turntable): the driver is real.
"""
import json
import math
import os
import random
import shlex
import subprocess
import time

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
import harness  # noqa: E402
import test_sequencer as seq  # noqa: E402  (its helpers: fakes, bag reader)
import test_turntable_driver as drv  # noqa: E402  (its SerialRig: emulator + serial driver)

DEG = math.pi / 180
LIMITS_DEG = {"1": (-90.0, 90.0), "2": (-60.0, 60.0)}   # config/turntable.yaml; axis 1 outer, 2 inner
MAX_VELOCITY_DEG_S = 10.0
POSES = 8


def emulator_commands(rig, start=0):
    reply = rig.control("commands %d" % start)
    return json.loads(reply[3:])


def motion_commands(commands):
    """[(axis, name, value)] of every set command that carries a number (PA, PR, VA, SL, SR...)."""
    out = []
    for c in commands:
        c = c.strip()
        if "?" in c or len(c) < 3 or not c[0].isdigit():
            continue
        i = 0
        while i < len(c) and c[i].isdigit():
            i += 1
        name, arg = c[i:i + 2].upper(), c[i + 2:].strip()
        if arg:
            out.append((c[:i], name, arg))
    return out


def assert_commands_safe(commands):
    checked = 0
    for axis, name, arg in motion_commands(commands):
        assert name != "PR", "relative move sent: %s%s%s" % (axis, name, arg)
        value = float(arg)
        assert math.isfinite(value), "non-finite %s sent to axis %s: %r" % (name, axis, arg)
        if name == "PA":
            lo, hi = LIMITS_DEG[axis]
            assert lo - 1e-6 <= value <= hi + 1e-6, "axis %s commanded to %.6f deg, limits [%g, %g]" % (
                axis, value, lo, hi)
            checked += 1
        elif name == "VA":
            assert 0 < value <= MAX_VELOCITY_DEG_S * (1 + 1e-9), "axis %s velocity %.6f deg/s" % (axis, value)
        elif name == "SL":
            assert value == pytest.approx(LIMITS_DEG[axis][0])
        elif name == "SR":
            assert value == pytest.approx(LIMITS_DEG[axis][1])
    return checked


# -- the sequencer against controller faults -------------------------------------------------------

def _wait_reconnected(rig, timeout=20.0):
    """Joint states flow again (the driver reconnected and stopped the axes)."""
    rig.rec.clear()
    rig.rec.wait_count(20, timeout, "joint states from the reconnected driver")


FAULTS = {
    # inject, clear (None: the fault clears by itself), expected text in the stop message
    "drop": ("drop 6", None, "connection to the turntable controller lost"),
    "error": ("error 108 4", None, "ESP301 error 108 (axis 1: MOTOR / STAGE NOT CONNECTED)"),
    "never_settle": ("never_settle on", "never_settle off", "did not settle within the settle timeout"),
}


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_sequencer_stops_cleanly_on_controller_fault_and_resumes(nodes, rospy_client, tmp_path, fault):
    from turntable_calibration_msgs.msg import CaptureRecord
    inject, clear, needle = FAULTS[fault]
    rig = drv.SerialRig(nodes, rospy_client)
    try:
        seq.start_fakes(nodes, rospy_client, "--no-turntable")
        logged = []
        sub = rospy_client.Subscriber("/sequencer/capture_log", CaptureRecord,
                                      lambda m: logged.append(m.pose_index))
        bag = str(tmp_path / "run.bag")
        args = ["--rig", seq.RIG, "--bag", bag, "--limit", str(POSES), "--retries", "2", "--retry-delay", "0.5",
                "--move-timeout", "30"]
        p = nodes.master.rosrun("sequencer_%s" % fault, "capture_sequencer", "sequencer", *args)
        try:
            harness.wait_for(lambda: len(logged) >= 2 or not p.alive(), 60.0, "2 captures before the fault")
            assert p.alive(), p.output()
            rig.control(inject)
            p.proc.wait(60)
        except subprocess.TimeoutExpired:
            raise AssertionError("sequencer did not stop after the fault:\n" + p.output())
        finally:
            out = p.output()
            p.stop()
            sub.unregister()
        assert p.proc.returncode == 1, out
        assert "move attempt 1 of 2 failed" in out and "move attempt 2 of 2 failed" in out, out
        assert needle in out, out
        assert "STOPPED at pose" in out and "to resume:" in out, out
        # the bag so far: closed cleanly (indexed, rosbag opens it as is), every capture in it
        topics, logs, plan, progress = seq.read_bag(bag)
        assert plan is not None and progress[-1] == "failed"
        assert 2 <= len(logs) < POSES and [l["pose_index"] for l in logs] == list(range(1, len(logs) + 1))
        assert "%d of %d poses captured" % (len(logs), POSES) in out
        for l in logs:
            assert l["stamp"] in set(seq.image_stamps(bag, l["camera"]))
        # the printed command resumes (after the fault is gone) and completes the grid
        command = out.split("to resume:")[1].strip().splitlines()[0].strip()
        assert command.startswith("rosrun capture_sequencer sequencer ") and "--resume %s" % bag in command
        if clear:
            rig.control(clear)
        _wait_reconnected(rig)
        time.sleep(1.0)   # the driver drains the controller's error buffer on its error polls
        r = subprocess.run(shlex.split(command), env=dict(nodes.master.env), capture_output=True, text=True,
                           timeout=90, cwd="/")
        assert r.returncode == 0, r.stdout + r.stderr
        _, logs2, plan2, progress2 = seq.read_bag(str(tmp_path / "run.resume1.bag"))
        keys = [l["key"] for l in logs + logs2]
        assert len(keys) == POSES and len(set(keys)) == POSES, "a pose lost or captured twice: %s" % keys
        assert progress2[-1] == "done"
        assert_commands_safe(emulator_commands(rig))
    finally:
        rig.rec.close()


# -- hardware safety --------------------------------------------------------------------------------

def _fuzz_goals(rnd, n):
    lo_o, hi_o = -90.0 * DEG, 90.0 * DEG
    lo_i, hi_i = -60.0 * DEG, 60.0 * DEG
    specials = [float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 5e-324, -0.0, 1e6, 2 * math.pi,
                hi_o + 1e-9, lo_i - 1e-9, hi_o, lo_i]
    goals = []
    for k in range(n):
        kind = rnd.random()
        if kind < 0.3:
            o, i = rnd.choice(specials), rnd.uniform(lo_i, hi_i)
        elif kind < 0.45:
            o, i = rnd.uniform(lo_o, hi_o), rnd.choice(specials)
        elif kind < 0.65:   # just outside the limits
            o, i = rnd.choice([hi_o, lo_o]) * (1 + rnd.uniform(1e-7, 0.2)), rnd.uniform(lo_i, hi_i)
        else:               # valid, anywhere in the range
            o, i = rnd.uniform(lo_o, hi_o), rnd.uniform(lo_i, hi_i)
        if rnd.random() < 0.5:
            o, i = i, o
        goals.append((o, i))
    return goals


def test_fuzzed_goals_and_preemptions_never_command_beyond_limits_or_max_speed(nodes, rospy_client):
    import actionlib
    rig = drv.SerialRig(nodes, rospy_client)
    try:
        clients = [rig.client, drv.action_client(rospy_client)]
        rnd = random.Random(8)
        goals = _fuzz_goals(rnd, 60)
        t_end = time.time() + 45.0
        for k, g in enumerate(goals):
            if time.time() > t_end:
                break
            c = clients[rnd.randrange(2)]
            c.send_goal(drv.goal(*g))
            r = rnd.random()
            if r < 0.15:
                time.sleep(0.05)
                c.cancel_goal()
            elif r < 0.2:
                c.cancel_all_goals()
            time.sleep(rnd.choice([0.0, 0.01, 0.05, 0.2, 0.4]))
        for c in clients:
            c.cancel_all_goals()
        time.sleep(0.5)
        # the driver is still alive, obeys, and stopped where it was told
        assert rig.driver.alive(), rig.driver.output()
        state, result, text = drv.run_goal(rospy_client, rig.client, 1.0 * DEG, -1.0 * DEG, timeout=60.0)
        assert state == actionlib.GoalStatus.SUCCEEDED, text
        commands = emulator_commands(rig)
        n_moves = assert_commands_safe(commands)
        assert n_moves >= 10, "too few moves reached the controller (%d): the fuzz did not exercise it" % n_moves
        refused = [c for c in commands if "nan" in c.lower() or "inf" in c.lower() or "e+" in c.lower()]
        assert not refused, refused[:5]
        st = rig.emulator_state()
        for axis in ("1", "2"):
            assert st[axis]["max_commanded_velocity"] <= MAX_VELOCITY_DEG_S
            assert (st[axis]["low"], st[axis]["high"]) == LIMITS_DEG[axis]
        assert "Traceback" not in rig.driver.output()
    finally:
        rig.rec.close()


def test_new_goal_preempts_old_one_on_the_serial_line(nodes, rospy_client):
    """Preemption on the serial backend: the old goal ends preempted, the axes are stopped (ST)
    before the new target is commanded, and the new goal reaches its target."""
    import actionlib
    rig = drv.SerialRig(nodes, rospy_client)
    try:
        first, second = rig.client, drv.action_client(rospy_client)
        start = len(emulator_commands(rig))
        first.send_goal(drv.goal(40.0 * DEG, 0.0))
        harness.wait_for(lambda: abs(rig.rec.last().velocity[0]) > 5 * DEG, 10.0, "the first move to start")
        second.send_goal(drv.goal(-2.0 * DEG, 3.0 * DEG))
        assert first.wait_for_result(rospy_client.Duration(10.0))
        assert first.get_state() == actionlib.GoalStatus.PREEMPTED
        assert "preempted by a new goal" in first.get_goal_status_text()
        assert second.wait_for_result(rospy_client.Duration(30.0))
        assert second.get_state() == actionlib.GoalStatus.SUCCEEDED, second.get_goal_status_text()
        r = second.get_result()
        assert abs(r.outer + 2.0 * DEG) < 1e-6 and abs(r.inner - 3.0 * DEG) < 1e-6
        sets = [c for c in emulator_commands(rig, start) if "?" not in c]
        pa = [k for k, c in enumerate(sets) if c.startswith("1PA")]
        assert len(pa) == 2, sets
        assert "1ST" in sets[pa[0]:pa[1]], "axes not stopped before the new target: %s" % sets
        assert_commands_safe(sets)
    finally:
        rig.rec.close()
