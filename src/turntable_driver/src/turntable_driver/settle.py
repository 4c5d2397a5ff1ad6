"""Settle detection and move supervision (ROS-free).

A move is settled when the controller reports its trajectory done and both measured angles have
stayed within ``tolerance`` of the target for ``dwell`` seconds without interruption (sample
stamps, so sim time works). ``settle_time`` = stamp of settling minus the end of the commanded
motion (the first sample with motion done), so it includes the dwell.

Settled also means standing still by the one standstill definition of the core
(turntable_calibration_core/standstill.h, through turntable_calibration_py): an exposure that
started at the settling sample would be judged still by the pairing of the calibration node and
calibrate_bag (the same code, the same criterion: config/turntable.yaml ``settle.encoder_noise_arcsec``
and ``settle.standstill_window_s``, mirrored by config/solver.yaml ``pairing``). So the window of
an image exposed after the settle lies in a stretch the driver already called still.

A move times out when it has not settled ``timeout`` seconds after the end of the motion. A
controller that never reports the motion done is given the planned motion time (trapezoid at the
move's speeds, by default the configured max velocity, and the acceleration) times 1.5 plus 1 s
before the timeout clock starts.
"""
import math
from collections import deque, namedtuple

import turntable_calibration_py as tcp

from turntable_calibration_py import trapezoidMoveSeconds

Progress = namedtuple("Progress", ["state", "settled", "timed_out", "settle_time", "message"])

ARCSEC = math.pi / (180.0 * 3600.0)


def standstill_criterion(encoder_noise, window):
    """The core's standstill criterion with this turntable's encoder noise (rad) and window (s);
    its other parameters are the core's defaults (the pairing's defaults too)."""
    c = tcp.StandstillCriterion()
    c.encoder_noise = encoder_noise
    c.before = window
    c.validate()
    return c


class MoveSupervisor:
    def __init__(self, target, start_sample, limits, tolerance, dwell, timeout, standstill=None, velocities=None):
        self.target = target  # (outer, inner) rad
        self.tolerance = tolerance
        self.dwell = dwell
        self.timeout = timeout
        self.standstill = standstill if standstill is not None else tcp.StandstillCriterion()
        self.recent = deque()  # (t, outer, inner, v_outer, v_inner) of the last standstill window
        self.last_verdict = None
        self.start = start_sample.stamp
        speeds = velocities if velocities is not None else [lim.max_velocity for lim in limits]
        planned = max(trapezoidMoveSeconds(t - p, v, lim.acceleration)
                      for t, p, lim, v in zip(target, (start_sample.outer, start_sample.inner), limits, speeds))
        self.planned_end = self.start + 1.5 * planned + 1.0
        self.motion_end = None
        self.within_since = None
        self.last = start_sample

    def errors(self, sample):
        return (sample.outer - self.target[0], sample.inner - self.target[1])

    def update(self, sample):
        """Feed one sample; returns Progress(state 'moving' | 'settling' | 'settled' | 'timeout')."""
        self.last = sample
        t = sample.stamp
        self.recent.append((t, sample.outer, sample.inner, sample.outer_velocity, sample.inner_velocity))
        while self.recent and self.recent[0][0] < t - self.standstill.before:
            self.recent.popleft()
        if sample.motion_done and self.motion_end is None:
            self.motion_end = t
        err = self.errors(sample)
        within = sample.motion_done and all(abs(e) <= self.tolerance for e in err)
        if within:
            if self.within_since is None:
                self.within_since = t
            if t - self.within_since >= self.dwell:
                v = tcp.judgeStandstill(self.standstill, list(self.recent), t, 0.0)
                self.last_verdict = v
                if v.still:
                    return Progress("settled", True, False, t - self.motion_end,
                                    "settled within %.2f arcsec for %.3f s, standing still (angle range %.2f "
                                    "arcsec <= %.2f over the last %.3f s); settle time %.3f s"
                                    % (self.tolerance / ARCSEC, self.dwell, v.spread / ARCSEC,
                                       v.threshold / ARCSEC, self.standstill.before, t - self.motion_end))
        else:
            self.within_since = None
        clock_start = self.motion_end if self.motion_end is not None else self.planned_end
        if t - clock_start > self.timeout:
            return Progress("timeout", False, True, float("nan"), self.timeout_message(sample))
        state = "settling" if sample.motion_done else "moving"
        return Progress(state, False, False, float("nan"), state)

    def timeout_message(self, sample):
        err = self.errors(sample)
        if self.motion_end is None:
            why = "the controller never reported the motion done"
        elif self.within_since is not None and self.last_verdict is not None and not self.last_verdict.still:
            why = "within %.2f arcsec of the target but not standing still: %s" % (
                self.tolerance / ARCSEC, self.last_verdict.reason)
        else:
            why = "the angles did not stay within %.2f arcsec for %.3f s" % (self.tolerance / ARCSEC, self.dwell)
        return ("turntable did not settle within the settle timeout of %.1f s after the end of the motion: "
                "%s (last errors: outer %.2f arcsec, inner %.2f arcsec); motion stopped"
                % (self.timeout, why, err[0] / ARCSEC, err[1] / ARCSEC))
