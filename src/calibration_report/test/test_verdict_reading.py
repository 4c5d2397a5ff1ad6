"""The verdict reads what it needs of a large result folder (issue 14): residuals.yaml's per-image
part only, not its per-corner rows (the installed modules; `source install/setup.bash` first)."""
import os

import numpy as np
import pytest
import yaml

from calibration_report import verdict as V
from turntable_calibration_files import ResultFolder, ResultFolderError


def _folder(d, outlier):
    cam = {"image_width": 1920, "image_height": 1080, "camera_matrix": [1255, 0, 960, 0, 1255, 540, 0, 0, 1],
           "distortion_model": "plumb_bob", "distortion_coefficients": [-0.4, 0.24, 0, 0, -0.05],
           "T_platform_camera": np.eye(4).reshape(16).tolist(),
           "intrinsics": {"fx": {"value": 1255.0, "sigma": 0.5}}}
    os.makedirs(d, exist_ok=True)
    yaml.safe_dump({"turntable_frame": "turntable_platform", "cameras": {"cam0": cam}, "rms_px": 0.07,
                    "sigma0_px": 0.06, "rank": 9, "num_parameters": 9}, open(os.path.join(d, "calibration.yaml"), "w"))
    images = [{"image": "cam0@%d" % i, "camera": "cam0", "rms_px": 0.07, "outlier": outlier and i == 1}
              for i in range(3)]
    with open(os.path.join(d, "residuals.yaml"), "w") as f:
        f.write(yaml.safe_dump({"images": images}))
        # The per-corner rows, here not even YAML: only a reader that stops before them succeeds.
        f.write("corners:\n  - [0, 0, 1, 2, 0.1, 0.1, 0]\n  - [0, 1, : not yaml {\n")
    return d


def test_verdict_reads_the_images_of_residuals_without_the_corner_rows(tmp_path):
    d = _folder(str(tmp_path / "outlier"), outlier=True)
    with pytest.raises(ResultFolderError, match="residuals.yaml: not valid YAML"):
        ResultFolder(d)  # the report reads every row
    partial = ResultFolder(d, residual_corners=False)
    assert [im["image"] for im in partial.images] == ["cam0@0", "cam0@1", "cam0@2"]
    assert partial.corners.shape == (0, 7)
    v = V.verdict(d)
    assert not v.trusted and "1 image(s) fit much worse than the others (cam0@1)" in v.reason, v.reason
    # Without an outlier image the verdict goes on to the next check (no observations: the lens reach).
    v = V.verdict(_folder(str(tmp_path / "clean"), outlier=False))
    assert "NOT TRUSTED near the image edges" in v.reason, v.reason


def _fit_check(passed):
    cam1 = {"passed": passed, "summary": "cam1: residual 0.728 px over 35 images",
            "causes": ["its lens is not plumb_bob: plumb_bob leaves 0.728 px of residual, equidistant 0.005 px"],
            "advice": "use model: equidistant (or model: auto) for cam1"}
    cam0 = {"passed": passed, "summary": "cam0: residual 0.125 px over 35 images", "collateral_of": "cam1",
            "causes": ["its misfit goes with cam1's (lens model)"], "advice": cam1["advice"]}
    return {"passed": passed, "advice": "" if passed else cam1["advice"], "left_out": [],
            "cameras": {"cam0": cam0, "cam1": cam1}}


def test_a_refusal_for_a_misfit_puts_the_fit_first(tmp_path):
    # calibration_failed.yaml with the fit check (issue 29): the verdict names the camera whose own
    # fit fails (not the collateral one) and its advice, never advice about the image edges.
    d = str(tmp_path)
    yaml.safe_dump({"usable": False, "errors": ["the fit fails, so the result is not reported: cam0 ...",
                                                "the fit fails, so the result is not reported: cam1 ..."],
                    "warnings": [], "fit_check": _fit_check(False)}, open(os.path.join(d, "calibration_failed.yaml"), "w"))
    v = V.verdict(d)
    assert not v.trusted
    assert v.reason.startswith("REFUSED, no calibration was written: the fit fails: cam1: residual 0.728 px"), v.reason
    assert "to do: use model: equidistant (or model: auto) for cam1, then calibrate again" in v.reason, v.reason
    assert "coverage plan" not in v.reason and "image edges" not in v.reason


def test_a_misfit_written_on_request_is_not_trusted_with_the_misfit_first(tmp_path):
    d = _folder(str(tmp_path), outlier=False)
    c = yaml.safe_load(open(os.path.join(d, "calibration.yaml")))
    c["fit_check"] = _fit_check(False)
    yaml.safe_dump(c, open(os.path.join(d, "calibration.yaml"), "w"))
    v = V.verdict(d)
    assert not v.trusted and v.reason.startswith("NOT TRUSTED: the fit fails (written only because "
                                                 "solver.accept_misfit is set): cam1"), v.reason
    # A fit that passed changes nothing of the rest of the verdict.
    c["fit_check"] = _fit_check(True)
    yaml.safe_dump(c, open(os.path.join(d, "calibration.yaml"), "w"))
    assert "NOT TRUSTED near the image edges" in V.verdict(d).reason


def test_images_repeating_their_errors_are_named_in_the_verdict(tmp_path):
    # The fit check's test 5: a camera whose images repeat each other's errors passes (the fit is
    # right), its sigmas count the images as the fewer they are worth, and the verdict says how many.
    d = _folder(str(tmp_path), outlier=False)
    c = yaml.safe_load(open(os.path.join(d, "calibration.yaml")))
    fit = _fit_check(True)
    fit["cameras"]["cam0"].update({"num_images": 1200, "variance_inflation": 10.0, "error_correlation": 9.0})
    fit["cameras"]["cam1"].update({"num_images": 35, "variance_inflation": 1.0, "error_correlation": 0.01})
    c["fit_check"] = fit
    yaml.safe_dump(c, open(os.path.join(d, "calibration.yaml"), "w"))
    v = V.verdict(d)
    assert "NOT TRUSTED near the image edges" in v.reason, v.reason
    assert v.reason.endswith("the images of cam0 repeat each other's errors, and their sigmas count them as "
                             "120 of 1200 independent ones"), v.reason
    assert ResultFolder(d, residual_corners=False).fit_check.repeated() == [("cam0", 1200, 10.0)]
    # Independent images: nothing said.
    fit["cameras"]["cam0"]["variance_inflation"] = 1.0
    yaml.safe_dump(c, open(os.path.join(d, "calibration.yaml"), "w"))
    assert "repeat each other's errors" not in V.verdict(d).reason
