// The sim backend: renders the rig_sim world's true camera at the latest TRUE turntable angles,
// received as sensor_msgs/JointState (joints turntable_outer, turntable_inner, rad) from the sim
// turntable driver on /sim/turntable/true_joint_states.
#pragma once

#include "rig_camera/camera_backend.h"
#include "rig_sim/renderer.h"

#include <ros/ros.h>
#include <sensor_msgs/JointState.h>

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

  SimBackendParams params_;
  std::unique_ptr<rig_sim::Renderer> renderer_;
  ros::Subscriber sub_;

  std::mutex state_mutex_;
  bool have_state_ = false;
  std::string state_error_;  // why the last joint state could not be used, if it could not
  double outer_ = 0.0, inner_ = 0.0;
  ros::Time state_stamp_;
};

}  // namespace rig_camera
