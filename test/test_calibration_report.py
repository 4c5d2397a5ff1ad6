"""The operator's report (issue 7): calibration_report on a real result folder.

The folder comes from the real offline solver (calibrate_bag --observations) on synthetic detections
of the paper's rig with known truth and one corrupted corner (test/calibration_fixture.py). Needs the
workspace built and sourced (scripts/env.sh); no ROS master.
"""
import os
import re
import subprocess

import numpy as np
import pytest
import yaml

import calibration_fixture
import harness


# (outer poses, inner poses, step in degrees) per camera whose whole-board views bring the detected
# corners to 0.91 (cam0) and 0.89 (cam1) of the distance to the farthest image corner, unlike the
# paper's (4, 4, 3): 0.46 and 0.48.
GOOD_GRID = (7, 7, 9.0)


def run(*args, timeout=100):
    env = harness.ros_env("http://127.0.0.1:1")
    return subprocess.run(list(args), env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def result_dir(tmp_path_factory):
    try:
        return calibration_fixture.make_result_folder(str(tmp_path_factory.mktemp("calib")))
    except FileNotFoundError as e:
        pytest.fail("build product missing: %s" % e, pytrace=False)


@pytest.fixture(scope="module")
def report(result_dir):
    p = run("rosrun", "calibration_report", "calibration_report", result_dir)
    assert p.returncode == 0, p.stdout + p.stderr
    index = os.path.join(result_dir, "report", "index.html")
    assert p.stdout.strip().endswith(index)
    with open(index) as f:
        return f.read()


def png_pixels(path):
    import matplotlib.image
    return matplotlib.image.imread(path)


def test_every_figure_is_written_and_not_blank(result_dir, report):
    names = re.findall(r'<img src="([^"]+)"', report)
    expected = {"rig_3d.png", "turntable_poses.png", "image_rms.png"}
    for cam in ("cam0", "cam1"):
        expected |= {cam + "_errors.png", cam + "_residual_vectors.png", cam + "_coverage.png",
                     cam + "_projection_uncertainty.png"}
    assert set(names) == expected
    for n in names:
        img = png_pixels(os.path.join(result_dir, "report", n))
        assert img.shape[0] >= 400 and img.shape[1] >= 600, (n, img.shape)
        rgb = img[..., :3]
        # Not blank: a good share of the pixels differs from the background, in more than grey.
        assert (rgb < 0.9).mean() > 0.02, n
        assert np.ptp(rgb, axis=2).max() > 0.3, n + " has no colour"


def test_parameter_table_has_every_parameter_with_its_sigma(result_dir, report):
    with open(os.path.join(result_dir, "calibration.yaml")) as f:
        calib = yaml.safe_load(f)
    text = report
    row_re = r"<tr><td>%s</td><td>[^<]*</td><td>([^<]*)</td><td>([^<]*)</td></tr>"
    for cam, c in calib["cameras"].items():
        section = text.split("<h2>Camera %s</h2>" % cam, 1)[1]
        for name, e in c["intrinsics"].items():
            row = re.search(row_re % name, section)
            assert row, (cam, name)
            if e.get("unit") == "px":
                assert row.group(1) == "%.3f px" % e["value"] and row.group(2) == "%.3f px" % e["sigma"]
        for name, e in c["T_platform_camera_parameters"].items():
            row = re.search(row_re % name, section)
            assert row, (cam, name)
            if e["unit"] == "m":
                assert row.group(1) == "%.3f mm" % (1e3 * e["value"])
                assert row.group(2) == "%.3f mm" % (1e3 * e["sigma"])
    turntable = text.split("<h2>Turntable</h2>", 1)[1]
    for name in calib["turntable"]:
        assert re.search(row_re % name, turntable), name
    assert "cam0 &rarr; cam1" in report
    # The camera-to-camera distance is the truth's 90.03 mm (fixture: (-88, -0.5, -19) mm).
    dist = float(re.search(r"</td><td>([0-9.]+) mm</td>", text.split("Camera to camera", 1)[1]).group(1))
    assert abs(dist - 90.03) < 3.0, dist


def test_warnings_in_plain_words(report):
    text = re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", report))
    # The corrupted corner (fixture: cam0, its 6th image, 7.2 px off) is reported as an outlier.
    assert "1 corner(s) in 1 image(s) were flagged as outliers" in text
    # Kalibr cannot hold k3 = -0.05 of this wide lens: the cost is said in pixels.
    assert re.search(r"cam0: Kalibr&#x27;s camchain.yaml \(radtan model\) has no k3 .* moves the image corners by "
                     r"[0-9.]+ px", text), text[:3000]
    # The paper grid (4x4 at 3 deg) leaves the image borders empty.
    assert re.search(r"cam1: detected corners cover only \d+ % of the image", text)


def test_outlier_is_drawn_in_the_error_scatter(result_dir, report):
    img = png_pixels(os.path.join(result_dir, "report", "cam0_errors.png"))[..., :3]
    red = (img[..., 0] > 0.75) & (img[..., 1] < 0.3) & (img[..., 2] < 0.3)
    assert red.sum() > 20  # the red cross of the outlier (and its legend entry)
    img1 = png_pixels(os.path.join(result_dir, "report", "cam1_errors.png"))[..., :3]
    red1 = (img1[..., 0] > 0.75) & (img1[..., 1] < 0.3) & (img1[..., 2] < 0.3)
    assert red1.sum() == 0  # cam1 has none


def test_failed_calibration_gets_a_report_of_why(tmp_path):
    try:
        res = calibration_fixture.make_result_folder(str(tmp_path), single_axis=True, outliers=())
    except FileNotFoundError as e:
        pytest.fail("build product missing: %s" % e, pytrace=False)
    except RuntimeError as e:  # calibrate_bag refuses (exit 1) and writes calibration_failed.yaml
        res = os.path.join(str(tmp_path), "result")
        assert os.path.exists(os.path.join(res, "calibration_failed.yaml")), str(e)
    assert not os.path.exists(os.path.join(res, "calibration.yaml"))
    p = run("rosrun", "calibration_report", "calibration_report", res)
    assert p.returncode == 0, p.stderr
    assert "the calibration failed" in p.stderr
    with open(os.path.join(res, "report", "index.html")) as f:
        html = f.read()
    assert "FAILED" in html and "the inner axis never moved" in html
    # The verdict: refused, why, and the solver's advice; last on stderr, pointing at the report.
    last = p.stderr.strip().splitlines()[-1]
    assert re.match(r"VERDICT: REFUSED, no calibration was written: .+; to do: add poses that turn both axes, then "
                    r"calibrate again; report: %s$" % re.escape(os.path.join(res, "report", "index.html")), last), last
    assert "<b>Verdict:</b> REFUSED" in html
    assert os.path.exists(os.path.join(res, "report", "turntable_poses.png"))
    assert os.path.exists(os.path.join(res, "report", "cam0_coverage.png"))


def verdict_of(folder):
    p = run("rosrun", "calibration_report", "calibration_report", folder, "--verdict-only")
    assert p.returncode == 0, p.stderr
    (line,) = p.stdout.strip().splitlines()
    return line


def test_verdict_names_how_far_the_paper_grid_constrains_the_lens(result_dir, report):
    """The paper's 4x4 grid at 3 deg: the detected corners stay near the centre, the lens model is
    extrapolated beyond; the verdict says how far out, from the observations themselves."""
    line = verdict_of(result_dir)
    m = re.match(r"VERDICT: NOT TRUSTED near the image edges: the lens model is not constrained cam0 beyond (\d+) px, "
                 r"cam1 beyond (\d+) px from the centre \(the image corners are (\d+) px out\); to do: add a near "
                 r"placement or run the coverage plan \(sequencer --plan coverage\)$", line)
    assert m, line
    calib = yaml.safe_load(open(os.path.join(result_dir, "calibration.yaml")))
    obs = yaml.safe_load(open(os.path.join(result_dir, "observations.yaml")))["observations"]
    far = []
    for k, cam in enumerate(("cam0", "cam1")):
        K = calib["cameras"][cam]["camera_matrix"]
        uv = np.vstack([np.reshape(o["corners"], (-1, 2)) for o in obs if o["camera"] == cam])
        assert abs(int(m.group(k + 1)) - np.hypot(uv[:, 0] - K[2], uv[:, 1] - K[5]).max()) < 1.0
        far.append(max(np.hypot(x - K[2], y - K[5]) for x in (0, 1919) for y in (0, 1079)))
    assert abs(int(m.group(3)) - max(far)) < 1.0
    assert int(m.group(1)) < 0.75 * far[0]
    assert "<b>Verdict:</b> NOT TRUSTED near the image edges" in report  # at the top of the report too


def test_verdict_trusts_a_grid_that_reaches_the_image_corners(tmp_path):
    try:
        res = calibration_fixture.make_result_folder(str(tmp_path), outliers=(), grid=GOOD_GRID, min_corners=54)
    except FileNotFoundError as e:
        pytest.fail("build product missing: %s" % e, pytrace=False)
    line = verdict_of(res)
    assert line.startswith("VERDICT: TRUSTED: every parameter is constrained by the data and the detected corners "
                           "reach at least 75 % of the way to the image corners in every camera"), line


def test_not_a_result_folder_fails_naming_the_file(tmp_path):
    p = run("rosrun", "calibration_report", "calibration_report", str(tmp_path))
    assert p.returncode == 1
    assert "calibration.yaml: no such file" in p.stderr
    (tmp_path / "calibration.yaml").write_text("cameras: {cam0: {image_width: 10}}\n")
    p = run("rosrun", "calibration_report", "calibration_report", str(tmp_path))
    assert p.returncode == 1 and "missing key 'image_height'" in p.stderr, p.stderr


def test_frustum_reaches_the_image_border():
    """The frustum outline (the core's unproject of the border) lands on the image border, checked
    with an independent oracle: OpenCV's projectPoints."""
    import cv2
    from calibration_report import geometry
    from turntable_calibration_files.results import Camera
    d = {"image_width": 1920, "image_height": 1080, "camera_matrix": [1255.3, 0, 962.4, 0, 1254.6, 538.1, 0, 0, 1],
         "distortion_model": "plumb_bob", "distortion_coefficients": [-0.41, 0.24, 3e-4, -2e-4, -0.05],
         "T_platform_camera": np.eye(4).ravel().tolist()}
    cam = Camera("c", d, "test")
    apex, outline, corners = geometry.frustum(cam, 0.5, per_edge=6)
    assert outline.shape == (25, 3) and np.allclose(outline[:, 2], 0.5) and np.allclose(apex, 0.0)
    uv, _ = cv2.projectPoints(outline.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), cam.K, cam.dist)
    np.testing.assert_allclose(uv.reshape(-1, 2), geometry.image_border(1920, 1080, 6), atol=1e-6)
    np.testing.assert_allclose(corners, outline[[0, 6, 12, 18]])


def test_radtan_costs_vanish_without_k3():
    from calibration_report import report
    from turntable_calibration_files import Camera
    d = {"image_width": 1920, "image_height": 1080, "camera_matrix": [1255.3, 0, 962.4, 0, 1254.6, 538.1, 0, 0, 1],
         "distortion_model": "plumb_bob", "distortion_coefficients": [-0.41, 0.24, 3e-4, -2e-4, 0.0],
         "T_platform_camera": np.eye(4).ravel().tolist()}
    cam = Camera("c", d, "test")
    c = report.radtan_costs(cam)
    assert c["drop_image"] < 1e-6 and c["refit_image"] < 1e-6
    assert report.k3_corner_shift_px(cam) == 0.0
    d["distortion_coefficients"][4] = -0.05
    cam = Camera("c", d, "test")
    c = report.radtan_costs(cam)
    assert c["drop_image"] > 50 and 0 < c["refit_image"] < c["drop_image"]


def test_many_corners_are_drawn_as_cell_means(result_dir, tmp_path, monkeypatch):
    """Above MAX_SINGLE_ARROWS corners the vector figure switches to one mean arrow per cell."""
    from calibration_report import figures
    from turntable_calibration_files import ResultFolder
    result = ResultFolder(result_dir)
    monkeypatch.setattr(figures, "MAX_SINGLE_ARROWS", 100)
    name = figures.residual_vectors(result, 0, str(tmp_path))
    img = png_pixels(os.path.join(str(tmp_path), name))[..., :3]
    blue = np.abs(img * 255 - np.array([31, 119, 180])).max(axis=2) < 20
    monkeypatch.setattr(figures, "MAX_SINGLE_ARROWS", 100000)
    os.makedirs(tmp_path / "single")
    name = figures.residual_vectors(result, 0, str(tmp_path / "single"))
    img1 = png_pixels(os.path.join(str(tmp_path / "single"), name))[..., :3]
    blue1 = np.abs(img1 * 255 - np.array([31, 119, 180])).max(axis=2) < 20
    # Far fewer arrow pixels for the ~60 cell means than for the ~860 single arrows, but some.
    assert 200 < blue.sum() < 0.5 * blue1.sum(), (blue.sum(), blue1.sum())
