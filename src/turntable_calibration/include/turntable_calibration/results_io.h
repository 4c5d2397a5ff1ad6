// The output folder of a calibration (the node and calibrate_bag write the same):
//   calibration.yaml        the contract: per camera image size, camera_matrix, plumb_bob
//                           distortion_coefficients, T_platform_camera (row-major 4x4, camera →
//                           platform, metres); plus sigmas, camera-to-camera transforms, turntable
//                           error model, board poses, residual statistics, warnings
//   camN.yaml               ROS camera_info YAML (camera_calibration_parsers)
//   camchain.yaml           Kalibr camchain (pinhole-radtan)
//   observations.yaml       the detections paired with the angles: a solve can be redone from it
//   residuals.yaml          per image and per corner residuals (for the report)
// Every file is written to a temporary name and renamed into place; an existing result is kept
// beside it as <name>.previous-<UTC time>.<ext>, never silently replaced.
#pragma once

#include "turntable_calibration/calibration_session.h"

#include <turntable_calibration_core/calibration.h>

#include <string>
#include <vector>

namespace turntable_calibration {

struct WrittenFiles {
  std::vector<std::string> files;      // written
  std::vector<std::string> kept;       // previous results kept beside
  std::vector<std::string> warnings;   // e.g. Kalibr's radtan dropping k3
};

/// Writes the results (refuses with CalibrationError if the result is not usable: then only the
/// observations and a calibration_failed.yaml with the reasons are written).
WrittenFiles writeResults(const std::string& dir, const CalibrationConfig& config, const PreparedData& data,
                          const CalibrationResult& result);

/// Writes observations.yaml only (also before a solve: nothing captured is lost).
std::string writeObservations(const std::string& dir, const CalibrationConfig& config, const PreparedData& data);

/// Reads observations.yaml back into PreparedData (cameras, placements, observations).
PreparedData readObservations(const std::string& path);

/// How far Kalibr's radtan model (no k3) would move the image corners for these intrinsics, px.
double k3CornerShiftPixels(const CameraIntrinsics& K);

/// Writes `content` to `path` atomically (temporary file, fsync, rename). If `path` exists and
/// `keep_previous` is set, the old file is first kept beside it (hard link, or copy) under
/// <name>.previous-<UTC>.<ext>, so `path` is never missing nor partial; returns that name (or "").
std::string writeFileAtomically(const std::string& path, const std::string& content, bool keep_previous);

}  // namespace turntable_calibration
