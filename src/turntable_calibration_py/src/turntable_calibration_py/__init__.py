"""Python binding of turntable_calibration_core (pybind11), like tf2_py beside tf2.

    import turntable_calibration_py as tcp
    cam = tcp.CameraIntrinsics(width=1920, height=1080, fx=1255.0, fy=1255.0, cx=959.5, cy=539.5,
                               dist=[-0.41, 0.24, 0.0, 0.0, -0.05])
    uv, valid = cam.project(points_C)        # (N, 3) in the optical frame -> (N, 2), (N,)
    rays, ok = cam.unproject(uv)             # (N, 2) -> (N, 3) rays (x, y, 1), converged mask
    T_B_P = tcp.platformPose(outer, inner, tcp.TurntableErrorModel(non_orthogonality=1e-4))

The math lives in the core (camera_model.h, kinematics.h, pose.h); this package only exposes it.
Names follow the core's C++ API. Errors are tcp.CalibrationError and its subclasses (InvalidInput,
...), mirroring the core's exceptions.h.
"""
from ._core import *  # noqa: F401,F403
