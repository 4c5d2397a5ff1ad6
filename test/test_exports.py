"""Exports of a calibration, each read back by its real consumer (issue 7):

- camN.yaml: camera_calibration_parsers (Python) and camera_info_manager (rig_camera's camera_node
  serving it on /camN/camera_info);
- camchain.yaml: Kalibr's keys and T_cn_cnm1 against calibration.yaml; calibrate_bag's k3 warning;
- opencv_calibration.yaml (export_opencv): cv2.FileStorage.

The result folder is the real solver's (test/calibration_fixture.py). Needs the workspace built and
sourced (scripts/env.sh); the camera_info_manager test starts a real roscore.
"""
import os
import subprocess
import threading

import numpy as np
import pytest
import yaml

import calibration_fixture
import harness

import turntable_calibration_py as tcp
from calibration_report import report
from turntable_calibration_files import ResultFolder


@pytest.fixture(scope="module")
def result_dir(tmp_path_factory):
    try:
        return calibration_fixture.make_result_folder(str(tmp_path_factory.mktemp("exports")))
    except FileNotFoundError as e:
        pytest.fail("build product missing: %s" % e, pytrace=False)


@pytest.fixture(scope="module")
def calib(result_dir):
    with open(os.path.join(result_dir, "calibration.yaml")) as f:
        return yaml.safe_load(f)


def matrix(values, n, m):
    return np.asarray(values, dtype=float).reshape(n, m)


def test_camera_info_yaml_read_by_camera_calibration_parsers(result_dir, calib):
    from camera_calibration_parsers import readCalibration
    for name, c in calib["cameras"].items():
        cam_name, info = readCalibration(os.path.join(result_dir, name + ".yaml"))
        assert cam_name == name
        assert (info.width, info.height) == (c["image_width"], c["image_height"])
        assert info.distortion_model == "plumb_bob"
        np.testing.assert_allclose(info.K, c["camera_matrix"], rtol=1e-9)
        np.testing.assert_allclose(info.D, c["distortion_coefficients"], rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(info.R, np.eye(3).ravel())
        K = matrix(c["camera_matrix"], 3, 3)
        np.testing.assert_allclose(matrix(info.P, 3, 4)[:, :3], K, rtol=1e-9)


def write_frames(directory, n, size):
    import cv2
    os.makedirs(directory, exist_ok=True)
    for i in range(n):
        img = np.full((size[1], size[0]), 60 + 40 * i, np.uint8)
        cv2.imwrite(os.path.join(directory, "frame_%03d.png" % i), img)


def test_camera_info_served_by_camera_info_manager(result_dir, calib, rospy_client, nodes, tmp_path):
    from sensor_msgs.msg import CameraInfo
    rospy = rospy_client
    c = calib["cameras"]["cam0"]
    frames = str(tmp_path / "frames")
    write_frames(frames, 2, (c["image_width"], c["image_height"]))
    got = []
    lock = threading.Lock()

    def cb(msg):
        with lock:
            got.append(msg)

    sub = rospy.Subscriber("/cam0/camera_info", CameraInfo, cb, queue_size=5)
    proc = nodes.rosrun("cam0", "rig_camera", "camera_node", "_camera_name:=cam0", "_backend:=opencv",
                        "_device:=%s/frame_%%03d.png" % frames, "_rate:=4.0",
                        "_camera_info_url:=file://%s" % os.path.join(result_dir, "cam0.yaml"))
    try:
        harness.wait_for(lambda: bool(got) or not proc.alive(), 40.0, "/cam0/camera_info")
        assert proc.alive(), proc.output()
        with lock:
            info = got[-1]
    finally:
        sub.unregister()
    assert (info.width, info.height) == (c["image_width"], c["image_height"])
    assert info.distortion_model == "plumb_bob"
    np.testing.assert_allclose(info.K, c["camera_matrix"], rtol=1e-9)
    np.testing.assert_allclose(info.D, c["distortion_coefficients"], rtol=1e-9, atol=1e-15)
    assert "does not match" not in proc.output()  # camera_info_manager's name check


def test_kalibr_camchain_matches_calibration(result_dir, calib):
    with open(os.path.join(result_dir, "camchain.yaml")) as f:
        chain = yaml.safe_load(f)
    names = list(calib["cameras"])
    assert sorted(chain) == ["cam%d" % i for i in range(len(names))]
    for i, name in enumerate(names):
        k, c = chain["cam%d" % i], calib["cameras"][name]
        assert k["camera_model"] == "pinhole"
        assert k["distortion_model"] == "radtan"
        K = matrix(c["camera_matrix"], 3, 3)
        np.testing.assert_allclose(k["intrinsics"], [K[0, 0], K[1, 1], K[0, 2], K[1, 2]], rtol=1e-9)
        np.testing.assert_allclose(k["distortion_coeffs"], c["distortion_coefficients"][:4], rtol=1e-9)
        assert k["resolution"] == [c["image_width"], c["image_height"]]
        assert k["rostopic"] == c["image_topic"] == "/%s/image_raw" % name
        if i == 0:
            assert "T_cn_cnm1" not in k
            continue
        # T_cn_cnm1 maps points of camera n-1 into camera n.
        T = np.asarray(k["T_cn_cnm1"], dtype=float)
        assert T.shape == (4, 4)
        T_P_prev = matrix(calib["cameras"][names[i - 1]]["T_platform_camera"], 4, 4)
        T_P_this = matrix(c["T_platform_camera"], 4, 4)
        np.testing.assert_allclose(T, np.linalg.inv(T_P_this) @ T_P_prev, atol=1e-9)
        # and it agrees with calibration.yaml's camera_to_camera (T_from_to: to -> from)
        rel = [r for r in calib["camera_to_camera"] if r["from"] == names[0] and r["to"] == name]
        if i == 1 and rel:
            np.testing.assert_allclose(np.linalg.inv(T), matrix(rel[0]["T_from_to"], 4, 4), atol=1e-8)
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)


def test_k3_warning_of_the_kalibr_export(result_dir, calib):
    with open(os.path.join(os.path.dirname(result_dir), "calibrate_bag.log")) as f:
        log = f.read()
    # The fixture's lens has k3 = -0.05: calibrate_bag warns for every camera with a measurable shift,
    # and the shift it names is the report's measure.
    result = ResultFolder(result_dir)
    for cam in result.cameras:
        shift = report.k3_corner_shift_px(cam)
        assert shift > 0.1
        line = [ln for ln in log.splitlines() if ln.startswith("WARNING: %s: Kalibr's radtan model has no k3" % cam.name)]
        assert line, log
        assert ("%.1f px" % shift) in line[0], (line[0], shift)


def test_no_k3_warning_when_k3_is_negligible(tmp_path):
    try:
        res = calibration_fixture.make_result_folder(str(tmp_path), k3=0.0, outliers=())
    except FileNotFoundError as e:
        pytest.fail("build product missing: %s" % e, pytrace=False)
    with open(os.path.join(str(tmp_path), "calibrate_bag.log")) as f:
        log = f.read()
    with open(os.path.join(res, "calibration.yaml")) as f:
        c = yaml.safe_load(f)
    shifts = {cam.name: report.k3_corner_shift_px(cam) for cam in ResultFolder(res).cameras}
    for name in c["cameras"]:
        warned = ("WARNING: %s: Kalibr" % name) in log
        assert warned == (shifts[name] > 0.1), (name, shifts, log)


def test_opencv_filestorage_export_read_by_opencv(result_dir, calib):
    import cv2
    env = harness.ros_env("http://127.0.0.1:1")
    p = subprocess.run(["rosrun", "calibration_report", "export_opencv", result_dir], env=env,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    path = os.path.join(result_dir, "opencv_calibration.yaml")
    assert p.stdout.strip() == path
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
    assert fs.isOpened()
    names_node = fs.getNode("cameras")
    names = [names_node.at(i).string() for i in range(names_node.size())]
    assert names == list(calib["cameras"])
    T_first = matrix(calib["cameras"][names[0]]["T_platform_camera"], 4, 4)
    for name in names:
        c = calib["cameras"][name]
        n = fs.getNode(name)
        assert int(n.getNode("image_width").real()) == c["image_width"]
        assert int(n.getNode("image_height").real()) == c["image_height"]
        K = n.getNode("camera_matrix").mat()
        D = n.getNode("distortion_coefficients").mat()
        T = n.getNode("T_platform_camera").mat()
        assert K.shape == (3, 3) and D.shape == (1, 5) and T.shape == (4, 4)
        np.testing.assert_allclose(K.ravel(), c["camera_matrix"], rtol=1e-12)
        np.testing.assert_allclose(D.ravel(), c["distortion_coefficients"], rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose(T.ravel(), c["T_platform_camera"], rtol=1e-12, atol=1e-15)
        R, t = n.getNode("R").mat(), n.getNode("T").mat()
        T_this_first = np.linalg.inv(matrix(c["T_platform_camera"], 4, 4)) @ T_first
        np.testing.assert_allclose(R, T_this_first[:3, :3], atol=1e-12)
        np.testing.assert_allclose(t.ravel(), T_this_first[:3, 3], atol=1e-12)
        # The export is usable as is: projecting with it matches the plumb_bob model of calibration.yaml.
        pts = np.array([[0.1, -0.05, 1.0], [-0.3, 0.2, 1.2]])
        uv, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), K, D)
        model = tcp.CameraIntrinsics.fromK(matrix(c["camera_matrix"], 3, 3), c["distortion_coefficients"])
        np.testing.assert_allclose(uv.reshape(-1, 2), model.project(pts)[0], atol=1e-6)
    fs.release()
