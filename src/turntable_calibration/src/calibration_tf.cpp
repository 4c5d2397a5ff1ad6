#include "turntable_calibration/calibration_tf.h"

#include <turntable_calibration_core/exceptions.h>

#include <ros/ros.h>
#include <tf2_eigen/tf2_eigen.h>
#include <yaml-cpp/yaml.h>

#include <sys/stat.h>

#include <cmath>
#include <tuple>

namespace turntable_calibration {

namespace {

std::string calibrationPath(const std::string& path) {
  struct stat st;
  if (stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) return path + "/calibration.yaml";
  return path;
}

geometry_msgs::TransformStamped transform(const std::string& parent, const std::string& child,
                                          const Eigen::Isometry3d& T, const ros::Time& stamp) {
  geometry_msgs::TransformStamped t = tf2::eigenToTransform(T);
  t.header.stamp = stamp;
  t.header.frame_id = parent;
  t.child_frame_id = child;
  return t;
}

}  // namespace

std::vector<geometry_msgs::TransformStamped> calibrationTransforms(const CalibrationFile& file,
                                                                  const CalibrationTfOptions& options,
                                                                  const ros::Time& stamp) {
  const std::string parent = options.parent_frame.empty() ? file.platform_frame : options.parent_frame;
  std::vector<geometry_msgs::TransformStamped> out;
  for (const auto& c : file.cameras)
    out.push_back(transform(parent, options.frame_prefix + c.name, c.T_platform_camera, stamp));
  if (options.turntable_angles)
    out.push_back(transform(options.base_frame, parent,
                            platformPose(options.turntable_angles->first, options.turntable_angles->second,
                                         file.turntable),
                            stamp));
  return out;
}

CalibrationFile publishCalibrationFile(tf2_ros::StaticTransformBroadcaster& broadcaster, const std::string& path,
                                       const CalibrationTfOptions& options) {
  const CalibrationFile file = readCalibrationFile(calibrationPath(path));
  broadcaster.sendTransform(calibrationTransforms(file, options, ros::Time::now()));
  return file;
}

int calibrationTfPublisherMain(int argc, char** argv) {
  ros::init(argc, argv, "calibration_tf_publisher");
  ros::NodeHandle pnh("~");
  std::string path;
  if (!pnh.getParam("calibration_file", path) || path.empty()) {
    ROS_FATAL("parameter ~calibration_file (path of a calibration.yaml, or its folder) is required");
    return 1;
  }
  CalibrationTfOptions options;
  bool use_file_frame = false;
  pnh.param<std::string>("parent_frame", options.parent_frame, "turntable_platform");
  pnh.param("use_file_frame", use_file_frame, false);
  if (use_file_frame) options.parent_frame.clear();
  pnh.param<std::string>("frame_prefix", options.frame_prefix, "");
  pnh.param<std::string>("base_frame", options.base_frame, "turntable_base");
  double rate = 1.0;
  pnh.param("rate", rate, 1.0);
  if (!std::isfinite(rate) || rate < 0.0) {
    ROS_FATAL("parameter ~rate must be >= 0 (got %g)", rate);
    return 1;
  }
  if (pnh.hasParam("turntable_pose_deg")) {
    std::vector<double> deg;
    std::string text;
    // roscpp reads `_turntable_pose_deg:=[10, -5]` on the command line as the string "[10, -5]".
    if (!pnh.getParam("turntable_pose_deg", deg) && pnh.getParam("turntable_pose_deg", text)) {
      try {
        deg = YAML::Load(text).as<std::vector<double>>();
      } catch (const YAML::Exception&) {
        deg.clear();
      }
    }
    if (deg.size() != 2 || !std::isfinite(deg[0]) || !std::isfinite(deg[1])) {
      ROS_FATAL("parameter ~turntable_pose_deg must be [outer, inner] in degrees");
      return 1;
    }
    options.turntable_angles = std::make_pair(deg[0] * M_PI / 180.0, deg[1] * M_PI / 180.0);
  }
  const std::string file_path = calibrationPath(path);
  tf2_ros::StaticTransformBroadcaster br;
  auto signature = [&]() {
    struct stat st;
    if (stat(file_path.c_str(), &st) != 0) return std::make_tuple<long long, long long, long long>(-1, -1, -1);
    return std::make_tuple<long long, long long, long long>(
        static_cast<long long>(st.st_mtim.tv_sec) * 1000000000LL + st.st_mtim.tv_nsec,
        static_cast<long long>(st.st_size), static_cast<long long>(st.st_ino));
  };
  auto last = signature();
  std::string problem;
  auto publish = [&](bool first) {
    try {
      const CalibrationFile cal = publishCalibrationFile(br, file_path, options);
      ROS_INFO("published %zu camera transforms from %s (file's platform frame: %s%s) under %s", cal.cameras.size(),
               file_path.c_str(), cal.platform_frame.c_str(), cal.method.empty() ? "" : (", method " + cal.method).c_str(),
               (options.parent_frame.empty() ? cal.platform_frame : options.parent_frame).c_str());
      problem.clear();
      return true;
    } catch (const std::exception& e) {
      if (first) {
        ROS_FATAL("%s", e.what());
      } else if (problem != e.what()) {
        ROS_WARN("%s (keeping the last transforms)", e.what());
        problem = e.what();
      }
      return false;
    }
  };
  if (!publish(true)) return 1;
  ros::Timer timer;
  if (rate > 0.0)
    timer = pnh.createTimer(ros::Duration(1.0 / rate), [&](const ros::TimerEvent&) {
      const auto now = signature();
      if (now == last) return;
      last = now;
      publish(false);
    });
  ros::spin();
  return 0;
}

}  // namespace turntable_calibration
