// The camera backends behind the one camera node: an exposure source that returns 8-bit frames.
#pragma once

#include <opencv2/core.hpp>
#include <ros/time.h>

#include <stdexcept>
#include <string>

namespace rig_camera {

/// A configuration the node cannot run with; the message names the parameter.
class ParameterError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class CameraBackend {
 public:
  virtual ~CameraBackend() = default;
  /// "sim" or "opencv".
  virtual std::string kind() const = 0;
  /// One line for the log: what the backend is connected to.
  virtual std::string describe() const = 0;
  /// Takes one exposure that starts now, at `exposure_start` (ROS time, sim time under
  /// use_sim_time; the camera's true time, before any ~clock_offset_s): an 8-bit image, CV_8UC1
  /// or CV_8UC3 (BGR). It may return once the exposure has ended. On failure returns false and
  /// says why in *error (the node answers the capture with it; it must never block long).
  virtual bool grab(const ros::Time& exposure_start, cv::Mat* image, std::string* error) = 0;
};

}  // namespace rig_camera
