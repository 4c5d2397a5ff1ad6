// The turntable's TRUE joint angles over a frame's exposure (issue 32: the turntable never
// stops): what the renderer integrates the exposure over (renderer.h), from a known motion
// (make_sim_bag's trajectory, a constant rate) or from the true joint states a sim camera node
// received (SampledJointPath: a short history, interpolated). ROS-free.
#pragma once

#include <deque>
#include <functional>

namespace rig_sim {

/// Controller-space joint angles (rad), the sim world's T_base_platform(outer, inner) arguments.
struct JointAngles {
  double outer = 0.0, inner = 0.0;
};

/// The joint angles at time s (seconds) after a frame's start: row 0 of the frame starts its
/// exposure at s = 0 (Renderer::Exposure).
using JointPath = std::function<JointAngles(double s)>;

/// The turntable at rest at (outer, inner).
JointPath stillPath(double outer, double inner);

/// Constant angular velocity (rad/s): (outer + outer_rate·s, inner + inner_rate·s).
JointPath constantRatePath(double outer, double inner, double outer_rate, double inner_rate);

/// A short history of joint states (stamp, angles, and velocities when known), interpolated:
/// between two states a cubic Hermite curve through their angles and velocities (both states with
/// velocities; exact for motion of constant acceleration), else linear. Before the first state:
/// the first state's angles; after the last: the last angles, moved on at the last velocity for
/// at most `max_extrapolation` s (then held). States must come in increasing stamp order; one
/// whose stamp is not after the last is dropped (returns false).
class SampledJointPath {
 public:
  struct State {
    double stamp = 0.0;           // s, any clock (the caller's, e.g. ROS time in seconds)
    JointAngles angles;
    JointAngles velocity;         // rad/s
    bool has_velocity = false;
  };

  explicit SampledJointPath(double max_extrapolation = 0.05) : max_extrapolation_(max_extrapolation) {}

  bool add(const State& state);
  /// Forgets the states before `stamp`, keeping the last one before it (the interpolation's left end).
  void forgetBefore(double stamp);
  void clear() { states_.clear(); }

  bool empty() const { return states_.empty(); }
  std::size_t size() const { return states_.size(); }
  const State& front() const { return states_.front(); }
  const State& back() const { return states_.back(); }

  /// The angles at `stamp`. Requires !empty().
  JointAngles at(double stamp) const;
  /// The states that at() uses over [t0, t1] (the ones inside and one on either side), as a path
  /// of its own: a copy that a renderer can use while this history goes on growing.
  SampledJointPath slice(double t0, double t1) const;
  /// The path of a frame that starts at `stamp`: s -> at(stamp + s) (copies the states needed over
  /// [stamp, stamp + span]).
  JointPath framePath(double stamp, double span) const;

 private:
  std::deque<State> states_;
  double max_extrapolation_;
};

}  // namespace rig_sim
