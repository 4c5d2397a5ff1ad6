// The simulated turntable's motion over a whole run, in controller space (encoder-nominal,
// noise-free angles): what make_sim_bag's joint states report (plus the encoder noise) and what
// its frames are rendered at (the sim world turns these into true poses). Each move is the core's
// motion model (motion_profile.h: a trapezoidal velocity profile per axis, each axis with its own
// speed limit), followed by a small damped ringing in the direction of the motion once the axis
// has arrived. ROS-free.
#pragma once

#include "rig_sim/joint_path.h"

#include <turntable_calibration_core/motion_profile.h>

#include <vector>

namespace rig_sim {

class TurntableMotion {
 public:
  /// The ringing after each move: amplitude (rad), frequency (Hz), time constant (s).
  TurntableMotion(double ring_amplitude, double ring_frequency, double ring_tau);

  /// Appends a move from the current end position to (outer, inner) starting at t (not before the
  /// previous move's end); per axis at most vmax_outer / vmax_inner (rad/s), accelerating and
  /// braking at acc (rad/s²). Returns the end time (the later axis'). Throws
  /// std::invalid_argument for a non-positive limit or a move that starts before the last ends.
  double moveTo(double t, double outer, double inner, double vmax_outer, double vmax_inner, double acc);
  /// The same with one speed limit for both axes.
  double moveTo(double t, double outer, double inner, double vmax, double acc) {
    return moveTo(t, outer, inner, vmax, vmax, acc);
  }

  /// Angle (rad) and velocity (rad/s) of both axes (0: outer, 1: inner) at t. Before the first
  /// move: at rest at (0, 0).
  void state(double t, double q[2], double dq[2]) const;
  JointAngles at(double t) const;
  /// The path of a frame whose exposure starts at t: s -> at(t + s). Keeps a reference to this
  /// motion, which must outlive it (and not be appended to while it is used).
  JointPath framePath(double t) const;

  /// Where the last move ends.
  JointAngles end() const { return {here_[0], here_[1]}; }

 private:
  struct Move {
    turntable_calibration::TrapezoidMove axis[2];
    double t_start = 0, t_end = 0;
    double ring_amp[2] = {0, 0};
  };
  double ring_amp_, ring_frequency_, tau_;
  double here_[2] = {0, 0};
  std::vector<Move> moves_;
};

}  // namespace rig_sim
