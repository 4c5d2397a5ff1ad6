"""The console progress of the Python tools (the sequencer's bar, the report's steps), on the core's
rule (ProgressThrottle, turntable_calibration_core/progress.h, as the C++ tools' ProgressBar): on a
terminal one line redrawn in place; elsewhere (a pipe, a log file) a line when a stage starts, at
most one per 5 s after 10 % more progress, and the final line always.

    line = ProgressLine(sys.stderr)
    line.show(done, total, "report [####] 3/11 rig sketch")   # printed when the rule says so
    line.say("a message")                                      # always; ends a redrawn line first
    line.stage()                                               # a new stage: its first update is shown
"""
import sys
import time

from ._core import ProgressThrottle


class ProgressLine:
    def __init__(self, stream=None, terminal=None):
        self.stream = stream or sys.stdout
        if terminal is None:
            terminal = bool(getattr(self.stream, "isatty", lambda: False)())
        self.terminal = terminal
        self._shown = False  # a redrawn line without its newline yet
        self.stage()

    def stage(self):
        self._throttle = ProgressThrottle(self.terminal)
        self._t0 = time.monotonic()

    def show(self, done, total, line, seconds=None):
        """Prints `line` as the progress `done` of `total` when the rule says so; returns whether it did.
        `seconds`: since the stage began (default: since stage())."""
        s = time.monotonic() - self._t0 if seconds is None else float(seconds)
        if not self._throttle.due(int(max(0, done)), int(max(0, total)), s):
            return False
        if self.terminal:
            self.stream.write("\r\033[K" + line)
            self._shown = True
            if done >= total:
                self.stream.write("\n")
                self._shown = False
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
        return True

    def say(self, text):
        if self._shown:
            self.stream.write("\n")
            self._shown = False
        self.stream.write(text + "\n")
        self.stream.flush()
