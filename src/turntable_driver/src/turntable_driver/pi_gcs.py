"""Physik Instrumente (PI) controllers speaking GCS 2.0 over a serial line (ROS-free).

Written from PI's public documentation of the General Command Set (the C-863.12 Mercury
controller manual MS249E, chapter "GCS Commands": command and reply syntax, the commands below,
the error code list). The subset used, axes by their identifiers (e.g. "1", "2"), angles in the
stage's physical unit (degrees for PI rotation stages):

    *IDN?                   identification (on connect)
    ERR?                    the last error code, which the query resets to 0 (PI keeps one error,
                            not a queue); queried after every set command that matters
    SVO {ax 1}, SVO? ax..   servo (closed loop) on; read back
    FRF? ax..               referenced? (1 = yes): a move is refused on an unreferenced axis
    TMN? / TMX? ax..        the controller's min / max commandable position
    NLM / PLM {ax v}        the low / high soft limit, set to the configured joint limits
    VEL / ACC / DEC {ax v}  closed-loop velocity, acceleration, deceleration; VEL? read back
    MOV {ax v}              absolute move, both axes in one line (one line executes entirely or not at all)
    POS? ax..               the current positions
    ONT? ax..               on target (1) when the axis is within the controller's settling
                            window for its delay time: the "motion done" of this backend
    HLT ax..                stop smoothly (sets error 10, "controller was stopped by command")

Syntax: one command per line, terminated by LF; arguments separated by spaces. Replies to a
query: one line per axis, "<axis>=<value>", every line but the last ending with a space before
the LF. Set commands have no reply, so errors are read with ERR?.

Speed of a move: the configured max_velocity is set with VEL on connect; a move with a lower speed
limit (a sweep at constant speed) first sets VEL to it (one line for the axes that change, read
back with VEL?), and the next ordinary move sets the configured one again. VEL is sent only when
it changes, so ordinary moves command exactly "MOV" as before.

Velocity: GCS has no actual-velocity query on these controllers; the sample's velocity is the
difference of successive positions over their stamps.
"""
import math
import termios

import serial

from .backend import Backend, BackendError, ConnectionLost, Sample
from .esp301 import SerialLine

ERRORS = {
    0: "No error",
    1: "Parameter syntax error",
    2: "Unknown command",
    3: "Command length out of limits or command buffer overrun",
    5: "Unallowable move attempted on unreferenced axis, or move attempted with servo off",
    7: "Position out of limits",
    8: "Velocity out of limits",
    10: "Controller was stopped by command",
    15: "Invalid axis identifier",
}
STOPPED_BY_COMMAND = 10

LINE_ERRORS = (serial.SerialException, OSError, termios.error)


def describe_error(code):
    return ERRORS.get(code, "GCS error %d (see the controller manual's error code list)" % code)


class PiGcsError(BackendError):
    def __init__(self, code, context):
        self.code = code
        BackendError.__init__(self, "PI GCS error %d (%s) after %s" % (code, describe_error(code), context))


class GcsLine(SerialLine):
    """One serial connection to a GCS controller: LF-terminated commands, multi-line replies."""

    TERMINATOR = "\n"

    def query(self, command):
        """The reply's lines (the continuation mark, a space before LF, removed)."""
        lines = []
        try:
            self.port.reset_input_buffer()
            self.port.write((command + "\n").encode("ascii"))
            while True:
                raw = self.port.read_until(b"\n")
                if not raw.endswith(b"\n"):
                    raise ConnectionLost("controller on %s did not answer '%s' within %.2f s (silent or unplugged)"
                                         % (self.port_name, command, self.timeout))
                text = raw.decode("ascii", "replace")
                more = text.endswith(" \n")
                lines.append(text.strip())
                if not more:
                    return lines
        except LINE_ERRORS as e:
            raise ConnectionLost("serial line %s dropped during '%s': %s" % (self.port_name, command, e))

    def query_axes(self, command, axes, parse=float):
        """Query ``command`` for ``axes``; returns {axis: parse(value)}; a reply without an axis
        asked for, or a value that does not parse, is an error naming both."""
        lines = self.query("%s %s" % (command, " ".join(axes)))
        values = {}
        for line in lines:
            key, sep, value = line.partition("=")
            if not sep:
                raise BackendError("controller answered %r to '%s', expected 'axis=value'" % (line, command))
            try:
                values[key.strip()] = parse(value.strip())
            except ValueError:
                raise BackendError("controller answered %r to '%s': %r is not a valid value"
                                   % (line, command, value.strip()))
        for a in axes:
            if a not in values:
                raise BackendError("controller's answer to '%s %s' has no value for axis %s: %r"
                                   % (command, " ".join(axes), a, lines))
        return values

    def read_error(self):
        lines = self.query("ERR?")
        try:
            return int(lines[-1])
        except ValueError:
            raise BackendError("controller answered %r to 'ERR?', expected an error code" % lines)


def _finite(text):
    v = float(text)
    if not math.isfinite(v):
        raise ValueError(text)
    return v


def _flag(text):
    if text not in ("0", "1"):
        raise ValueError(text)
    return text == "1"


class PiGcsBackend(Backend):
    kind = "pi_gcs"

    def __init__(self, limits, clock, cfg, line_factory=GcsLine):
        Backend.__init__(self, limits, clock)
        self.cfg = cfg
        self.axes = (cfg["outer_axis"], cfg["inner_axis"])
        self.line = None
        self.identity = ""
        self.faults = []
        self._line_factory = line_factory
        self._last_error_poll = -float("inf")
        self._previous = None          # (stamp, outer, inner) for the velocity estimate
        self._halted = False           # we sent HLT: error 10 that follows is ours
        self._velocity = [None, None]  # the VEL text each axis holds (set on connect and by moves); None: unknown

    @property
    def connected(self):
        return self.line is not None

    def _check(self, line, context, allow_stop=False):
        code = line.read_error()
        if code != 0 and not (allow_stop and code == STOPPED_BY_COMMAND):
            raise PiGcsError(code, context)

    def connect(self):
        self.close()
        line = self._line_factory(self.cfg["port"], self.cfg["baud"], self.cfg["read_timeout_s"])
        axes = list(self.axes)
        try:
            self.identity = " ".join(line.query("*IDN?"))
            line.read_error()                      # an error left from before this connection
            line.write("HLT %s" % " ".join(axes))  # whatever it was doing: stop (lost-connection rule)
            self._check(line, "'HLT %s'" % " ".join(axes), allow_stop=True)
            line.write("SVO %s" % " ".join("%s 1" % a for a in axes))
            self._check(line, "switching the servo on ('SVO')")
            servo = line.query_axes("SVO?", axes, _flag)
            off = [a for a in axes if not servo[a]]
            if off:
                raise BackendError("axis %s: servo still off after 'SVO' (SVO? = 0)" % ", ".join(off))
            referenced = line.query_axes("FRF?", axes, _flag)
            unref = [a for a in axes if not referenced[a]]
            if unref:
                raise BackendError("axis %s is not referenced (FRF? = 0): the controller refuses moves; reference "
                                   "it once (FRF, e.g. from PIMikroMove) with the stage free to move, then restart "
                                   "the driver" % ", ".join(unref))
            tmn = line.query_axes("TMN?", axes, _finite)
            tmx = line.query_axes("TMX?", axes, _finite)
            for a, lim in zip(axes, self.limits):
                lo, hi = math.degrees(lim.min), math.degrees(lim.max)
                if lo < tmn[a] or hi > tmx[a]:
                    raise BackendError("%s soft limits [%g, %g] deg lie outside axis %s's travel range "
                                       "[%g, %g] (TMN?/TMX?); narrow joints.*.min_deg/max_deg"
                                       % (lim.name, lo, hi, a, tmn[a], tmx[a]))
            for cmd, values in (("NLM", [math.degrees(l.min) for l in self.limits]),
                                ("PLM", [math.degrees(l.max) for l in self.limits]),
                                ("ACC", [math.degrees(l.acceleration) for l in self.limits]),
                                ("DEC", [math.degrees(l.acceleration) for l in self.limits]),
                                ("VEL", [math.degrees(l.max_velocity) for l in self.limits])):
                text = "%s %s" % (cmd, " ".join("%s %.6f" % (a, v) for a, v in zip(axes, values)))
                line.write(text)
                self._check(line, "'%s'" % text)
            vel = line.query_axes("VEL?", axes, _finite)
            for a, lim in zip(axes, self.limits):
                vmax = math.degrees(lim.max_velocity)
                if vel[a] <= 0 or vel[a] > vmax * (1 + 1e-6):
                    raise BackendError("axis %s reports velocity %.6f after 'VEL', not in (0, %.6f]" % (a, vel[a], vmax))
        except BackendError:
            line.close()
            raise
        self.line = line
        self._previous = None
        self._halted = False
        self._velocity = ["%.6f" % math.degrees(lim.max_velocity) for lim in self.limits]

    def close(self):
        if self.line is not None:
            self.line.close()
            self.line = None

    def _guard(self, fn):
        if self.line is None:
            raise ConnectionLost("not connected to the PI controller on %s" % self.cfg["port"])
        try:
            return fn(self.line)
        except ConnectionLost:
            self.close()
            raise

    def hardware_id(self):
        return "PI GCS %s on %s" % (self.identity or "(not identified)", self.cfg["port"])

    def status(self):
        return {"port": self.cfg["port"], "controller": self.identity or "-",
                "axes (outer, inner)": "%s, %s" % self.axes}

    def sample(self):
        axes = list(self.axes)

        def read(line):
            stamp = self.clock()
            pos = line.query_axes("POS?", axes, _finite)
            ont = line.query_axes("ONT?", axes, _flag)
            outer, inner = math.radians(pos[axes[0]]), math.radians(pos[axes[1]])
            vo = vi = 0.0
            if self._previous is not None and stamp > self._previous[0]:
                dt = stamp - self._previous[0]
                vo, vi = (outer - self._previous[1]) / dt, (inner - self._previous[2]) / dt
            self._previous = (stamp, outer, inner)
            if stamp - self._last_error_poll >= self.cfg["error_poll_period_s"]:
                self._last_error_poll = stamp
                code = line.read_error()
                if code == STOPPED_BY_COMMAND and self._halted:
                    self._halted = False
                elif code != 0:
                    self.faults.append("PI GCS error %d (%s) reported while polling" % (code, describe_error(code)))
            return Sample(stamp, outer, inner, vo, vi, all(ont.values()), None, None, None, None)
        return self._guard(read)

    def _move(self, outer, inner, velocities):
        def go(line):
            code = line.read_error()      # clear an old error (e.g. our own HLT's 10) before the move
            if code not in (0, STOPPED_BY_COMMAND):
                self.faults.append("PI GCS error %d (%s) before the move" % (code, describe_error(code)))
            self._halted = False
            speeds = ["%.6f" % math.degrees(v) for v in velocities]
            changed = [(k, a) for k, a in enumerate(self.axes) if speeds[k] != self._velocity[k]]
            if changed:
                text = "VEL %s" % " ".join("%s %s" % (a, speeds[k]) for k, a in changed)
                for k, _ in changed:
                    self._velocity[k] = None   # unknown until confirmed
                line.write(text)
                self._check(line, "'%s'" % text)
                vel = line.query_axes("VEL?", [a for _, a in changed], _finite)
                for k, a in changed:
                    if abs(vel[a] - float(speeds[k])) > 1e-6 * max(1.0, abs(vel[a])):
                        raise BackendError("axis %s reports velocity %.6f after '%s'; no motion" % (a, vel[a], text))
                    self._velocity[k] = speeds[k]
            text = "MOV %s %.6f %s %.6f" % (self.axes[0], math.degrees(outer), self.axes[1], math.degrees(inner))
            line.write(text)
            try:
                self._check(line, "'%s'" % text)
            except PiGcsError:
                line.write("HLT %s %s" % self.axes)
                self._halted = True
                raise
        self._guard(go)

    def stop(self):
        def halt(line):
            line.write("HLT %s %s" % self.axes)
            self._halted = True
        self._guard(halt)

    def take_faults(self):
        faults, self.faults = self.faults, []
        return faults
