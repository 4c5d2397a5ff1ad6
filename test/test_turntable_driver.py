"""Node tests of turntable_driver with a real roscore (launch-free harness, test/conftest.py).

Sim backend: joint-state rate and stamps (wall and sim time), tf, diagnostics, the
/turntable/move action (success, refused goals, cancel, preemption, settle timeout).
Serial backend against the ESP301 pty emulator script: success, error replies, a silent
controller, an unplugged line and reconnection, a controller that never settles.
Every wait is bounded; nothing depends on the working directory or the network.
"""
import math
import os
import tempfile
import threading
import time

import pytest
import yaml

import harness


def oracle_platform_quaternion(outer, inner):
    """Independent oracle: q_Y(outer) * q_X(inner) (x, y, z, w) written out from half angles."""
    half_o, half_i = outer / 2, inner / 2
    return (math.cos(half_o) * math.sin(half_i), math.sin(half_o) * math.cos(half_i),
            -math.sin(half_o) * math.sin(half_i), math.cos(half_o) * math.cos(half_i))

ROOT = harness.ROOT
CONFIG = os.path.join(ROOT, "config", "turntable.yaml")
SIM_WORLD = os.path.join(ROOT, "config", "sim_world.yaml")
JOINTS = ["turntable_outer", "turntable_inner"]
ARCSEC = math.pi / 180 / 3600
DEG = math.pi / 180


def write_config(directory, **changes):
    """A copy of config/turntable.yaml with dotted-key changes, e.g. {'settle.timeout_s': 1.5}."""
    with open(CONFIG) as f:
        cfg = yaml.safe_load(f)
    for dotted, value in changes.items():
        node = cfg
        parts = dotted.split(".")
        for p in parts[:-1]:
            node = node[p]
        node[parts[-1]] = value
    path = os.path.join(directory, "turntable_test.yaml")
    with open(path, "w") as f:
        yaml.safe_dump(cfg, f)
    return path


class Recorder:
    """Records (receive wall time, message) of a topic."""

    def __init__(self, rospy, topic, msg_type):
        self.rospy = rospy
        self.msgs = []
        self.lock = threading.Lock()
        self.sub = rospy.Subscriber(topic, msg_type, self._cb, queue_size=1000)

    def _cb(self, msg):
        with self.lock:
            self.msgs.append((time.time(), msg))

    def clear(self):
        with self.lock:
            self.msgs = []

    def snapshot(self):
        with self.lock:
            return list(self.msgs)

    def last(self):
        with self.lock:
            return self.msgs[-1][1] if self.msgs else None

    def wait_count(self, n, timeout, what="messages"):
        harness.wait_for(lambda: len(self.snapshot()) >= n, timeout, "%d %s" % (n, what))

    def close(self):
        self.sub.unregister()


_driver_count = [0]


def start_driver(nodes, rospy, *args, config=CONFIG, name="turntable_driver"):
    """Start the driver under a fresh node name (private parameters of an earlier run stay on the
    parameter server); returns (process, joint-state recorder); process.node_name is the name."""
    from sensor_msgs.msg import JointState
    _driver_count[0] += 1
    name = "%s_%d" % (name, _driver_count[0])
    proc = nodes.rosrun(name, "turntable_driver", "turntable_driver_node", "__name:=" + name,
                        "_config:=" + config, *args)
    rec = Recorder(rospy, "/turntable/joint_states", JointState)
    try:
        harness.wait_for(lambda: rec.snapshot() or not proc.alive(), 30.0, "the first joint state")
    except AssertionError:
        raise AssertionError("driver did not publish; log:\n" + proc.output())
    assert proc.alive(), "driver exited; log:\n" + proc.output()
    proc.node_name = name
    return proc, rec


def start_sim_driver(nodes, rospy, *args, config=CONFIG):
    return start_driver(nodes, rospy, "_backend:=sim", "_sim_world:=" + SIM_WORLD, *args, config=config)


def action_client(rospy):
    import actionlib
    from turntable_calibration_msgs.msg import MoveTurntableAction
    client = actionlib.SimpleActionClient("/turntable/move", MoveTurntableAction)
    assert client.wait_for_server(rospy.Duration(20.0)), "no /turntable/move action server"
    return client


def goal(outer, inner):
    from turntable_calibration_msgs.msg import MoveTurntableGoal
    return MoveTurntableGoal(outer=outer, inner=inner)


def run_goal(rospy, client, outer, inner, timeout=30.0, feedback=None):
    client.send_goal(goal(outer, inner), feedback_cb=feedback)
    assert client.wait_for_result(rospy.Duration(timeout)), "no result within %.0f s" % timeout
    return client.get_state(), client.get_result(), client.get_goal_status_text()


def stable_position(rec, seconds=0.4):
    """Mean (outer, inner) over the last ``seconds`` of joint states, and the spread."""
    time.sleep(seconds)
    msgs = [m for t, m in rec.snapshot() if t > time.time() - seconds]
    assert len(msgs) > 5, "too few joint states"
    outs = [m.position[0] for m in msgs]
    ins = [m.position[1] for m in msgs]
    return (sum(outs) / len(outs), sum(ins) / len(ins)), max(max(outs) - min(outs), max(ins) - min(ins))


# -- sim backend ----------------------------------------------------------------------------------

def test_joint_states_rate_names_and_stamps(nodes, rospy_client):
    from sensor_msgs.msg import JointState
    proc, rec = start_sim_driver(nodes, rospy_client)
    true_rec = Recorder(rospy_client, "/sim/turntable/true_joint_states", JointState)
    time.sleep(0.5)
    rec.clear()
    true_rec.clear()
    time.sleep(3.0)
    msgs = rec.snapshot()
    rec.close()
    true_msgs = true_rec.snapshot()
    true_rec.close()
    assert len(msgs) > 100
    stamps = [m.header.stamp.to_sec() for _, m in msgs]
    for recv, m in msgs:
        assert list(m.name) == JOINTS and len(m.position) == 2 and len(m.velocity) == 2
        assert abs(recv - m.header.stamp.to_sec()) < 0.5  # hardware (sample) time, not a stale clock
    assert all(b > a for a, b in zip(stamps, stamps[1:])), "stamps not strictly increasing"
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    assert 85.0 < rate < 115.0, "joint-state rate %.1f Hz, configured 100" % rate
    gaps = sorted(b - a for a, b in zip(stamps, stamps[1:]))
    assert gaps[len(gaps) // 2] == pytest.approx(0.01, abs=0.003)
    # truth: same joints, same stamps, no encoder noise
    true_stamps = {m.header.stamp.to_nsec() for _, m in true_msgs}
    common = [m for _, m in msgs if m.header.stamp.to_nsec() in true_stamps]
    assert len(common) > 0.9 * len(msgs)
    assert all(list(m.name) == JOINTS for _, m in true_msgs)
    assert all(m.position[0] == 0.0 and m.position[1] == 0.0 for _, m in true_msgs)  # at rest at 0
    noise = [m.position[0] for _, m in msgs]
    assert 0.3 * ARCSEC < max(noise) - min(noise) < 20 * ARCSEC  # the 1 arcsec encoder noise


def test_rate_parameter_overrides_config(nodes, rospy_client):
    proc, rec = start_sim_driver(nodes, rospy_client, "_rate_hz:=200")
    time.sleep(0.5)
    rec.clear()
    time.sleep(2.0)
    stamps = [m.header.stamp.to_sec() for _, m in rec.snapshot()]
    rec.close()
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    assert 160.0 < rate < 240.0, "rate %.1f Hz, asked 200" % rate


def test_move_succeeds_with_feedback_and_tf_follows(nodes, rospy_client):
    import actionlib
    import tf2_ros
    proc, rec = start_sim_driver(nodes, rospy_client)
    client = action_client(rospy_client)
    feedback = []
    target = (5.0 * DEG, -3.0 * DEG)
    t_send = rospy_client.Time.now()
    state, result, text = run_goal(rospy_client, client, *target, feedback=feedback.append)
    assert state == actionlib.GoalStatus.SUCCEEDED, text
    assert result.success and "settled" in result.message
    tol = 5.0 * ARCSEC
    assert abs(result.outer - target[0]) <= tol and abs(result.inner - target[1]) <= tol
    # 5 deg at 10 deg/s, 20 deg/s^2: 1 s of motion before the settle clock starts
    assert (result.stamp - t_send).to_sec() > 1.0
    assert 0.2 <= result.settle_time < 10.0  # includes the 0.2 s dwell, below the timeout
    states = [f.state for f in feedback]
    assert "moving" in states and "settling" in states
    assert max(abs(f.outer_velocity) for f in feedback) <= 10.0 * DEG * 1.01
    # tf from the measured angles: RotY(outer) RotX(inner)
    buf = tf2_ros.Buffer()
    listener = tf2_ros.TransformListener(buf)
    try:
        tf = buf.lookup_transform("turntable_base", "turntable_platform", rospy_client.Time(0),
                                  rospy_client.Duration(5.0))
    finally:
        listener.unregister()
    q = tf.transform.rotation
    o, i = rec.last().position
    assert (q.x, q.y, q.z, q.w) == pytest.approx(oracle_platform_quaternion(o, i), abs=1e-4)
    assert tf.transform.translation.x == 0.0
    rec.close()


@pytest.mark.parametrize("outer,inner,needle", [
    (float("nan"), 0.0, "NaN"),
    (0.0, float("inf"), "infinite"),
    (95.0 * DEG, 0.0, "outside the soft limits"),
    (0.0, -61.0 * DEG, "outside the soft limits"),
])
def test_refused_goals_abort_without_motion(nodes, rospy_client, outer, inner, needle):
    import actionlib
    proc, rec = start_sim_driver(nodes, rospy_client)
    client = action_client(rospy_client)
    (o0, i0), _ = stable_position(rec, 0.3)
    state, result, text = run_goal(rospy_client, client, outer, inner, timeout=10.0)
    assert state == actionlib.GoalStatus.ABORTED
    assert not result.success and needle in result.message and "refused" in result.message
    assert "no motion" in result.message
    rec.clear()
    time.sleep(0.8)
    for _, m in rec.snapshot():
        assert abs(m.position[0] - o0) < 10 * ARCSEC and abs(m.position[1] - i0) < 10 * ARCSEC
        assert m.velocity[0] == 0.0 and m.velocity[1] == 0.0
    rec.close()


def test_cancel_stops_motion(nodes, rospy_client):
    import actionlib
    proc, rec = start_sim_driver(nodes, rospy_client)
    client = action_client(rospy_client)
    client.send_goal(goal(80.0 * DEG, 0.0))
    harness.wait_for(lambda: abs(rec.last().velocity[0]) > 5 * DEG, 10.0, "the move to start")
    time.sleep(0.5)
    client.cancel_goal()
    assert client.wait_for_result(rospy_client.Duration(10.0))
    assert client.get_state() == actionlib.GoalStatus.PREEMPTED
    assert "canceled" in client.get_goal_status_text()
    harness.wait_for(lambda: rec.last().velocity[0] == 0.0, 3.0, "the axis to stop")
    (o, _), spread = stable_position(rec, 0.5)
    assert o < 20 * DEG and spread < 20 * ARCSEC  # stopped far from the 80 deg target
    rec.close()


def test_new_goal_preempts_old_one(nodes, rospy_client):
    import actionlib
    proc, rec = start_sim_driver(nodes, rospy_client)
    first = action_client(rospy_client)
    second = action_client(rospy_client)
    first.send_goal(goal(60.0 * DEG, 20.0 * DEG))
    harness.wait_for(lambda: abs(rec.last().velocity[0]) > 3 * DEG, 10.0, "the first move to start")
    target = (2.0 * DEG, 1.0 * DEG)
    second.send_goal(goal(*target))
    assert first.wait_for_result(rospy_client.Duration(10.0))
    assert first.get_state() == actionlib.GoalStatus.PREEMPTED
    assert "preempted by a new goal" in first.get_goal_status_text()
    assert second.wait_for_result(rospy_client.Duration(30.0))
    assert second.get_state() == actionlib.GoalStatus.SUCCEEDED, second.get_goal_status_text()
    r = second.get_result()
    assert abs(r.outer - target[0]) <= 5 * ARCSEC and abs(r.inner - target[1]) <= 5 * ARCSEC
    rec.close()


def test_settle_timeout_aborts(nodes, rospy_client, tmp_path):
    import actionlib
    cfg = write_config(str(tmp_path), **{"settle.timeout_s": 1.0, "sim.ring_amplitude_arcsec": 120.0,
                                         "sim.ring_time_constant_s": 1000.0})
    proc, rec = start_sim_driver(nodes, rospy_client, config=cfg)
    client = action_client(rospy_client)
    t0 = time.time()
    state, result, text = run_goal(rospy_client, client, 1.0 * DEG, 0.0, timeout=20.0)
    assert state == actionlib.GoalStatus.ABORTED
    assert "did not settle within the settle timeout of 1.0 s" in result.message
    assert time.time() - t0 < 10.0
    rec.close()


def test_diagnostics_report_connection_and_motion(nodes, rospy_client):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    proc, rec = start_sim_driver(nodes, rospy_client)
    diag = Recorder(rospy_client, "/diagnostics", DiagnosticArray)

    def names():
        return {s.name: s for _, a in diag.snapshot() for s in a.status}

    n = proc.node_name + ": turntable "
    harness.wait_for(lambda: {n + "connection", n + "motion", n + "joint_states rate"} <= set(names()), 10.0,
                     "the driver's diagnostics")
    time.sleep(2.5)
    st = names()
    conn = st[n + "connection"]
    assert conn.level == DiagnosticStatus.OK and "connected" in conn.message
    assert st[n + "motion"].message == "idle"
    assert st[n + "joint_states rate"].level == DiagnosticStatus.OK
    diag.close()
    rec.close()


def test_sim_time_stamps(nodes, rospy_client):
    """Under use_sim_time the stamps are sim time (from /clock), and a move still completes."""
    import actionlib
    from rosgraph_msgs.msg import Clock
    rospy = rospy_client
    rospy.set_param("/use_sim_time", True)
    clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
    stop = threading.Event()
    sim_t0, wall_t0 = 5000.0, time.time()

    def sim_now():
        return sim_t0 + (time.time() - wall_t0)

    def clock_loop():
        while not stop.is_set():
            clock_pub.publish(Clock(clock=rospy.Time.from_sec(sim_now())))
            time.sleep(0.002)

    th = threading.Thread(target=clock_loop, daemon=True)
    th.start()
    try:
        proc, rec = start_sim_driver(nodes, rospy)
        time.sleep(0.5)
        rec.clear()
        time.sleep(2.0)
        msgs = rec.snapshot()
        stamps = [m.header.stamp.to_sec() for _, m in msgs]
        assert stamps and all(sim_t0 < s <= sim_now() + 0.01 for s in stamps), stamps[:3]
        rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
        assert 80.0 < rate < 120.0, rate
        client = action_client(rospy)
        state, result, text = run_goal(rospy, client, 1.0 * DEG, 1.0 * DEG, timeout=20.0)
        assert state == actionlib.GoalStatus.SUCCEEDED, text
        assert sim_t0 < result.stamp.to_sec() <= sim_now()
        rec.close()
    finally:
        stop.set()
        th.join(2.0)
        clock_pub.unregister()
        rospy.delete_param("/use_sim_time")


def test_missing_config_fails_loudly(nodes, rospy_client, tmp_path):
    bad = write_config(str(tmp_path), **{"settle.dwell": 0.1})
    proc = nodes.rosrun("turntable_driver_bad", "turntable_driver", "turntable_driver_node",
                        "__name:=turntable_driver_bad", "_config:=" + bad, "_backend:=sim",
                        "_sim_world:=" + SIM_WORLD)
    harness.wait_for(lambda: not proc.alive(), 20.0, "the driver to refuse the config")
    assert "unknown config key 'settle.dwell'" in proc.output()


# -- serial backend against the ESP301 emulator --------------------------------------------------

class SerialRig:
    def __init__(self, nodes, rospy, **config_changes):
        from turntable_driver.esp301_emulator import send_control
        self.send_control = send_control
        self.dir = tempfile.mkdtemp(prefix="tc_esp_")
        self.link = os.path.join(self.dir, "esp301")
        self.ctl = os.path.join(self.dir, "ctl")
        self.emulator = nodes.rosrun("esp301_emulator", "turntable_driver", "esp301_emulator",
                                     "--link", self.link, "--control", self.ctl)
        harness.wait_for(lambda: os.path.exists(self.ctl) or not self.emulator.alive(), 20.0,
                         "the emulator's control socket")
        assert self.emulator.alive(), self.emulator.output()
        changes = {"serial.read_timeout_s": 0.2, "serial.reconnect_period_s": 0.3, "settle.timeout_s": 2.0}
        changes.update(config_changes)
        cfg = write_config(self.dir, **changes)
        self.driver, self.rec = start_driver(nodes, rospy, "_backend:=serial", "_port:=" + self.link,
                                             config=cfg, name="turntable_driver_serial")
        self.rospy = rospy
        self.client = action_client(rospy)

    def control(self, line):
        reply = self.send_control(self.ctl, line)
        assert reply.startswith("ok"), reply
        return reply

    def emulator_state(self):
        import json
        return json.loads(self.control("state")[3:])


@pytest.fixture
def serial_rig(nodes, rospy_client):
    rig = SerialRig(nodes, rospy_client)
    yield rig
    rig.rec.close()


def test_serial_move_succeeds(serial_rig):
    import actionlib
    rig = serial_rig
    time.sleep(0.3)
    rig.rec.clear()
    time.sleep(1.0)
    stamps = [m.header.stamp.to_sec() for _, m in rig.rec.snapshot()]
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    assert rate > 60.0, "serial joint-state rate %.1f Hz" % rate
    state, result, text = run_goal(rig.rospy, rig.client, 3.0 * DEG, 2.0 * DEG, timeout=20.0)
    assert state == actionlib.GoalStatus.SUCCEEDED, text
    assert abs(result.outer - 3.0 * DEG) < 1e-6 and abs(result.inner - 2.0 * DEG) < 1e-6
    st = rig.emulator_state()
    assert st["1"]["max_commanded_velocity"] <= 10.0 and st["1"]["high"] == 90.0 and st["2"]["low"] == -60.0


def test_serial_error_reply_aborts_with_clear_message(serial_rig):
    import actionlib
    rig = serial_rig
    rig.control("error 108")
    state, result, text = run_goal(rig.rospy, rig.client, 1.0 * DEG, 0.0, timeout=10.0)
    assert state == actionlib.GoalStatus.ABORTED
    assert "ESP301 error 108 (axis 1: MOTOR / STAGE NOT CONNECTED)" in result.message
    assert not rig.emulator_state()["1"]["moving"]
    state, result, text = run_goal(rig.rospy, rig.client, 1.0 * DEG, 0.0, timeout=20.0)
    assert state == actionlib.GoalStatus.SUCCEEDED, text


def test_serial_out_of_limits_goal_never_reaches_the_controller(serial_rig):
    import actionlib
    rig = serial_rig
    state, result, text = run_goal(rig.rospy, rig.client, 0.0, 75.0 * DEG, timeout=10.0)
    assert state == actionlib.GoalStatus.ABORTED and "outside the soft limits" in result.message
    st = rig.emulator_state()
    assert st["2"]["target"] == 0.0 and not st["2"]["moving"]


def test_serial_silent_controller_then_recovery(serial_rig):
    import actionlib
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    rig = serial_rig
    diag = Recorder(rig.rospy, "/diagnostics", DiagnosticArray)
    rig.client.send_goal(goal(20.0 * DEG, 0.0))
    time.sleep(0.3)
    rig.control("silent on")
    assert rig.client.wait_for_result(rig.rospy.Duration(10.0))
    assert rig.client.get_state() == actionlib.GoalStatus.ABORTED
    text = rig.client.get_goal_status_text()
    assert "connection to the turntable controller lost" in text and "did not answer" in text

    def connection_level():
        st = [s for _, a in diag.snapshot() for s in a.status if s.name.endswith("turntable connection")]
        return st[-1].level if st else None

    harness.wait_for(lambda: connection_level() == DiagnosticStatus.ERROR, 5.0, "diagnostics to show ERROR")
    rig.rec.clear()
    time.sleep(0.6)
    assert len(rig.rec.snapshot()) == 0, "joint states published while the controller is silent"
    state, result, _ = run_goal(rig.rospy, rig.client, 1.0 * DEG, 0.0, timeout=10.0)
    assert state == actionlib.GoalStatus.ABORTED and "not connected" in result.message
    rig.control("silent off")
    rig.rec.wait_count(20, 10.0, "joint states after the controller answers again")
    harness.wait_for(lambda: connection_level() == DiagnosticStatus.OK, 5.0, "diagnostics back to OK")
    state, result, text = run_goal(rig.rospy, rig.client, 1.0 * DEG, 0.0, timeout=20.0)
    assert state == actionlib.GoalStatus.SUCCEEDED, text
    diag.close()


def test_serial_unplugged_line_stops_motion_and_reconnects(serial_rig):
    import actionlib
    rig = serial_rig
    rig.client.send_goal(goal(30.0 * DEG, 0.0))
    harness.wait_for(lambda: abs(rig.rec.last().velocity[0]) > 5 * DEG, 10.0, "the move to start")
    rig.control("drop 1.5")
    assert rig.client.wait_for_result(rig.rospy.Duration(10.0))
    assert rig.client.get_state() == actionlib.GoalStatus.ABORTED
    assert "connection to the turntable controller lost" in rig.client.get_goal_status_text()
    rig.rec.clear()
    time.sleep(0.5)
    assert len(rig.rec.snapshot()) == 0, "joint states published with the line unplugged"
    rig.rec.wait_count(20, 10.0, "joint states after the line is back")
    harness.wait_for(lambda: rig.rec.last().velocity[0] == 0.0, 5.0, "the axis to be stopped")
    (o, _), spread = stable_position(rig.rec, 0.5)
    assert o < 29.0 * DEG and spread < 1e-9, "the stage went on moving after reconnection"
    state, result, text = run_goal(rig.rospy, rig.client, 2.0 * DEG, 0.0, timeout=20.0)
    assert state == actionlib.GoalStatus.SUCCEEDED, text


def test_serial_never_settling_controller_times_out(serial_rig):
    import actionlib
    rig = serial_rig
    rig.control("never_settle on")
    t0 = time.time()
    state, result, text = run_goal(rig.rospy, rig.client, 1.0 * DEG, 0.0, timeout=20.0)
    assert state == actionlib.GoalStatus.ABORTED
    assert "did not settle within the settle timeout of 2.0 s" in result.message
    assert "never reported the motion done" in result.message
    assert time.time() - t0 < 10.0
