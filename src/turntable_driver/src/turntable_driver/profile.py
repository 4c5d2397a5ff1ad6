"""Trapezoidal velocity profiles of one axis (ROS-free).

A profile is a chain of constant-acceleration segments that brings an axis from its current
position and velocity to rest at a target, never faster than ``vmax`` and never accelerating
harder than ``amax``. If the axis moves away from the target, or is too fast to stop in time,
it first brakes to rest and then goes. Units are whatever the caller uses (rad or deg), times in s.
The duration of a rest-to-rest move is the core's motion model (turntable_calibration_py.
trapezoidMoveSeconds, motion_profile.h), as the planners and make_sim_bag count it.
"""
import math


def _sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


class Profile:
    """Planned motion of one axis, started at absolute time ``t0``."""

    def __init__(self, t0, p0, v0, target, vmax, amax):
        if not (vmax > 0 and amax > 0):
            raise ValueError("vmax and amax must be > 0")
        self.t0 = t0
        self.target = target
        self.vmax = vmax
        self.amax = amax
        self.segments = []  # (duration, p_start, v_start, a)
        v0 = max(-vmax, min(vmax, v0))
        p = p0
        d = target - p
        stop_dist = v0 * abs(v0) / (2.0 * amax)
        if v0 != 0.0 and (_sign(v0) != _sign(d) or abs(stop_dist) > abs(d)):
            self.segments.append((abs(v0) / amax, p, v0, -_sign(v0) * amax))
            p += stop_dist
            v0 = 0.0
            d = target - p
        s = _sign(d)
        dist = abs(d)
        if dist > 0.0:
            u0 = abs(v0)
            vp = min(vmax, math.sqrt(amax * dist + 0.5 * u0 * u0))
            vp = max(vp, u0)
            t1 = (vp - u0) / amax
            d1 = (vp * vp - u0 * u0) / (2.0 * amax)
            t3 = vp / amax
            d3 = vp * vp / (2.0 * amax)
            d2 = max(0.0, dist - d1 - d3)
            t2 = d2 / vp if vp > 0 else 0.0
            if t1 > 0:
                self.segments.append((t1, p, s * u0, s * amax))
            if t2 > 0:
                self.segments.append((t2, p + s * d1, s * vp, 0.0))
            self.segments.append((t3, target - s * d3, s * vp, -s * amax))
        self.duration = sum(seg[0] for seg in self.segments)

    @property
    def t_end(self):
        return self.t0 + self.duration

    def done(self, t):
        return t >= self.t_end

    def state(self, t):
        """(position, velocity) at absolute time t."""
        dt = t - self.t0
        if dt <= 0.0 and self.segments:
            _, p, v, _ = self.segments[0]
            return p, v
        for dur, p, v, a in self.segments:
            if dt < dur:
                return p + v * dt + 0.5 * a * dt * dt, v + a * dt
            dt -= dur
        return self.target, 0.0


def rest_profile(t0, position, vmax=1.0, amax=1.0):
    """A profile that holds still at ``position``."""
    return Profile(t0, position, 0.0, position, vmax, amax)


def braking_profile(t0, p, v, vmax, amax):
    """Brake at ``amax`` from (p, v) to rest."""
    v = max(-vmax, min(vmax, v))
    return Profile(t0, p, v, p + v * abs(v) / (2.0 * amax), vmax, amax)

