"""A roscore on a free port and the nodes as plain processes, launch-free.

    free_port()                      a free TCP port on the loopback
    ros_env(master_uri, extra, ip)   the environment of a node: /usr/bin first on PATH, the master's
                                     URI, ROS_IP, unbuffered Python
    Process(name, cmd, env, ...)     a child in its own session, its output in a log file;
                                     output(), tail(n), stop() (SIGINT, then SIGKILL), kill()
    RosMaster(host, home, log_dir)   roscore on a free port with its own ROS_HOME; start() and
                                     rosrun() start processes against it, shutdown() stops them all

The one copy, used by the entry points (scripts/sim_rig.py, scripts/real_rig.py) and the test
harness (test/harness.py).
"""
import os
import signal
import socket
import subprocess
import tempfile
import time
import xmlrpc.client


def free_port(host="127.0.0.1"):
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def ros_env(master_uri, extra=None, ip="127.0.0.1"):
    """os.environ for a node of the master at master_uri: /usr/bin first on PATH (Debian's ROS
    Python; a pyenv python cannot import rospy), ROS_IP = ip, no ROS_HOSTNAME, unbuffered Python."""
    env = dict(os.environ)
    env["PATH"] = "/usr/bin:/bin:/usr/sbin:/sbin:" + env.get("PATH", "")
    env["ROS_MASTER_URI"] = master_uri
    env["ROS_IP"] = ip
    env.pop("ROS_HOSTNAME", None)
    env["PYTHONUNBUFFERED"] = "1"
    if extra:
        env.update(extra)
    return env


class _Transport(xmlrpc.client.Transport):
    """An XML-RPC transport whose connections time out (a socket that accepts and never answers
    must not hang the wait)."""

    def __init__(self, timeout):
        super().__init__()
        self._timeout = timeout

    def make_connection(self, host):
        conn = super().make_connection(host)
        conn.timeout = self._timeout
        return conn


class PortTaken(RuntimeError):
    """Another XML-RPC server (a ROS node, not a master) answers on the master's port."""


def wait_for_master(uri, timeout=30.0, alive=None):
    """Waits until the master at uri answers; False after timeout s, or as soon as `alive()` (the
    roscore process, when given) says it has ended. Raises PortTaken when a server that is not a
    master answers there (the free port was taken by another process before roscore bound it)."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            xmlrpc.client.ServerProxy(uri, transport=_Transport(2.0)).getSystemState("/rig_bringup")
            return True
        except xmlrpc.client.Fault as e:
            raise PortTaken("%s answers, but is not a ROS master (%s)" % (uri, e.faultString))
        except OSError:
            if alive is not None and not alive():
                return False
            time.sleep(0.2)
    return False


class Process:
    """A child process in its own session with its output in a log file (log_path, or a file named
    after it in the temporary folder); stop() interrupts its process group, then kills it."""

    def __init__(self, name, cmd, env, cwd=None, log_path=None):
        self.name = name
        self.log_path = log_path or os.path.join(tempfile.gettempdir(), "tc_test_%s_%d.log" % (name, os.getpid()))
        self._log = open(self.log_path, "wb")
        self.proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=self._log,
                                     stderr=subprocess.STDOUT, start_new_session=True)

    def alive(self):
        return self.proc.poll() is None

    def output(self):
        if not self._log.closed:
            self._log.flush()
        with open(self.log_path, "rb") as f:
            return f.read().decode("utf-8", "replace")

    def tail(self, n=30):
        try:
            return "\n".join(self.output().splitlines()[-n:])
        except OSError:
            return ""

    def stop(self, timeout=10.0, sig=signal.SIGINT):
        if self.alive():
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.proc.wait(5)
        self._log.close()
        return self.proc.returncode

    def kill(self):
        return self.stop(timeout=2.0, sig=signal.SIGKILL)


class RosMaster:
    """roscore on a free port of `host` with its own ROS_HOME (`home`, or a new temporary folder);
    the processes it starts log to `log_dir`/<name>.log (or the temporary folder)."""

    def __init__(self, host="127.0.0.1", home=None, log_dir=None, timeout=30.0, attempts=3):
        self.home = home or tempfile.mkdtemp(prefix="tc_roshome_")
        self.log_dir = log_dir
        self.started = []  # every process start() made: shutdown() stops those still running
        # The free port can be taken by another process (a node's XML-RPC server) before roscore
        # binds it: then roscore exits or another server answers there; another port is tried.
        tried = []
        for attempt in range(attempts):
            self.port = free_port(host)
            self.uri = "http://%s:%d" % (host, self.port)
            self.env = ros_env(self.uri, {"ROS_HOME": self.home, "ROS_LOG_DIR": os.path.join(self.home, "log")},
                               ip=host)
            self.proc = self._process("roscore" if log_dir else "roscore_%d" % self.port,
                                      ["roscore", "-p", str(self.port)], self.env, None)
            try:
                # (roscore does not exit when its port is taken: it says so and waits for a master)
                up = lambda: self.proc.alive() and "Address already in use" not in self.proc.output()
                if wait_for_master(self.uri, timeout, alive=up):
                    return
                why = "roscore ended or its port is in use" if not up() else "no answer within %g s" % timeout
            except PortTaken as e:
                why = str(e)
            out = self.proc.output()
            self.proc.stop()
            tried.append("port %d: %s" % (self.port, why))
            if "Address already in use" not in out and "not a ROS master" not in why:
                break  # not the port: trying another would not help
        raise RuntimeError("roscore did not come up (%s):\n%s" % ("; ".join(tried), out))

    def _process(self, name, cmd, env, cwd):
        log_path = os.path.join(self.log_dir, name + ".log") if self.log_dir else None
        return Process(name, cmd, env, cwd, log_path)

    def start(self, name, cmd, extra_env=None, cwd=None):
        env = dict(self.env)
        if extra_env:
            env.update(extra_env)
        p = self._process(name, cmd, env, cwd)
        self.started.append(p)
        return p

    def rosrun(self, name, package, executable, *args, extra_env=None):
        return self.start(name, ["rosrun", package, executable] + list(args), extra_env)

    def shutdown(self):
        # A node left running (an assertion failed first, or it relied on the master's end) would
        # outlive the master and keep a core busy.
        for p in reversed(self.started):
            if p.alive():
                p.stop(timeout=5.0)
        self.proc.stop()
