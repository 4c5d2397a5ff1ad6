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
  sub_ = nh.subscribe(params_.joint_states_topic, 10, &SimBackend::onJointState, this,
                      ros::TransportHints().tcpNoDelay());
  if (!params_.board_placements_topic.empty()) {
    placements_applied_pub_ = nh.advertise<std_msgs::String>(params_.board_placements_applied_topic, 10, true);
    placements_sub_ = nh.subscribe(params_.board_placements_topic, 10, &SimBackend::onBoardPlacements, this);
  }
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
  std::ostringstream s;
  s << "sim camera '" << params_.sim_camera << "' of " << params_.sim_world << " (" << c.width
    << "x" << c.height << "), true angles from " << sub_.getTopic() << ", board placement(s) "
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
  const double outer = msg->position[io], inner = msg->position[ii];
  if (!std::isfinite(outer) || !std::isfinite(inner)) {
    state_error_ = "the joint state on " + sub_.getTopic() + " holds a non-finite angle";
    return;
  }
  outer_ = outer;
  inner_ = inner;
  state_stamp_ = msg->header.stamp;
  have_state_ = true;
  state_error_.clear();
}

bool SimBackend::grab(cv::Mat* image, std::string* error) {
  double outer, inner;
  {
    std::lock_guard<std::mutex> lock(state_mutex_);
    if (!state_error_.empty()) {
      *error = state_error_;
      return false;
    }
    if (!have_state_) {
      *error = "no true joint state received yet on " + sub_.getTopic() + " (joints " +
               params_.outer_joint + ", " + params_.inner_joint +
               "; is the sim turntable driver running?)";
      return false;
    }
    outer = outer_;
    inner = inner_;
  }
  std::lock_guard<std::mutex> lock(render_mutex_);
  *image = renderer_->renderMono8(outer, inner);
  return true;
}

}  // namespace rig_camera
