"""Drawing helpers for the sketches and the rviz markers: the image border and the frustum of a
camera, a rotation in words (roll/pitch/yaw, angle). The camera model and the rotations themselves
are the core's, through the binding turntable_calibration_py."""
import numpy as np

import turntable_calibration_py as tcp


def intrinsics(camera):
    """The core's CameraIntrinsics of a result camera (turntable_calibration_files.results.Camera: K, dist, distortion_model,
    width, height)."""
    return tcp.CameraIntrinsics.fromK(camera.K, camera.dist, camera.width, camera.height,
                                      getattr(camera, "distortion_model", "plumb_bob"))


def rotation_to_rpy(R):
    """roll, pitch, yaw (rad) with R = Rz(yaw) Ry(pitch) Rx(roll) (the core's rpyFromRotation)."""
    roll, pitch, yaw = tcp.rpyFromRotation(np.asarray(R, dtype=float))
    return float(roll), float(pitch), float(yaw)


def rotation_angle(R):
    """Angle of a rotation matrix, rad (norm of the core's rotation vector)."""
    return float(np.linalg.norm(tcp.rotationVector(np.asarray(R, dtype=float))))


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
    rays, ok = intrinsics(camera).unproject(border)
    xy = rays[:, :2]
    if not ok.all():
        # The distortion model folds back before the border: fall back to the pinhole field there.
        pin = tcp.CameraIntrinsics(fx=camera.fx, fy=camera.fy, cx=camera.cx, cy=camera.cy).unproject(border)[0]
        xy = np.where(ok[:, None], xy, pin[:, :2])
    outline = np.concatenate([xy * depth, np.full((len(xy), 1), depth)], axis=1)
    corners = outline[[0, per_edge, 2 * per_edge, 3 * per_edge]]
    return np.zeros(3), outline, corners
