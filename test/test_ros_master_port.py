"""rig_bringup's RosMaster (sim_rig's, the tests'): the free port it picks can be taken by another
process before roscore binds it (seen in CI: a node's XML-RPC server answered on it, "getSystemState
is not supported", and the main job died). It tries another port then, and says what it tried when
none works. Needs roscore (Debian's ros-core)."""
import threading
import xmlrpc.server

import pytest

import harness  # noqa: F401  (puts the installed rig_bringup on the path)
from rig_bringup import processes


def a_non_master_server():
    """An XML-RPC server that is not a ROS master (as a node's slave API), on a free port."""
    srv = xmlrpc.server.SimpleXMLRPCServer(("127.0.0.1", 0), logRequests=False, allow_none=True)
    srv.register_function(lambda *a: [1, "", 0], "getPid")
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    return srv


def test_a_taken_port_is_left_for_another(monkeypatch):
    srv = a_non_master_server()
    taken = [srv.server_address[1]]
    real = processes.free_port

    def free_port(host="127.0.0.1"):
        return taken.pop(0) if taken else real(host)

    monkeypatch.setattr(processes, "free_port", free_port)
    master = processes.RosMaster(timeout=20.0)
    try:
        assert master.port != srv.server_address[1]
        assert processes.wait_for_master(master.uri, 5.0)
    finally:
        master.proc.stop()
        srv.shutdown()


def test_a_non_master_on_the_port_is_named():
    srv = a_non_master_server()
    try:
        with pytest.raises(processes.PortTaken, match="not a ROS master"):
            processes.wait_for_master("http://127.0.0.1:%d" % srv.server_address[1], 5.0)
    finally:
        srv.shutdown()
