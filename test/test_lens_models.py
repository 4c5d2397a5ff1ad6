"""Lens models end to end (issue 16), no roscore: the fisheye sim world (config/sim_world_fisheye.yaml:
the paper's cam0 and a 154-degree equidistant fisheye, cam2) is rendered by rig_sim's make_sim_bag
over a wide grid about each camera's centred pose, calibrate_bag detects and solves it, and every
export is read back by its real consumer:

- calibration.yaml: the fisheye's distortion_model, its intrinsics against the sim truth, the
  projection_uncertainty grid (>= 16 x 9 over the whole image, corners included);
- camN.yaml: camera_calibration_parsers (Python), the model and D as in calibration.yaml;
- camchain.yaml: Kalibr's pinhole-equi for the fisheye;
- export_opencv: cv2.FileStorage, projected with cv2.fisheye as the camera model projects.
(`model: auto` is checked in the core gtest test_lens_models, ModelAutoChoosesTheTrueModel.)

    source install/setup.bash
    /usr/bin/python3 -m pytest -p no:cacheprovider test/test_lens_models.py
"""
import math
import os

import numpy as np
import pytest
import yaml

import harness

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WORLD = os.path.join(ROOT, "config", "sim_world_fisheye.yaml")
TIMEOUT = 600


def run(cmd, timeout=TIMEOUT):
    return harness.run_offline(cmd, timeout)


def world_cameras():
    import turntable_calibration_py as tcp
    w = yaml.safe_load(open(WORLD))
    out = {}
    for c in w["cameras"]:
        roll, pitch, yaw = [math.radians(a) for a in c["T_platform_camera"]["rpy_deg"]]
        out[c["name"]] = dict(
            K=tcp.CameraIntrinsics(width=c["width"], height=c["height"], fx=c["fx"], fy=c["fy"], cx=c["cx"],
                                   cy=c["cy"], dist=c["distortion"],
                                   distortion_model=c.get("distortion_model", "plumb_bob")),
            T=tcp.poseFromRpy(c["T_platform_camera"]["translation"], roll, pitch, yaw))
    return out, w


def poses(cams, w):
    """cam0: 5 x 5 at 4 degrees, cam2 (fisheye): 7 x 7 at 11 degrees about their centred poses."""
    import turntable_calibration_py as tcp
    b = w["board"]
    board = tcp.BoardSpec(cols=b["inner_corners"][0], rows=b["inner_corners"][1], square_size=b["square_size"])
    roll, pitch, yaw = [math.radians(a) for a in b["T_base_board"]["rpy_deg"]]
    T_B_W = tcp.poseFromRpy(b["T_base_board"]["translation"], roll, pitch, yaw)
    lines = []
    for name, n, step in (("cam0", 5, 4.0), ("cam2", 7, 11.0)):
        c = tcp.centredPose(cams[name]["T"], T_B_W, tcp.boardCentre(board))
        for i in range(n):
            for j in range(n):
                lines.append("%s %.9f %.9f" % (name, c[0] + math.radians((i - (n - 1) / 2) * step),
                                               c[1] + math.radians((j - (n - 1) / 2) * step)))
    return lines


def write_config(path, models):
    lines = ["board:", "  inner_corners: [9, 6]", "  square_size: 0.05",
             "turntable:", "  joint_states_topic: /turntable/joint_states",
             "  outer_joint: turntable_outer", "  inner_joint: turntable_inner", "cameras:"]
    sheet = {"cam0": (3.6, 3.0), "cam2": (1.7, 3.0)}
    for name, model in models.items():
        lines += ["  - name: %s" % name, "    image_topic: /%s/image_raw" % name, "    model: %s" % model,
                  "    focal_length_mm: %g" % sheet[name][0], "    pixel_size_um: %g" % sheet[name][1]]
    open(path, "w").write("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    harness.require_built("rig_sim", "turntable_calibration")
    cams, w = world_cameras()
    d = tmp_path_factory.mktemp("lens_models")
    (d / "poses.txt").write_text("\n".join(poses(cams, w)) + "\n")
    rc, so, se = run(["rosrun", "rig_sim", "make_sim_bag", "--world", WORLD, "--poses", d / "poses.txt",
                      "--output", d / "fisheye.bag", "--camera-info", "zeros", "--seed", 5, "--quiet"])
    assert rc == 0, "make_sim_bag failed:\n%s\n%s" % (so, se)
    cfg = write_config(d / "config.yaml", {"cam0": "plumb_bob", "cam2": "equidistant"})
    out = d / "out"
    rc, so, se = run(["rosrun", "turntable_calibration", "calibrate_bag", "--bag", d / "fisheye.bag",
                      "--config", cfg, "--output", out])
    assert rc == 0, "calibrate_bag failed:\n%s\n%s" % (so, se)
    with open(out / "calibration.yaml") as f:
        calib = yaml.safe_load(f)
    return {"dir": d, "out": out, "calib": calib, "cams": cams}


def test_fisheye_recovers_its_truth(solved):
    c = solved["calib"]["cameras"]["cam2"]
    assert c["distortion_model"] == "equidistant" and len(c["distortion_coefficients"]) == 4
    assert c["num_images"] >= 30, "the fisheye's strongly distorted views must be detected"
    truth = solved["cams"]["cam2"]["K"]
    est = {k: v for k, v in c["intrinsics"].items()}
    for name, t in zip(["fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"], truth.parameters("equidistant")):
        e = est[name]
        assert abs(e["value"] - t) < 5 * e["sigma"] + 1e-9, "%s: %.6g against the truth %.6g (1-sigma %.2g)" % (
            name, e["value"], t, e["sigma"])


def test_projection_uncertainty_grid_spans_the_whole_image(solved):
    for name, c in solved["calib"]["cameras"].items():
        pu = c["projection_uncertainty"]
        u, v, s = np.array(pu["u"]), np.array(pu["v"]), np.array(pu["sigma_px"], dtype=float)
        assert len(u) >= 16 and len(v) >= 9 and s.shape == (len(v), len(u)), name
        assert u[0] == 0 and u[-1] == c["image_width"] - 1 and v[0] == 0 and v[-1] == c["image_height"] - 1
        assert np.isfinite(s).all() and (s > 0).all(), name
        assert 0.3 < pu["distance_m"] < 3.0, name


def test_camera_info_yaml_carries_the_model(solved):
    from camera_calibration_parsers import readCalibration
    for name, c in solved["calib"]["cameras"].items():
        cam_name, info = readCalibration(str(solved["out"] / (name + ".yaml")))
        assert cam_name == name
        assert info.distortion_model == c["distortion_model"]
        np.testing.assert_allclose(info.D, c["distortion_coefficients"], rtol=1e-9, atol=1e-15)


def test_kalibr_camchain_is_pinhole_equi_for_the_fisheye(solved):
    chain = yaml.safe_load(open(solved["out"] / "camchain.yaml"))
    models = {v["camera_name"]: (v["camera_model"], v["distortion_model"]) for v in chain.values()}
    assert models["cam2"] == ("pinhole", "equidistant")
    assert models["cam0"] == ("pinhole", "radtan")
    equi = [v for v in chain.values() if v["camera_name"] == "cam2"][0]
    np.testing.assert_allclose(equi["distortion_coeffs"], solved["calib"]["cameras"]["cam2"]["distortion_coefficients"])


def test_opencv_export_projects_with_cv_fisheye(solved):
    import cv2
    harness.require_built("calibration_report")
    rc, so, se = run(["rosrun", "calibration_report", "export_opencv", solved["out"]])
    assert rc == 0, so + se
    fs = cv2.FileStorage(str(solved["out"] / "opencv_calibration.yaml"), cv2.FILE_STORAGE_READ)
    node = fs.getNode("cam2")
    assert node.getNode("distortion_model").string() == "equidistant"
    K, D = node.getNode("camera_matrix").mat(), node.getNode("distortion_coefficients").mat()
    fs.release()
    import turntable_calibration_py as tcp
    c = solved["calib"]["cameras"]["cam2"]
    cam = tcp.CameraIntrinsics.fromK(np.array(c["camera_matrix"]).reshape(3, 3), c["distortion_coefficients"],
                                     c["image_width"], c["image_height"], "equidistant")
    X = np.array([[0.1, 0.05, 1.0], [1.5, -0.9, 1.0], [-2.5, 1.2, 1.0]])
    ref, _ = cv2.fisheye.projectPoints(X.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, D.reshape(-1))
    np.testing.assert_allclose(cam.project(X)[0], ref.reshape(-1, 2), atol=1e-6)
