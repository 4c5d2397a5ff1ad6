#include "multicam_positioning/positioning_node.h"

#include <turntable_calibration/message_adapter.h>
#include <turntable_calibration_io/calibration_file.h>
#include <turntable_calibration_core/detection.h>
#include <turntable_calibration_core/exceptions.h>

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <std_msgs/String.h>
#include <tf2_eigen/tf2_eigen.h>

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace multicam_positioning {

namespace {

template <typename T>
T param(const ros::NodeHandle& pnh, const std::string& key, const T& def) {
  T v;
  if (!pnh.hasParam(key)) return def;
  if (!pnh.getParam(key, v)) throw std::runtime_error("parameter ~" + key + " has the wrong type");
  return v;
}

}  // namespace

PositioningNode::PositioningNode(ros::NodeHandle nh, ros::NodeHandle pnh) : nh_(nh), pnh_(pnh) {
  readParameters();
  tf_listener_ = std::make_unique<tf2_ros::TransformListener>(tf_buffer_, nh_);
  pose_pub_ = pnh_.advertise<geometry_msgs::PoseStamped>("pose", 10);
  pose_cov_pub_ = pnh_.advertise<geometry_msgs::PoseWithCovarianceStamped>("pose_with_covariance", 10);
  status_pub_ = pnh_.advertise<std_msgs::String>("status", 10, true);
  intrinsics_.resize(cameras_.size());
  for (std::size_t i = 0; i < cameras_.size(); ++i) {
    const int c = static_cast<int>(i);
    const std::string& cam = cameras_[i];
    if (use_images_)
      subs_.push_back(nh_.subscribe<sensor_msgs::Image>(cam + "/image_raw", 5,
                                                         [this, c](const sensor_msgs::ImageConstPtr& m) { imageCallback(m, c); }));
    if (use_control_points_)
      subs_.push_back(nh_.subscribe<sensor_msgs::PointCloud>(
          cam + "/control_points", 20, [this, c](const sensor_msgs::PointCloudConstPtr& m) { controlPointsCallback(m, c); }));
  }
  if (!calibration_file_.empty()) {
    const auto cal = turntable_calibration::readCalibrationFile(calibration_file_);  // the error names the key
    for (std::size_t i = 0; i < cameras_.size(); ++i) {
      const auto* cc = cal.camera(cameras_[i]);
      if (!cc) throw std::runtime_error("~calibration_file " + calibration_file_ + " has no camera " + cameras_[i]);
      intrinsics_[i] = cc->intrinsics;
    }
  } else {
    for (std::size_t i = 0; i < cameras_.size(); ++i) {
      const int c = static_cast<int>(i);
      subs_.push_back(nh_.subscribe<sensor_msgs::CameraInfo>(
          cameras_[i] + "/camera_info", 2, [this, c](const sensor_msgs::CameraInfoConstPtr& m) { cameraInfoCallback(m, c); }));
    }
  }
  flush_timer_ = nh_.createWallTimer(ros::WallDuration(0.05), &PositioningNode::flushTimer, this);
  std::ostringstream s;
  s << "waiting for observations: " << targets_.points.size() << " control points and " << targets_.boards.size()
    << " checkerboards in " << world_frame_ << "; cameras";
  for (const auto& c : cameras_) s << " " << c;
  s << " (rig frame " << rig_frame_ << ")";
  setStatus("info", s.str());
}

void PositioningNode::readParameters() {
  if (!pnh_.getParam("targets", targets_path_) || targets_path_.empty())
    throw std::runtime_error("parameter ~targets (path of the target description YAML) is required");
  targets_ = loadTargets(targets_path_);  // TargetFileError names the key
  cameras_ = {"cam0", "cam1"};
  if (pnh_.hasParam("cameras") && !pnh_.getParam("cameras", cameras_)) {
    // Also accepted as one string, "cam0,cam1" or "[cam0, cam1]" (rosrun _cameras:=... gives a string).
    std::string text;
    if (!pnh_.getParam("cameras", text)) throw std::runtime_error("parameter ~cameras: expected a list of camera names");
    cameras_.clear();
    std::string cur;
    for (char ch : text + ",") {
      if (ch == ',' || ch == ' ' || ch == '[' || ch == ']') {
        if (!cur.empty()) cameras_.push_back(cur);
        cur.clear();
      } else {
        cur += ch;
      }
    }
  }
  if (cameras_.empty()) throw std::runtime_error("parameter ~cameras: the list of camera names is empty");
  rig_frame_ = param<std::string>(pnh_, "rig_frame", cameras_.front());
  world_frame_ = param<std::string>(pnh_, "world_frame", targets_.frame_id);
  platform_frame_ = param<std::string>(pnh_, "platform_frame", "turntable_platform");
  tf_child_frame_ = param<std::string>(pnh_, "tf_child_frame", platform_frame_);
  for (const auto& c : cameras_)
    if (tf_child_frame_ == c)
      throw std::runtime_error("parameter ~tf_child_frame: '" + c +
                               "' is a camera frame that already has a parent (the calibration's " + platform_frame_ +
                               "); use the platform frame (default) or a separate name such as 'rig'");
  publish_tf_ = param<bool>(pnh_, "publish_tf", true);
  calibration_file_ = param<std::string>(pnh_, "calibration_file", "");
  use_images_ = param<bool>(pnh_, "use_images", !targets_.boards.empty());
  use_control_points_ = param<bool>(pnh_, "use_control_points", !targets_.points.empty());
  if (!use_images_ && !use_control_points_)
    throw std::runtime_error("parameters ~use_images and ~use_control_points are both false: nothing to observe");
  if (use_images_ && targets_.boards.empty())
    throw std::runtime_error("parameter ~use_images is true but " + targets_path_ + " has no checkerboards");
  if (use_control_points_ && targets_.points.empty())
    throw std::runtime_error("parameter ~use_control_points is true but " + targets_path_ + " has no control_points");
  sync_tolerance_ = param<double>(pnh_, "sync_tolerance", 0.002);
  sync_timeout_ = param<double>(pnh_, "sync_timeout", 1.0);
  tf_timeout_ = param<double>(pnh_, "tf_timeout", 0.1);
  if (!(sync_tolerance_ >= 0.0)) throw std::runtime_error("parameter ~sync_tolerance must be >= 0 (s)");
  if (!(sync_timeout_ > 0.0)) throw std::runtime_error("parameter ~sync_timeout must be > 0 (s)");
  pnp_.robust_loss = param<std::string>(pnh_, "robust_loss", "huber");
  pnp_.robust_scale_px = param<double>(pnh_, "robust_scale_px", 1.0);
  pnp_.pixel_sigma = param<double>(pnh_, "pixel_sigma", 0.1);
  pnp_.min_points_initial = param<int>(pnh_, "min_points", 4);
  pnp_.min_points_total = param<int>(pnh_, "min_points_total", 6);
  if (pnp_.robust_loss != "none" && pnp_.robust_loss != "huber" && pnp_.robust_loss != "cauchy")
    throw std::runtime_error("parameter ~robust_loss must be none, huber or cauchy, got '" + pnp_.robust_loss + "'");
  if (!(pnp_.robust_scale_px > 0.0)) throw std::runtime_error("parameter ~robust_scale_px must be > 0 (px)");
  if (pnp_.min_points_initial < 3) throw std::runtime_error("parameter ~min_points must be at least 3");
}

void PositioningNode::setStatus(const std::string& level, const std::string& text) {
  const std::string s = level + ": " + text;
  if (s == last_status_) return;
  last_status_ = s;
  if (level == "warn")
    ROS_WARN("%s", text.c_str());
  else if (level == "error")
    ROS_ERROR("%s", text.c_str());
  else
    ROS_INFO("%s", text.c_str());
  std_msgs::String m;
  m.data = s;
  status_pub_.publish(m);
}

PositioningNode::Set& PositioningNode::setFor(const ros::Time& stamp) {
  for (auto& kv : sets_)
    if (std::abs((kv.first - stamp).toSec()) <= sync_tolerance_) return kv.second;
  Set& s = sets_[stamp];
  s.stamp = stamp;
  s.first_arrival = ros::WallTime::now();
  return s;
}

void PositioningNode::cameraInfoCallback(const sensor_msgs::CameraInfoConstPtr& m, int camera) {
  if (m->K[0] <= 0.0 || m->K[4] <= 0.0) return;  // uncalibrated
  CameraIntrinsics K;
  K.width = static_cast<int>(m->width);
  K.height = static_cast<int>(m->height);
  K.fx = m->K[0];
  K.cx = m->K[2];
  K.fy = m->K[4];
  K.cy = m->K[5];
  // The camera_info's lens model, when it is one of the core's (camera_model.h) and D fits it.
  try {
    const auto lens = turntable_calibration::distortionModelFromString(m->distortion_model);
    const std::size_t nd = turntable_calibration::numDistortionCoefficients(lens);
    if (m->D.size() >= nd) K.setDistortion(lens, std::vector<double>(m->D.begin(), m->D.begin() + nd));
  } catch (const turntable_calibration::CalibrationError&) {
    ROS_WARN_THROTTLE(10.0, "camera %d: camera_info distortion_model '%s' is not supported: no distortion used",
                      camera, m->distortion_model.c_str());
  }
  intrinsics_[camera] = K;
}

void PositioningNode::imageCallback(const sensor_msgs::ImageConstPtr& msg, int camera) {
  if (msg->header.stamp <= last_solved_ && !last_solved_.isZero()) return;  // a set already solved
  Set& set = setFor(msg->header.stamp);
  const ros::Time key = set.stamp;
  Correspondences& c = set.cameras[camera];
  // The calibration's message adapter: the same encodings as the calibration node and calibrate_bag.
  const turntable_calibration::DecodedImage decoded = turntable_calibration::decodeImage(*msg);
  const cv::Mat& gray = decoded.gray;
  if (gray.empty()) setStatus("warn", cameras_[camera] + ": cannot convert the image: " + decoded.error);
  if (!gray.empty()) {
    for (const auto& b : targets_.boards) {
      const auto d = turntable_calibration::detectCheckerboard(gray, b.board);
      if (!d.found) continue;
      ++c.boards_found;
      for (std::size_t i = 0; i < d.corners.size(); ++i) {
        c.world.push_back(b.corner(d.ids[i]));
        c.pixels.push_back(d.corners[i]);
      }
    }
  }
  ++c.sources;
  maybeSolve(key);
}

void PositioningNode::controlPointsCallback(const sensor_msgs::PointCloudConstPtr& msg, int camera) {
  if (msg->header.stamp <= last_solved_ && !last_solved_.isZero()) return;
  const sensor_msgs::ChannelFloat32* ids = nullptr;
  for (const auto& ch : msg->channels)
    if (ch.name == "id") ids = &ch;
  if (!ids || ids->values.size() != msg->points.size()) {
    setStatus("warn", cameras_[camera] + "/control_points: needs a channel 'id' with one value per point; ignored");
    return;
  }
  Set& set = setFor(msg->header.stamp);
  const ros::Time key = set.stamp;
  Correspondences& c = set.cameras[camera];
  for (std::size_t i = 0; i < msg->points.size(); ++i) {
    const ControlPoint* p = targets_.point(static_cast<int>(std::lround(ids->values[i])));
    if (!p) {
      ++c.unknown_ids;
      continue;
    }
    c.world.push_back(p->position);
    c.pixels.emplace_back(msg->points[i].x, msg->points[i].y);
  }
  ++c.sources;
  maybeSolve(key);
}

void PositioningNode::maybeSolve(const ros::Time& key) {
  auto it = sets_.find(key);
  if (it == sets_.end()) return;
  const int expected = (use_images_ ? 1 : 0) + (use_control_points_ ? 1 : 0);
  for (std::size_t i = 0; i < cameras_.size(); ++i) {
    const auto c = it->second.cameras.find(static_cast<int>(i));
    if (c == it->second.cameras.end() || c->second.sources < expected) return;  // not complete yet
  }
  const Set set = it->second;
  sets_.erase(sets_.begin(), std::next(it));  // older incomplete sets are superseded
  solve(set);
}

void PositioningNode::flushTimer(const ros::WallTimerEvent&) {
  const ros::WallTime now = ros::WallTime::now();
  while (!sets_.empty() && (now - sets_.begin()->second.first_arrival).toSec() > sync_timeout_) {
    const Set set = sets_.begin()->second;
    sets_.erase(sets_.begin());
    solve(set);  // incomplete: solved with the cameras that reported
  }
}

void PositioningNode::solve(const Set& set) {
  last_solved_ = std::max(last_solved_, set.stamp);
  // The rig frame must be attached to the calibration on tf (the calibration's /tf_static).
  geometry_msgs::TransformStamped rig_platform;
  try {
    rig_platform = tf_buffer_.lookupTransform(rig_frame_, platform_frame_, ros::Time(0), ros::Duration(tf_timeout_));
  } catch (const tf2::TransformException& e) {
    setStatus("warn", "no calibration on tf yet (" + rig_frame_ + " <- " + platform_frame_ + ": " + e.what() +
                          "); is the calibration's /tf_static published?");
    return;
  }
  std::vector<CameraObservations> obs;
  std::vector<std::string> notes;
  for (const auto& kv : set.cameras) {
    const std::string& name = cameras_[kv.first];
    if (kv.second.unknown_ids) notes.push_back(name + ": " + std::to_string(kv.second.unknown_ids) + " unknown ids");
    if (kv.second.pixels.empty()) continue;
    if (!intrinsics_[kv.first]) {
      notes.push_back(name + ": no intrinsics yet (no calibrated " + name + "/camera_info), left out");
      continue;
    }
    geometry_msgs::TransformStamped tr;
    try {
      tr = tf_buffer_.lookupTransform(rig_frame_, name, ros::Time(0), ros::Duration(tf_timeout_));
    } catch (const tf2::TransformException& e) {
      notes.push_back(name + ": not on tf (" + std::string(e.what()) + "), left out");
      continue;
    }
    CameraObservations o;
    o.name = name;
    o.intrinsics = *intrinsics_[kv.first];
    o.T_rig_camera = tf2::transformToEigen(tr);
    o.world_points = kv.second.world;
    o.pixels = kv.second.pixels;
    obs.push_back(o);
  }
  std::ostringstream counts;
  for (std::size_t i = 0; i < cameras_.size(); ++i) {
    const auto c = set.cameras.find(static_cast<int>(i));
    counts << (i ? ", " : "") << cameras_[i] << ": "
           << (c == set.cameras.end() ? std::string("no data") : std::to_string(c->second.pixels.size()));
  }
  std::string note_text;
  for (const auto& n : notes) note_text += "; " + n;
  if (obs.empty()) {
    setStatus("warn", "too few targets seen at t=" + std::to_string(set.stamp.toSec()) + " (" + counts.str() + ")" +
                          note_text);
    return;
  }
  RigPoseResult r;
  try {
    r = solveRigPose(obs, pnp_);
  } catch (const InsufficientTargets& e) {
    setStatus("warn", std::string(e.what()) + " at t=" + std::to_string(set.stamp.toSec()) + note_text);
    return;
  } catch (const turntable_calibration::CalibrationError& e) {
    setStatus("error", std::string("no pose at t=") + std::to_string(set.stamp.toSec()) + ": " + e.what() + note_text);
    return;
  }
  geometry_msgs::PoseWithCovarianceStamped pc;
  pc.header.stamp = set.stamp;
  pc.header.frame_id = world_frame_;
  pc.pose.pose = tf2::toMsg(r.T_world_rig);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) pc.pose.covariance[6 * i + j] = r.covariance(i, j);
  pose_cov_pub_.publish(pc);
  geometry_msgs::PoseStamped ps;
  ps.header = pc.header;
  ps.pose = pc.pose.pose;
  pose_pub_.publish(ps);
  if (publish_tf_) {
    Eigen::Isometry3d T = r.T_world_rig;
    if (tf_child_frame_ == platform_frame_) T = T * tf2::transformToEigen(rig_platform);
    geometry_msgs::TransformStamped t = tf2::eigenToTransform(T);
    t.header = pc.header;
    t.child_frame_id = tf_child_frame_;
    tf_broadcaster_.sendTransform(t);
  }
  std::ostringstream s;
  s.precision(3);
  s << std::fixed << "pose from " << r.num_points << " points (" << counts.str() << "), rms " << r.rms_px
    << " px, sigma " << 1e3 * std::sqrt(r.covariance.topLeftCorner<3, 3>().trace()) << " mm";
  setStatus(notes.empty() ? "ok" : "warn", s.str() + note_text);
}

}  // namespace multicam_positioning
