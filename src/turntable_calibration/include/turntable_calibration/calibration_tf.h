// The one /tf_static publisher of a result file (calibration.yaml): <parent> → camN =
// T_platform_camera for every camera of the file, optionally <base_frame> → <platform> at given
// turntable angles with the file's turntable error model (to look at a result without a
// turntable driver). Used by the calibration node (the existing result at start-up and every new
// result), the calibration_tf_publisher tool and, through the tool, calibration_report's
// rig_markers.
#pragma once

#include <turntable_calibration_io/calibration_file.h>

#include <geometry_msgs/TransformStamped.h>
#include <ros/time.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace turntable_calibration {

struct CalibrationTfOptions {
  std::string parent_frame;     // "" = the file's turntable_frame
  std::string frame_prefix;     // prepended to every camera frame
  std::optional<std::pair<double, double>> turntable_angles;  // (outer, inner) rad: also base → platform
  std::string base_frame = "turntable_base";
};

/// The transforms of a calibration file (no camera is ever dropped: the file was read whole).
std::vector<geometry_msgs::TransformStamped> calibrationTransforms(const CalibrationFile& file,
                                                                  const CalibrationTfOptions& options,
                                                                  const ros::Time& stamp);

/// Reads `path` (a calibration.yaml, or the folder holding it) and sends its transforms on
/// /tf_static. A file with a camera that cannot be used is refused whole: FileFormatError naming
/// the file, the camera and the key, nothing sent. Returns the file read.
CalibrationFile publishCalibrationFile(tf2_ros::StaticTransformBroadcaster& broadcaster, const std::string& path,
                                       const CalibrationTfOptions& options = CalibrationTfOptions());

/// The calibration_tf_publisher tool (rosrun turntable_calibration calibration_tf_publisher):
/// parameters ~calibration_file (required), ~parent_frame (turntable_platform), ~use_file_frame (false: true = the file's turntable_frame),
/// ~frame_prefix (""), ~turntable_pose_deg ([outer, inner], optional), ~base_frame
/// (turntable_base), ~rate (1 Hz: the file is published again when it changes; a malformed new
/// file keeps the last transforms and says why; 0 = never reload). Returns the exit code.
int calibrationTfPublisherMain(int argc, char** argv);

}  // namespace turntable_calibration
