"""Launch-free test harness: a real roscore on a free port and nodes started as processes.

Used by the pytest suites under test/. No roslaunch: each node is a plain process with the
master's URI in its environment; its output goes to a log file that a failing test prints.
"""
import os
import shutil
import subprocess
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


# The roscore on a free port and the processes: one copy, shared with the entry points
# (scripts/sim_rig.py, scripts/real_rig.py), installed by the rig_bringup package.
try:
    from rig_bringup.processes import Process, RosMaster, free_port, ros_env  # noqa: E402,F401
except ImportError as e:  # not a skip: the suites cannot run without the built workspace
    raise ImportError("%s: build the workspace (scripts/setup.sh) and source scripts/env.sh" % e) from e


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
