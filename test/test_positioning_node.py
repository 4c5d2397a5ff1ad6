"""Node tests of multicam_positioning's positioning_node (issue 6), with a real roscore.

Needs the workspace built and sourced. A static tf calibration (turntable_platform -> cam0, cam1)
is published by turntable_calibration's calibration_tf_publisher from a calibration.yaml written here; the
control-field observations (ids + pixels, sensor_msgs/PointCloud with an 'id' channel) are the
exact projections of a random control field for a known rig pose, plus a little noise.
"""
import math
import threading
import time

import numpy as np
import pytest
import turntable_calibration_py as tcp

import harness

CAMERAS = ["cam0", "cam1"]
K0 = dict(fx=1254.3, fy=1255.1, cx=963.2, cy=538.7, dist=[-0.41, 0.24, 0.0006, -0.0004, -0.05])
K1 = dict(fx=1256.8, fy=1256.1, cx=957.4, cy=542.0, dist=[-0.405, 0.236, -0.0005, 0.0007, -0.048])


def pose(t, roll=0.0, pitch=0.0, yaw=0.0):
    """4x4 from a translation and roll/pitch/yaw (rad), R = Rz(yaw)·Ry(pitch)·Rx(roll) (the core's)."""
    return tcp.poseFromRpy(np.asarray(t, dtype=float), roll, pitch, yaw)


# Calibration on the platform: cam0 a little off the platform origin, cam1 turned 31 deg about y.
T_P_C0 = pose([0.032, -0.018, 0.045], roll=0.01)
T_C0_C1 = pose([-0.088, -0.0005, -0.019], pitch=math.radians(31.0))
T_P_C1 = T_P_C0 @ T_C0_C1
# The true rig (cam0) pose in the world: looking along +y, image down = -z, a few degrees of yaw.
T_W_R = pose([0.3, -0.4, 1.5], roll=math.radians(-90.0), yaw=math.radians(5.0))


def oracle_quaternion_matrix(x, y, z, w):
    """Independent oracle: the rotation matrix of a unit quaternion, written out."""
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def calibration_yaml(path):
    lines = ["turntable_frame: turntable_platform", "cameras:"]
    for name, K, T in (("cam0", K0, T_P_C0), ("cam1", K1, T_P_C1)):
        lines += ["  %s:" % name, "    image_width: 1920", "    image_height: 1080",
                  "    camera_matrix: [%r, 0, %r, 0, %r, %r, 0, 0, 1]" % (K["fx"], K["cx"], K["fy"], K["cy"]),
                  "    distortion_model: plumb_bob",
                  "    distortion_coefficients: [%s]" % ", ".join(repr(d) for d in K["dist"]),
                  "    T_platform_camera: [%s]" % ", ".join(repr(float(v)) for v in T.reshape(-1))]
    path.write_text("\n".join(lines) + "\n")


def field(seed=4, n=300):
    rng = np.random.default_rng(seed)
    return rng.uniform([-2.5, 0.5, 0.0], [2.5, 5.0, 3.0], size=(n, 3))


def targets_yaml(path, pts):
    lines = ["frame_id: world", "control_points:", "  sigma_m: 0.0001", "  points:"]
    lines += ["    - [%d, %r, %r, %r]" % (i + 1, *map(float, p)) for i, p in enumerate(pts)]
    path.write_text("\n".join(lines) + "\n")


def project(pts, T_W_C, K, noise, rng):
    """Pixels and ids of the points the camera sees (in front, inside the image)."""
    import cv2
    T_C_W = np.linalg.inv(T_W_C)
    Xc = (T_C_W[:3, :3] @ pts.T).T + T_C_W[:3, 3]
    keep = (Xc[:, 2] > 1.0) & (np.hypot(Xc[:, 0] / Xc[:, 2], Xc[:, 1] / Xc[:, 2]) < 0.8)
    Km = np.array([[K["fx"], 0, K["cx"]], [0, K["fy"], K["cy"]], [0, 0, 1.0]])
    uv, _ = cv2.projectPoints(Xc[keep].reshape(-1, 1, 3), np.zeros(3), np.zeros(3), Km, np.array(K["dist"]))
    uv = uv.reshape(-1, 2) + noise * rng.standard_normal((int(keep.sum()), 2))
    ids = np.nonzero(keep)[0] + 1
    inside = (uv[:, 0] > 2) & (uv[:, 1] > 2) & (uv[:, 0] < 1917) & (uv[:, 1] < 1077)
    return ids[inside], uv[inside]


def cloud(rospy, name, stamp, ids, uv):
    from geometry_msgs.msg import Point32
    from sensor_msgs.msg import ChannelFloat32, PointCloud
    m = PointCloud()
    m.header.stamp = stamp
    m.header.frame_id = name
    m.points = [Point32(float(u), float(v), 0.0) for u, v in uv]
    m.channels = [ChannelFloat32(name="id", values=[float(i) for i in ids])]
    return m


class Collector:
    def __init__(self, rospy, topic, msg_type):
        self.msgs = []
        self.lock = threading.Lock()
        self.sub = rospy.Subscriber(topic, msg_type, self._cb, queue_size=50)

    def _cb(self, m):
        with self.lock:
            self.msgs.append(m)

    def snapshot(self):
        with self.lock:
            return list(self.msgs)

    def close(self):
        self.sub.unregister()


@pytest.fixture
def files(tmp_path):
    pts = field()
    calibration_yaml(tmp_path / "calibration.yaml")
    targets_yaml(tmp_path / "targets.yaml", pts)
    return tmp_path, pts


def start_node(nodes, tmp, name):
    return nodes.rosrun(name, "multicam_positioning", "positioning_node", "__name:=%s" % name,
                        "_targets:=%s" % (tmp / "targets.yaml"), "_calibration_file:=%s" % (tmp / "calibration.yaml"),
                        "_cameras:=[cam0, cam1]", "_sync_timeout:=0.5")


def publishers(rospy):
    from sensor_msgs.msg import PointCloud
    pubs = {c: rospy.Publisher("/%s/control_points" % c, PointCloud, queue_size=10) for c in CAMERAS}
    return pubs


def wait_subscribed(pubs, proc):
    for p in pubs.values():
        harness.wait_for(lambda: p.get_num_connections() > 0 or not proc.alive(), 20.0, "the node to subscribe")
    assert proc.alive(), proc.output()


def wait_status(status, text, proc, timeout=10.0):
    def ok():
        return any(text in m.data for m in status.snapshot())
    try:
        harness.wait_for(ok, timeout, "status containing %r" % text)
    except AssertionError:
        raise AssertionError("statuses: %r\nnode log:\n%s" % ([m.data for m in status.snapshot()], proc.output()))


def publish_set(rospy, pubs, pts, stamp, noise=0.05, per_camera=None, seed=1):
    rng = np.random.default_rng(seed)
    for name, K, T in (("cam0", K0, np.eye(4)), ("cam1", K1, T_C0_C1)):
        ids, uv = project(pts, T_W_R @ T, K, noise, rng)
        if per_camera is not None:
            ids, uv = ids[:per_camera], uv[:per_camera]
        pubs[name].publish(cloud(rospy, name, stamp, ids, uv))


def test_pose_from_control_points_with_tf_calibration(rospy_client, nodes, files):
    rospy = rospy_client
    from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
    from std_msgs.msg import String
    import tf2_ros
    tmp, pts = files
    nodes.rosrun("calib_tf", "turntable_calibration", "calibration_tf_publisher", "__name:=calib_tf",
                 "_calibration_file:=%s" % (tmp / "calibration.yaml"))
    proc = start_node(nodes, tmp, "positioning_a")
    pose_c = Collector(rospy, "/positioning_a/pose", PoseStamped)
    cov_c = Collector(rospy, "/positioning_a/pose_with_covariance", PoseWithCovarianceStamped)
    status = Collector(rospy, "/positioning_a/status", String)
    buf = tf2_ros.Buffer()
    tf2_ros.TransformListener(buf)
    pubs = publishers(rospy)
    wait_subscribed(pubs, proc)
    stamp = rospy.Time(1234, 500000000)
    # Retry until the node has the static calibration (tf arrives asynchronously).
    deadline = time.time() + 20.0
    while not pose_c.snapshot() and time.time() < deadline:
        publish_set(rospy, pubs, pts, stamp)
        time.sleep(0.5)
        stamp = stamp + rospy.Duration(1.0)
    assert pose_c.snapshot(), "no pose; statuses %r\n%s" % ([m.data for m in status.snapshot()], proc.output())
    harness.wait_for(lambda: cov_c.snapshot(), 5.0, "pose_with_covariance")
    p = pose_c.snapshot()[-1]
    assert p.header.frame_id == "world"
    assert abs(p.header.stamp.to_sec() - 1234.5) < 100  # a stamp of the data, not the wall clock
    pos = np.array([p.pose.position.x, p.pose.position.y, p.pose.position.z])
    assert np.linalg.norm(pos - T_W_R[:3, 3]) < 1e-3, (pos, T_W_R[:3, 3])
    q = p.pose.orientation
    R = oracle_quaternion_matrix(q.x, q.y, q.z, q.w)
    angle = float(np.linalg.norm(tcp.rotationVector(R @ T_W_R[:3, :3].T)))
    assert math.degrees(angle) * 3600.0 < 20.0, angle
    c = cov_c.snapshot()[-1]
    cov = np.array(c.pose.covariance).reshape(6, 6)
    assert np.all(np.diag(cov) > 0.0)
    assert math.sqrt(cov[0, 0]) < 1e-3  # well below a millimetre with 2 x ~100 points
    assert np.allclose(cov, cov.T, atol=1e-15)
    # tf: world -> turntable_platform -> cam0 gives the same rig pose.
    tr = buf.lookup_transform("world", "cam0", rospy.Time(0), rospy.Duration(5.0))
    tpos = np.array([tr.transform.translation.x, tr.transform.translation.y, tr.transform.translation.z])
    assert np.linalg.norm(tpos - pos) < 1e-6
    assert abs(abs(q.w * tr.transform.rotation.w + q.x * tr.transform.rotation.x + q.y * tr.transform.rotation.y
                   + q.z * tr.transform.rotation.z) - 1.0) < 1e-9
    wait_status(status, "ok: pose from", proc)
    for x in (pose_c, cov_c, status):
        x.close()


def test_too_few_targets_gives_a_status_and_no_pose(rospy_client, nodes, files):
    rospy = rospy_client
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import String
    tmp, pts = files
    nodes.rosrun("calib_tf_b", "turntable_calibration", "calibration_tf_publisher", "__name:=calib_tf_b",
                 "_calibration_file:=%s" % (tmp / "calibration.yaml"))
    proc = start_node(nodes, tmp, "positioning_b")
    pose_c = Collector(rospy, "/positioning_b/pose", PoseStamped)
    status = Collector(rospy, "/positioning_b/status", String)
    pubs = publishers(rospy)
    wait_subscribed(pubs, proc)
    stamp = rospy.Time(2000)
    deadline = time.time() + 20.0
    while time.time() < deadline and not any("too few targets" in m.data for m in status.snapshot()):
        publish_set(rospy, pubs, pts, stamp, per_camera=2)
        time.sleep(0.5)
        stamp = stamp + rospy.Duration(1.0)
    wait_status(status, "too few targets", proc, timeout=1.0)
    assert any("cam0: 2, cam1: 2" in m.data for m in status.snapshot())
    assert not pose_c.snapshot()
    assert proc.alive()


def test_no_calibration_on_tf_yet(rospy_client, nodes, files):
    rospy = rospy_client
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import String
    tmp, pts = files
    proc = nodes.rosrun("positioning_c", "multicam_positioning", "positioning_node", "__name:=positioning_c",
                        "_targets:=%s" % (tmp / "targets.yaml"), "_calibration_file:=%s" % (tmp / "calibration.yaml"),
                        "_cameras:=[camX0, camX1]", "_rig_frame:=camX0", "_platform_frame:=no_such_platform")
    pose_c = Collector(rospy, "/positioning_c/pose", PoseStamped)
    status = Collector(rospy, "/positioning_c/status", String)
    from sensor_msgs.msg import PointCloud
    pubs = {c: rospy.Publisher("/%s/control_points" % c, PointCloud, queue_size=10) for c in ("camX0", "camX1")}
    # The calibration file has no camX*: the node refuses to start and says which camera.
    harness.wait_for(lambda: not proc.alive(), 20.0, "the node to exit")
    assert "has no camera camX0" in proc.output()
    # With the right cameras but no tf at all, it waits and says so.
    proc = start_node(nodes, tmp, "positioning_d")
    status = Collector(rospy, "/positioning_d/status", String)
    pose_c = Collector(rospy, "/positioning_d/pose", PoseStamped)
    pubs = publishers(rospy)
    wait_subscribed(pubs, proc)
    stamp = rospy.Time(3000)
    deadline = time.time() + 20.0
    while time.time() < deadline and not any("no calibration on tf" in m.data for m in status.snapshot()):
        publish_set(rospy, pubs, pts, stamp)
        time.sleep(0.5)
        stamp = stamp + rospy.Duration(1.0)
    wait_status(status, "no calibration on tf yet", proc, timeout=1.0)
    assert not pose_c.snapshot()
    assert proc.alive()


def test_bad_target_file_names_the_key(rospy_client, nodes, tmp_path):
    (tmp_path / "targets.yaml").write_text("control_points:\n  points:\n    - [1, 0.0, 1.0]\n")
    proc = nodes.rosrun("positioning_e", "multicam_positioning", "positioning_node", "__name:=positioning_e",
                        "_targets:=%s" % (tmp_path / "targets.yaml"))
    harness.wait_for(lambda: not proc.alive(), 20.0, "the node to exit")
    assert proc.proc.returncode == 1
    assert "control_points.points[0]" in proc.output(), proc.output()


def render_board(K, T_C_B, cols=9, rows=6, s=0.05, margin=0.03):
    """A pinhole (no distortion) view of the board: antialiased polygons, then a slight blur."""
    import cv2
    img = np.full((1080, 1920), 110, np.uint8)

    def px(x, y):
        X = T_C_B[:3, :3] @ np.array([x, y, 0.0]) + T_C_B[:3, 3]
        return [K["fx"] * X[0] / X[2] + K["cx"], K["fy"] * X[1] / X[2] + K["cy"]]

    def poly(pts, value):
        p = np.round(np.array(pts) * 16.0).astype(np.int32)
        cv2.fillConvexPoly(img, p, int(value), lineType=cv2.LINE_AA, shift=4)

    x0, y0, x1, y1 = -s - margin, -s - margin, cols * s + margin, rows * s + margin
    poly([px(x0, y0), px(x1, y0), px(x1, y1), px(x0, y1)], 225)
    for r in range(-1, rows):
        for c in range(-1, cols):
            if (r + c) % 2 == 0:
                poly([px(c * s, r * s), px((c + 1) * s, r * s), px((c + 1) * s, (r + 1) * s), px(c * s, (r + 1) * s)], 20)
    return cv2.GaussianBlur(img, (0, 0), 0.7)


def test_pose_from_a_checkerboard_image(rospy_client, nodes, tmp_path):
    rospy = rospy_client
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import Image
    from std_msgs.msg import String
    K = dict(K0, dist=[0.0] * 5)
    lines = ["turntable_frame: turntable_platform", "cameras:", "  cam0:", "    image_width: 1920",
             "    image_height: 1080",
             "    camera_matrix: [%r, 0, %r, 0, %r, %r, 0, 0, 1]" % (K["fx"], K["cx"], K["fy"], K["cy"]),
             "    distortion_model: plumb_bob", "    distortion_coefficients: [0, 0, 0, 0, 0]",
             "    T_platform_camera: [%s]" % ", ".join(repr(float(v)) for v in T_P_C0.reshape(-1))]
    (tmp_path / "calibration.yaml").write_text("\n".join(lines) + "\n")
    T_C_B = pose([-0.2, -0.125, 1.2], roll=math.radians(-8.0), pitch=math.radians(12.0))
    T_W_B = T_W_R @ T_C_B
    (tmp_path / "targets.yaml").write_text(
        "frame_id: world\ncheckerboards:\n  - name: board0\n    inner_corners: [9, 6]\n    square_size: 0.05\n"
        "    T_world_board:\n      matrix: [%s]\n" % ", ".join(repr(float(v)) for v in T_W_B.reshape(-1)))
    nodes.rosrun("calib_tf_f", "turntable_calibration", "calibration_tf_publisher", "__name:=calib_tf_f",
                 "_calibration_file:=%s" % (tmp_path / "calibration.yaml"))
    proc = nodes.rosrun("positioning_f", "multicam_positioning", "positioning_node", "__name:=positioning_f",
                        "_targets:=%s" % (tmp_path / "targets.yaml"),
                        "_calibration_file:=%s" % (tmp_path / "calibration.yaml"), "_cameras:=cam0")
    pose_c = Collector(rospy, "/positioning_f/pose", PoseStamped)
    status = Collector(rospy, "/positioning_f/status", String)
    pub = rospy.Publisher("/cam0/image_raw", Image, queue_size=2)
    harness.wait_for(lambda: pub.get_num_connections() > 0 or not proc.alive(), 20.0, "the node to subscribe")
    assert proc.alive(), proc.output()
    img = render_board(K, T_C_B)
    msg = Image(height=1080, width=1920, encoding="mono8", step=1920, data=img.tobytes())
    stamp = rospy.Time(5000)
    deadline = time.time() + 30.0
    while not pose_c.snapshot() and time.time() < deadline:
        msg.header.stamp = stamp
        msg.header.frame_id = "cam0"
        pub.publish(msg)
        time.sleep(1.0)
        stamp = stamp + rospy.Duration(1.0)
    assert pose_c.snapshot(), "no pose; statuses %r\n%s" % ([m.data for m in status.snapshot()], proc.output())
    p = pose_c.snapshot()[-1]
    pos = np.array([p.pose.position.x, p.pose.position.y, p.pose.position.z])
    assert np.linalg.norm(pos - T_W_R[:3, 3]) < 3e-3, (pos, T_W_R[:3, 3])
    q = p.pose.orientation
    R = oracle_quaternion_matrix(q.x, q.y, q.z, q.w)
    angle = float(np.linalg.norm(tcp.rotationVector(R @ T_W_R[:3, :3].T)))
    assert math.degrees(angle) < 0.1
    assert any("pose from 54 points" in m.data for m in status.snapshot()), [m.data for m in status.snapshot()]
