#include "rig_sim/joint_path.h"

#include <algorithm>
#include <iterator>
#include <memory>

namespace rig_sim {

JointPath stillPath(double outer, double inner) {
  return [outer, inner](double) { return JointAngles{outer, inner}; };
}

JointPath constantRatePath(double outer, double inner, double outer_rate, double inner_rate) {
  return [=](double s) { return JointAngles{outer + outer_rate * s, inner + inner_rate * s}; };
}

bool SampledJointPath::add(const State& state) {
  if (!states_.empty() && !(state.stamp > states_.back().stamp)) return false;
  states_.push_back(state);
  return true;
}

void SampledJointPath::forgetBefore(double stamp) {
  while (states_.size() > 1 && states_[1].stamp <= stamp) states_.pop_front();
}

namespace {

// Cubic Hermite between (t0, q0, v0) and (t1, q1, v1) at t in [t0, t1].
double hermite(double t, double t0, double q0, double v0, double t1, double q1, double v1) {
  const double h = t1 - t0, u = (t - t0) / h, u2 = u * u, u3 = u2 * u;
  return (2 * u3 - 3 * u2 + 1) * q0 + (u3 - 2 * u2 + u) * h * v0 + (-2 * u3 + 3 * u2) * q1 + (u3 - u2) * h * v1;
}

}  // namespace

JointAngles SampledJointPath::at(double stamp) const {
  const State& first = states_.front();
  if (stamp <= first.stamp) return first.angles;
  const State& last = states_.back();
  if (stamp >= last.stamp) {
    if (!last.has_velocity) return last.angles;
    const double dt = std::min(stamp - last.stamp, max_extrapolation_);
    return {last.angles.outer + last.velocity.outer * dt, last.angles.inner + last.velocity.inner * dt};
  }
  // The first state after stamp, and the one before it.
  const auto it = std::upper_bound(states_.begin(), states_.end(), stamp,
                                   [](double t, const State& s) { return t < s.stamp; });
  const State& b = *it;
  const State& a = *std::prev(it);
  if (a.has_velocity && b.has_velocity)
    return {hermite(stamp, a.stamp, a.angles.outer, a.velocity.outer, b.stamp, b.angles.outer, b.velocity.outer),
            hermite(stamp, a.stamp, a.angles.inner, a.velocity.inner, b.stamp, b.angles.inner, b.velocity.inner)};
  const double w = (stamp - a.stamp) / (b.stamp - a.stamp);
  return {a.angles.outer + w * (b.angles.outer - a.angles.outer), a.angles.inner + w * (b.angles.inner - a.angles.inner)};
}

SampledJointPath SampledJointPath::slice(double t0, double t1) const {
  SampledJointPath out(max_extrapolation_);
  if (states_.empty()) return out;
  auto lo = std::upper_bound(states_.begin(), states_.end(), t0, [](double t, const State& s) { return t < s.stamp; });
  if (lo != states_.begin()) --lo;
  auto hi = std::lower_bound(states_.begin(), states_.end(), t1, [](const State& s, double t) { return s.stamp < t; });
  if (hi != states_.end()) ++hi;
  for (auto it = lo; it != hi; ++it) out.states_.push_back(*it);
  return out;
}

JointPath SampledJointPath::framePath(double stamp, double span) const {
  auto part = std::make_shared<const SampledJointPath>(slice(stamp, stamp + span));
  return [part, stamp](double s) { return part->at(stamp + s); };
}

}  // namespace rig_sim
