"""Simulated turntable (ROS-free).

Each axis follows a trapezoidal velocity profile (the move's speed, by default limits.max_velocity;
limits.acceleration) in controller space q. When a profile ends the axis rings: a damped oscillation
A·exp(-t/tau)·sin(2·pi·f·t), in the direction of the motion, decays onto the target.

Truth and measurement (the sim world's ``turntable:`` section):
    true angle      = q · (1 + scale)             (scale = outer_scale / inner_scale)
    encoder reading = true / (1 + scale) + noise  (noise: Gaussian, encoder_noise_arcsec 1-sigma)
The "true" topic carries the noise-free controller angles q: the sim world (rig_sim's
T_base_platform, shared with make_sim_bag) applies the encoder scale, the axis non-orthogonality
and the axis offset to them, so each is applied exactly once.
Everything is a pure function of the clock, so it runs under sim time (no wall clock).
"""
import math
import random

import turntable_calibration_py as tcp

from .backend import Backend, Sample
from .profile import Profile, braking_profile, rest_profile

ARCSEC = math.pi / (180.0 * 3600.0)


class SimAxis:
    def __init__(self, limits, t0, ring_amplitude, ring_frequency, ring_time_constant):
        self.limits = limits
        self.profile = rest_profile(t0, 0.0, limits.max_velocity, limits.acceleration)
        self.rings = []  # (t_start, signed amplitude) of the damped oscillations still alive
        self.ring_amplitude = ring_amplitude
        self.ring_frequency = ring_frequency
        self.tau = ring_time_constant
        self._ring_pending = None  # signed amplitude to start when the current profile ends

    def _ring(self, t):
        q = 0.0
        dq = 0.0
        for t_start, amp in self.rings:
            dt = t - t_start
            if dt < 0.0:
                continue
            o, r = tcp.ringing(dt, amp, self.ring_frequency, self.tau)  # the core's model (motion_profile.h)
            q += o
            dq += r
        return q, dq

    def _update_rings(self, t):
        if self._ring_pending is not None and self.profile.done(t):
            self.rings.append((self.profile.t_end, self._ring_pending))
            self._ring_pending = None
        # forget oscillations decayed below 1e-9 of their amplitude
        self.rings = [(ts, a) for ts, a in self.rings if t - ts < 21.0 * self.tau]

    def state(self, t):
        """(q, dq/dt) in controller space, rad and rad/s."""
        self._update_rings(t)
        p, v = self.profile.state(t)
        rq, rdq = self._ring(t)
        return p + rq, v + rdq

    def commanded(self, t):
        return self.profile.state(t)

    def move(self, t, target, vmax=None):
        self._update_rings(t)
        p, v = self.profile.state(t)
        self.profile = Profile(t, p, v, target, self.limits.max_velocity if vmax is None else vmax,
                               self.limits.acceleration)
        direction = 1.0 if target > p else -1.0
        self._ring_pending = direction * self.ring_amplitude if target != p else None

    def stop(self, t):
        self._update_rings(t)
        p, v = self.profile.state(t)
        self.profile = braking_profile(t, p, v, self.limits.max_velocity, self.limits.acceleration)
        self._ring_pending = None

    def done(self, t):
        return self.profile.done(t)


class SimBackend(Backend):
    """The simulated turntable. ``world`` is the sim world's ``turntable`` section (dict) plus
    ``seed``; ``sim`` the driver config's ``sim`` section (ringing, initial angles)."""

    kind = "sim"

    def __init__(self, limits, clock, world, sim):
        Backend.__init__(self, limits, clock)
        self.noise = float(world["encoder_noise_arcsec"]) * ARCSEC
        self.scales = (float(world["outer_scale"]), float(world["inner_scale"]))
        self.rng = random.Random(int(world.get("seed", 0)))
        t0 = clock()
        self.axes = [SimAxis(lim, t0, sim["ring_amplitude_arcsec"] * ARCSEC,
                             sim["ring_frequency_hz"], sim["ring_time_constant_s"])
                     for lim in self.limits]
        initial = (math.radians(sim["initial_outer_deg"]), math.radians(sim["initial_inner_deg"]))
        for axis, q in zip(self.axes, initial):
            axis.profile = rest_profile(t0, q, axis.limits.max_velocity, axis.limits.acceleration)
        self._connected = False

    def connect(self):
        self._connected = True

    def close(self):
        self._connected = False

    @property
    def connected(self):
        return self._connected

    def hardware_id(self):
        return "sim turntable"

    def status(self):
        t = self.clock()
        return {
            "encoder noise (arcsec)": "%.3f" % (self.noise / ARCSEC),
            "commanded outer (deg)": "%.6f" % math.degrees(self.axes[0].commanded(t)[0]),
            "commanded inner (deg)": "%.6f" % math.degrees(self.axes[1].commanded(t)[0]),
        }

    def sample(self):
        t = self.clock()
        q = [axis.state(t) for axis in self.axes]
        meas = [qi + self.rng.gauss(0.0, self.noise) if self.noise > 0 else qi for qi, _ in q]
        true = [qi for qi, _ in q]
        true_v = [dqi for _, dqi in q]
        return_done = all(axis.done(t) for axis in self.axes)
        return Sample(t, meas[0], meas[1], q[0][1], q[1][1], return_done,
                      true[0], true[1], true_v[0], true_v[1])

    def _move(self, outer, inner, velocities):
        t = self.clock()
        self.axes[0].move(t, outer, velocities[0])
        self.axes[1].move(t, inner, velocities[1])

    def stop(self):
        t = self.clock()
        for axis in self.axes:
            axis.stop(t)
