"""rig_markers alone (issue 7), with a real roscore: the frusta are built from the intrinsics (their
far corners project back onto the image corners), every marker is in the right frame, the static
transforms equal calibration.yaml's T_platform_camera, a changed calibration.yaml is reloaded, a
broken one keeps the last markers, and a missing parameter stops the node with its name.
"""
import math
import os
import threading

import numpy as np
import pytest
import yaml

import calibration_fixture
import harness

from turntable_calibration_files import ResultFolder


def oracle_project_plumb_bob(K, dist, X_C):
    """Independent oracle: OpenCV's projectPoints with identity extrinsics."""
    import cv2
    uv, _ = cv2.projectPoints(np.asarray(X_C, float).reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                              np.asarray(K, float), np.asarray(dist, float))
    return uv.reshape(-1, 2)


def oracle_platform_pose(outer, inner, non_orthogonality, axis_offset, outer_scale, inner_scale):
    """Independent oracle: DESIGN.md §2 written out, RotY(outer') . [RotZ(g) | (0, 0, d)] . RotX(inner')."""
    b, a, g = outer * (1 + outer_scale), inner * (1 + inner_scale), non_orthogonality
    Ry, E, Rx = np.eye(4), np.eye(4), np.eye(4)
    Ry[:3, :3] = [[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]]
    E[:3, :3] = [[math.cos(g), -math.sin(g), 0], [math.sin(g), math.cos(g), 0], [0, 0, 1]]
    E[2, 3] = axis_offset
    Rx[:3, :3] = [[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]]
    return Ry @ E @ Rx


@pytest.fixture(scope="module")
def result_dir(tmp_path_factory):
    try:
        return calibration_fixture.make_result_folder(str(tmp_path_factory.mktemp("markers")), outliers=())
    except FileNotFoundError as e:
        pytest.fail("build product missing: %s" % e, pytrace=False)


class Latest:
    def __init__(self, rospy, topic, msg_type):
        self.msgs, self.lock = [], threading.Lock()
        self.sub = rospy.Subscriber(topic, msg_type, self._cb, queue_size=10)

    def _cb(self, m):
        with self.lock:
            self.msgs.append(m)

    def all(self):
        with self.lock:
            return list(self.msgs)


def quat_to_R(q):
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_markers_tf_and_reload(rospy_client, nodes, result_dir, tmp_path):
    import shutil
    from tf2_msgs.msg import TFMessage
    from visualization_msgs.msg import Marker, MarkerArray
    rospy = rospy_client
    folder = str(tmp_path / "result")
    shutil.copytree(result_dir, folder)
    result = ResultFolder(folder)
    arrays = Latest(rospy, "/calibration/rig_markers", MarkerArray)
    statics = Latest(rospy, "/tf_static", TFMessage)
    proc = nodes.rosrun("rig_markers", "calibration_report", "rig_markers", "_calibration:=%s/calibration.yaml" % folder,
                        "_publish_tf:=true", "_frustum_depth:=0.2", "_rate:=5")
    harness.wait_for(lambda: arrays.all() and statics.all() or not proc.alive(), 30.0, "markers and /tf_static")
    assert proc.alive(), proc.output()
    arr = arrays.all()[-1]
    by_key = {(m.ns, m.id): m for m in arr.markers}
    assert {k for k in by_key} == {("frusta", 0), ("frusta", 1), ("camera_labels", 0), ("camera_labels", 1),
                                   ("board", 0), ("board", 1)}
    for i, cam in enumerate(result.cameras):
        m = by_key[("frusta", i)]
        assert m.header.frame_id == cam.name and m.type == Marker.LINE_LIST
        assert m.header.stamp.to_sec() == 0.0  # drawn at the latest tf: follows the turntable
        P = np.array([[p.x, p.y, p.z] for p in m.points])
        assert len(P) % 2 == 0
        # The first 4 segments run from the apex to the far corners, in image order TL TR BR BL.
        apex, far = P[0:8:2], P[1:8:2]
        np.testing.assert_allclose(apex, 0.0)
        np.testing.assert_allclose(far[:, 2], 0.2)
        uv = oracle_project_plumb_bob(cam.K, cam.dist, far)
        corners = np.array([[0, 0], [cam.width - 1, 0], [cam.width - 1, cam.height - 1], [0, cam.height - 1]])
        np.testing.assert_allclose(uv, corners, atol=1e-3)
        # The border is the image border: every far point projects onto it.
        border = oracle_project_plumb_bob(cam.K, cam.dist, P[P[:, 2] > 0.1])
        on_edge = (np.minimum(np.abs(border[:, 0]), np.abs(border[:, 0] - (cam.width - 1))) < 1e-3) | \
                  (np.minimum(np.abs(border[:, 1]), np.abs(border[:, 1] - (cam.height - 1))) < 1e-3)
        assert on_edge.all()
        assert by_key[("camera_labels", i)].text == cam.name
    board = by_key[("board", 0)]
    assert board.header.frame_id == "turntable_base" and board.type == Marker.TRIANGLE_LIST
    b = result.boards[0]
    assert len(board.points) == 6 * (b.cols + 1) * (b.rows + 1) == len(board.colors)
    np.testing.assert_allclose([board.pose.position.x, board.pose.position.y, board.pose.position.z],
                               b.T_base_board[:3, 3])
    np.testing.assert_allclose(quat_to_R(board.pose.orientation), b.T_base_board[:3, :3], atol=1e-9)
    # /tf_static turntable_platform -> camN = T_platform_camera
    tfs = {t.child_frame_id: t for msg in statics.all() for t in msg.transforms}
    for cam in result.cameras:
        t = tfs[cam.name]
        assert t.header.frame_id == "turntable_platform"
        tr = t.transform.translation
        np.testing.assert_allclose([tr.x, tr.y, tr.z], cam.T_platform_camera[:3, 3])
        np.testing.assert_allclose(quat_to_R(t.transform.rotation), cam.T_platform_camera[:3, :3], atol=1e-9)

    # The node sends every array once more a second later (for an rviz that got it before its frames):
    # that repeat is the same array, and it must be in before counting what the reloads publish.
    harness.wait_for(lambda: len(arrays.all()) >= 2, 5.0, "the markers once more a second later")
    assert arrays.all()[1].markers == arr.markers

    # A broken file: logged, the last markers stay (nothing new published).
    calib = os.path.join(folder, "calibration.yaml")
    with open(calib) as f:
        good = yaml.safe_load(f)
    n = len(arrays.all())
    with open(calib, "w") as f:
        f.write("cameras: [not, a, mapping\n")
    harness.wait_for(lambda: "keeping the last markers" in proc.output(), 10.0, "the warning about the bad file")
    assert len(arrays.all()) == n

    # A new result with one camera: cam1's markers are deleted, cam0's replaced.
    del good["cameras"]["cam1"]
    good["cameras"]["cam0"]["camera_matrix"][0] *= 2.0  # a longer focal length: a narrower frustum
    with open(calib + ".tmp", "w") as f:
        yaml.safe_dump(good, f)
    os.replace(calib + ".tmp", calib)
    harness.wait_for(lambda: len(arrays.all()) > n, 10.0, "markers after the reload")
    arr = arrays.all()[-1]
    deleted = {(m.ns, m.id) for m in arr.markers if m.action == Marker.DELETE}
    assert deleted == {("frusta", 1), ("camera_labels", 1)}
    f0 = [m for m in arr.markers if (m.ns, m.id) == ("frusta", 0) and m.action == Marker.ADD][0]
    width_new = f0.points[3].x - f0.points[1].x  # TR.x - TL.x at the far plane
    old = [m for m in arrays.all()[0].markers if (m.ns, m.id) == ("frusta", 0)][0]
    width_old = old.points[3].x - old.points[1].x
    assert 0.4 < width_new / width_old < 0.6
    assert proc.alive()


def test_missing_calibration_parameter_stops_the_node(nodes):
    # (its own node name: private parameters of an earlier /rig_markers stay on the parameter server)
    proc = nodes.rosrun("rig_markers_bad", "calibration_report", "rig_markers", "__name:=rig_markers_bad")
    harness.wait_for(lambda: not proc.alive(), 20.0, "rig_markers to exit")
    assert proc.proc.returncode == 2
    assert "parameter ~calibration (/rig_markers_bad/calibration) is required" in proc.output()


def test_offline_turntable_pose(rospy_client, nodes, result_dir):
    from tf2_msgs.msg import TFMessage
    rospy = rospy_client
    statics = Latest(rospy, "/tf_static", TFMessage)
    proc = nodes.rosrun("rig_markers_offline", "calibration_report", "rig_markers", "__name:=rig_markers_offline",
                        "_calibration:=%s" % result_dir, "_publish_tf:=true", "_turntable_pose_deg:=[10.0, -5.0]")

    def base_tf():
        for msg in statics.all():
            for t in msg.transforms:
                if t.child_frame_id == "turntable_platform":
                    return t
    harness.wait_for(lambda: base_tf() is not None or not proc.alive(), 30.0, "turntable_base -> turntable_platform")
    t = base_tf()
    assert t is not None, proc.output()
    assert t.header.frame_id == "turntable_base"
    result = ResultFolder(result_dir)
    kin = {k: result.turntable_value(k) for k in ("non_orthogonality", "axis_offset", "outer_scale", "inner_scale")}
    T = oracle_platform_pose(math.radians(10.0), math.radians(-5.0), **kin)
    np.testing.assert_allclose(quat_to_R(t.transform.rotation), T[:3, :3], atol=1e-9)
    tr = t.transform.translation
    np.testing.assert_allclose([tr.x, tr.y, tr.z], T[:3, 3], atol=1e-12)
    bad = nodes.rosrun("rig_markers_bad2", "calibration_report", "rig_markers", "__name:=rig_markers_bad2",
                       "_calibration:=%s" % result_dir, "_turntable_pose_deg:=[1.0]", "_publish_tf:=true")
    harness.wait_for(lambda: not bad.alive(), 20.0, "rig_markers to refuse [1.0]")
    assert bad.proc.returncode == 2 and "~turntable_pose_deg must be [outer, inner]" in bad.output()
