"""Camera geometry for the sketches and the rviz markers: plumb_bob projection, its inverse, and
the frustum outline of a camera from its intrinsics. numpy only."""
import math

import numpy as np


def distort(xy, dist):
    """Normalised undistorted (N x 2) -> normalised distorted, OpenCV plumb_bob (k1 k2 p1 p2 k3)."""
    k1, k2, p1, p2, k3 = dist
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 ** 3
    return np.stack([x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                     y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y], axis=1)


def project(K, dist, X_C):
    """Camera-frame points (N x 3, z > 0) -> pixels (N x 2)."""
    X_C = np.asarray(X_C, dtype=float)
    xy = X_C[:, :2] / X_C[:, 2:3]
    d = distort(xy, dist)
    return np.stack([K[0, 0] * d[:, 0] + K[0, 1] * d[:, 1] + K[0, 2], K[1, 1] * d[:, 1] + K[1, 2]], axis=1)


def undistort(K, dist, uv, iterations=50):
    """Pixels (N x 2) -> normalised undistorted coordinates by damped Gauss-Newton on the forward
    model (robust for the strong barrel distortion of wide lenses, where the fixed-point iteration
    diverges near the image corners). Returns (xy, converged mask: reprojection < 1e-3 px)."""
    uv = np.asarray(uv, dtype=float)
    target = np.stack([(uv[:, 0] - K[0, 2] - K[0, 1] * (uv[:, 1] - K[1, 2]) / K[1, 1]) / K[0, 0],
                       (uv[:, 1] - K[1, 2]) / K[1, 1]], axis=1)
    x = target.copy()
    h = 1e-7
    for _ in range(iterations):
        f = distort(x, dist) - target
        jx = (distort(x + [h, 0.0], dist) - distort(x, dist)) / h
        jy = (distort(x + [0.0, h], dist) - distort(x, dist)) / h
        det = jx[:, 0] * jy[:, 1] - jy[:, 0] * jx[:, 1]
        det = np.where(np.abs(det) < 1e-12, 1e-12, det)
        dx = (jy[:, 1] * f[:, 0] - jy[:, 0] * f[:, 1]) / det
        dy = (-jx[:, 1] * f[:, 0] + jx[:, 0] * f[:, 1]) / det
        step = np.stack([dx, dy], axis=1)
        # Damping: halve the step where it does not reduce the error.
        err0 = np.linalg.norm(f, axis=1)
        scale = np.ones(len(x))
        for _ in range(8):
            trial = x - step * scale[:, None]
            worse = np.linalg.norm(distort(trial, dist) - target, axis=1) > err0
            if not worse.any():
                break
            scale = np.where(worse, scale * 0.5, scale)
        x = x - step * scale[:, None]
        if np.max(np.linalg.norm(distort(x, dist) - target, axis=1)) * K[0, 0] < 1e-6:
            break
    residual_px = np.linalg.norm(distort(x, dist) - target, axis=1) * K[0, 0]
    return x, residual_px < 1e-3


def image_border(width, height, per_edge=8):
    """Pixel points around the image border, clockwise from the top-left corner, closed."""
    w, h = width - 1.0, height - 1.0
    t = np.linspace(0.0, 1.0, per_edge, endpoint=False)
    top = np.stack([t * w, 0 * t], axis=1)
    right = np.stack([0 * t + w, t * h], axis=1)
    bottom = np.stack([w - t * w, 0 * t + h], axis=1)
    left = np.stack([0 * t, h - t * h], axis=1)
    pts = np.concatenate([top, right, bottom, left, [[0.0, 0.0]]])
    return pts


def frustum(camera, depth, per_edge=8):
    """The camera's field of view as a pyramid in its optical frame (metres): returns (apex (3,),
    outline (M x 3) at z = depth, closed; corners (4 x 3) at z = depth, TL TR BR BL). The image
    border is unprojected through the distortion, so a barrel lens shows its true, curved field."""
    border = image_border(camera.width, camera.height, per_edge)
    xy, ok = undistort(camera.K, camera.dist, border)
    if not ok.all():
        # The distortion model folds back before the border: fall back to the pinhole field there.
        pin = np.stack([(border[:, 0] - camera.K[0, 2]) / camera.K[0, 0],
                        (border[:, 1] - camera.K[1, 2]) / camera.K[1, 1]], axis=1)
        xy = np.where(ok[:, None], xy, pin)
    outline = np.concatenate([xy * depth, np.full((len(xy), 1), depth)], axis=1)
    corners = outline[[0, per_edge, 2 * per_edge, 3 * per_edge]]
    return np.zeros(3), outline, corners


def transform(T, P):
    P = np.asarray(P, dtype=float).reshape(-1, 3)
    return P @ T[:3, :3].T + T[:3, 3]


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=float)


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=float)


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=float)


def platform_pose(outer, inner, non_orthogonality=0.0, axis_offset=0.0, outer_scale=0.0, inner_scale=0.0):
    """T_base_platform = RotY(outer') . [RotZ(gamma) | (0, 0, d)] . RotX(inner') (DESIGN.md §2)."""
    Ry, E, Rx = np.eye(4), np.eye(4), np.eye(4)
    Ry[:3, :3] = rot_y(outer * (1.0 + outer_scale))
    E[:3, :3] = rot_z(non_orthogonality)
    E[2, 3] = axis_offset
    Rx[:3, :3] = rot_x(inner * (1.0 + inner_scale))
    return Ry @ E @ Rx
