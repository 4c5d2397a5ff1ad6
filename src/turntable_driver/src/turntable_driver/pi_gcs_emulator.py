"""An emulator of a PI GCS 2.0 controller on a pseudo-terminal (ROS-free, for tests).

Behaves as the C-863.12 manual (MS249E) describes the GCS: LF-terminated command lines, replies
"<axis>=<value>" one line per axis with a space before the LF on every line but the last, one
error variable (the last error; ERR? returns it and resets it to 0), a line that cannot be
executed entirely is not executed at all (e.g. MOV with one axis beyond its soft limit moves
neither axis), moves refused with servo off or on an unreferenced axis (error 5) and beyond the
soft limits (error 7), HLT stops smoothly and sets error 10. Axes "1", "2" by default, degrees,
trapezoidal profiles on the monotonic clock, each MOV at the velocity VEL held when it arrived; on target (ONT?) once the profile is done and the
position has stayed within the settling window for the delay time.

Faults (methods, or lines on the control socket of the script), as the ESP301 emulator's:
    drop SECONDS | silent on|off | error CODE [N] (next N MOV fail with CODE, no motion) |
    never_settle on|off (after a move the axis keeps oscillating outside the settling window,
    ONT? stays 0) | unreferenced AXIS (FRF? = 0 for that axis) | garbage on|off (POS? answers
    a malformed line) | state (per axis also its last moves as [target, velocity setting]) |
    commands [FROM]
"""
import math
import re
import threading
import time

from .profile import Profile, braking_profile, rest_profile
from .pty_emulator import PtyEmulator, send_control, serve_control  # noqa: F401 (the script's API)

NEVER_SETTLE_AMPLITUDE_DEG = 0.01
NEVER_SETTLE_FREQUENCY_HZ = 3.0
SETTLING_WINDOW_DEG = 1e-4
SETTLING_DELAY_S = 0.02

_AXIS_ID = re.compile(r"^[A-Za-z0-9_]{1,16}$")


class GcsAxis:
    def __init__(self, t0):
        self.servo = False
        self.referenced = True
        self.velocity = 20.0
        self.max_velocity = 60.0
        self.acceleration = 40.0
        self.deceleration = 40.0
        self.tmn, self.tmx = -180.0, 180.0
        self.nlm, self.plm = -180.0, 180.0
        self.profile = rest_profile(t0, 0.0)
        self.max_commanded_velocity = 0.0
        self.moves = []             # (target, velocity setting) of the last 100 moves, for tests
        self.unsettled = False

    def move(self, t, target):
        p, v = self.profile.state(t)
        self.profile = Profile(t, p, v, target, self.velocity, min(self.acceleration, self.deceleration))
        self.max_commanded_velocity = max(self.max_commanded_velocity, self.velocity)
        self.moves.append((target, self.velocity))
        del self.moves[:-100]

    def halt(self, t):
        p, v = self.profile.state(t)
        self.profile = braking_profile(t, p, v, max(self.velocity, abs(v)), self.deceleration)


class PiGcsEmulator(PtyEmulator):
    TERMINATOR = "\n"
    NAME = "pi_gcs_emulator"

    def __init__(self, link, axes=("1", "2"), clock=time.monotonic):
        t0 = clock()
        self.axes = {a: GcsAxis(t0) for a in axes}
        self.error = 0
        self.never_settle = False
        self.garbage = False
        self.injected = []
        self.commands = []
        self.lock = threading.RLock()
        PtyEmulator.__init__(self, link, clock)

    # -- replies ----------------------------------------------------------------------------
    def _set_error(self, code):
        self.error = code        # only the last error is buffered (ERR? in the manual)

    def _reply_lines(self, lines):
        for i, text in enumerate(lines):
            self._reply(text + (" " if i < len(lines) - 1 else ""))

    def _handle_line(self, text):
        with self.lock:
            self.commands.append(text)
            try:
                self._handle(text)
            except _Refused as e:
                self._set_error(e.code)

    def _axes(self, args):
        if not args:
            return list(self.axes)
        for a in args:
            if a not in self.axes:
                raise _Refused(15)
        return args

    def _pairs(self, args):
        if not args or len(args) % 2:
            raise _Refused(1)
        out = []
        for a, v in zip(args[::2], args[1::2]):
            if a not in self.axes:
                raise _Refused(15)
            try:
                value = float(v)
            except ValueError:
                raise _Refused(1)
            if not math.isfinite(value):
                raise _Refused(1)
            out.append((a, value))
        return out

    def _position(self, axis, t):
        p, _ = axis.profile.state(t)
        if self.never_settle and axis.unsettled and axis.profile.done(t):
            p += NEVER_SETTLE_AMPLITUDE_DEG * math.sin(2 * math.pi * NEVER_SETTLE_FREQUENCY_HZ * (t - axis.profile.t_end))
        return p

    def _on_target(self, axis, t):
        if not axis.servo:
            return False
        if self.never_settle and axis.unsettled:
            return False
        return axis.profile.done(t - SETTLING_DELAY_S)

    def _handle(self, text):
        words = text.split()
        cmd, args = words[0].upper(), words[1:]
        t = self.clock()
        if cmd == "*IDN?":
            self._reply("(c)2026 Physik Instrumente (PI) emulator, C-863.12 (emulated), 0, 2.0")
        elif cmd == "ERR?":
            code, self.error = self.error, 0
            self._reply(str(code))
        elif cmd in ("POS?", "ONT?", "SVO?", "FRF?", "VEL?", "ACC?", "DEC?", "TMN?", "TMX?", "NLM?", "PLM?",
                     "MOV?"):
            axes = self._axes(args)
            if cmd == "POS?" and self.garbage:
                self._reply("%s=not-a-number" % axes[0])
                return
            value = {
                "POS?": lambda a: "%.6f" % self._position(a, t),
                "ONT?": lambda a: "1" if self._on_target(a, t) else "0",
                "SVO?": lambda a: "1" if a.servo else "0",
                "FRF?": lambda a: "1" if a.referenced else "0",
                "VEL?": lambda a: "%.6f" % a.velocity,
                "ACC?": lambda a: "%.6f" % a.acceleration,
                "DEC?": lambda a: "%.6f" % a.deceleration,
                "TMN?": lambda a: "%.6f" % a.tmn,
                "TMX?": lambda a: "%.6f" % a.tmx,
                "NLM?": lambda a: "%.6f" % a.nlm,
                "PLM?": lambda a: "%.6f" % a.plm,
                "MOV?": lambda a: "%.6f" % a.profile.target,
            }[cmd]
            self._reply_lines(["%s=%s" % (a, value(self.axes[a])) for a in axes])
        elif cmd == "SVO":
            pairs = self._pairs(args)
            if any(v not in (0.0, 1.0) for _, v in pairs):
                raise _Refused(1)
            for a, v in pairs:
                self.axes[a].servo = v == 1.0
                if not self.axes[a].servo:
                    self.axes[a].halt(t)
        elif cmd in ("VEL", "ACC", "DEC", "NLM", "PLM"):
            pairs = self._pairs(args)
            for a, v in pairs:   # check the whole line first
                ax = self.axes[a]
                if cmd == "VEL" and not 0 < v <= ax.max_velocity:
                    raise _Refused(8)
                if cmd in ("ACC", "DEC") and v <= 0:
                    raise _Refused(1)
                if cmd in ("NLM", "PLM") and not ax.tmn <= v <= ax.tmx:
                    raise _Refused(7)
            for a, v in pairs:
                setattr(self.axes[a], {"VEL": "velocity", "ACC": "acceleration", "DEC": "deceleration",
                                       "NLM": "nlm", "PLM": "plm"}[cmd], v)
        elif cmd == "MOV":
            pairs = self._pairs(args)
            if self.injected:
                raise _Refused(self.injected.pop(0))
            for a, v in pairs:
                ax = self.axes[a]
                if not ax.servo or not ax.referenced:
                    raise _Refused(5)
                if not ax.nlm <= v <= ax.plm:
                    raise _Refused(7)
            for a, v in pairs:
                self.axes[a].move(t, v)
                self.axes[a].unsettled = self.never_settle
        elif cmd in ("HLT", "STP"):
            for a in self._axes(args):
                self.axes[a].halt(t)
            self._set_error(10)
        else:
            raise _Refused(2)

    # -- fault control ----------------------------------------------------------------------
    def set_never_settle(self, on):
        with self.lock:
            self.never_settle = bool(on)
            if not on:
                for a in self.axes.values():
                    a.unsettled = False

    def inject_error(self, code, count=1):
        with self.lock:
            self.injected.extend([int(code)] * int(count))

    def state(self):
        with self.lock:
            t = self.clock()
            return {a: {"position": self._position(x, t), "target": x.profile.target,
                        "moving": not x.profile.done(t), "velocity_setting": x.velocity,
                        "max_commanded_velocity": x.max_commanded_velocity,
                        "moves": [list(m) for m in x.moves], "nlm": x.nlm, "plm": x.plm,
                        "servo": x.servo, "error": self.error}
                    for a, x in self.axes.items()}

    def extra_controls(self):
        def garbage(a):
            with self.lock:
                self.garbage = a[0] == "on"

        def unreferenced(a):
            with self.lock:
                self.axes[a[0]].referenced = False
        return {"garbage": garbage, "unreferenced": unreferenced}


class _Refused(Exception):
    def __init__(self, code):
        Exception.__init__(self, code)
        self.code = code
