"""The pseudo-terminal line shared by the controller emulators (ROS-free, for tests).

A subclass implements the protocol (``_handle_line(text)``, called for every line received, with
the emulator's lock held by the subclass as it needs) and sets ``TERMINATOR``, the end of its reply
lines. The base owns the pty pair and publishes the slave device under a stable symlink
(``link``), the way udev names a USB serial adapter, so a client can reopen the same path after
the line drops; it also implements the faults every emulator shares (``drop``, ``silent``) and
the control socket (``serve_control`` / ``send_control``).
"""
import errno
import json
import os
import re
import select
import socket
import threading
import time
import tty


class PtyEmulator:
    TERMINATOR = "\r\n"
    NAME = "emulator"

    def __init__(self, link, clock=time.monotonic):
        """Subclasses set up their own state first, then call this (it starts the line thread)."""
        self.link = link
        self.clock = clock
        self.silent = False
        if not hasattr(self, "lock"):
            self.lock = threading.RLock()
        self._drop_request = None
        self._stop = threading.Event()
        self.master = self.slave = None
        self.connected = threading.Event()
        self._open()
        self.thread = threading.Thread(target=self._run, name=self.NAME, daemon=True)
        self.thread.start()

    # -- the line ---------------------------------------------------------------------------
    def _open(self):
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        tmp = self.link + ".tmp"
        if os.path.lexists(tmp):
            os.unlink(tmp)
        os.symlink(os.ttyname(self.slave), tmp)
        os.replace(tmp, self.link)
        self.connected.set()

    def _close_line(self):
        self.connected.clear()
        if os.path.lexists(self.link):
            os.unlink(self.link)
        for fd in (self.master, self.slave):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self.master = self.slave = None

    def drop(self, seconds):
        """Unplug the line now and plug it back in after ``seconds``."""
        with self.lock:
            self._drop_request = seconds
        # wait until the run loop has unplugged it, so a caller can rely on it
        deadline = time.monotonic() + 2.0
        while self.connected.is_set() and time.monotonic() < deadline:
            time.sleep(0.005)

    def close(self):
        self._stop.set()
        self.thread.join(2.0)
        self._close_line()

    def _run(self):
        buf = b""
        while not self._stop.is_set():
            with self.lock:
                drop, self._drop_request = self._drop_request, None
            if drop is not None:
                self._close_line()
                buf = b""
                if self._stop.wait(drop):
                    return
                self._open()
                continue
            try:
                ready, _, _ = select.select([self.master], [], [], 0.02)
            except (OSError, ValueError):
                continue
            if not ready:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError as e:
                if e.errno in (errno.EAGAIN, errno.EIO):
                    time.sleep(0.005)
                    continue
                raise
            buf += data
            while True:
                m = re.search(rb"[\r\n]", buf)
                if not m:
                    break
                line, buf = buf[:m.start()], buf[m.end():]
                text = line.decode("ascii", "replace").strip()
                if text:
                    self._handle_line(text)

    def _reply(self, text):
        if self.silent or self.master is None:
            return
        try:
            os.write(self.master, (text + self.TERMINATOR).encode("ascii"))
        except OSError:
            pass  # nobody reads the line: a real controller's output would be lost too

    def _handle_line(self, text):
        raise NotImplementedError

    def set_silent(self, on):
        with self.lock:
            self.silent = bool(on)

    # -- the control socket (serve_control): the faults every emulator has, then its own --------
    def extra_controls(self):
        """{command: handler(args) -> reply line or None ("ok")}: a subclass's own control commands."""
        return {}

    def control(self, line):
        """Execute one control-socket line; returns the reply line. Every emulator takes drop SECONDS,
        silent on|off, never_settle on|off, error CODE [COUNT], state, commands [FROM] (its
        set_never_settle, inject_error, state() and commands list); extra_controls() adds the rest."""
        words = line.split()
        if not words:
            return "error empty command"
        cmd, args = words[0], words[1:]
        handlers = {
            "drop": lambda a: self.drop(float(a[0])),
            "silent": lambda a: self.set_silent(a[0] == "on"),
            "never_settle": lambda a: self.set_never_settle(a[0] == "on"),
            "error": lambda a: self.inject_error(int(a[0]), int(a[1]) if len(a) > 1 else 1),
            "state": lambda a: "ok " + json.dumps(self.state()),
            "commands": self._commands_since,
        }
        handlers.update(self.extra_controls())
        if cmd not in handlers:
            return "error unknown command %r" % cmd
        try:
            return handlers[cmd](args) or "ok"
        except (IndexError, ValueError, KeyError) as e:
            return "error %s" % e

    def _commands_since(self, args):
        with self.lock:
            return "ok " + json.dumps(self.commands[int(args[0]) if args else 0:])


def serve_control(emulator, path, stop_event):
    """Serve control lines on a UNIX stream socket at ``path`` until stop_event is set."""
    if os.path.lexists(path):
        os.unlink(path)
    srv = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    srv.bind(path)
    srv.listen(4)
    srv.settimeout(0.1)
    try:
        while not stop_event.is_set():
            try:
                conn, _ = srv.accept()
            except socket.timeout:
                continue
            with conn:
                conn.settimeout(2.0)
                data = b""
                try:
                    while not data.endswith(b"\n"):
                        chunk = conn.recv(1024)
                        if not chunk:
                            break
                        data += chunk
                    reply = emulator.control(data.decode("utf-8", "replace").strip())
                    conn.sendall((reply + "\n").encode("utf-8"))
                except OSError:
                    pass
    finally:
        srv.close()
        if os.path.lexists(path):
            os.unlink(path)


def send_control(path, line, timeout=5.0):
    """Client side of the control socket: send one line, return the reply line."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(timeout)
        s.connect(path)
        s.sendall((line + "\n").encode("utf-8"))
        data = b""
        while not data.endswith(b"\n"):
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    return data.decode("utf-8").strip()
