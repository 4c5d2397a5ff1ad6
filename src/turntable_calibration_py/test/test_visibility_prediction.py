"""Unit tests of the binding's visibility rule, centred pose and in-process predictor (installed
module: `source install/setup.bash` first). Oracles, named as such: OpenCV's projectPoints, and the
predict_uncertainty CLI (the same request through the executable must give the same answer)."""
import json
import math
import os
import subprocess
import tempfile

import cv2
import numpy as np
import pytest

import turntable_calibration_py as tcp

LENS = dict(width=1920, height=1080, fx=1255.3, fy=1254.6, cx=962.4, cy=538.1,
            dist=[-0.41, 0.24, 3e-4, -2e-4, -0.05])


def board_ahead(board, distance):
    T = np.eye(4)
    T[:3, 3] = np.array([0.0, 0.0, distance]) - tcp.boardCentre(board)
    return T


def oracle_project_plumb_bob(lens, X_C):
    K = np.array([[lens["fx"], 0, lens["cx"]], [0, lens["fy"], lens["cy"]], [0, 0, 1.0]])
    uv, _ = cv2.projectPoints(np.asarray(X_C, float).reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K,
                              np.asarray(lens["dist"], float))
    return uv.reshape(-1, 2)


def test_board_view_pixels_are_opencv_projections_with_distortion():
    cam = tcp.CameraIntrinsics(**LENS)
    board = tcp.BoardSpec(9, 6, 0.05)
    T_P_C = np.eye(4)
    T_B_W = board_ahead(board, 0.7)
    partial = 0
    for outer in np.radians([0.0, 15.0, 30.0, 34.0, 38.0, 40.0]):
        v = tcp.boardView(cam, T_P_C, board, T_B_W, outer, 0.0,
                          options=tcp.VisibilityOptions(margin_px=10.0, require_full_board=False))
        T_C_W = tcp.cameraFromBoard(T_P_C, T_B_W, outer, 0.0)
        X = board.cornerPositions() @ T_C_W[:3, :3].T + T_C_W[:3, 3]
        uv = oracle_project_plumb_bob(LENS, X)
        inside = [i for i, p in enumerate(uv) if 10 <= p[0] <= 1909 and 10 <= p[1] <= 1069]
        assert v.corner_ids == inside
        assert np.allclose(v.pixels, uv[inside], atol=1e-6)
        assert v.visible == (len(inside) >= 4)
        partial += 0 < len(inside) < 54
    assert partial >= 1  # the sweep leaves the image
    full = tcp.boardView(cam, T_P_C, board, T_B_W, math.radians(40.0), 0.0)
    assert not full.visible and "corners outside the image" in full.reason
    # further round, corners beyond the lens' fold-back radius (which OpenCV still maps into the
    # image) are not visible
    far = tcp.boardView(cam, T_P_C, board, T_B_W, math.radians(52.0), 0.0,
                        options=tcp.VisibilityOptions(require_full_board=False))
    assert far.num_fold_back > 0 and far.visible


def test_centred_pose_images_the_board_centre_at_the_principal_point():
    cam = tcp.CameraIntrinsics(**LENS)
    board = tcp.BoardSpec()
    c, s = math.cos(math.radians(31.0)), math.sin(math.radians(31.0))
    T_P_C = np.eye(4)
    T_P_C[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    T_P_C[:3, 3] = [-0.088, -0.0005, -0.019]
    T_B_W = board_ahead(board, 0.9)
    e = tcp.TurntableErrorModel(non_orthogonality=2e-3, axis_offset=0.003)
    outer, inner = tcp.centredPose(T_P_C, T_B_W, tcp.boardCentre(board), e)
    assert -35.0 < math.degrees(outer) < -20.0
    T_C_W = tcp.cameraFromBoard(T_P_C, T_B_W, outer, inner, e)
    X = T_C_W[:3, :3] @ tcp.boardCentre(board) + T_C_W[:3, 3]
    uv = oracle_project_plumb_bob(LENS, X[None, :])[0]
    assert abs(uv[0] - LENS["cx"]) < 1e-5 and abs(uv[1] - LENS["cy"]) < 1e-5
    with pytest.raises(tcp.NoCentredPose):
        tcp.centredPose(np.eye(4), np.eye(4), np.zeros(3))
    with pytest.raises(tcp.InvalidInput):
        tcp.centredPose(np.eye(4), np.full((4, 4), np.nan), np.zeros(3))


def _request():
    T1 = np.eye(4)
    c, s = math.cos(math.radians(31.0)), math.sin(math.radians(31.0))
    T1[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    T1[:3, 3] = [-0.088, -0.0005, -0.019]
    T_B_W = board_ahead(tcp.BoardSpec(), 0.9)
    cams = [{"name": n, "width": 1920, "height": 1080, "fx": 1200.0, "fy": 1200.0, "cx": 959.5, "cy": 539.5,
             "T_platform_camera": T.reshape(16).tolist()} for n, T in (("cam0", np.eye(4)), ("cam1", T1))]
    poses = []
    for cam, oc in (("cam0", 0.0), ("cam1", -26.8)):
        for i in range(4):
            for j in range(4):
                poses.append({"camera": cam, "placement": "board0", "outer": math.radians(oc + 3 * (i - 1.5)),
                              "inner": math.radians(3 * (j - 1.5))})
    poses.append({"camera": "cam0", "placement": "board0", "outer": math.radians(80.0), "inner": 0.0})
    return {"mode": "predict", "method": "both", "poses": poses,
            "rig": {"cameras": cams, "placements": [{"name": "board0", "inner_corners": [9, 6], "square_size": 0.05,
                                                     "T_base_board": T_B_W.reshape(16).tolist()}],
                    "margin_px": 20.0, "corner_sigma_px": 0.05}}


def _strip_seconds(doc):
    if isinstance(doc, dict):
        return {k: _strip_seconds(v) for k, v in doc.items() if k != "seconds"}
    if isinstance(doc, list):
        return [_strip_seconds(v) for v in doc]
    return doc


def _predict_uncertainty_exe():
    for prefix in os.environ.get("CMAKE_PREFIX_PATH", "").split(os.pathsep):
        p = os.path.join(prefix, "lib", "turntable_calibration_prediction", "predict_uncertainty")
        if prefix and os.access(p, os.X_OK):
            return p
    raise AssertionError("predict_uncertainty is not installed in the sourced workspace (CMAKE_PREFIX_PATH)")


def test_in_process_predictor_answers_as_the_cli():
    req = _request()
    answer = json.loads(tcp.predictUncertainty(json.dumps(req)))
    assert answer["core"]["usable"] and answer["information"]["usable"]
    assert answer["core"]["corners_per_pose"][:32] == [54] * 32
    assert answer["core"]["corners_per_pose"][32] == 0 and answer["core"]["pose_notes"][32]
    with tempfile.TemporaryDirectory() as d:
        qin, qout = os.path.join(d, "q.json"), os.path.join(d, "a.json")
        with open(qin, "w") as f:
            json.dump(req, f)
        subprocess.run([_predict_uncertainty_exe(), qin, qout], check=True)
        with open(qout) as f:
            cli = json.load(f)
    assert _strip_seconds(cli) == _strip_seconds(answer)


def test_bad_request_names_the_key():
    req = _request()
    req["mode"] = "guess"
    with pytest.raises(tcp.InvalidInput, match="mode"):
        tcp.predictUncertainty(json.dumps(req))
