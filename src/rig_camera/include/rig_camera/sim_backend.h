// The sim backend: renders the rig_sim world's true camera at the latest TRUE turntable angles,
// received as sensor_msgs/JointState (joints turntable_outer, turntable_inner, rad) from the sim
// turntable driver on /sim/turntable/true_joint_states. The board placements standing in the
// world follow /sim/board_placements (the sim "operator" moves the board between segments).
#pragma once

#include "rig_camera/camera_backend.h"
#include "rig_sim/renderer.h"

#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>

#include <memory>
#include <mutex>
#include <string>

namespace rig_camera {

struct SimBackendParams {
  std::string sim_world;     // path of the sim world YAML (config/sim_world.yaml)
  std::string sim_camera;    // camera of the sim world to render
  std::string joint_states_topic = "/sim/turntable/true_joint_states";
  std::string outer_joint = "turntable_outer";
  std::string inner_joint = "turntable_inner";
  // Which board placements of the sim world stand now: std_msgs/String, comma-separated names,
  // followed by every sim camera node; each applies it and answers on board_placements_applied_topic
  // with "<camera>:<names now up>" (or "<camera>:error: <why>"). "" = not followed.
  std::string board_placements_topic = "/sim/board_placements";
  std::string board_placements_applied_topic = "/sim/board_placements_applied";
};

class SimBackend : public CameraBackend {
 public:
  /// Loads the world (throws rig_sim::SimWorldError naming the key) and subscribes with `nh`.
  SimBackend(ros::NodeHandle nh, const SimBackendParams& params);

  std::string kind() const override { return "sim"; }
  std::string describe() const override;
  bool grab(cv::Mat* image, std::string* error) override;

 private:
  void onJointState(const sensor_msgs::JointState::ConstPtr& msg);
  void onBoardPlacements(const std_msgs::String::ConstPtr& msg);

  SimBackendParams params_;
  std::unique_ptr<rig_sim::Renderer> renderer_;
  ros::Subscriber sub_;
  ros::Subscriber placements_sub_;
  ros::Publisher placements_applied_pub_;
  std::mutex render_mutex_;  // the renderer: one frame at a time, placements changed between frames

  std::mutex state_mutex_;
  bool have_state_ = false;
  std::string state_error_;  // why the last joint state could not be used, if it could not
  double outer_ = 0.0, inner_ = 0.0;
  ros::Time state_stamp_;
};

}  // namespace rig_camera
