// Noisy synthetic observations (synthetic_observations.h).
#include "rig_sim/synthetic_observations.h"

#include "turntable_calibration_core/visibility.h"

#include <cmath>

namespace rig_sim {

namespace tc = turntable_calibration;

tc::Observation NoisyObservations::operator()(tc::Observation o) {
  for (auto& uv : o.corners) {
    // v first, then u: the sequence the planner's simulate() drew before this generator
    // (GCC evaluates the arguments of Eigen::Vector2d(g(rng), g(rng)) right to left), now fixed
    // whatever the compiler.
    const double dv = g_(rng_);
    const double du = g_(rng_);
    uv += noise_.corner_px * Eigen::Vector2d(du, dv);
  }
  const double d_outer = g_(rng_);
  const double d_inner = g_(rng_);
  o.outer += noise_.encoder_rad * d_outer;
  o.inner += noise_.encoder_rad * d_inner;
  // Each observation's own angle error, of this 1-sigma (the covariance's angle term).
  o.outer_sigma = o.inner_sigma = noise_.encoder_rad;
  o.angle_group = -1;
  return o;
}

std::vector<tc::Observation> NoisyObservations::operator()(std::vector<tc::Observation> exact) {
  for (auto& o : exact) o = (*this)(std::move(o));
  return exact;
}

tc::Observation exactSimObservation(const SimWorld& world, int camera, int placement, double outer, double inner) {
  const CameraSpec& cam = world.cameras().at(camera);
  const BoardSpec& board = world.placements().at(placement).board;
  tc::Observation o;
  o.camera = camera;
  o.placement = placement;
  o.outer = outer;
  o.inner = inner;
  for (const auto& p : world.projectCorners(cam, outer, inner, placement)) {
    if (!p.in_image) continue;
    o.corners.push_back(p.uv);
    o.corner_ids.push_back(p.row * board.cols + p.col);
  }
  return o;
}

std::pair<int, int> centredLatticeIndices(const SimWorld& world, int camera, int placement, double step) {
  const auto& cam = world.cameras().at(camera);
  const auto& b = world.placements().at(placement).board;
  const Eigen::Vector3d centre_W = tc::boardCentre(b.core());
  const auto& e = world.turntable().error_model;
  const tc::TurntableAngles c = tc::centredPose(cam.T_platform_camera, b.T_base_board, centre_W, e);
  const tc::TurntableAngles l = tc::nearestLatticePose(c, step, cam.T_platform_camera, b.T_base_board, centre_W, e);
  return {static_cast<int>(std::lround(l.outer / step)), static_cast<int>(std::lround(l.inner / step))};
}

}  // namespace rig_sim
