"""pytest fixtures: one roscore per test session and a rospy client node in this process.

The suites import the workspace's packages as installed (`source install/setup.bash`), never from
src/ or scripts/ by path; importable by name here are only this folder's helpers (harness,
calibration_fixture, sequencer_fakes, the suites' shared helpers). The comparison with the sim truth
is calibration_validation.sim_truth, the process helpers rig_bringup.processes (both installed)."""
import os
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import harness  # noqa: E402


@pytest.fixture(scope="session")
def ros_master():
    master = harness.RosMaster()
    os.environ.update({k: v for k, v in master.env.items() if k.startswith("ROS_")})
    yield master
    master.shutdown()


@pytest.fixture(scope="session")
def rospy_client(ros_master):
    import rospy
    rospy.init_node("pytest_client", anonymous=True, disable_signals=True)
    yield rospy
    rospy.signal_shutdown("tests done")


@pytest.fixture
def nodes(ros_master):
    """Start nodes with nodes.rosrun(...) / nodes.start(...); all are stopped after the test."""
    started = []

    class Starter:
        master = ros_master

        def start(self, name, cmd, extra_env=None):
            p = ros_master.start(name, cmd, extra_env)
            started.append(p)
            return p

        def rosrun(self, name, package, executable, *args, extra_env=None):
            p = ros_master.rosrun(name, package, executable, *args, extra_env=extra_env)
            started.append(p)
            return p

    yield Starter()
    for p in reversed(started):
        code = p.stop()
        if code not in (0, None, -2, -15, 130, 143, 1):
            print("node %s exited %s; log:\n%s" % (p.name, code, p.output()))
    _clear_parameters(ros_master)


# The master's own parameters; everything else a test's nodes set (their private `_name:=value`
# parameters, /use_sim_time) is removed after the test, so that no test runs with another's settings
# (a node started under the same name reads the parameters left on the server by the last one).
_MASTER_PARAMETERS = ("/rosdistro", "/rosversion", "/run_id", "/roslaunch")


def _clear_parameters(master):
    import rosgraph
    api = rosgraph.Master("/pytest_cleanup", master_uri=master.env["ROS_MASTER_URI"])
    for name in api.getParamNames():
        if not name.startswith(_MASTER_PARAMETERS):
            try:
                api.deleteParam(name)
            except rosgraph.masterapi.Error:
                pass


@pytest.fixture(scope="session")
def small_plan_main_job(tmp_path_factory):
    """The main job on one host (scripts/sim_rig.py, its own roscore) driving harness.small_plan_file's
    18 poses, run once per session: test_entry_point_plans checks the plan file's path through it, and
    the two-hosts test compares its own run of the same plan against this one-host result."""
    import subprocess
    base = tmp_path_factory.mktemp("small_plan_main_job")
    plan_file = str(base / "small_plan.yaml")
    poses = harness.small_plan_file(plan_file)
    out = str(base / "run")
    harness.require_built("capture_sequencer", "turntable_calibration", "turntable_driver", "rig_camera")
    proc = subprocess.run(["/usr/bin/python3", os.path.join(harness.ROOT, "scripts", "sim_rig.py"),
                           "--plan-file", plan_file, "--output", out],
                          env=harness.ros_env("http://127.0.0.1:1"), cwd="/", stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=300)
    return {"plan_file": plan_file, "poses": poses, "out": out, "returncode": proc.returncode,
            "stdout": proc.stdout}
