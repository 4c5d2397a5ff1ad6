"""pytest fixtures: one roscore per test session and a rospy client node in this process."""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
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
