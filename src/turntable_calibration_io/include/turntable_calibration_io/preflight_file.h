// What a preflight measured of a rig (`rosrun turntable_calibration preflight_bag`, issue 31), as
// the file preflight_measured.yaml. Units in the key names (arcsec, s, ms, px). The verdicts and
// the proposed configuration are judged from it by rig_preflight (preflight.yaml).
//
//   preflight_measured:
//     format: 1
//     created, bag, joint_state_rate_hz, window_s (the pairing's window the means are taken over)
//     axes: [{name: outer|inner, noise: {measured, sample_sigma_arcsec, window_mean_sigma_arcsec,
//             white_window_mean_sigma_arcsec, drift_arcsec_per_s, samples, windows, note},
//             moves: [{target_deg, step_deg, success, message, settle_time_s, ringing: {resolved,
//                      amplitude_arcsec, frequency_hz, time_constant_s, residual_rms_arcsec, samples, note},
//                      left_at_settle_arcsec, reached_error_arcsec}]}]
//     cameras: [{name, first_pose_deg: [outer, inner], captures, failed, failures: [...],
//                trigger_round_trip_ms, delivery_ms, clock: {measured, one_way_offset_ms, bracketed,
//                lower_ms, upper_ms, triggers}, images, board: {seen, corners, corners_total,
//                coverage, sharpness, reason}, corner_noise: {measured, sigma_px, images, corners,
//                max_shift_px, detector_sigma_px, note}}]
//     problems: [...]   what could not be measured, in words
//     failed_moves: [...]   moves to a camera's first pose that failed (the driver's message)
//     assumed: {encoder_noise_arcsec, angle_accuracy_arcsec, clock_warn_offset_s, clock_max_offset_s,
//               clock_max_latency_s, min_sharpness}   the solver configuration's values
#pragma once

#include <turntable_calibration_core/rig_preflight.h>

#include <cmath>
#include <string>
#include <vector>

namespace turntable_calibration {

struct PreflightMove {
  double target = 0.0, step = 0.0;  // rad: where the axis went, and by how much
  bool success = false;
  std::string message;
  double settle_time = NAN;         // s: the driver's settle stamp minus the end of the commanded motion
  RingingFit ringing;
  double left_at_settle = NAN;      // rad: the ringing's envelope at the settle (0 when none resolved)
  double reached_error = NAN;       // rad: the standstill's mean minus the target
};

struct PreflightAxis {
  std::string name;                 // outer, inner
  bool noise_measured = false;
  StandstillNoise noise;
  std::string noise_note;
  std::vector<PreflightMove> moves;
};

struct PreflightClock {
  bool measured = false;            // the one-way bound (image stream against joint states)
  double one_way_offset = 0.0;      // s (clock_offset.h: a lower bound)
  bool bracketed = false;           // triggered exposures bound it from both sides
  double lower = 0.0, upper = 0.0;  // s
  int triggers = 0;
};

struct PreflightCamera {
  std::string name;
  double first_outer = 0.0, first_inner = 0.0;  // rad: the plan's first pose of this camera
  int captures = 0, failed = 0;
  std::vector<std::string> failures;
  double trigger_round_trip = NAN;  // s: median, trigger sent to answered
  double delivery = NAN;            // s: median of arrival minus stamp (the camera's clock included)
  PreflightClock clock;
  int images = 0;                   // images of this camera in the bag
  bool board_seen = false;
  int corners = 0, corners_total = 0;
  double coverage = 0.0;            // the corners' bounding box over the image area
  double sharpness = NAN;           // median of the detector's sharpness (grey levels per px)
  std::string board_reason;         // why not seen
  bool spread_measured = false;
  CornerSpread spread;
  double detector_sigma = NAN;      // px: median of the detector's own corner sigmas
  std::string spread_note;
};

/// What the solver configuration assumes (its parser's values, defaults included), beside the
/// measurements it is judged against.
struct PreflightAssumed {
  double encoder_noise = NAN;    // rad: pairing.encoder_noise_arcsec
  double angle_accuracy = NAN;   // rad: pairing.angle_accuracy_arcsec
  double warn_offset = NAN, max_offset = NAN, max_latency = NAN;  // s: clock.*
  double min_sharpness = NAN;    // detection.min_sharpness
};

struct PreflightMeasurement {
  std::string bag;
  PreflightAssumed assumed;
  double joint_state_rate_hz = 0.0;
  double window_s = 0.0;
  std::vector<PreflightAxis> axes;
  std::vector<PreflightCamera> cameras;
  std::vector<std::string> problems;
  std::vector<std::string> failed_moves;  // moves to a pose that did not settle, with the driver's words
};

std::string preflightMeasuredYaml(const PreflightMeasurement& m);
/// Atomically (atomic_file.h); throws FileFormatError.
void writePreflightMeasured(const std::string& path, const PreflightMeasurement& m);

}  // namespace turntable_calibration
