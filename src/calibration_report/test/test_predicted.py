"""The report's predicted-against-obtained section (issue 9) on a minimal result folder: the
installed calibration_report.predicted (`source install/setup.bash` first; ROS-free, no roscore)."""
import math
import os

import numpy as np
import yaml

from calibration_report import predicted as P
from turntable_calibration_files import ResultFolder

ARCSEC = math.pi / (180.0 * 3600.0)


def _result_folder(d):
    """A minimal result folder (calibration.yaml of a two-camera rig with sigmas)."""
    T1 = np.eye(4)
    T1[:3, 3] = [-0.088, 0, -0.019]
    cam = {"image_width": 1920, "image_height": 1080, "camera_matrix": [1255, 0, 960, 0, 1255, 540, 0, 0, 1],
           "distortion_model": "plumb_bob", "distortion_coefficients": [-0.4, 0.24, 0, 0, -0.05],
           "T_platform_camera": np.eye(4).reshape(16).tolist(),
           "intrinsics": {"fx": {"value": 1255.0, "sigma": 0.5}, "cx": {"value": 960.0, "sigma": 0.2}}}
    cal = {"turntable_frame": "turntable_platform", "cameras": {"cam0": cam, "cam1": dict(cam, T_platform_camera=T1.reshape(16).tolist())},
           "camera_to_camera": [{"from": "cam0", "to": "cam1", "T_from_to": T1.reshape(16).tolist(),
                                 "rotation_sigma_rad": [v * ARCSEC for v in (10, 20, 5)],
                                 "translation_sigma_m": [1e-4, 5e-5, 3e-4]}],
           "rms_px": 0.07, "sigma0_px": 0.06}
    os.makedirs(d, exist_ok=True)
    yaml.safe_dump(cal, open(os.path.join(d, "calibration.yaml"), "w"))
    return d


def test_report_section_predicted_against_obtained(tmp_path):
    d = _result_folder(str(tmp_path / "result"))
    doc = {"plan": {"kind": "planned", "num_poses": 40}, "corner_sigma_px": 0.05,
           "cameras": {"cam0": {"intrinsics_sigma": {"fx": 0.25, "cx": 0.1}}},
           "camera_to_camera": [{"from": "cam0", "to": "cam1", "rotation_sigma_arcsec": [5, 10, 2.5],
                                 "translation_sigma_mm": [0.05, 0.025, 0.15]}]}
    path = os.path.join(d, "predicted.yaml")
    yaml.safe_dump(doc, open(path, "w"))
    assert P.find_predicted(d) == path
    html = P.section(ResultFolder(d), P.load_predicted(path), path)
    assert "Predicted before the sweep against obtained" in html
    # obtained / predicted = 2 everywhere in this folder
    assert html.count("<td>2.00</td>") == 6 + 2, html
    assert "<td>10.00</td>" in html and "<td>0.1500</td>" in html
