"""Launch-free test harness: a real roscore on a free port and nodes started as processes.

Used by the pytest suites under test/. No roslaunch: each node is a plain process with the
master's URI in its environment; its output goes to a log file that a failing test prints.
"""
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import xmlrpc.client

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def ros_env(master_uri, extra=None):
    env = dict(os.environ)
    env["PATH"] = "/usr/bin:/bin:/usr/sbin:/sbin:" + env.get("PATH", "")
    env["ROS_MASTER_URI"] = master_uri
    env["ROS_IP"] = "127.0.0.1"
    env.pop("ROS_HOSTNAME", None)
    env["PYTHONUNBUFFERED"] = "1"
    if extra:
        env.update(extra)
    return env


def offline_env(extra=None):
    """The environment of a tool run without a ROS master: /usr/bin first (Debian's ROS Python), no
    ROS_MASTER_URI (nothing offline may need one), unbuffered Python output; `extra` on top."""
    env = dict(os.environ)
    env["PATH"] = "/usr/bin:/bin:/usr/sbin:/sbin:" + env.get("PATH", "")
    env.pop("ROS_MASTER_URI", None)
    env["PYTHONUNBUFFERED"] = "1"
    if extra:
        env.update(extra)
    return env


def run_offline(cmd, timeout, merge=False, extra_env=None, cwd=None):
    """Runs `cmd` (its parts str()-ed) in offline_env(extra_env): (returncode, stdout, stderr) as
    text, or with merge=True (returncode, stdout and stderr interleaved)."""
    p = subprocess.run([str(c) for c in cmd], env=offline_env(extra_env), stdout=subprocess.PIPE,
                       stderr=subprocess.STDOUT if merge else subprocess.PIPE, timeout=timeout, cwd=cwd)
    out = p.stdout.decode("utf-8", "replace")
    if merge:
        return p.returncode, out
    return p.returncode, out, p.stderr.decode("utf-8", "replace")


class Process:
    """A child process with its output in a log file; stop() interrupts, then kills."""

    def __init__(self, name, cmd, env, cwd=None):
        self.name = name
        self.log_path = os.path.join(tempfile.gettempdir(), "tc_test_%s_%d.log" % (name, os.getpid()))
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

    def stop(self, timeout=10.0, sig=signal.SIGINT):
        if self.alive():
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        self._log.close()
        return self.proc.returncode

    def kill(self):
        return self.stop(timeout=2.0, sig=signal.SIGKILL)


class RosMaster:
    """roscore on a free loopback port, with its own ROS_HOME."""

    def __init__(self):
        self.port = free_port()
        self.uri = "http://127.0.0.1:%d" % self.port
        self.home = tempfile.mkdtemp(prefix="tc_roshome_")
        self.env = ros_env(self.uri, {"ROS_HOME": self.home, "ROS_LOG_DIR": os.path.join(self.home, "log")})
        self.proc = Process("roscore_%d" % self.port, ["roscore", "-p", str(self.port)], self.env)
        self.started = []  # every process start() made: shutdown() stops those a test left running
        deadline = time.time() + 30.0
        while time.time() < deadline:
            try:
                xmlrpc.client.ServerProxy(self.uri).getSystemState("/harness")
                return
            except OSError:
                time.sleep(0.2)
        raise RuntimeError("roscore did not come up on port %d:\n%s" % (self.port, self.proc.output()))

    def start(self, name, cmd, extra_env=None, cwd=None):
        env = dict(self.env)
        if extra_env:
            env.update(extra_env)
        p = Process(name, cmd, env, cwd)
        self.started.append(p)
        return p

    def rosrun(self, name, package, executable, *args, extra_env=None):
        return self.start(name, ["rosrun", package, executable] + list(args), extra_env)

    def shutdown(self):
        # A node a test did not stop (an assertion failed first, or it relied on the master's end)
        # would outlive the master and keep a core busy after the suite.
        for p in reversed(self.started):
            if p.alive():
                p.stop(timeout=5.0)
        self.proc.stop()


def wait_for(predicate, timeout, what, period=0.05):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if predicate():
            return
        time.sleep(period)
    raise AssertionError("timed out after %.1f s waiting for %s" % (timeout, what))


def require_built(*packages):
    """Fails (never skips) when a package is not built and sourced: a missing build product must not
    let a broken build report green."""
    missing = [p for p in packages
               if subprocess.run(["rospack", "find", p], capture_output=True).returncode != 0]
    if missing:
        import pytest
        pytest.fail("build product missing: package(s) %s not in the sourced workspace (build with "
                    "scripts/setup.sh, then source scripts/env.sh)" % ", ".join(missing), pytrace=False)


def require_programs(*programs):
    """Fails (never skips) when a program of scripts/debian-packages.txt is not installed."""
    missing = [p for p in programs if shutil.which(p) is None]
    if missing:
        import pytest
        pytest.fail("missing program(s) %s: they come from scripts/debian-packages.txt (scripts/setup.sh "
                    "installs them)" % ", ".join(missing), pytrace=False)


def paper_poses():
    """The paper plan's poses (sequencer dry run) as plan-file entries, per camera in plan order."""
    from sweep_planner.planning import make_plan
    from sweep_planner.rig import load_rig
    import math
    plan = make_plan(load_rig(os.path.join(ROOT, "config", "rig_nominal.yaml")), "paper")
    return [{"segment": p.segment, "camera": p.camera, "outer_deg": round(math.degrees(p.outer), 6),
             "inner_deg": round(math.degrees(p.inner), 6)} for p in plan.poses()]


def small_plan_file(path):
    """A plan file of 3x3 of the paper's 4x4 poses per camera (18 poses): a short sweep that still
    constrains every camera (the grid corners and centre of each camera's block)."""
    by_cam = {}
    for p in paper_poses():
        by_cam.setdefault(p["camera"], []).append(p)
    poses = []
    for cam, ps in sorted(by_cam.items()):
        outers = sorted(set(p["outer_deg"] for p in ps))
        inners = sorted(set(p["inner_deg"] for p in ps))
        keep_o, keep_i = {outers[0], outers[1], outers[-1]}, {inners[0], inners[2], inners[-1]}
        poses += [p for p in ps if p["outer_deg"] in keep_o and p["inner_deg"] in keep_i]
    import yaml
    with open(path, "w") as f:
        yaml.safe_dump({"poses": poses}, f)
    return poses
