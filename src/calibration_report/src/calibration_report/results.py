"""The result folder as the report reads it: the one reader is turntable_calibration_files (kept
importable here under its old names), plus the report's rotation helpers."""
import numpy as np
import turntable_calibration_py as tcp

from turntable_calibration_files.results import (Board, Camera, CalibrationFailed, CalibrationFile,  # noqa: F401
                                                 Estimate, FailedFolder, ObservedCamera, Relative, ResultFolder,
                                                 ResultFolderError, load_calibration, load_observations)


def rotation_to_rpy(R):
    """roll, pitch, yaw (rad) with R = Rz(yaw) Ry(pitch) Rx(roll) (the core's rpyFromRotation)."""
    roll, pitch, yaw = tcp.rpyFromRotation(np.asarray(R, dtype=float))
    return float(roll), float(pitch), float(yaw)


def rotation_angle(R):
    """Angle of a rotation matrix, rad (norm of the core's rotation vector)."""
    return float(np.linalg.norm(tcp.rotationVector(np.asarray(R, dtype=float))))
