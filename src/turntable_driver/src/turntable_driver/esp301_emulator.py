"""An emulator of an ESP301-style controller on a pseudo-terminal (ROS-free, for tests).

The emulator owns a pty pair and publishes the slave device under a stable symlink (``link``),
the way udev names a USB serial adapter, so a client can reopen the same path after the line
drops. Its axes move with trapezoidal profiles in degrees on the wall (monotonic) clock, each move
at the velocity VA held when its PA arrived (and the acceleration AC/AG).

Faults it can be told to produce (methods, or lines on the control socket of the script):
    drop SECONDS      unplug the line: close the pty and remove the link; replug after SECONDS
                      (the controller keeps running meanwhile, as a real one would)
    silent on|off     read commands but answer nothing
    error CODE [N]    the next N (default 1) motion commands fail with error CODE, no motion
    never_settle on|off  after a move (even one to where the axis already is, e.g. a retry) the
                      axis keeps oscillating and MD? never answers 1, until never_settle off
    velocity_dither DEG_S  at standstill TV? reports a velocity dithering uniformly within ±DEG_S
                      (a servo's velocity estimate at rest); the position does not move (0 = off)
    state             one line: JSON of positions, targets, moving flags and counters, and per axis
                      its last moves as [target, velocity setting] (the VA each one ran at)
    commands [FROM]   one line: JSON list of every command received (from index FROM), for tests
"""
import math
import random
import re
import threading
import time

from .esp301 import describe_error
from .pty_emulator import PtyEmulator, send_control, serve_control  # noqa: F401 (the script's API)
from .profile import Profile, braking_profile, rest_profile

_COMMAND = re.compile(r"^\s*(\d*)\s*([A-Za-z]{2})\s*(\?)?\s*([-+0-9.eE]*)\s*$")

NEVER_SETTLE_AMPLITUDE_DEG = 0.01
NEVER_SETTLE_FREQUENCY_HZ = 3.0


class EmulatedAxis:
    def __init__(self, t0):
        self.velocity = 20.0        # VA, deg/s
        self.max_velocity = 60.0    # VU: VA above it is refused
        self.acceleration = 40.0    # AC
        self.deceleration = 40.0    # AG
        self.low = -170.0           # SL
        self.high = 170.0           # SR
        self.motor_on = False
        self.profile = rest_profile(t0, 0.0)
        self.max_commanded_velocity = 0.0  # the fastest VA a client ever made a move with
        self.moves = []             # (target, velocity setting) of the last 100 moves, for tests
        self.unsettled = False      # moved while never_settle was on: never reports done

    def state(self, t):
        return self.profile.state(t)

    def move(self, t, target):
        p, v = self.profile.state(t)
        self.profile = Profile(t, p, v, target, self.velocity, min(self.acceleration, self.deceleration))
        self.max_commanded_velocity = max(self.max_commanded_velocity, self.velocity)
        self.moves.append((target, self.velocity))
        del self.moves[:-100]

    def stop(self, t):
        p, v = self.profile.state(t)
        self.profile = braking_profile(t, p, v, max(self.velocity, abs(v)), self.deceleration)


class Esp301Emulator(PtyEmulator):
    TERMINATOR = "\r\n"
    NAME = "esp301_emulator"

    def __init__(self, link, axes=3, clock=time.monotonic, velocity_dither=0.0):
        self.t_start = clock()
        self.axes = {n: EmulatedAxis(self.t_start) for n in range(1, axes + 1)}
        self.errors = []            # the controller's error buffer: (code, timestamp ms)
        self.never_settle = False
        self.velocity_dither = float(velocity_dither)  # deg/s, reported by TV? at standstill
        self._dither_rng = random.Random(301)
        self.injected = []          # error codes for the next motion commands
        self.commands = []          # every command received, for tests
        self.lock = threading.RLock()
        PtyEmulator.__init__(self, link, clock)

    # -- the protocol -----------------------------------------------------------------------
    def _error(self, code):
        self.errors.append((code, int((self.clock() - self.t_start) * 1000)))
        del self.errors[:-10]  # the buffer holds the last 10 errors

    def _handle_line(self, text):
        with self.lock:
            for command in text.split(";"):
                if command.strip():
                    self.commands.append(command.strip())
                    self._handle(command.strip())

    def _handle(self, command):
        m = _COMMAND.match(command)
        if not m:
            self._error(6)
            return
        axis_s, name, query, arg = m.groups()
        name = name.upper()
        t = self.clock()
        if name in ("VE", "TB", "TE") and not axis_s:
            if name == "VE":
                self._reply("ESP301 Version 3.0 (emulator)")
            elif not self.errors:
                self._reply("0, %d, NO ERROR DETECTED" % int((t - self.t_start) * 1000) if name == "TB" else "0")
            else:
                code, stamp = self.errors.pop(0)
                self._reply("%d, %d, %s" % (code, stamp, describe_error(code)) if name == "TB" else str(code))
            return
        try:
            axis_n = int(axis_s)
        except ValueError:
            # ESP300-series manual, section 3: a command without its axis prefix is error 37
            self._error(6 if name not in ("PA", "TP", "TV", "MD", "ST", "MO", "MF", "VA", "AC", "AG",
                                          "SL", "SR", "PR", "VU") else 37)
            return
        axis = self.axes.get(axis_n)
        if axis is None:
            self._error(9)
            return
        value = None
        if arg:
            try:
                value = float(arg)
            except ValueError:
                self._error(7)
                return
            if not math.isfinite(value):
                self._error(7)
                return
        if name == "TP":
            self._reply("%.6f" % self._position(axis, t))
        elif name == "TV":
            v = axis.state(t)[1]
            if self.velocity_dither > 0 and axis.profile.done(t):
                v += self._dither_rng.uniform(-self.velocity_dither, self.velocity_dither)
            self._reply("%.6f" % v)
        elif name == "MD":
            done = axis.profile.done(t) and not (self.never_settle and axis.unsettled)
            self._reply("1" if done else "0")
        elif name in ("PA", "PR"):
            if query or value is None:
                if query and name == "PA":
                    self._reply("%.6f" % axis.profile.target)
                else:
                    self._error(38)   # COMMAND PARAMETER MISSING
                return
            target = value if name == "PA" else axis.profile.target + value
            if self.injected:
                self._error(self.injected.pop(0))
            elif not axis.motor_on:
                self._error(axis_n * 100 + 13)
            elif target > axis.high:
                self._error(axis_n * 100 + 6)
            elif target < axis.low:
                self._error(axis_n * 100 + 7)
            else:
                axis.move(t, target)
                axis.unsettled = self.never_settle
        elif name == "ST":
            axis.stop(t)
        elif name in ("MO", "MF"):
            if name == "MF":
                axis.stop(t)
            axis.motor_on = name == "MO"
        elif name in ("VA", "AC", "AG", "SL", "SR", "VU"):
            attr = {"VA": "velocity", "AC": "acceleration", "AG": "deceleration", "SL": "low",
                    "SR": "high", "VU": "max_velocity"}[name]
            if query:
                self._reply("%.6f" % getattr(axis, attr))
            elif value is None:
                self._error(38)   # COMMAND PARAMETER MISSING
            elif name == "VA" and not 0 < value <= axis.max_velocity:
                self._error(axis_n * 100 + 10)
            elif name in ("AC", "AG") and value <= 0:
                self._error(axis_n * 100 + 11)
            else:
                setattr(axis, attr, value)
        else:
            self._error(6)

    def _position(self, axis, t):
        p, _ = axis.state(t)
        if self.never_settle and axis.unsettled and axis.profile.done(t):
            p += NEVER_SETTLE_AMPLITUDE_DEG * math.sin(2 * math.pi * NEVER_SETTLE_FREQUENCY_HZ * (t - axis.profile.t_end))
        return p

    # -- fault control ----------------------------------------------------------------------
    def set_never_settle(self, on):
        with self.lock:
            self.never_settle = bool(on)
            if not on:
                for a in self.axes.values():
                    a.unsettled = False

    def set_velocity_dither(self, deg_s):
        with self.lock:
            self.velocity_dither = abs(float(deg_s))

    def inject_error(self, code, count=1):
        with self.lock:
            self.injected.extend([int(code)] * int(count))

    def state(self):
        with self.lock:
            t = self.clock()
            return {str(n): {"position": self._position(a, t), "target": a.profile.target,
                             "moving": not a.profile.done(t), "velocity_setting": a.velocity,
                             "max_commanded_velocity": a.max_commanded_velocity,
                             "moves": [list(m) for m in a.moves],
                             "low": a.low, "high": a.high, "motor_on": a.motor_on}
                    for n, a in self.axes.items()}

    def extra_controls(self):
        return {"velocity_dither": lambda a: self.set_velocity_dither(float(a[0]))}
