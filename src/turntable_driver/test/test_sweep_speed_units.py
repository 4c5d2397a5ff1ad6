"""Unit tests (no ROS) of a move's speed limit (issue 32, MoveTurntable's outer_velocity /
inner_velocity): every backend moves at that speed (the sim backend's profile, the ESP301's VA and
the PI GCS's VEL on their pty emulators, the trajectory backend's timing), restores the configured
speed for an ordinary move and commands exactly what it did before when the speed is 0; bad speeds
are refused in the Backend base class with no motion and nothing sent. The installed package."""
import math
import os
import tempfile
import time

import pytest
import yaml

from turntable_calibration_py import trapezoidMoveSeconds as move_duration
from turntable_driver import config
from turntable_driver.backend import GoalRejected, Sample, check_velocities
from turntable_driver.esp301 import Esp301Backend
from turntable_driver.esp301_emulator import Esp301Emulator
from turntable_driver.fake_trajectory_controller import FakeTrajectoryController
from turntable_driver.pi_gcs import PiGcsBackend
from turntable_driver.pi_gcs_emulator import PiGcsEmulator
from turntable_driver.settle import ARCSEC, MoveSupervisor
from turntable_driver.sim_backend import SimBackend
from turntable_driver.trajectory_backend import StateSample, TrajectoryBackend

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
CONFIG = os.path.join(ROOT, "config", "turntable.yaml")
DEG = math.pi / 180
BAD_SPEEDS = [-1.0 * DEG, float("nan"), float("inf"), 10.5 * DEG]   # the config's maximum: 10 deg/s


def base_config():
    with open(CONFIG) as f:
        return yaml.safe_load(f)


class Clock:
    def __init__(self, t=100.0):
        self.t = t

    def __call__(self):
        return self.t


def wait_sample(backend, pred, timeout, period=0.005):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        s = backend.sample()
        if pred(s):
            return s
        time.sleep(period)
    raise AssertionError("condition not reached within %.1f s" % timeout)


# -- the check in the base class -------------------------------------------------------------------

def test_speeds_resolved_and_refused_with_clear_messages():
    limits = config.axis_limits(config.validate(base_config()))
    assert check_velocities(limits, 0.0, 0.0) == (limits[0].max_velocity, limits[1].max_velocity)
    assert check_velocities(limits, 2 * DEG, 0.0) == (2 * DEG, limits[1].max_velocity)
    assert check_velocities(limits, limits[0].max_velocity, 0.0)[0] == limits[0].max_velocity  # the maximum itself
    for v, needle in zip(BAD_SPEEDS, ["is negative", "velocity is NaN", "velocity is infinite",
                                      "above the configured max_velocity"]):
        with pytest.raises(GoalRejected, match=needle) as e:
            check_velocities(limits, 0.0, v)
        assert "turntable_inner" in str(e.value) and "refused, no motion" in str(e.value)


# -- sim backend -----------------------------------------------------------------------------------

def make_sim():
    cfg = config.validate(base_config())
    clock = Clock()
    b = SimBackend(config.axis_limits(cfg), clock, {"encoder_noise_arcsec": 0.0, "outer_scale": 0.0,
                                                     "inner_scale": 0.0, "seed": 1},
                   dict(cfg["sim"], ring_amplitude_arcsec=0.0))
    b.connect()
    return b, clock, cfg


def run_sim(b, clock, dt=0.002, until=30.0):
    samples = []
    t_end = clock.t + until
    while clock.t < t_end:
        clock.t += dt
        s = b.sample()
        samples.append(s)
        if s.motion_done and len(samples) > 1 and not samples[-2].motion_done:
            break
    return samples


def test_sim_moves_at_the_requested_speed_and_the_other_axis_stands_still():
    b, clock, cfg = make_sim()
    acc = math.radians(cfg["joints"]["outer"]["acceleration_deg_s2"])
    t0 = clock.t
    b.move(6 * DEG, 0.0, 2 * DEG, 0.0)          # the inner axis: at its target already
    samples = run_sim(b, clock)
    done = samples[-1].stamp - t0
    assert done == pytest.approx(move_duration(6 * DEG, 2 * DEG, acc), abs=0.005)
    cruise = [s for s in samples if abs(s.true_outer_velocity - 2 * DEG) < 1e-9]
    assert len(cruise) * 0.002 == pytest.approx(6 / 2.0 - 2 * DEG / acc, abs=0.01)   # constant 2 deg/s
    assert max(abs(s.true_outer_velocity) for s in samples) == pytest.approx(2 * DEG, abs=1e-12)
    assert all(s.inner == 0.0 and s.true_inner_velocity == 0.0 for s in samples)
    # the next ordinary move runs at the configured maximum again
    b.move(0.0, 0.0)
    samples = run_sim(b, clock)
    vmax = math.radians(cfg["joints"]["outer"]["max_velocity_deg_s"])
    assert max(abs(s.true_outer_velocity) for s in samples) == pytest.approx(vmax, abs=1e-12)


def test_sim_speed_zero_is_exactly_the_ordinary_move():
    a, ca, _ = make_sim()
    b, cb, cfg = make_sim()
    vmax = math.radians(cfg["joints"]["outer"]["max_velocity_deg_s"])
    a.move(5 * DEG, -3 * DEG)
    b.move(5 * DEG, -3 * DEG, 0.0, vmax)        # 0 and the maximum itself: the same profile
    for _ in range(2000):
        ca.t += 0.003
        cb.t += 0.003
        assert a.sample() == b.sample()


@pytest.mark.parametrize("speed", BAD_SPEEDS)
def test_sim_refuses_bad_speeds_without_motion(speed):
    b, clock, _ = make_sim()
    with pytest.raises(GoalRejected, match="refused, no motion"):
        b.move(5 * DEG, 0.0, speed, 0.0)
    clock.t += 5.0
    s = b.sample()
    assert (s.outer, s.inner, s.motion_done) == (0.0, 0.0, True)


# -- ESP301 (VA) against its pty emulator ----------------------------------------------------------

@pytest.fixture
def esp():
    emu = Esp301Emulator(os.path.join(tempfile.mkdtemp(prefix="tc_esp_"), "esp301"))
    yield emu
    emu.close()


def make_esp(emu):
    cfg = config.validate(base_config(), {"backend": "serial", "serial.port": emu.link})
    b = Esp301Backend(config.axis_limits(cfg), time.monotonic, cfg["serial"])
    b.connect()
    return b


def test_esp301_moves_at_va_and_restores_the_configured_speed(esp):
    b = make_esp(esp)
    n = len(esp.commands)
    b.move(1.0 * DEG, 0.0)                                  # ordinary: exactly as before (PA only)
    assert [c for c in esp.commands[n:] if c != "TB?"] == ["1PA1.000000", "2PA0.000000"]
    wait_sample(b, lambda s: s.motion_done, 5.0)
    n = len(esp.commands)
    b.move(3.0 * DEG, 0.0, 2.0 * DEG, 0.0)                 # a row: VA first, read back, then PA
    assert [c for c in esp.commands[n:] if c != "TB?"] == ["1VA2.000000", "1VA?", "1PA3.000000", "2PA0.000000"]
    s = wait_sample(b, lambda s: not s.motion_done and abs(s.outer - 2.0 * DEG) < 0.2 * DEG, 5.0)
    assert math.degrees(s.outer_velocity) == pytest.approx(2.0, abs=1e-6)   # TV?: the row's speed
    wait_sample(b, lambda s: s.motion_done, 5.0)
    assert esp.state()["1"]["moves"][-1] == [3.0, 2.0] and esp.state()["2"]["moves"][-1] == [0.0, 10.0]
    n = len(esp.commands)
    b.move(0.0, 0.0)                                        # ordinary again: the configured VA back
    assert [c for c in esp.commands[n:] if c != "TB?"] == ["1VA10.000000", "1VA?", "1PA0.000000", "2PA0.000000"]
    assert esp.state()["1"]["moves"][-1] == [0.0, 10.0]
    b.close()


def test_esp301_refuses_bad_speeds_without_sending(esp):
    b = make_esp(esp)
    n = len(esp.commands)
    for speed in BAD_SPEEDS:
        with pytest.raises(GoalRejected):
            b.move(1.0 * DEG, 0.0, 0.0, speed)
    assert esp.commands[n:] == []
    b.close()


def test_esp301_refused_va_is_resent_next_time(esp):
    b = make_esp(esp)
    esp.axes[1].max_velocity = 1.0                          # the controller's VU below the row's speed
    with pytest.raises(Exception, match="ESP301 error 110 \\(axis 1: MAXIMUM VELOCITY EXCEEDED\\)"):
        b.move(1.0 * DEG, 0.0, 2.0 * DEG, 0.0)
    assert not [c for c in esp.commands if "PA" in c]       # no motion
    esp.axes[1].max_velocity = 60.0
    n = len(esp.commands)
    b.move(1.0 * DEG, 0.0)                                  # the VA the axis holds is unknown: set again
    assert "1VA10.000000" in esp.commands[n:]
    b.close()


# -- PI GCS (VEL) against its pty emulator ---------------------------------------------------------

@pytest.fixture
def gcs():
    emu = PiGcsEmulator(os.path.join(tempfile.mkdtemp(prefix="tc_gcs_"), "pi"))
    yield emu
    emu.close()


def make_gcs(emu):
    cfg = config.validate(base_config(), {"backend": "pi_gcs", "port": emu.link})
    b = PiGcsBackend(config.axis_limits(cfg), time.monotonic, cfg["pi_gcs"])
    b.connect()
    return b


def test_gcs_moves_at_vel_and_restores_the_configured_speed(gcs):
    b = make_gcs(gcs)
    n = len(gcs.commands)
    b.move(1.0 * DEG, 0.0)
    assert [c for c in gcs.commands[n:] if c != "ERR?"] == ["MOV 1 1.000000 2 0.000000"]
    wait_sample(b, lambda s: s.motion_done, 5.0)
    n = len(gcs.commands)
    b.move(1.0 * DEG, 2.0 * DEG, 0.0, 1.5 * DEG)
    assert [c for c in gcs.commands[n:] if c != "ERR?"] == ["VEL 2 1.500000", "VEL? 2", "MOV 1 1.000000 2 2.000000"]
    # the velocity of the samples (successive positions) during the cruise
    t0 = time.monotonic()
    s0 = wait_sample(b, lambda s: s.inner > 0.5 * DEG, 5.0)
    s1 = wait_sample(b, lambda s: s.inner > 1.5 * DEG, 5.0)
    assert math.degrees((s1.inner - s0.inner) / (s1.stamp - s0.stamp)) == pytest.approx(1.5, rel=0.02)
    wait_sample(b, lambda s: s.motion_done, 5.0)
    assert time.monotonic() - t0 > 1.2                      # 2 deg at 1.5 deg/s, not at 10 deg/s
    assert gcs.state()["2"]["moves"][-1] == [2.0, 1.5]
    n = len(gcs.commands)
    b.move(0.0, 0.0)
    assert [c for c in gcs.commands[n:] if c != "ERR?"] == ["VEL 2 10.000000", "VEL? 2", "MOV 1 0.000000 2 0.000000"]
    b.close()


def test_gcs_refuses_bad_speeds_without_sending(gcs):
    b = make_gcs(gcs)
    n = len(gcs.commands)
    for speed in BAD_SPEEDS:
        with pytest.raises(GoalRejected):
            b.move(1.0 * DEG, 0.0, speed, 0.0)
    assert gcs.commands[n:] == []
    b.close()


# -- trajectory backend: timing from the speed -----------------------------------------------------

class FakeLink:
    def __init__(self, controller, clock):
        self.controller, self.clock, self.sent, self.latest = controller, clock, [], None

    def publish_trajectory(self, names, points):
        self.sent.append((names, points))
        self.controller.command(self.clock(), names, points)

    def tick(self):
        names, pos, vel = self.controller.state(self.clock())
        self.latest = StateSample(self.clock(), self.clock(), names, pos, vel)

    def latest_state(self):
        return self.latest


def test_trajectory_is_timed_from_the_speed():
    cfg = config.validate(base_config(), {"backend": "trajectory"})
    clock = Clock(1000.0)
    ctl = FakeTrajectoryController([cfg["trajectory"]["outer_joint"], cfg["trajectory"]["inner_joint"]])
    link = FakeLink(ctl, clock)
    b = TrajectoryBackend(config.axis_limits(cfg), clock, cfg["trajectory"], link)
    link.tick()
    b.connect()
    acc = math.radians(cfg["joints"]["outer"]["acceleration_deg_s2"])
    b.move(4 * DEG, 0.0, 1 * DEG, 0.0)
    points = link.sent[-1][1]
    assert points[-1][0] == pytest.approx(move_duration(4 * DEG, 1 * DEG, acc), abs=1e-9)
    assert max(abs(p[2][0]) for p in points) == pytest.approx(1 * DEG, abs=1e-12)
    assert all(p[1][1] == 0.0 for p in points)
    clock.t += 10.0
    link.tick()
    b.move(0.0, 0.0)                                        # ordinary: the configured maximum
    vmax = math.radians(cfg["joints"]["outer"]["max_velocity_deg_s"])
    points = link.sent[-1][1]
    assert points[-1][0] == pytest.approx(move_duration(4 * DEG, vmax, acc), abs=1e-9)
    n = len(link.sent)
    with pytest.raises(GoalRejected):
        b.move(1 * DEG, 0.0, float("nan"), 0.0)
    assert len(link.sent) == n


# -- supervision: a controller that never reports "done" is given the slow move's time -------------

def test_supervisor_plans_with_the_moves_speed():
    limits = config.axis_limits(config.validate(base_config()))
    start = Sample(0.0, 0.0, 0.0, 0.0, 0.0, False, None, None, None, None)
    fast = MoveSupervisor((4 * DEG, 0.0), start, limits, 5 * ARCSEC, 0.2, 1.0)
    slow = MoveSupervisor((4 * DEG, 0.0), start, limits, 5 * ARCSEC, 0.2, 1.0,
                          velocities=(0.5 * DEG, limits[1].max_velocity))
    acc = limits[0].acceleration
    assert fast.planned_end == pytest.approx(1.5 * move_duration(4 * DEG, limits[0].max_velocity, acc) + 1.0)
    assert slow.planned_end == pytest.approx(1.5 * move_duration(4 * DEG, 0.5 * DEG, acc) + 1.0)
    # 9 s into the slow move (planned 8 s): not yet timed out; the fast supervisor has
    at = Sample(9.0, 3 * DEG, 0.0, 0.5 * DEG, 0.0, False, None, None, None, None)
    assert not slow.update(at).timed_out and fast.update(at).timed_out
