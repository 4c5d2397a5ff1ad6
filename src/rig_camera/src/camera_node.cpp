#include "rig_camera/camera_node.h"

#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgproc.hpp>
#include <sensor_msgs/image_encodings.h>

#include <cmath>

namespace rig_camera {
namespace {

std::string key(const ros::NodeHandle& pnh, const std::string& name) {
  return "~" + name + " (" + pnh.resolveName(name) + ")";
}

template <typename T>
const char* typeName();
template <> const char* typeName<std::string>() { return "a string"; }
template <> const char* typeName<double>() { return "a number"; }
template <> const char* typeName<int>() { return "an integer"; }

// Reads an optional parameter: keeps *value when absent, throws when present with a wrong type.
template <typename T>
bool optional(const ros::NodeHandle& pnh, const std::string& name, T* value) {
  if (!pnh.hasParam(name)) return false;
  if (!pnh.getParam(name, *value))
    throw ParameterError("parameter " + key(pnh, name) + " must be " + typeName<T>());
  return true;
}

template <typename T>
void required(const ros::NodeHandle& pnh, const std::string& name, T* value, const std::string& why) {
  if (!optional(pnh, name, value))
    throw ParameterError("parameter " + key(pnh, name) + " is required " + why);
}

void nonNegativeFinite(const ros::NodeHandle& pnh, const std::string& name, double v) {
  if (!std::isfinite(v) || v < 0.0)
    throw ParameterError("parameter " + key(pnh, name) + " must be a finite number >= 0, got " +
                         std::to_string(v));
}

bool validName(const std::string& n) {
  if (n.empty() || !std::isalpha(static_cast<unsigned char>(n[0]))) return false;
  for (char c : n)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  return true;
}

}  // namespace

CameraNodeParams CameraNode::readParameters(const ros::NodeHandle& pnh) {
  CameraNodeParams p;
  required(pnh, "camera_name", &p.camera_name, "(the camera's name, e.g. cam0: it serves /cam0/...)");
  if (!validName(p.camera_name))
    throw ParameterError("parameter " + key(pnh, "camera_name") + ": '" + p.camera_name +
                         "' must start with a letter and hold only letters, digits and '_'");
  optional(pnh, "backend", &p.backend);
  if (p.backend != "sim" && p.backend != "opencv")
    throw ParameterError("parameter " + key(pnh, "backend") + ": unknown backend '" + p.backend +
                         "' (known: sim, opencv)");
  p.frame_id = p.camera_name;
  optional(pnh, "frame_id", &p.frame_id);
  optional(pnh, "encoding", &p.encoding);
  if (p.encoding != "mono8" && p.encoding != "bgr8")
    throw ParameterError("parameter " + key(pnh, "encoding") + ": '" + p.encoding +
                         "' is not supported (mono8 or bgr8)");
  optional(pnh, "rate", &p.rate);
  nonNegativeFinite(pnh, "rate", p.rate);
  optional(pnh, "camera_info_url", &p.camera_info_url);
  optional(pnh, "clock_offset_s", &p.clock_offset_s);
  if (!std::isfinite(p.clock_offset_s) || std::abs(p.clock_offset_s) > 3600.0)
    throw ParameterError("parameter " + key(pnh, "clock_offset_s") + " must be a finite number of seconds (|x| <= 3600)");

  if (p.backend == "sim") {
    required(pnh, "sim_world", &p.sim.sim_world, "by the sim backend (path of config/sim_world.yaml)");
    p.sim.sim_camera = p.camera_name;
    optional(pnh, "sim_camera", &p.sim.sim_camera);
    optional(pnh, "true_joint_states_topic", &p.sim.joint_states_topic);
    if (p.sim.joint_states_topic.empty())
      throw ParameterError("parameter " + key(pnh, "true_joint_states_topic") + " must not be empty");
    optional(pnh, "board_placements_topic", &p.sim.board_placements_topic);
    optional(pnh, "board_placements_applied_topic", &p.sim.board_placements_applied_topic);
  } else {
    // ~device: an integer index or a string (path, URL, pipeline, or index as text).
    XmlRpc::XmlRpcValue device;
    if (!pnh.getParam("device", device))
      throw ParameterError("parameter " + key(pnh, "device") +
                           " is required by the opencv backend (index, file, URL or pipeline)");
    if (device.getType() == XmlRpc::XmlRpcValue::TypeInt)
      p.opencv.device = std::to_string(static_cast<int>(device));
    else if (device.getType() == XmlRpc::XmlRpcValue::TypeString)
      p.opencv.device = static_cast<std::string>(device);
    else
      throw ParameterError("parameter " + key(pnh, "device") + " must be an integer or a string");
    optional(pnh, "api", &p.opencv.api);
    openCvApiFromString(p.opencv.api);  // throws naming ~api
    optional(pnh, "width", &p.opencv.width);
    optional(pnh, "height", &p.opencv.height);
    if (p.opencv.width < 0 || p.opencv.height < 0)
      throw ParameterError("parameters ~width and ~height must be >= 0 (0 = the device's default)");
    optional(pnh, "fps", &p.opencv.fps);
    nonNegativeFinite(pnh, "fps", p.opencv.fps);
    optional(pnh, "exposure", &p.opencv.exposure);
    if (!std::isfinite(p.opencv.exposure))
      throw ParameterError("parameter " + key(pnh, "exposure") + " must be a finite number");
    optional(pnh, "reconnect_interval", &p.opencv.reconnect_interval);
    nonNegativeFinite(pnh, "reconnect_interval", p.opencv.reconnect_interval);
  }
  return p;
}

CameraNode::CameraNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : params_(readParameters(pnh)), cam_nh_(nh, params_.camera_name) {
  if (params_.backend == "sim")
    backend_ = std::make_unique<SimBackend>(nh, params_.sim);
  else
    backend_ = std::make_unique<OpenCvBackend>(params_.opencv);

  cinfo_ = std::make_unique<camera_info_manager::CameraInfoManager>(cam_nh_, params_.camera_name);
  if (!cinfo_->validateURL(params_.camera_info_url))
    throw ParameterError("parameter " + key(pnh, "camera_info_url") + ": '" +
                         params_.camera_info_url + "' is not a valid camera_info URL (file:///..., package://...)");
  cinfo_->loadCameraInfo(params_.camera_info_url);

  it_ = std::make_unique<image_transport::ImageTransport>(cam_nh_);
  pub_ = it_->advertiseCamera("image_raw", 5);
  capture_srv_ = cam_nh_.advertiseService("capture", &CameraNode::onCapture, this);
  if (params_.rate > 0.0)
    timer_ = nh.createTimer(ros::Duration(1.0 / params_.rate), &CameraNode::onTimer, this);

  ROS_INFO("camera '%s': %s; serving %s and %s (%s, %s)", params_.camera_name.c_str(),
           backend_->describe().c_str(), pub_.getTopic().c_str(), capture_srv_.getService().c_str(),
           params_.encoding.c_str(),
           params_.rate > 0.0 ? ("free-running at " + std::to_string(params_.rate) + " Hz").c_str()
                              : "triggered");
}

bool CameraNode::expose(ros::Time* stamp, std::uint32_t* seq, std::string* error) {
  std::lock_guard<std::mutex> lock(expose_mutex_);
  const ros::Time exposed = ros::Time::now();  // the exposure (sim time under use_sim_time)
  if (exposed.isZero()) {
    *error = "ROS time is zero (use_sim_time is set but no /clock has arrived yet)";
    return false;
  }
  // The stamp on this camera host's clock (~clock_offset_s: a host whose clock is off).
  const ros::Time now = params_.clock_offset_s == 0.0 ? exposed : exposed + ros::Duration(params_.clock_offset_s);
  cv::Mat frame;
  if (!backend_->grab(exposed, &frame, error)) return false;

  if (params_.encoding == "mono8" && frame.channels() == 3)
    cv::cvtColor(frame, frame, cv::COLOR_BGR2GRAY);
  else if (params_.encoding == "bgr8" && frame.channels() == 1)
    cv::cvtColor(frame, frame, cv::COLOR_GRAY2BGR);

  std_msgs::Header header;
  header.stamp = now;
  header.frame_id = params_.frame_id;
  header.seq = seq_;
  const sensor_msgs::ImagePtr image = cv_bridge::CvImage(header, params_.encoding, frame).toImageMsg();

  sensor_msgs::CameraInfoPtr info(new sensor_msgs::CameraInfo(cinfo_->getCameraInfo()));
  if (info->width == 0 || info->height == 0) {  // uncalibrated: at least the size
    info->width = frame.cols;
    info->height = frame.rows;
  } else if ((static_cast<int>(info->width) != frame.cols || static_cast<int>(info->height) != frame.rows) &&
             !warned_size_) {
    ROS_WARN("camera '%s': the camera_info is for %ux%u images but the camera delivers %dx%d",
             params_.camera_name.c_str(), info->width, info->height, frame.cols, frame.rows);
    warned_size_ = true;
  }
  info->header = header;
  pub_.publish(image, info);
  *stamp = now;
  *seq = seq_++;
  return true;
}

bool CameraNode::onCapture(turntable_calibration_msgs::Capture::Request& req,
                           turntable_calibration_msgs::Capture::Response& res) {
  std::string error;
  ros::Time stamp;
  std::uint32_t seq = 0;
  res.success = expose(&stamp, &seq, &error);
  if (res.success) {
    res.stamp = stamp;
    res.seq = seq;
    res.message = "captured frame " + std::to_string(seq);
    ROS_INFO("camera '%s': capture '%s' -> frame %u at %.6f", params_.camera_name.c_str(),
             req.tag.c_str(), seq, stamp.toSec());
  } else {
    res.message = "camera '" + params_.camera_name + "': capture failed: " + error;
    ROS_WARN("%s (tag '%s')", res.message.c_str(), req.tag.c_str());
  }
  return true;  // the caller reads success / message
}

void CameraNode::onTimer(const ros::TimerEvent&) {
  std::string error;
  ros::Time stamp;
  std::uint32_t seq;
  if (!expose(&stamp, &seq, &error))
    ROS_WARN_THROTTLE(5.0, "camera '%s': free-running exposure failed: %s",
                      params_.camera_name.c_str(), error.c_str());
}

}  // namespace rig_camera
