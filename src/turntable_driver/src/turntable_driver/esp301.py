"""Newport ESP301-style motion controller over a serial line (ROS-free).

The subset of the ESP301 ASCII command set used here (one command per line, terminated by CR;
the controller answers queries with one line terminated by CR LF and answers nothing to set
commands; axis number first, angles in the controller's unit, degrees):

    VE?          firmware version (used to identify the controller on connect)
    nMO          motor on                 nST          stop (decelerate at AG)
    nSL<deg>     soft lower limit         nSR<deg>     soft upper limit
    nVA<deg/s>   velocity                 nVA?         read velocity back
    nAC<deg/s2>  acceleration             nAG<deg/s2>  deceleration
    nPA<deg>     absolute move            nTP?         tell position (deg)
    nTV?         tell actual velocity     nMD?         motion done: 1 done, 0 moving
    TB?          oldest error: "code, timestamp, MESSAGE" (0 = no error); TE? code only

Speed of a move: the configured max_velocity is set with VA on connect; a move with a lower speed
limit (a sweep at constant speed) first sets VA to it (read back with VA?), and the next ordinary
move sets the configured one again. VA is sent only when it changes, so ordinary moves command
exactly "nPA" as before.

Errors are not answered directly; they queue in the controller's error buffer, so every set
command that matters is followed by TB?. Codes >= 100 are axis errors: code = 100 * axis + n.
"""
import math
import termios

import serial

from .backend import Backend, BackendError, ConnectionLost, Sample

GENERAL_ERRORS = {
    0: "NO ERROR DETECTED",
    1: "PCI COMMUNICATION TIME-OUT",
    4: "EMERGENCY STOP ACTIVATED",
    6: "COMMAND DOES NOT EXIST",
    7: "PARAMETER OUT OF RANGE",
    8: "CABLE INTERLOCK ERROR",
    9: "AXIS NUMBER OUT OF RANGE",
    13: "GROUP NUMBER MISSING",
    37: "AXIS NUMBER MISSING",
    38: "COMMAND PARAMETER MISSING",
}

AXIS_ERRORS = {
    0: "MOTOR TYPE NOT DEFINED",
    1: "PARAMETER OUT OF RANGE",
    2: "AMPLIFIER FAULT DETECTED",
    3: "FOLLOWING ERROR THRESHOLD EXCEEDED",
    4: "POSITIVE HARDWARE LIMIT DETECTED",
    5: "NEGATIVE HARDWARE LIMIT DETECTED",
    6: "POSITIVE SOFTWARE LIMIT DETECTED",
    7: "NEGATIVE SOFTWARE LIMIT DETECTED",
    8: "MOTOR / STAGE NOT CONNECTED",
    9: "FEEDBACK SIGNAL FAULT DETECTED",
    10: "MAXIMUM VELOCITY EXCEEDED",
    11: "MAXIMUM ACCELERATION EXCEEDED",
    13: "MOTOR NOT ENABLED",
}


def describe_error(code):
    """Human-readable text of an ESP301 error code."""
    if code >= 100:
        axis, sub = divmod(code, 100)
        return "axis %d: %s" % (axis, AXIS_ERRORS.get(sub, "UNKNOWN AXIS ERROR %d" % sub))
    return GENERAL_ERRORS.get(code, "UNKNOWN ERROR %d" % code)


class Esp301Error(BackendError):
    """The controller's error buffer held an error."""

    def __init__(self, code, text, context):
        self.code = code
        BackendError.__init__(self, "ESP301 error %d (%s) after %s" % (code, text, context))


# what a dropped line can raise from pyserial on POSIX
LINE_ERRORS = (serial.SerialException, OSError, termios.error)


class SerialLine:
    """One serial connection to a controller: open, close and write (each command followed by
    the protocol's TERMINATOR), a dropped line raised as ConnectionLost naming the port. The
    protocols' classes add their query (ESP301 below, PI GCS in pi_gcs.py)."""

    TERMINATOR = "\r"

    def __init__(self, port, baud, timeout):
        self.port_name = port
        self.timeout = timeout
        try:
            self.port = serial.Serial(port, baudrate=baud, timeout=timeout, write_timeout=timeout)
        except LINE_ERRORS + (ValueError,) as e:
            raise ConnectionLost("cannot open serial line %s: %s" % (port, e))

    def close(self):
        try:
            self.port.close()
        except LINE_ERRORS:
            pass

    def write(self, command):
        try:
            self.port.write((command + self.TERMINATOR).encode("ascii"))
        except LINE_ERRORS as e:
            raise ConnectionLost("serial line %s dropped while sending '%s': %s" % (self.port_name, command, e))


class Esp301Line(SerialLine):
    """One ESP301 serial connection: CR-terminated commands, query with a read timeout."""

    def query(self, command):
        try:
            self.port.reset_input_buffer()  # discard late answers (e.g. after a silent spell)
            self.port.write((command + self.TERMINATOR).encode("ascii"))
            reply = self.port.read_until(b"\n")
        except LINE_ERRORS as e:
            raise ConnectionLost("serial line %s dropped during '%s': %s" % (self.port_name, command, e))
        if not reply.endswith(b"\n"):
            raise ConnectionLost("controller on %s did not answer '%s' within %.2f s (silent or unplugged)"
                                 % (self.port_name, command, self.timeout))
        return reply.decode("ascii", "replace").strip()

    def query_float(self, command):
        reply = self.query(command)
        try:
            value = float(reply)
        except ValueError:
            raise BackendError("controller answered %r to '%s', expected a number" % (reply, command))
        if not math.isfinite(value):
            raise BackendError("controller answered %r to '%s', expected a finite number" % (reply, command))
        return value

    def read_error(self):
        """Pop the oldest error: (code, text); code 0 means none."""
        reply = self.query("TB?")
        parts = [p.strip() for p in reply.split(",", 2)]
        try:
            code = int(parts[0])
        except ValueError:
            raise BackendError("controller answered %r to 'TB?', expected 'code, timestamp, message'" % reply)
        text = parts[2] if len(parts) == 3 and parts[2] else describe_error(code)
        return code, text


class Esp301Backend(Backend):
    """Two turntable joints on two axes of an ESP301-style controller."""

    kind = "serial"

    def __init__(self, limits, clock, serial_cfg, line_factory=Esp301Line):
        Backend.__init__(self, limits, clock)
        self.cfg = serial_cfg
        self.axes = (serial_cfg["outer_axis"], serial_cfg["inner_axis"])
        self.line = None
        self.version = ""
        self.faults = []          # controller errors seen while polling, for the node to act on
        self._line_factory = line_factory
        self._last_error_poll = -float("inf")
        self._velocity = [None, None]  # the VA text each axis holds (set on connect and by moves); None: unknown

    # -- connection -------------------------------------------------------------------------
    @property
    def connected(self):
        return self.line is not None

    def connect(self):
        self.close()
        line = self._line_factory(self.cfg["port"], self.cfg["baud"], self.cfg["read_timeout_s"])
        try:
            self.version = line.query("VE?")
            stale = []
            for _ in range(16):   # drain errors left from before this connection
                code, text = line.read_error()
                if code == 0:
                    break
                stale.append("%d (%s)" % (code, text))
            for axis, lim in zip(self.axes, self.limits):
                line.write("%dST" % axis)  # whatever it was doing: stop (lost-connection rule)
                line.write("%dMO" % axis)
                line.write("%dSL%.6f" % (axis, math.degrees(lim.min)))
                line.write("%dSR%.6f" % (axis, math.degrees(lim.max)))
                line.write("%dAC%.6f" % (axis, math.degrees(lim.acceleration)))
                line.write("%dAG%.6f" % (axis, math.degrees(lim.acceleration)))
                line.write("%dVA%.6f" % (axis, math.degrees(lim.max_velocity)))
                self._check(line, "configuring axis %d" % axis)
                va = line.query_float("%dVA?" % axis)
                if va > math.degrees(lim.max_velocity) * (1 + 1e-6) or va <= 0:
                    raise BackendError("axis %d reports velocity %.6f deg/s after '%dVA', above the maximum %.6f"
                                       % (axis, va, axis, math.degrees(lim.max_velocity)))
        except BackendError:
            line.close()
            raise
        self.line = line
        self.stale_errors = stale
        self._velocity = ["%.6f" % math.degrees(lim.max_velocity) for lim in self.limits]

    def close(self):
        if self.line is not None:
            self.line.close()
            self.line = None

    def _require(self):
        if self.line is None:
            raise ConnectionLost("not connected to the controller on %s" % self.cfg["port"])
        return self.line

    def _guard(self, fn):
        """Run fn(line); a dropped line closes the connection before the error goes up."""
        line = self._require()
        try:
            return fn(line)
        except ConnectionLost:
            self.close()
            raise

    @staticmethod
    def _check(line, context):
        code, text = line.read_error()
        if code != 0:
            raise Esp301Error(code, text, context)

    def hardware_id(self):
        return "ESP301 %s on %s" % (self.version or "(not identified)", self.cfg["port"])

    def status(self):
        return {"port": self.cfg["port"], "controller": self.version or "-",
                "axes (outer, inner)": "%d, %d" % self.axes}

    # -- motion -----------------------------------------------------------------------------
    def sample(self):
        def read(line):
            stamp = self.clock()
            pos = [math.radians(line.query_float("%dTP?" % a)) for a in self.axes]
            vel = [math.radians(line.query_float("%dTV?" % a)) for a in self.axes]
            done = all(line.query("%dMD?" % a) == "1" for a in self.axes)
            if stamp - self._last_error_poll >= self.cfg["error_poll_period_s"]:
                self._last_error_poll = stamp
                code, text = line.read_error()
                if code != 0:
                    self.faults.append("ESP301 error %d (%s) reported while polling" % (code, text))
            return Sample(stamp, pos[0], pos[1], vel[0], vel[1], done, None, None, None, None)
        return self._guard(read)

    def _move(self, outer, inner, velocities):
        def go(line):
            speeds = ["%.6f" % math.degrees(v) for v in velocities]
            changed = [(k, a) for k, a in enumerate(self.axes) if speeds[k] != self._velocity[k]]
            if changed:
                commands = ["%dVA%s" % (a, speeds[k]) for k, a in changed]
                for (k, _), c in zip(changed, commands):
                    self._velocity[k] = None   # unknown until confirmed
                    line.write(c)
                self._check(line, "'%s'" % "', '".join(commands))
                for k, a in changed:
                    va = line.query_float("%dVA?" % a)
                    if abs(va - float(speeds[k])) > 1e-6 * max(1.0, abs(va)):
                        raise BackendError("axis %d reports velocity %.6f deg/s after '%dVA%s'; no motion"
                                           % (a, va, a, speeds[k]))
                    self._velocity[k] = speeds[k]
            commands = ["%dPA%.6f" % (a, math.degrees(q)) for a, q in zip(self.axes, (outer, inner))]
            for c in commands:
                line.write(c)
            try:
                self._check(line, "'%s'" % "', '".join(commands))
            except Esp301Error:
                for a in self.axes:
                    line.write("%dST" % a)
                raise
        self._guard(go)

    def stop(self):
        def halt(line):
            for a in self.axes:
                line.write("%dST" % a)
        self._guard(halt)

    def take_faults(self):
        faults, self.faults = self.faults, []
        return faults
