// calibration.yaml, the calibration contract: read and written by the one result-file library,
// turntable_calibration_io (calibration_file.h has the keys). These names are kept for the
// positioning package and its tools; the errors are TargetFileError naming the file and key
// ("<file>.cameras.cam0.image_height: ...", as the package's messages have always read).
//
// The control-field calibration writes the same keys with `turntable_frame: cam0` (its platform
// frame IS cam0: T_platform_cam0 = identity) and `method: control_field`; readers that only need
// camera-to-camera transforms (T_cam0_camN = T_P_C0⁻¹ · T_P_CN) can use either file.
#pragma once

#include "multicam_positioning/errors.h"

#include <turntable_calibration_io/calibration_file.h>

#include <string>

namespace multicam_positioning {

using CalibratedCamera = turntable_calibration::CalibrationFileCamera;
using RigCalibration = turntable_calibration::CalibrationFile;

/// Reads the contract keys (extra keys are ignored). Throws TargetFileError naming the key.
inline RigCalibration readCalibrationFile(const std::string& path) {
  return turntable_calibration::readCalibrationFile(path, &turntable_calibration::yaml_keys::raiseAs<TargetFileError>,
                                                    ".");
}
inline RigCalibration readCalibrationString(const std::string& text, const std::string& source = "<string>") {
  return turntable_calibration::parseCalibrationYaml(text, source,
                                                     &turntable_calibration::yaml_keys::raiseAs<TargetFileError>, ".");
}
/// Writes calibration.yaml text (contract keys, plus method and spreads when set).
inline std::string calibrationToYaml(const RigCalibration& c, const std::string& header_comment = "") {
  return turntable_calibration::calibrationFileYaml(c, header_comment);
}
/// Writes it atomically (temporary file, fsync, rename): the library's own function.
using turntable_calibration::writeCalibrationFile;

}  // namespace multicam_positioning
