// Publishes a calibration.yaml (the turntable calibration's or the control-field calibration's)
// on /tf_static: <~parent_frame> → camN = T_platform_camera. For a control-field file (whose
// platform frame is cam0) this makes ~parent_frame coincide with cam0; only the camera-to-camera
// transforms matter to the positioning node.
//   rosrun multicam_positioning calibration_tf_publisher _calibration_file:=DIR/calibration.yaml
#include "multicam_positioning/calibration_file.h"

#include <ros/ros.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/static_transform_broadcaster.h>

int main(int argc, char** argv) {
  ros::init(argc, argv, "calibration_tf_publisher");
  ros::NodeHandle pnh("~");
  std::string path, parent;
  if (!pnh.getParam("calibration_file", path) || path.empty()) {
    ROS_FATAL("parameter ~calibration_file (path of a calibration.yaml) is required");
    return 1;
  }
  pnh.param<std::string>("parent_frame", parent, "turntable_platform");
  multicam_positioning::RigCalibration cal;
  try {
    cal = multicam_positioning::readCalibrationFile(path);
  } catch (const std::exception& e) {
    ROS_FATAL("%s", e.what());
    return 1;
  }
  tf2_ros::StaticTransformBroadcaster br;
  std::vector<geometry_msgs::TransformStamped> ts;
  for (const auto& c : cal.cameras) {
    geometry_msgs::TransformStamped t = tf2::eigenToTransform(c.T_platform_camera);
    t.header.stamp = ros::Time::now();
    t.header.frame_id = parent;
    t.child_frame_id = c.name;
    ts.push_back(t);
  }
  br.sendTransform(ts);
  ROS_INFO("published %zu camera transforms from %s (file's platform frame: %s%s) under %s", ts.size(), path.c_str(),
           cal.platform_frame.c_str(), cal.method.empty() ? "" : (", method " + cal.method).c_str(), parent.c_str());
  ros::spin();
  return 0;
}
