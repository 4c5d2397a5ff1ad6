// The positioning node (roscpp; thin over the library): synchronised sets of the rig's camera
// observations → one multi-camera PnP → the rig pose in the world. See README.md for the topics
// and parameters.
#pragma once

#include "multicam_positioning/multi_camera_pnp.h"
#include "multicam_positioning/targets.h"

#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace multicam_positioning {

class PositioningNode {
 public:
  /// Reads the parameters (throws std::runtime_error naming the key), subscribes and advertises.
  PositioningNode(ros::NodeHandle nh, ros::NodeHandle pnh);

 private:
  struct Correspondences {
    std::vector<Eigen::Vector3d> world;
    std::vector<Eigen::Vector2d> pixels;
    int sources = 0;        // how many of the camera's inputs (image, control points) arrived
    int unknown_ids = 0;    // control point ids not in the target description
    int boards_found = 0;
  };
  struct Set {
    ros::Time stamp;
    ros::WallTime first_arrival;
    std::map<int, Correspondences> cameras;
  };

  void readParameters();
  void imageCallback(const sensor_msgs::ImageConstPtr& msg, int camera);
  void controlPointsCallback(const sensor_msgs::PointCloudConstPtr& msg, int camera);
  void cameraInfoCallback(const sensor_msgs::CameraInfoConstPtr& msg, int camera);
  void flushTimer(const ros::WallTimerEvent&);
  Set& setFor(const ros::Time& stamp);
  void maybeSolve(const ros::Time& key);
  void solve(const Set& set);
  void setStatus(const std::string& level, const std::string& text);

  ros::NodeHandle nh_, pnh_;
  // Parameters.
  std::string targets_path_, calibration_file_, world_frame_, rig_frame_, platform_frame_, tf_child_frame_;
  std::vector<std::string> cameras_;
  bool use_images_ = false, use_control_points_ = false, publish_tf_ = true;
  double sync_tolerance_ = 0.002, sync_timeout_ = 1.0, tf_timeout_ = 0.1;
  PnpOptions pnp_;

  TargetDescription targets_;
  std::vector<std::optional<CameraIntrinsics>> intrinsics_;
  std::map<ros::Time, Set> sets_;
  ros::Time last_solved_;

  tf2_ros::Buffer tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
  std::vector<ros::Subscriber> subs_;
  ros::Publisher pose_pub_, pose_cov_pub_, status_pub_;
  ros::WallTimer flush_timer_;
  std::string last_status_;
};

}  // namespace multicam_positioning
