// What a preflight measures of a rig before a sweep (issue 31): from the encoder angles of a few
// short moves and standstills, and from a few exposures of one still scene.
//
//   fitRinging()            the ringing after a move: angle(t) = rest + A·exp(-u/τ)·sin(2πf·u + φ),
//                           u = t - the end of the commanded motion (the model of motion_profile.h,
//                           with a phase: a real mount does not start ringing exactly at the end of
//                           the profile), fitted by Ceres from a grid start;
//   measureStandstillNoise() the encoder noise at standstill: per sample, and of the mean over the
//                           pairing's window (what the pairing's angle sigma of an image rests on;
//                           correlated noise or creep shows here and not in the per-sample figure);
//   measureCornerSpread()   the corners' scatter over repeated exposures of one still scene: the
//                           camera's real corner noise (shot noise, compression, optics).
//
// Angles in rad, times in s, pixels; ROS-free.
#pragma once

#include "turntable_calibration_core/calibration.h"
#include "turntable_calibration_core/motion_profile.h"

#include <string>
#include <vector>

namespace turntable_calibration {

struct RingingFit {
  bool resolved = false;     // an oscillation the noise does not explain was found
  double amplitude = 0.0;    // rad, >= 0: the envelope A at the end of the motion (u = 0)
  double frequency_hz = 0.0;
  double time_constant_s = 0.0;
  double phase = 0.0;        // rad
  double rest = 0.0;         // rad: the angle it comes to rest at
  double residual_rms = 0.0; // rad: what the model leaves (the encoder noise when it fits)
  int samples = 0;
  std::string note;          // why not resolved, or "" 
  /// The envelope A·exp(-u/τ) u seconds after the end of the motion (0 when not resolved).
  double envelope(double u) const;
  /// Seconds after the end of the motion until the envelope is below `level` (0 when it already is).
  double timeToDecayTo(double level) const;
};

/// Fits the ringing of one axis to the samples (t, angle) with t >= motion_end; `noise_sigma` (rad,
/// > 0, the encoder noise as far as known) scales the problem. Resolved when the oscillation's four
/// parameters lower the residual sum of squares significantly against a constant (F > 6, about
/// 1e-4 by chance) and its time constant lies within the trace (a longer one is creep, not ringing).
/// Throws InvalidInput on mismatched or non-finite input.
RingingFit fitRinging(const std::vector<double>& t, const std::vector<double>& angle, double motion_end,
                      double noise_sigma);

/// One move's samples for fitRingingJoint().
struct RingingTrace {
  std::vector<double> t, angle;
  double motion_end = 0.0;
};

/// The ringing of several moves of one axis, fitted together: one frequency and time constant (the
/// mount's), each move its own rest, amplitude and phase. Far better determined than one trace
/// (the time constant, and so the envelope left at the settle, from every move at once). Starts
/// from fitRinging() of each trace; when fewer than one trace resolves alone, returns those fits.
std::vector<RingingFit> fitRingingJoint(const std::vector<RingingTrace>& traces, double noise_sigma);

struct StandstillNoise {
  double sample_sigma = 0.0;       // rad: 1-sigma of one sample about its segment's mean
  double window_mean_sigma = 0.0;  // rad: 1-sigma of the mean over `window_s` about its segment's mean
  double white_window_mean_sigma = 0.0;  // rad: sample_sigma / sqrt(samples per window), for comparison
  double drift_rate = 0.0;         // rad/s: the largest |slope| of a segment (creep)
  int samples = 0, windows = 0, segments = 0;
  double window_s = 0.0;
};

/// Segments of samples (t, angle) at standstill (each: one hold of one axis). Per-sample sigma
/// about each segment's mean (n - 1 degrees of freedom per segment); the window means over
/// consecutive non-overlapping windows of window_s s, about their segment's mean (m - 1 per
/// segment). Throws InvalidInput when there are fewer than 2 windows in all or window_s <= 0.
StandstillNoise measureStandstillNoise(const std::vector<std::vector<std::pair<double, double>>>& segments,
                                       double window_s);

struct CornerSpread {
  double sigma_px = 0.0;        // 1-sigma per coordinate, pooled over the corners seen more than once
  double max_shift_px = 0.0;    // largest distance of one image's mean corner offset from the mean (a
                                // scene that moved between exposures shows here)
  int images = 0, corners = 0;  // images used; distinct corners seen in at least two of them
  double dof = 0.0;             // degrees of freedom of sigma_px
};

/// The scatter of each corner (by corner id; by index when an image has no ids) over `images`, all
/// of one still scene. Throws InvalidInput when fewer than two images see a common corner.
CornerSpread measureCornerSpread(const std::vector<Observation>& images);

}  // namespace turntable_calibration
