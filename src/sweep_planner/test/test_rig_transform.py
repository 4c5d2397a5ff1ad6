"""The rig description's poses go through the core's poseFromRpy: the config files keep their
meaning (rpy_deg = [roll about x, pitch about y, yaw about z], R = Rz(yaw)·Ry(pitch)·Rx(roll)).
Checked against an independent oracle: the formula rig.py used before, written out."""
import math
import os

import numpy as np
import pytest

from sweep_planner import planning
from sweep_planner.rig import load_rig, transform

CONFIG = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "config")


def oracle_transform_rz_ry_rx(translation, rpy_deg):
    r, p, y = (math.radians(v) for v in rpy_deg)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3] = Rz @ Ry @ Rx
    T[:3, 3] = translation
    return T


def oracle_pinhole(f, cx, cy, X_C):
    return np.stack([f * X_C[:, 0] / X_C[:, 2] + cx, f * X_C[:, 1] / X_C[:, 2] + cy], axis=1)


@pytest.mark.parametrize("rpy", [[0.0, 31.0, 0.0], [0.4, -0.3, 0.2], [10.0, -20.0, 30.0], [-90.0, 0.0, 5.0]])
def test_transform_is_rz_ry_rx(rpy):
    np.testing.assert_allclose(transform([0.1, -0.2, 0.3], rpy), oracle_transform_rz_ry_rx([0.1, -0.2, 0.3], rpy),
                               atol=1e-15)


def test_rig_nominal_gives_the_same_transforms_as_before():
    import yaml
    path = os.path.join(CONFIG, "rig_nominal.yaml")
    raw = yaml.safe_load(open(path))
    rig = load_rig(path)
    n = 0
    for name, c in raw["cameras"].items():
        m = c["T_platform_camera"]
        np.testing.assert_allclose(rig.cameras[name].T_platform_camera,
                                   oracle_transform_rz_ry_rx(m["translation_m"], m["rpy_deg"]), atol=1e-15)
        n += 1
    assert n >= 2
    # cam1 is turned 31 degrees about its y axis (the file's comment).
    R = rig.cameras["cam1"].T_platform_camera[:3, :3]
    assert abs(math.degrees(math.atan2(R[0, 2], R[2, 2])) - 31.0) < 1e-9


def test_planning_projection_matches_the_pinhole_oracle():
    rig = load_rig(os.path.join(CONFIG, "rig_nominal.yaml"))
    pl = rig.placements[0]
    for cam_name, cam in rig.cameras.items():
        for outer, inner in [(0.0, 0.0), (-0.5, 0.05), (0.1, -0.1)]:
            # every corner in front of the camera (no image bounds): the core's visibility rule
            view = planning.board_view(rig, cam_name, pl, outer, inner, margin=-1e9, full_board=False, min_corners=0)
            T_B_P = np.eye(4)
            T_B_P[:3, :3] = (oracle_transform_rz_ry_rx([0, 0, 0], [0, math.degrees(outer), 0])[:3, :3]
                             @ oracle_transform_rz_ry_rx([0, 0, 0], [math.degrees(inner), 0, 0])[:3, :3])
            T_C_W = np.linalg.inv(cam.T_platform_camera) @ np.linalg.inv(T_B_P) @ pl.T_base_board
            X = rig.board_points()
            X_C = X @ T_C_W[:3, :3].T + T_C_W[:3, 3]
            front = X_C[:, 2] > 1e-3
            assert view.corner_ids == [i for i in range(len(X)) if front[i]]
            np.testing.assert_allclose(view.pixels, oracle_pinhole(cam.f_px, cam.cx, cam.cy, X_C[front]), atol=1e-8)
