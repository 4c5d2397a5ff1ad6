"""rviz with config/turntable_calibration.rviz under Xvfb (issue 7): the rig's frames and markers
are drawn, follow the turntable, and the debug image is shown.

A real roscore (test/harness.py), rig_markers on a real solver result (it also broadcasts the static
turntable_platform -> camN transforms), the test itself standing in for the turntable driver (tf
turntable_base -> turntable_platform) and for the calibration node's /calibration/debug_image, and
rviz (scripts/open_rviz.sh) on a private X server; screenshots with imagemagick's `import -window root`.
Needs the workspace built and sourced, Xvfb, imagemagick and rviz.
"""
import math
import os
import subprocess
import tempfile
import threading
import time

import numpy as np
import pytest
import turntable_calibration_py as tcp

import calibration_fixture
import harness

RVIZ_CONFIG = os.path.join(harness.ROOT, "config", "turntable_calibration.rviz")
WIDTH, HEIGHT = 1280, 800
# Marker colours of rig_markers (cameras 0 and 1, the board's outline) and the board's squares, 0-255.
CAM0_RGB, CAM1_RGB = (31, 120, 181), (43, 160, 43)
BOARD_OUTLINE_RGB = (230, 26, 26)
BOARD_BLACK, BOARD_WHITE = (12, 12, 12), (242, 242, 242)
DEBUG_RGB = (255, 0, 255)  # what this test draws as "detected corners" on its debug image

# Xvfb, imagemagick and rviz are in scripts/debian-packages.txt: missing, the tests fail (never skip).
pytestmark = pytest.mark.usefixtures("x_programs")


@pytest.fixture(scope="module")
def x_programs():
    harness.require_programs("Xvfb", "import", "rviz")


def free_display():
    for n in range(140, 400):
        if not os.path.exists("/tmp/.X11-unix/X%d" % n) and not os.path.exists("/tmp/.X%d-lock" % n):
            return n
    raise RuntimeError("no free X display number")


@pytest.fixture
def xvfb(ros_master):
    n = free_display()
    proc = ros_master.start("xvfb_%d" % n, ["Xvfb", ":%d" % n, "-ac", "-screen", "0", "%dx%dx24" % (WIDTH, HEIGHT),
                                            "-nolisten", "tcp"])
    harness.wait_for(lambda: os.path.exists("/tmp/.X11-unix/X%d" % n) or not proc.alive(), 20.0, "Xvfb")
    assert proc.alive(), proc.output()
    yield ":%d" % n
    proc.stop()


SHOT_DIR = tempfile.mkdtemp(prefix="rviz_shots_")  # the last screenshots stay here to look at


def screenshot(display, name="last"):
    path = os.path.join(SHOT_DIR, name + ".png")
    # PNG24: a uniform screen would otherwise be written as a grey-scale PNG.
    subprocess.run(["import", "-display", display, "-window", "root", "PNG24:" + path], check=True, timeout=30,
                   capture_output=True)
    import matplotlib.image
    img = matplotlib.image.imread(path)
    if img.ndim == 2:
        img = np.stack([img] * 3, axis=2)
    img = (img[..., :3] * 255).round().astype(int)
    return img, path


def mask(img, rgb, tol=6):
    return np.abs(img - np.array(rgb)).max(axis=2) <= tol


def view_3d(img):
    """The 3D view: right of the left dock (displays, debug image), below the toolbar."""
    return img[70:HEIGHT - 40, int(0.33 * WIDTH):]


def centroid(m):
    ys, xs = np.nonzero(m)
    return np.array([xs.mean(), ys.mean()])


class TurntableStandIn:
    """Publishes tf turntable_base -> turntable_platform at 20 Hz (like the driver) and a debug image."""

    def __init__(self, rospy):
        import tf2_ros
        from sensor_msgs.msg import Image
        self.rospy = rospy
        self.outer = 0.0
        self.tf = tf2_ros.TransformBroadcaster()
        self.image_pub = rospy.Publisher("/calibration/debug_image", Image, queue_size=1, latch=True)
        self.stop = False
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def debug_image(self):
        import cv2
        from sensor_msgs.msg import Image
        img = np.full((360, 640, 3), 90, np.uint8)
        for u in range(120, 560, 60):
            for v in range(90, 300, 60):
                cv2.circle(img, (u, v), 14, DEBUG_RGB[::-1], -1)
        msg = Image()
        msg.header.stamp = self.rospy.Time.now()
        msg.header.frame_id = "cam0"
        msg.height, msg.width, msg.encoding, msg.step = 360, 640, "bgr8", 640 * 3
        msg.data = img.tobytes()
        return msg

    def run(self):
        from geometry_msgs.msg import TransformStamped
        while not self.stop and not self.rospy.is_shutdown():
            t = TransformStamped()
            t.header.stamp = self.rospy.Time.now()
            t.header.frame_id, t.child_frame_id = "turntable_base", "turntable_platform"
            q = tcp.quaternionFromRotation(tcp.platformPose(self.outer, 0.0)[:3, :3])
            t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = q
            self.tf.sendTransform(t)
            time.sleep(0.05)

    def close(self):
        self.stop = True
        self.thread.join(2.0)
        self.image_pub.unregister()


def test_rviz_draws_the_rig_and_follows_the_turntable(rospy_client, nodes, xvfb, tmp_path):
    try:
        result = calibration_fixture.make_result_folder(str(tmp_path / "calib"))
    except FileNotFoundError as e:
        pytest.fail("build product missing: %s" % e, pytrace=False)
    rospy = rospy_client
    stand_in = TurntableStandIn(rospy)
    try:
        # The operator's command (rviz only; rig_markers is started below, to see rviz without markers first).
        rviz = nodes.start("open_rviz", ["bash", os.path.join(harness.ROOT, "scripts", "open_rviz.sh")],
                           extra_env={"DISPLAY": xvfb})
        # rviz up, before any marker: the grid is drawn, no frustum colour anywhere.
        def grid_drawn():
            assert rviz.alive(), rviz.output()
            img, _ = screenshot(xvfb)
            return mask(view_3d(img), (70, 70, 72), 3).sum() > 500
        harness.wait_for(grid_drawn, 40.0, "rviz to draw its grid", period=1.0)
        img, _ = screenshot(xvfb)
        assert mask(img, CAM0_RGB).sum() == 0 and mask(img, CAM1_RGB).sum() == 0

        stand_in.image_pub.publish(stand_in.debug_image())
        markers = nodes.rosrun("rig_markers", "calibration_report", "rig_markers", "_calibration:=%s" % result,
                               "_publish_tf:=true")

        def drawn():
            assert markers.alive(), markers.output()
            img, _ = screenshot(xvfb)
            v = view_3d(img)
            return mask(v, CAM0_RGB).sum() > 300 and mask(v, CAM1_RGB).sum() > 300
        # rig_markers' start (rospy, the binding, the result file) and rviz's next frame: seconds when
        # idle, up to about 30 s on a loaded 2-core machine (seen once in the suite); 60 s is a wait
        harness.wait_for(drawn, 60.0, "the frusta in rviz", period=1.0)
        time.sleep(1.0)
        img0, path0 = screenshot(xvfb, "outer_0deg")
        v0 = view_3d(img0)
        print("screenshot at outer 0 deg: %s" % path0)
        # The board: its squares and its red outline, in the 3D view.
        assert mask(v0, BOARD_BLACK, 4).sum() > 2000 and mask(v0, BOARD_WHITE, 4).sum() > 2000
        assert mask(v0, BOARD_OUTLINE_RGB).sum() > 200
        # The tf frames: the TF display's axes (pure red/green/blue, shaded) near the cameras.
        tf_red = (v0[..., 0] > 150) & (v0[..., 1] < 60) & (v0[..., 2] < 60) & ~mask(v0, BOARD_OUTLINE_RGB, 30)
        assert tf_red.sum() > 30
        # The debug image with its corners, in the left dock.
        assert mask(img0[:, :int(0.33 * WIDTH)], DEBUG_RGB, 20).sum() > 500

        # The turntable turns: the camera frusta move with turntable_platform, the board stays.
        stand_in.outer = math.radians(-25.0)
        time.sleep(2.0)
        img1, path1 = screenshot(xvfb, "outer_-25deg")
        v1 = view_3d(img1)
        print("screenshot at outer -25 deg: %s" % path1)
        for rgb in (CAM0_RGB, CAM1_RGB):
            assert mask(v1, rgb).sum() > 300
            moved = np.linalg.norm(centroid(mask(v1, rgb)) - centroid(mask(v0, rgb)))
            assert moved > 15.0, (rgb, moved)
        still = np.linalg.norm(centroid(mask(v1, BOARD_OUTLINE_RGB)) - centroid(mask(v0, BOARD_OUTLINE_RGB)))
        assert still < 3.0, still

        # calibration.yaml changes (a new solve): rig_markers reloads and rviz redraws the new frusta.
        calib = os.path.join(result, "calibration.yaml")
        with open(calib) as f:
            text = f.read()
        import yaml
        data = yaml.safe_load(text)
        del data["cameras"]["cam1"]
        with open(calib + ".new", "w") as f:
            yaml.safe_dump(data, f)
        os.replace(calib + ".new", calib)

        def cam1_gone():
            img, _ = screenshot(xvfb)
            return mask(view_3d(img), CAM1_RGB).sum() == 0 and mask(view_3d(img), CAM0_RGB).sum() > 300
        harness.wait_for(cam1_gone, 15.0, "rviz to drop cam1's frustum after the reload", period=1.0)
    finally:
        stand_in.close()


def test_rviz_config_names_the_contract_topics():
    import yaml
    with open(RVIZ_CONFIG) as f:
        cfg = yaml.safe_load(f)
    vm = cfg["Visualization Manager"]
    assert vm["Global Options"]["Fixed Frame"] == "turntable_base"
    displays = {d["Class"]: d for d in vm["Displays"]}
    assert displays["rviz/MarkerArray"]["Marker Topic"] == "/calibration/rig_markers"
    assert displays["rviz/Image"]["Image Topic"] == "/calibration/debug_image"
    assert displays["rviz/TF"]["Show Names"] is True
