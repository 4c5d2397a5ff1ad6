// The opencv backend: a real camera through cv::VideoCapture (device index, video file, image
// sequence pattern such as /data/frame_%03d.png, URL, or GStreamer pipeline), with resolution,
// frame rate and exposure requests, and reconnection when the device disappears. A file or image
// sequence that reaches its end is reopened the same way, so it loops.
#pragma once

#include "rig_camera/camera_backend.h"

#include <opencv2/videoio.hpp>

#include <chrono>
#include <string>

namespace rig_camera {

struct OpenCvBackendParams {
  std::string device;             // "0" (index), a path, a URL, or a GStreamer pipeline
  std::string api = "any";        // any | v4l2 | gstreamer | ffmpeg | images
  int width = 0, height = 0;      // requested resolution (0 = the device's default)
  double fps = 0.0;               // requested frame rate (0 = default)
  double exposure = -1.0;         // CAP_PROP_EXPOSURE value (< 0 = leave the device's setting)
  double reconnect_interval = 1.0;  // s between attempts to reopen a lost device
};

/// The cv::VideoCapture API of a name; throws ParameterError naming ~api.
int openCvApiFromString(const std::string& api);

class OpenCvBackend : public CameraBackend {
 public:
  explicit OpenCvBackend(const OpenCvBackendParams& params);

  std::string kind() const override { return "opencv"; }
  std::string describe() const override;
  bool grab(const ros::Time& exposure_start, cv::Mat* image, std::string* error) override;

 private:
  bool tryOpen(std::string* error);

  OpenCvBackendParams params_;
  int api_ = cv::CAP_ANY;
  cv::VideoCapture capture_;
  std::chrono::steady_clock::time_point last_attempt_{};
  bool ever_attempted_ = false;
  std::string last_open_error_;
};

}  // namespace rig_camera
