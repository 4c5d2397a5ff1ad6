#include "rig_camera/opencv_backend.h"

#include <opencv2/imgproc.hpp>
#include <ros/console.h>

#include <algorithm>
#include <cctype>
#include <sstream>

namespace rig_camera {

int openCvApiFromString(const std::string& api) {
  if (api == "any") return cv::CAP_ANY;
  if (api == "v4l2") return cv::CAP_V4L2;
  if (api == "gstreamer") return cv::CAP_GSTREAMER;
  if (api == "ffmpeg") return cv::CAP_FFMPEG;
  if (api == "images") return cv::CAP_IMAGES;
  throw ParameterError("parameter ~api: unknown capture API '" + api +
                       "' (known: any, v4l2, gstreamer, ffmpeg, images)");
}

namespace {
bool isIndex(const std::string& s) {
  return !s.empty() && s.size() < 4 &&
         std::all_of(s.begin(), s.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
}
}  // namespace

OpenCvBackend::OpenCvBackend(const OpenCvBackendParams& params) : params_(params) {
  if (params_.device.empty()) throw ParameterError("parameter ~device: must not be empty");
  api_ = openCvApiFromString(params_.api);
  std::string error;
  if (!tryOpen(&error)) ROS_WARN("%s; will retry every %.1f s", error.c_str(), params_.reconnect_interval);
}

std::string OpenCvBackend::describe() const {
  std::ostringstream s;
  s << "OpenCV capture '" << params_.device << "' (api " << params_.api << ")";
  if (params_.width > 0) s << ", requested " << params_.width << "x" << params_.height;
  return s.str();
}

bool OpenCvBackend::tryOpen(std::string* error) {
  const auto now = std::chrono::steady_clock::now();
  if (ever_attempted_ &&
      now - last_attempt_ < std::chrono::duration<double>(params_.reconnect_interval)) {
    *error = last_open_error_ + " (next attempt to reopen within " +
             std::to_string(params_.reconnect_interval) + " s)";
    return false;
  }
  ever_attempted_ = true;
  last_attempt_ = now;
  capture_.release();
  bool ok = false;
  try {
    ok = isIndex(params_.device) ? capture_.open(std::stoi(params_.device), api_)
                                 : capture_.open(params_.device, api_);
  } catch (const cv::Exception& e) {
    ok = false;
  }
  if (!ok || !capture_.isOpened()) {
    last_open_error_ = "cannot open camera device '" + params_.device + "'";
    *error = last_open_error_;
    return false;
  }
  if (params_.width > 0) capture_.set(cv::CAP_PROP_FRAME_WIDTH, params_.width);
  if (params_.height > 0) capture_.set(cv::CAP_PROP_FRAME_HEIGHT, params_.height);
  if (params_.fps > 0.0) capture_.set(cv::CAP_PROP_FPS, params_.fps);
  if (params_.exposure >= 0.0 && !capture_.set(cv::CAP_PROP_EXPOSURE, params_.exposure))
    ROS_WARN("camera device '%s' does not accept the exposure setting %g", params_.device.c_str(),
             params_.exposure);
  ROS_INFO("opened camera device '%s'", params_.device.c_str());
  return true;
}

bool OpenCvBackend::grab(const ros::Time& /*exposure_start: the device's own*/, cv::Mat* image, std::string* error) {
  if (!capture_.isOpened() && !tryOpen(error)) return false;
  cv::Mat frame;
  bool ok = false;
  try {
    ok = capture_.read(frame) && !frame.empty();
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) {
    // The device disappeared, or a file / image sequence ended: reopen (a file loops).
    ROS_WARN("camera device '%s' delivered no frame; reopening", params_.device.c_str());
    capture_.release();
    ever_attempted_ = false;  // reopen at once, then at the reconnect interval
    if (!tryOpen(error)) return false;
    try {
      ok = capture_.read(frame) && !frame.empty();
    } catch (const cv::Exception&) {
      ok = false;
    }
    if (!ok) {
      capture_.release();
      *error = "camera device '" + params_.device + "' opened but delivered no frame";
      return false;
    }
  }
  if (frame.depth() != CV_8U) {
    cv::Mat converted;
    frame.convertTo(converted, CV_8U, frame.depth() == CV_16U ? 1.0 / 256.0 : 1.0);
    frame = converted;
  }
  if (frame.channels() == 4) cv::cvtColor(frame, frame, cv::COLOR_BGRA2BGR);
  if (frame.channels() != 1 && frame.channels() != 3) {
    *error = "camera device '" + params_.device + "' delivered a frame with " +
             std::to_string(frame.channels()) + " channels";
    return false;
  }
  *image = frame;
  return true;
}

}  // namespace rig_camera
