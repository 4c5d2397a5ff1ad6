// calibration.yaml, the result contract (README "The output folder"), read and written here only.
//
// Contract keys (never renamed):
//   turntable_frame: turntable_platform
//   cameras:
//     camN: {image_width, image_height, camera_matrix [9, row-major], distortion_model (plumb_bob,
//            rational_polynomial or equidistant, ROS camera_info's names; plumb_bob if absent),
//            distortion_coefficients (in camera_info's D order: plumb_bob [k1 k2 p1 p2 k3],
//            rational_polynomial [k1 k2 p1 p2 k3 k4 k5 k6], equidistant [k1 k2 k3 k4]),
//            T_platform_camera [16, row-major 4x4, camera → platform, metres]}
// Extensions written by the calibration (readers ignore what they do not need): per camera model,
// image_topic, rms_px, num_images, num_corners, intrinsics / T_platform_camera_parameters
// ({value, sigma, fixed, unit}); where the camera's time is modelled (a clock offset or line delay
// given or estimated): time_offset_s (camera clock minus turntable clock), time_offset_sigma_s
// (when estimated), time_offset_estimated, rolling_shutter_line_delay_us (per image row),
// rolling_shutter_line_delay_sigma_us, rolling_shutter_line_delay_estimated; camera_to_camera, turntable, boards, rms_px, sigma0_px,
// num_observations, num_residuals, num_parameters, rank, num_outliers, warnings, created,
// model_covariance (the joint covariance of the camera and turntable parameters).
// The control-field calibration writes the contract keys with `turntable_frame: cam0` (its
// platform IS cam0), `method: control_field` and per camera num_views and the pose spreads.
#pragma once

#include <turntable_calibration_core/calibration.h>
#include <turntable_calibration_core/camera_model.h>
#include <turntable_calibration_core/kinematics.h>
#include <turntable_calibration_core/yaml_keys.h>

#include <Eigen/Geometry>

#include <limits>
#include <map>
#include <string>
#include <vector>

namespace turntable_calibration {

struct CalibrationFileCamera {
  std::string name;
  CameraModelKind model = CameraModelKind::kPlumbBob;  // extension key `model` (plumb_bob if absent)
  CameraIntrinsics intrinsics;
  Eigen::Isometry3d T_platform_camera = Eigen::Isometry3d::Identity();
  std::string image_topic;  // extension key, "" if absent
  // Extension keys (0 / NaN / false if absent: the time was not modelled): the camera's clock
  // offset (s, camera minus turntable) and rolling-shutter line delay (us per row), their 1-sigma
  // when estimated, and whether each was estimated (else given).
  double time_offset_s = 0.0, time_offset_sigma_s = std::numeric_limits<double>::quiet_NaN();
  bool time_offset_estimated = false;
  double rolling_shutter_line_delay_us = 0.0;
  double rolling_shutter_line_delay_sigma_us = std::numeric_limits<double>::quiet_NaN();
  bool rolling_shutter_line_delay_estimated = false;
  // Written by the control-field calibration: the number of rig poses and the spread over them.
  int num_views = 0;
  Eigen::Vector3d rotation_spread_rad = Eigen::Vector3d::Zero();
  Eigen::Vector3d translation_spread_m = Eigen::Vector3d::Zero();
};

/// The contract part of a calibration.yaml (what every consumer reads).
struct CalibrationFile {
  std::string platform_frame = "turntable_platform";  // the file's turntable_frame
  std::string method;                                 // "" (turntable), "control_field"
  std::vector<CalibrationFileCamera> cameras;         // in the file's order
  // The calibrated turntable error model (`turntable: {non_orthogonality: {value}, ...}`; a part
  // absent or unobservable reads as 0). Not written by calibrationFileYaml.
  TurntableErrorModel turntable;
  // Extensions read when present (not written by calibrationFileYaml): the boards of the
  // calibration (`boards: [{name, inner_corners, square_size}]`) and its a-posteriori corner
  // noise `sigma0_px` (0 if absent), and `covariance_sigma_px`, the corner noise its covariance
  // counts (sigma0 less the paired angles' share; 0 when absent: then sigma0's).
  std::vector<BoardSpec> boards;
  double sigma0_px = 0.0;
  double covariance_sigma_px = 0.0;
  // Extension read when present (not written by calibrationFileYaml): `model_covariance:
  // {parameters: [names], matrix: [n*n, row-major]}`, the joint covariance of the calibrated camera
  // and turntable parameters (CalibrationResult::model_covariance); empty in older files.
  std::vector<std::string> covariance_parameters;
  Eigen::MatrixXd covariance;

  const CalibrationFileCamera* camera(const std::string& name) const;
  /// T_from_to between two cameras (maps points from `to` into `from`); throws InvalidInput.
  Eigen::Isometry3d cameraToCamera(const std::string& from, const std::string& to) const;
};

/// Reads the contract keys of a calibration.yaml (extra keys are ignored). A camera that cannot be
/// used (a key missing or of the wrong type, a non-rigid T_platform_camera, an unknown distortion
/// model or a coefficient count that does not fit it, non-positive focal lengths) is refused: the error names the file, the
/// camera and the key ("DIR/calibration.yaml: cameras.cam1.T_platform_camera: expected 16 values,
/// got 12"); a camera is never dropped. `raise` chooses the exception type (default
/// FileFormatError), `sep` what separates the file from the key path.
CalibrationFile readCalibrationFile(const std::string& path,
                                    yaml_keys::RaiseFn raise = &yaml_keys::raiseAs<FileFormatError>,
                                    const std::string& sep = ": ");
CalibrationFile parseCalibrationYaml(const std::string& text, const std::string& source = "<string>",
                                     yaml_keys::RaiseFn raise = &yaml_keys::raiseAs<FileFormatError>,
                                     const std::string& sep = ": ");

/// The contract keys (plus model/image_topic when set, method and spreads when set) as YAML text.
/// `precision`: significant digits of the numbers. Throws InvalidInput for a camera that could not
/// be read back (non-finite numbers, non-rigid transform, empty name, no camera).
std::string calibrationFileYaml(const CalibrationFile& c, const std::string& header_comment = "",
                                int precision = 12);
/// calibrationFileYaml written atomically (without keeping a previous file).
void writeCalibrationFile(const std::string& path, const CalibrationFile& c, const std::string& header_comment = "");

/// What a result file says beside the solve's result.
struct ResultFileContext {
  std::string turntable_frame = "turntable_platform";
  std::map<std::string, std::string> image_topics;  // per camera name; absent: /<name>/image_raw
  int num_observations = 0;
  std::string created;  // UTC time; "" = now
};

/// The full calibration.yaml of a solve (contract keys and every extension); validated like
/// calibrationFileYaml.
std::string calibrationResultYaml(const CalibrationResult& result, const ResultFileContext& context);

/// calibration_failed.yaml of a result that is not usable: its errors and warnings, model: auto's
/// choices and the goodness-of-fit check (fit_check.h) when they ran.
std::string calibrationFailedYaml(const CalibrationResult& result);

/// The contract part of a solve's result (what calibrationResultYaml writes, read back).
CalibrationFile toCalibrationFile(const CalibrationResult& result, const ResultFileContext& context);

}  // namespace turntable_calibration
