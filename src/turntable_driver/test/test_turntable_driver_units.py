"""Unit tests of the turntable driver library without ROS: profiles, config, sim backend, settle
supervision, kinematics, and the ESP301 serial backend against the pty emulator (in process). The
installed package (`source install/setup.bash` first; scripts/run_tests.sh runs it from /tmp)."""
import math
import os
import tempfile
import time

import pytest

from turntable_driver import config
from turntable_driver.backend import AxisLimits, ConnectionLost, GoalRejected, Sample
from turntable_driver.esp301 import Esp301Backend, Esp301Error, describe_error
from turntable_driver.esp301_emulator import Esp301Emulator, send_control, serve_control
from turntable_driver.kinematics import platform_quaternion, platform_rotation
from turntable_calibration_py import trapezoidMoveSeconds as move_duration  # the core's motion model
from turntable_driver.profile import Profile
from turntable_driver.settle import ARCSEC, MoveSupervisor, standstill_criterion
from turntable_driver.sim_backend import SimBackend

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))  # the config files
CONFIG = os.path.join(ROOT, "config", "turntable.yaml")
SIM_WORLD = os.path.join(ROOT, "config", "sim_world.yaml")


def base_config():
    import yaml
    with open(CONFIG) as f:
        return yaml.safe_load(f)


class FakeClock:
    def __init__(self, t=100.0):
        self.t = t

    def __call__(self):
        return self.t


# -- profiles ------------------------------------------------------------------------------------

@pytest.mark.parametrize("p0,v0,target", [(0.0, 0.0, 1.0), (0.0, 0.0, -0.01), (0.5, 0.3, -0.5),
                                          (0.0, 0.4, 0.05), (1.0, -0.2, 1.0), (0.0, 0.0, 0.0)])
def test_profile_limits_and_arrival(p0, v0, target):
    vmax, amax = 0.5, 2.0
    prof = Profile(10.0, p0, v0, target, vmax, amax)
    dt = 1e-3
    prev_p, prev_v = prof.state(10.0)
    assert prev_p == pytest.approx(p0) and prev_v == pytest.approx(v0)
    t = 10.0
    while t < prof.t_end + 0.1:
        t += dt
        p, v = prof.state(t)
        assert abs(v) <= vmax + 1e-9
        assert abs(v - prev_v) <= amax * dt + 1e-9
        assert abs(p - prev_p) <= vmax * dt + 1e-9
        prev_p, prev_v = p, v
    assert prof.done(t)
    assert prof.state(t) == (target, 0.0)


def test_profile_duration_matches_trapezoid_formula():
    for d in (0.01, 0.2, 3.0):
        prof = Profile(0.0, 0.0, 0.0, d, 0.5, 2.0)
        assert prof.duration == pytest.approx(move_duration(d, 0.5, 2.0))
    assert move_duration(3.0, 0.5, 2.0) == pytest.approx(3.0 / 0.5 + 0.5 / 2.0)


# -- config --------------------------------------------------------------------------------------

def test_config_file_loads_and_every_key_is_commented():
    cfg = config.load(CONFIG)
    assert cfg["rate_hz"] >= 50 and cfg["backend"] in ("sim", "serial")
    limits = config.axis_limits(cfg)
    assert limits[0].name == "turntable_outer" and limits[0].max == pytest.approx(math.radians(90))
    with open(CONFIG) as f:
        for line in f:
            code = line.split("#")[0]
            if ":" in code:
                assert "#" in line, "config key without a comment: %r" % line


@pytest.mark.parametrize("mutate,needle", [
    (lambda c: c["joints"]["outer"].pop("max_deg"), "missing config key 'joints.outer.max_deg'"),
    (lambda c: c["settle"].update(tolerence_arcsec=1.0), "unknown config key 'settle.tolerence_arcsec'"),
    (lambda c: c.update(rate_hz=20.0), "'rate_hz': must be >= 50"),
    (lambda c: c["joints"]["inner"].update(max_velocity_deg_s=-1), "'joints.inner.max_velocity_deg_s': must be > 0"),
    (lambda c: c["joints"]["inner"].update(min_deg=70.0), "'joints.inner.min_deg': must be <"),
    (lambda c: c["serial"].update(baud="fast"), "'serial.baud': expected an integer"),
    (lambda c: c.update(backend="usb"), "'backend': must be one of sim, serial"),
    (lambda c: c["settle"].update(dwell_s=float("nan")), "'settle.dwell_s': must be finite"),
])
def test_config_errors_name_the_key(mutate, needle):
    c = base_config()
    mutate(c)
    with pytest.raises(config.ConfigError) as e:
        config.validate(c)
    assert needle in str(e.value)


def test_config_overrides_and_sim_world():
    cfg = config.validate(base_config(), {"backend": "serial", "serial.port": "/tmp/x", "rate_hz": 200})
    assert cfg["backend"] == "serial" and cfg["serial"]["port"] == "/tmp/x" and cfg["rate_hz"] == 200.0
    world = config.load_sim_world(SIM_WORLD)
    assert set(world) == {"encoder_noise_arcsec", "outer_scale", "inner_scale", "seed"}
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        f.write("turntable:\n  outer_scale: 0.0\n  inner_scale: 0.0\n")
    try:
        with pytest.raises(config.ConfigError, match="turntable.encoder_noise_arcsec"):
            config.load_sim_world(f.name)
    finally:
        os.unlink(f.name)


# -- sim backend ---------------------------------------------------------------------------------

def make_sim(noise=1.0, outer_scale=0.0, inner_scale=0.0, ring=30.0):
    cfg = config.validate(base_config())
    clock = FakeClock()
    world = {"encoder_noise_arcsec": noise, "outer_scale": outer_scale, "inner_scale": inner_scale, "seed": 3}
    sim = dict(cfg["sim"], ring_amplitude_arcsec=ring)
    b = SimBackend(config.axis_limits(cfg), clock, world, sim)
    b.connect()
    return b, clock, cfg


def test_sim_move_profile_ringing_and_truth():
    b, clock, cfg = make_sim(noise=0.0, outer_scale=1e-3, inner_scale=-2e-3)
    vmax = math.radians(cfg["joints"]["outer"]["max_velocity_deg_s"])
    target = (math.radians(20.0), math.radians(-5.0))
    b.move(*target)
    t0 = clock.t
    peak_v = 0.0
    done_at = None
    overshoot = 0.0
    while clock.t < t0 + 6.0:
        clock.t += 0.005
        s = b.sample()
        peak_v = max(peak_v, abs(s.outer_velocity) if not s.motion_done else 0.0)
        if s.motion_done and done_at is None:
            done_at = clock.t
        if s.motion_done:
            overshoot = max(overshoot, abs(s.outer - target[0]))
        # The "true" topic carries the noise-free controller angles; the sim world applies the
        # encoder scale (rig_sim's T_base_platform), so it is not applied twice.
        assert s.true_outer == pytest.approx(s.outer, abs=1e-12)
        assert s.true_inner == pytest.approx(s.inner, abs=1e-12)
    assert peak_v == pytest.approx(vmax, rel=1e-3)
    assert done_at - t0 == pytest.approx(move_duration(target[0], vmax, math.radians(20.0)), abs=0.01)
    assert 5 * ARCSEC < overshoot < 31 * ARCSEC  # it rings after the motion...
    assert abs(s.outer - target[0]) < 1e-3 * ARCSEC  # ...and settles onto the target


def test_sim_encoder_noise_statistics():
    b, clock, _ = make_sim(noise=1.0)
    errs = []
    for _ in range(4000):
        clock.t += 0.01
        errs.append(b.sample().outer)
    mean = sum(errs) / len(errs)
    std = math.sqrt(sum((e - mean) ** 2 for e in errs) / len(errs))
    assert abs(mean) < 0.1 * ARCSEC
    assert std == pytest.approx(ARCSEC, rel=0.1)


@pytest.mark.parametrize("outer,inner", [(float("nan"), 0.0), (0.0, float("inf")), (math.radians(91), 0.0),
                                         (0.0, math.radians(-60.5))])
def test_sim_refuses_unsafe_targets_without_motion(outer, inner):
    b, clock, _ = make_sim(noise=0.0)
    with pytest.raises(GoalRejected, match="refused, no motion"):
        b.move(outer, inner)
    clock.t += 5.0
    s = b.sample()
    assert (s.outer, s.inner, s.motion_done) == (0.0, 0.0, True)


def test_sim_stop_brakes_within_limits():
    b, clock, cfg = make_sim(noise=0.0, ring=0.0)
    b.move(math.radians(80), 0.0)
    clock.t += 3.0
    mid = b.sample()
    b.stop()
    clock.t += 10.0
    s = b.sample()
    assert s.motion_done and abs(s.outer_velocity) == 0.0
    vmax = math.radians(cfg["joints"]["outer"]["max_velocity_deg_s"])
    acc = math.radians(cfg["joints"]["outer"]["acceleration_deg_s2"])
    assert s.outer == pytest.approx(mid.outer + vmax ** 2 / (2 * acc), abs=1e-9)


# -- settle supervision --------------------------------------------------------------------------

LIMS = (AxisLimits("o", -1, 1, 0.2, 0.4), AxisLimits("i", -1, 1, 0.2, 0.4))


def smp(t, o, i, done):
    return Sample(t, o, i, 0.0, 0.0, done, None, None, None, None)


def test_supervisor_settles_after_dwell_and_reports_settle_time():
    sup = MoveSupervisor((0.1, 0.0), smp(0.0, 0.0, 0.0, True), LIMS, 5 * ARCSEC, 0.2, 2.0)
    assert sup.update(smp(0.5, 0.05, 0.0, False)).state == "moving"
    assert sup.update(smp(1.0, 0.1 + 20 * ARCSEC, 0.0, True)).state == "settling"  # done, ringing
    assert not sup.update(smp(1.1, 0.1, 0.0, True)).settled
    assert not sup.update(smp(1.25, 0.1 + 6 * ARCSEC, 0.0, True)).settled  # left the band: restart
    assert not sup.update(smp(1.3, 0.1, 0.0, True)).settled
    p = sup.update(smp(1.51, 0.1 + 4 * ARCSEC, 0.0, True))
    assert p.settled and p.settle_time == pytest.approx(0.51)


def test_supervisor_times_out_when_never_settling_or_never_done():
    sup = MoveSupervisor((0.1, 0.0), smp(0.0, 0.0, 0.0, True), LIMS, 5 * ARCSEC, 0.2, 1.0)
    p = sup.update(smp(1.0, 0.1 + 30 * ARCSEC, 0.0, True))
    assert not p.timed_out
    p = sup.update(smp(2.01, 0.1 + 30 * ARCSEC, 0.0, True))
    assert p.timed_out and "did not settle" in p.message and "did not stay within" in p.message
    sup = MoveSupervisor((0.1, 0.0), smp(0.0, 0.0, 0.0, True), LIMS, 5 * ARCSEC, 0.2, 1.0)
    planned = move_duration(0.1, 0.2, 0.4)
    assert not sup.update(smp(1.5 * planned + 1.9, 0.1, 0.0, False)).timed_out
    p = sup.update(smp(1.5 * planned + 2.1, 0.1, 0.0, False))
    assert p.timed_out and "never reported the motion done" in p.message


# -- kinematics ----------------------------------------------------------------------------------

def quat_to_matrix(q):
    x, y, z, w = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


@pytest.mark.parametrize("outer,inner", [(0.3, -0.7), (-1.2, 0.4), (0.0, 0.5), (0.5, 0.0)])
def test_platform_quaternion_is_rot_y_times_rot_x(outer, inner):
    cb, sb, ca, sa = math.cos(outer), math.sin(outer), math.cos(inner), math.sin(inner)
    roty = [[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]]
    rotx = [[1, 0, 0], [0, ca, -sa], [0, sa, ca]]
    expected = [[sum(roty[r][k] * rotx[k][c] for k in range(3)) for c in range(3)] for r in range(3)]
    for got in (quat_to_matrix(platform_quaternion(outer, inner)), platform_rotation(outer, inner)):
        for r in range(3):
            assert got[r] == pytest.approx(expected[r], abs=1e-12)


def oracle_platform_quaternion_half_angles(outer, inner):
    """The closed form the driver published before it used the core: q_Y(outer) * q_X(inner)."""
    cb, sb = math.cos(0.5 * outer), math.sin(0.5 * outer)
    ca, sa = math.cos(0.5 * inner), math.sin(0.5 * inner)
    return (cb * sa, sb * ca, -sb * sa, cb * ca)


def test_platform_quaternion_output_is_unchanged():
    # Over the travel (|angle| < 180 deg) the tf the driver publishes is the same numbers as before.
    for outer in [-3.1, -1.2, -0.05, 0.0, 0.3, 1.5, 3.1]:
        for inner in [-3.1, -0.7, 0.0, 0.4, 2.0, 3.1]:
            assert platform_quaternion(outer, inner) == pytest.approx(
                oracle_platform_quaternion_half_angles(outer, inner), abs=1e-15)


# -- ESP301 serial backend against the emulator ---------------------------------------------------

@pytest.fixture
def emulator():
    d = tempfile.mkdtemp(prefix="tc_esp301_")
    emu = Esp301Emulator(os.path.join(d, "esp301"))
    yield emu
    emu.close()


def make_serial(emu, read_timeout=0.2):
    cfg = config.validate(base_config(), {"backend": "serial", "serial.port": emu.link,
                                          "serial.read_timeout_s": read_timeout})
    return Esp301Backend(config.axis_limits(cfg), time.monotonic, cfg["serial"]), cfg


def wait_sample(backend, pred, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        s = backend.sample()
        if pred(s):
            return s
        time.sleep(0.01)
    raise AssertionError("condition not reached within %.1f s" % timeout)


def test_serial_connect_configures_limits_and_velocity(emulator):
    b, cfg = make_serial(emulator)
    b.connect()
    assert b.connected and "ESP301" in b.hardware_id()
    st = emulator.state()
    assert st["1"]["velocity_setting"] == pytest.approx(cfg["joints"]["outer"]["max_velocity_deg_s"])
    assert st["1"]["low"] == pytest.approx(-90.0) and st["2"]["high"] == pytest.approx(60.0)
    assert st["1"]["motor_on"] and st["2"]["motor_on"]
    b.close()


def test_serial_move_reaches_target_never_faster_than_max(emulator):
    b, cfg = make_serial(emulator)
    b.connect()
    b.move(math.radians(2.0), math.radians(-1.0))
    wait_sample(b, lambda s: s.motion_done, 5.0)
    # One sample reads TP? before MD?: the first "done" sample can hold the last microdegrees of
    # the braking ramp (1.999991 seen under load). The next one is read wholly after the stop.
    s = b.sample()
    assert s.motion_done
    assert math.degrees(s.outer) == pytest.approx(2.0, abs=1e-6)
    assert math.degrees(s.inner) == pytest.approx(-1.0, abs=1e-6)
    assert emulator.state()["1"]["max_commanded_velocity"] <= cfg["joints"]["outer"]["max_velocity_deg_s"]
    assert "1PA2.000000" in emulator.commands and "2PA-1.000000" in emulator.commands


def test_serial_refuses_unsafe_targets_without_sending(emulator):
    b, _ = make_serial(emulator)
    b.connect()
    for target in ((math.radians(95), 0.0), (0.0, float("nan")), (float("-inf"), 0.0)):
        with pytest.raises(GoalRejected):
            b.move(*target)
    assert not [c for c in emulator.commands if "PA" in c]


def test_serial_error_reply_becomes_clear_message(emulator):
    b, _ = make_serial(emulator)
    b.connect()
    emulator.inject_error(108)
    with pytest.raises(Esp301Error) as e:
        b.move(math.radians(1.0), 0.0)
    assert e.value.code == 108
    assert "ESP301 error 108 (axis 1: MOTOR / STAGE NOT CONNECTED)" in str(e.value)
    assert "1PA1.000000" in str(e.value)
    assert describe_error(7) == "PARAMETER OUT OF RANGE"
    assert b.connected  # an error reply is not a lost line


def test_serial_silent_controller_times_out(emulator):
    b, _ = make_serial(emulator, read_timeout=0.1)
    b.connect()
    emulator.set_silent(True)
    t0 = time.monotonic()
    with pytest.raises(ConnectionLost, match="did not answer"):
        b.sample()
    assert time.monotonic() - t0 < 1.0
    assert not b.connected
    with pytest.raises(ConnectionLost, match="did not answer 'VE\\?'"):
        b.connect()
    emulator.set_silent(False)
    b.connect()
    assert b.sample().motion_done


def test_serial_unplugged_line_then_reconnect_stops_motion(emulator):
    b, _ = make_serial(emulator)
    b.connect()
    b.move(math.radians(30.0), 0.0)
    time.sleep(0.3)
    emulator.drop(0.8)
    with pytest.raises(ConnectionLost):
        b.sample()
    assert not b.connected
    with pytest.raises(ConnectionLost, match="cannot open"):
        b.connect()
    assert emulator.state()["1"]["moving"]  # the controller still runs its move meanwhile
    deadline = time.monotonic() + 5.0
    while True:
        try:
            b.connect()
            break
        except ConnectionLost:
            assert time.monotonic() < deadline, "no reconnection"
            time.sleep(0.1)
    # Reconnection stopped the axes. One sample reads the position (TP?) and velocity a moment
    # before the done flag (MD?): a "done" sample may still be on the last microradians of the
    # braking ramp (0.8 mrad/s seen under load), so the stop is the first done sample that also
    # reads zero velocity; after it the axes count as stopped when they stay within 1e-6 rad
    # (0.2 arcsec) and far short of the 30 deg target.
    s1 = wait_sample(b, lambda s: s.motion_done and s.outer_velocity == 0.0 and s.inner_velocity == 0.0, 3.0)
    time.sleep(0.3)
    s2 = b.sample()
    assert abs(s2.outer - s1.outer) < 1e-6 and math.degrees(s2.outer) < 29.0


def test_serial_never_settling_controller(emulator):
    b, _ = make_serial(emulator)
    b.connect()
    emulator.set_never_settle(True)
    b.move(math.radians(0.5), 0.0)
    time.sleep(0.6)
    samples = [b.sample() for _ in range(20)]
    assert not any(s.motion_done for s in samples)
    assert max(abs(math.degrees(s.outer) - 0.5) for s in samples) > 0.001


def test_serial_velocity_dither_at_standstill(emulator):
    """The emulator's standstill velocity dither (issue 21): TV? dithers within ±0.02°/s at rest,
    the angles do not move, and the driver's settle (the core's standstill definition) still
    settles: the velocity is a second witness only."""
    b, _ = make_serial(emulator)
    b.connect()
    emulator.set_velocity_dither(0.02)
    samples = [b.sample() for _ in range(30)]
    v = [math.degrees(x) for s in samples for x in (s.outer_velocity, s.inner_velocity)]
    assert max(abs(x) for x in v) <= 0.02 + 1e-6 and max(abs(x) for x in v) > 0.005
    assert len(set(s.outer for s in samples)) == 1
    sup = MoveSupervisor((samples[0].outer, samples[0].inner), samples[0], LIMS, 5 * ARCSEC, 0.05, 2.0,
                         standstill_criterion(1.0 * ARCSEC, 0.05))
    t0 = time.monotonic()
    while not sup.update(b.sample()).settled:
        assert time.monotonic() - t0 < 2.0, sup.last_verdict.reason if sup.last_verdict else "never within"


def test_supervisor_requires_standstill_by_the_core_definition():
    """Within the tolerance of the target for the dwell, but creeping faster than the standstill
    definition allows: not settled, and the timeout says why (evidence: angles)."""
    crit = standstill_criterion(0.0, 0.1)
    sup = MoveSupervisor((0.1, 0.0), smp(0.0, 0.0, 0.0, True), LIMS, 100 * ARCSEC, 0.2, 1.0, crit)
    rate = 3e-3  # rad/s: a sawtooth creep at 3x the standstill definition's max_velocity
    p = None
    for k in range(0, 150):
        t = 1.0 + 0.01 * k
        p = sup.update(smp(t, 0.1 - 40 * ARCSEC + rate * 0.01 * (k % 10), 0.0, True))
        assert not p.settled
        if p.timed_out:
            break
    assert p.timed_out and "not standing still" in p.message and "evidence: angles" in p.message, p.message
    still = MoveSupervisor((0.1, 0.0), smp(0.0, 0.0, 0.0, True), LIMS, 100 * ARCSEC, 0.2, 1.0, crit)
    assert any(still.update(smp(1.0 + 0.01 * k, 0.1, 0.0, True)).settled for k in range(30))


def test_emulator_control_socket(emulator):
    import threading
    path = emulator.link + ".ctl"
    stop = threading.Event()
    th = threading.Thread(target=serve_control, args=(emulator, path, stop), daemon=True)
    th.start()
    deadline = time.monotonic() + 3
    while not os.path.exists(path):
        assert time.monotonic() < deadline
        time.sleep(0.02)
    assert send_control(path, "silent on") == "ok" and emulator.silent
    assert send_control(path, "silent off") == "ok" and not emulator.silent
    assert send_control(path, "error 7 2") == "ok" and emulator.injected == [7, 7]
    assert send_control(path, "state").startswith("ok {")
    assert send_control(path, "bogus").startswith("error")
    stop.set()
    th.join(2)
