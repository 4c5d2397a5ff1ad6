"""The result folder as the report reads it: the one reader is turntable_calibration_files (kept
importable here under its old names), plus the report's rotation helpers."""
import math

import numpy as np

from turntable_calibration_files.results import (Board, Camera, CalibrationFailed, CalibrationFile,  # noqa: F401
                                                 Estimate, FailedFolder, ObservedCamera, Relative, ResultFolder,
                                                 ResultFolderError, load_calibration, load_observations)


def rotation_to_rpy(R):
    """roll, pitch, yaw (rad) with R = Rz(yaw) Ry(pitch) Rx(roll)."""
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    roll = math.atan2(R[2, 1], R[2, 2])
    yaw = math.atan2(R[1, 0], R[0, 0])
    return roll, pitch, yaw


def rotation_angle(R):
    return math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0)))
