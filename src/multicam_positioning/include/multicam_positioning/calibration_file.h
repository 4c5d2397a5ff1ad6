// calibration.yaml, the calibration contract shared with turntable_calibration (see its
// results_io.cpp): cameras.camN.{image_width, image_height, camera_matrix[9], distortion_model,
// distortion_coefficients[5], T_platform_camera[16 row-major, camera → platform]}, turntable_frame.
//
// The control-field calibration writes the same keys with `turntable_frame: cam0` (its platform
// frame IS cam0: T_platform_cam0 = identity) and `method: control_field`; readers that only need
// camera-to-camera transforms (T_cam0_camN = T_P_C0⁻¹ · T_P_CN) can use either file.
#pragma once

#include "multicam_positioning/errors.h"

#include <turntable_calibration_core/camera_model.h>

#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace multicam_positioning {

struct CalibratedCamera {
  std::string name;
  turntable_calibration::CameraIntrinsics intrinsics;
  Eigen::Isometry3d T_platform_camera = Eigen::Isometry3d::Identity();
  // Optional extras written by the control-field calibration: spread over the rig poses.
  int num_views = 0;
  Eigen::Vector3d rotation_spread_rad = Eigen::Vector3d::Zero();
  Eigen::Vector3d translation_spread_m = Eigen::Vector3d::Zero();
};

struct RigCalibration {
  std::string platform_frame = "turntable_platform";  // the file's turntable_frame
  std::string method;                                 // "turntable" (absent key), "control_field"
  std::vector<CalibratedCamera> cameras;              // in the file's order (sorted by name)

  const CalibratedCamera* camera(const std::string& name) const;
  /// T_from_to between two cameras (maps points from `to` into `from`); throws InvalidInput.
  Eigen::Isometry3d cameraToCamera(const std::string& from, const std::string& to) const;
};

/// Reads the contract keys (extra keys are ignored). Throws TargetFileError naming the key.
RigCalibration readCalibrationFile(const std::string& path);
RigCalibration readCalibrationString(const std::string& text, const std::string& source = "<string>");
/// Writes calibration.yaml text (contract keys, plus method and spreads when set).
std::string calibrationToYaml(const RigCalibration& c, const std::string& header_comment = "");
void writeCalibrationFile(const std::string& path, const RigCalibration& c, const std::string& header_comment = "");

}  // namespace multicam_positioning
