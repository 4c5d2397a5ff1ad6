// The sim backend: renders the rig_sim world's true camera at the TRUE turntable angles over its
// exposure (issue 32), from the sensor_msgs/JointState (joints turntable_outer, turntable_inner,
// rad, with velocities) that the sim turntable driver publishes on /sim/turntable/true_joint_states.
// The states of the last few seconds are kept (rig_sim::SampledJointPath: Hermite interpolation
// through angles and velocities); a frame whose exposure starts at t is rendered over [t, t + span]
// (span: the sim world camera's image.exposure_s plus its rolling shutter's readout; 0 = the
// instant t) at the angles interpolated there, once a state at or after its end has arrived
// (while states stream in; at most kMaxStateWait) — the frame is delivered after its exposure,
// as a camera's. A state stamped at or before the last one starts the history afresh (a restart,
// or a publisher without stamps: the latest state wins). The states are received on their own
// callback queue and thread, so a frame waiting for them never starves their callback. The board
// placements standing in the world follow /sim/board_placements (the sim "operator" moves the
// board between segments).
#pragma once

#include "rig_camera/camera_backend.h"
#include "rig_sim/joint_path.h"
#include "rig_sim/renderer.h"

#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>

#include <chrono>
#include <condition_variable>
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
  ~SimBackend() override;

  std::string kind() const override { return "sim"; }
  std::string describe() const override;
  bool grab(const ros::Time& exposure_start, cv::Mat* image, std::string* error) override;

  /// Seconds of true joint states kept (a frame rendered later than this after its exposure
  /// would find its states gone).
  static constexpr double kHistorySeconds = 5.0;
  /// The longest a frame waits (wall clock) for the state that ends its exposure.
  static constexpr double kMaxStateWait = 0.5;

 private:
  void onJointState(const sensor_msgs::JointState::ConstPtr& msg);
  void onBoardPlacements(const std_msgs::String::ConstPtr& msg);
  // The states are streaming in: the last two arrived within kMaxStateWait of each other and of now.
  bool streaming(std::chrono::steady_clock::time_point now) const;

  SimBackendParams params_;
  std::unique_ptr<rig_sim::Renderer> renderer_;
  ros::Subscriber sub_;
  ros::Subscriber placements_sub_;
  ros::Publisher placements_applied_pub_;
  std::mutex render_mutex_;  // the renderer: one frame at a time, placements changed between frames

  ros::CallbackQueue state_queue_;                  // the true joint states' own queue ...
  std::unique_ptr<ros::AsyncSpinner> state_spinner_;  // ... and thread

  std::mutex state_mutex_;
  std::condition_variable state_arrived_;
  std::string state_error_;  // why the last joint state could not be used, if it could not
  rig_sim::SampledJointPath history_;
  std::chrono::steady_clock::time_point arrival_, previous_arrival_;  // of the last two states
};

}  // namespace rig_camera
