// The turntable's motion model, written once: the simulated driver (turntable_driver's sim
// backend), make_sim_bag, the best plan's time budget and the verification plan's time estimate
// all take it from here (Python through the binding).
//
//   a move of one axis: rest to rest, a trapezoidal velocity profile (at most vmax, accelerating
//   and braking at amax; triangular when the distance is shorter than vmax²/amax);
//   the ringing after it: a damped oscillation A·exp(-u/tau)·sin(2πf·u), u the time since the
//   move ended, in the direction of the motion.
//
// Any unit of angle (rad or deg), seconds.
#pragma once

namespace turntable_calibration {

/// Duration (s) of a rest-to-rest move over |distance| (0 for none). Throws InvalidInput unless
/// vmax > 0 and amax > 0.
double trapezoidMoveSeconds(double distance, double vmax, double amax);

/// A rest-to-rest move of one axis from `from` to `to`, starting at `start` (s).
struct TrapezoidMove {
  TrapezoidMove() = default;
  /// Throws InvalidInput unless vmax > 0 and amax > 0.
  TrapezoidMove(double start, double from, double to, double vmax, double amax);
  double start = 0.0, from = 0.0, to = 0.0, vmax = 1.0, amax = 1.0;
  double accel_s = 0.0, cruise_s = 0.0, duration = 0.0, peak_velocity = 0.0;
  double end() const { return start + duration; }
  /// Position and velocity at time t (before the start: `from` at rest; after the end: `to`).
  void state(double t, double* position, double* velocity) const;
};

/// The damped ringing after a move: amplitude (signed: the direction of the motion), frequency (Hz),
/// time constant (s).
struct Ringing {
  double amplitude = 0.0, frequency_hz = 1.0, time_constant_s = 1.0;
  /// Offset and its rate u seconds after the move's end (0 for u <= 0).
  void at(double u, double* offset, double* rate) const;
};

}  // namespace turntable_calibration
