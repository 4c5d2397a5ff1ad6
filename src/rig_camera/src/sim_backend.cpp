#include "rig_camera/sim_backend.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace rig_camera {

SimBackend::SimBackend(ros::NodeHandle nh, const SimBackendParams& params) : params_(params) {
  try {
    const rig_sim::SimWorld world = rig_sim::SimWorld::loadFile(params_.sim_world);
    renderer_ = std::make_unique<rig_sim::Renderer>(world, params_.sim_camera);
  } catch (const rig_sim::UnknownCameraError& e) {
    throw ParameterError("parameter ~sim_camera (or ~camera_name): " + std::string(e.what()));
  } catch (const rig_sim::SimWorldError& e) {
    throw ParameterError("parameter ~sim_world: " + std::string(e.what()));
  }
  ros::SubscribeOptions so = ros::SubscribeOptions::create<sensor_msgs::JointState>(
      params_.joint_states_topic, 100, [this](const sensor_msgs::JointState::ConstPtr& m) { onJointState(m); },
      ros::VoidPtr(), &state_queue_);
  so.transport_hints = ros::TransportHints().tcpNoDelay();
  sub_ = nh.subscribe(so);
  state_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &state_queue_);
  state_spinner_->start();
  if (!params_.board_placements_topic.empty()) {
    placements_applied_pub_ = nh.advertise<std_msgs::String>(params_.board_placements_applied_topic, 10, true);
    placements_sub_ = nh.subscribe(params_.board_placements_topic, 10, &SimBackend::onBoardPlacements, this);
  }
}

SimBackend::~SimBackend() {
  state_spinner_->stop();
  sub_.shutdown();
}

void SimBackend::onBoardPlacements(const std_msgs::String::ConstPtr& msg) {
  std::vector<std::string> names;
  std::stringstream in(msg->data);
  std::string item;
  while (std::getline(in, item, ',')) {
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (!item.empty()) names.push_back(item);
  }
  std_msgs::String ack;
  try {
    std::lock_guard<std::mutex> lock(render_mutex_);
    if (names.empty()) {  // "" = back to the world file's placements_up
      const auto w = rig_sim::SimWorld::loadFile(params_.sim_world);
      for (const int i : w.upPlacements()) names.push_back(w.placements()[i].name);
    }
    renderer_->setUpPlacements(names);
    ack.data = params_.sim_camera + ":" + renderer_->world().upPlacementNames();
    ROS_INFO("sim camera %s: board placement(s) now up: %s", params_.sim_camera.c_str(),
             renderer_->world().upPlacementNames().c_str());
  } catch (const rig_sim::SimWorldError& e) {
    ack.data = params_.sim_camera + ":error: " + e.what();
    ROS_ERROR("sim camera %s: %s on %s: %s", params_.sim_camera.c_str(), msg->data.c_str(),
              placements_sub_.getTopic().c_str(), e.what());
  }
  placements_applied_pub_.publish(ack);
}

std::string SimBackend::describe() const {
  const auto& c = renderer_->camera().intrinsics;
  const rig_sim::Exposure x = renderer_->exposure();
  std::ostringstream s;
  s << "sim camera '" << params_.sim_camera << "' of " << params_.sim_world << " (" << c.width
    << "x" << c.height << ", ";
  if (x.instantaneous())
    s << "an instantaneous exposure";
  else
    s << x.duration * 1e3 << " ms exposure"
      << (x.line_delay > 0.0 ? ", rolling shutter " + std::to_string(x.line_delay * 1e6) + " us a row" : std::string());
  s << "), true angles from " << sub_.getTopic() << " over each exposure, board placement(s) "
    << renderer_->world().upPlacementNames()
    << (placements_sub_ ? " following " + placements_sub_.getTopic() : std::string());
  return s.str();
}

void SimBackend::onJointState(const sensor_msgs::JointState::ConstPtr& msg) {
  auto index = [&](const std::string& joint) -> int {
    const auto it = std::find(msg->name.begin(), msg->name.end(), joint);
    return it == msg->name.end() ? -1 : static_cast<int>(it - msg->name.begin());
  };
  const int io = index(params_.outer_joint), ii = index(params_.inner_joint);
  std::lock_guard<std::mutex> lock(state_mutex_);
  if (io < 0 || ii < 0) {
    state_error_ = "the joint state on " + sub_.getTopic() + " lacks joint '" +
                   (io < 0 ? params_.outer_joint : params_.inner_joint) + "'";
    return;
  }
  if (msg->position.size() != msg->name.size()) {
    state_error_ = "the joint state on " + sub_.getTopic() + " has " +
                   std::to_string(msg->position.size()) + " positions for " +
                   std::to_string(msg->name.size()) + " names";
    return;
  }
  rig_sim::SampledJointPath::State state;
  state.stamp = msg->header.stamp.toSec();
  state.angles = {msg->position[io], msg->position[ii]};
  if (!std::isfinite(state.angles.outer) || !std::isfinite(state.angles.inner)) {
    state_error_ = "the joint state on " + sub_.getTopic() + " holds a non-finite angle";
    return;
  }
  if (msg->velocity.size() == msg->name.size()) {
    state.velocity = {msg->velocity[io], msg->velocity[ii]};
    // An unstamped state (stamp 0) is held, never moved on at its velocity.
    state.has_velocity =
        std::isfinite(state.velocity.outer) && std::isfinite(state.velocity.inner) && !msg->header.stamp.isZero();
  }
  if (!history_.add(state)) {  // not after the last: time went back, or no stamps: start afresh
    history_.clear();
    history_.add(state);
  }
  history_.forgetBefore(state.stamp - kHistorySeconds);
  previous_arrival_ = arrival_;
  arrival_ = std::chrono::steady_clock::now();
  state_error_.clear();
  state_arrived_.notify_all();
}

bool SimBackend::streaming(std::chrono::steady_clock::time_point now) const {
  const auto wait = std::chrono::duration<double>(kMaxStateWait);
  return history_.size() >= 2 && arrival_ - previous_arrival_ < wait && now - arrival_ < wait;
}

bool SimBackend::grab(const ros::Time& exposure_start, cv::Mat* image, std::string* error) {
  const rig_sim::Exposure exposure = renderer_->exposure();
  const double t0 = exposure_start.toSec(), span = exposure.span(renderer_->camera().intrinsics.height);
  rig_sim::JointPath path;
  {
    std::unique_lock<std::mutex> lock(state_mutex_);
    auto failed = [&] {
      if (!state_error_.empty()) {
        *error = state_error_;
        return true;
      }
      if (history_.empty()) {
        *error = "no true joint state received yet on " + sub_.getTopic() + " (joints " + params_.outer_joint + ", " +
                 params_.inner_joint + "; is the sim turntable driver running?)";
        return true;
      }
      return false;
    };
    if (failed()) return false;
    // The angles over the exposure: wait for the state that ends it while the states stream in.
    const auto start = std::chrono::steady_clock::now();
    if (streaming(start) && history_.back().stamp < t0 + span) {
      const auto deadline = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(std::max(kMaxStateWait, 3.0 * span)));
      state_arrived_.wait_until(lock, deadline, [&] {
        return !state_error_.empty() || history_.empty() || history_.back().stamp >= t0 + span;
      });
      if (failed()) return false;
      if (history_.back().stamp < t0 + span)
        ROS_WARN_THROTTLE(5.0,
                          "sim camera %s: no true joint state after the exposure's end %.6f on %s within %.2f s "
                          "(the last is stamped %.6f): the angles are extrapolated from it",
                          params_.sim_camera.c_str(), t0 + span, sub_.getTopic().c_str(),
                          std::max(kMaxStateWait, 3.0 * span), history_.back().stamp);
    }
    path = history_.framePath(t0, span);
  }
  std::lock_guard<std::mutex> lock(render_mutex_);
  *image = renderer_->renderMono8(path, exposure);
  return true;
}

}  // namespace rig_camera
