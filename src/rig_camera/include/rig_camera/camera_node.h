// The camera node (DESIGN.md §3): one per camera, a thin ROS shell over a CameraBackend.
//
//   publishes  <ns>/<camera_name>/image_raw, <ns>/<camera_name>/camera_info (image_transport)
//   serves     <ns>/<camera_name>/capture          turntable_calibration_msgs/Capture
//              <ns>/<camera_name>/set_camera_info  (camera_info_manager; stores camera_info YAML
//                                                   at ~camera_info_url)
// Every image is stamped with ros::Time::now() at the start of its exposure (sim time under
// use_sim_time; + ~clock_offset_s); the sim backend delivers it after the exposure's end.
// Parameters: see README.md; readParameters() throws ParameterError naming the key.
#pragma once

#include "rig_camera/camera_backend.h"
#include "rig_camera/opencv_backend.h"
#include "rig_camera/sim_backend.h"

#include <camera_info_manager/camera_info_manager.h>
#include <image_transport/image_transport.h>
#include <ros/ros.h>
#include <turntable_calibration_msgs/Capture.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

namespace rig_camera {

struct CameraNodeParams {
  std::string camera_name;       // required: serves /<camera_name>/...
  std::string backend = "sim";   // sim | opencv
  std::string frame_id;          // header.frame_id (default: camera_name, the optical frame)
  std::string encoding = "mono8";  // mono8 | bgr8
  double rate = 0.0;             // Hz of the free-running mode (0 = only on /capture)
  std::string camera_info_url;   // camera_info_manager URL ("" = its default location)
  double clock_offset_s = 0.0;   // added to every stamp: a camera whose host clock is off (sim and tests)
  SimBackendParams sim;
  OpenCvBackendParams opencv;
};

class CameraNode {
 public:
  /// `nh`: the node's namespace; `pnh`: its private namespace (parameters). Throws
  /// ParameterError (or rig_sim::SimWorldError) when the configuration is unusable.
  CameraNode(ros::NodeHandle nh, ros::NodeHandle pnh);

  const CameraNodeParams& params() const { return params_; }

  /// Reads and checks every parameter; throws ParameterError naming the key.
  static CameraNodeParams readParameters(const ros::NodeHandle& pnh);

 private:
  /// Takes one exposure and publishes it. Returns false with the reason in *error.
  bool expose(ros::Time* stamp, std::uint32_t* seq, std::string* error);
  bool onCapture(turntable_calibration_msgs::Capture::Request& req,
                 turntable_calibration_msgs::Capture::Response& res);
  void onTimer(const ros::TimerEvent&);

  CameraNodeParams params_;
  ros::NodeHandle cam_nh_;  // <ns>/<camera_name>
  std::unique_ptr<CameraBackend> backend_;
  std::unique_ptr<image_transport::ImageTransport> it_;
  image_transport::CameraPublisher pub_;
  std::unique_ptr<camera_info_manager::CameraInfoManager> cinfo_;
  ros::ServiceServer capture_srv_;
  ros::Timer timer_;

  std::mutex expose_mutex_;  // one exposure at a time (capture service and free-running timer)
  std::uint32_t seq_ = 0;
  bool warned_size_ = false;
};

}  // namespace rig_camera
