// Pairs image exposures with the turntable's angles (one implementation for the calibration node
// and the offline bag tool), in one of two modes (config/solver.yaml pairing.mode):
//   standstill (default): an image is used only when the turntable stood still at its exposure, the
//     core's one definition (turntable_calibration_core/standstill.h), which the driver's settle
//     criterion uses too; its angles are the window's mean;
//   moving: every image's angles are interpolated at its exposure's midpoint from the joint states
//     around it, with their 1-sigma and the angular velocities there (the core's
//     turntable_calibration_core/exposure_interpolation.h); an image exposed while the velocity
//     changes is refused, as one exposed at a gap in the joint states. An image taken at a
//     standstill gets (nearly) its standstill angles and a velocity of ~0.
#pragma once

#include <turntable_calibration_core/exposure_interpolation.h>
#include <turntable_calibration_core/standstill.h>

#include <deque>
#include <string>
#include <vector>

namespace turntable_calibration {

enum class PairingMode { kStandstill, kMoving };
const char* toString(PairingMode m);

struct PairingOptions {
  PairingMode mode = PairingMode::kStandstill;
  /// The standstill definition: evidence window [stamp - standstill.before, stamp + exposure].
  /// Its encoder_noise is the moving mode's too.
  StandstillCriterion standstill;
  // s: standstill mode: with no joint state in the window, the nearest one must be this close to
  // the stamp; moving mode: a larger gap between the joint states around the exposure refuses it
  double max_gap = 0.1;
  // Moving mode (exposure_interpolation.h): the fit window (s, ± half of it about the exposure's
  // midpoint) and the largest acceleration at an exposure (rad/s²)
  double moving_window = InterpolationCriterion().window;
  double max_acceleration = InterpolationCriterion().max_acceleration;
  double exposure = 0.0;  // s: exposure time of an image when its camera's is not known
  // rad: 1-sigma of the encoders' reading at a standstill that no averaging removes (the
  // turntable's accuracy: scale and interpolation errors, repeatability); added in quadrature to
  // the window's own uncertainty (StandstillVerdict::outer_sigma). 0: the encoders are exact.
  double angle_accuracy = 0.0;
  /// The moving mode's criterion (encoder_noise and max_gap shared with the standstill mode's).
  InterpolationCriterion interpolation() const;
};

struct PairingResult {
  bool ok = false;
  // rejected because the turntable moved during the exposure window (moving mode: because its
  // velocity changed during the exposure)
  bool moving = false;
  StandstillEvidence refused_by = StandstillEvidence::kNone;  // which evidence said "moving"
  std::string reason;      // why not paired, in words
  // rad: standstill mode: the mean of the encoder angles within the window; moving mode: the
  // angles interpolated at the exposure's midpoint
  double outer = 0.0, inner = 0.0;
  // rad: their 1-sigma as the exposure's angles (the window's, StandstillVerdict, or the
  // interpolation's, ExposureAngles; and the options' angle_accuracy in quadrature)
  double outer_sigma = 0.0, inner_sigma = 0.0;
  // rad/s: the angular velocities at the exposure's midpoint (moving mode; standstill mode: 0)
  double outer_rate = 0.0, inner_rate = 0.0;
  int samples = 0;
  double spread = 0.0, threshold = 0.0;  // rad: the angle range over the window and the range allowed (standstill mode)
  ExposureAngles interpolated;           // moving mode: the interpolation's details
};

/// A time-ordered buffer of joint states. Out-of-order samples are inserted in order; samples
/// with a duplicate stamp are dropped and counted; NaN or infinite samples are refused and counted.
class JointStateBuffer {
 public:
  explicit JointStateBuffer(PairingOptions options = PairingOptions()) : options_(options) {}

  /// Returns false (and counts it) if the sample is not usable.
  bool add(double stamp, double outer, double inner, double outer_velocity = 0.0, double inner_velocity = 0.0);
  /// The angles of an exposure that starts at `image_stamp` and lasts `exposure` s (< 0: the
  /// options' default exposure), in the options' mode. Standstill mode: samples after the end of
  /// the exposure are not used. Moving mode: the samples around its midpoint are; with
  /// `time_modelled` (the camera's clock offset or rolling shutter is modelled: core
  /// parameter_layout.h timeModelled) only a full window at one constant acceleration pairs
  /// (exposure_interpolation.h InterpolationCriterion::require_constant_speed).
  PairingResult pair(double image_stamp, double exposure = -1.0, bool time_modelled = false) const;

  size_t size() const { return samples_.size(); }
  int duplicates() const { return duplicates_; }
  int out_of_order() const { return out_of_order_; }
  int non_finite() const { return non_finite_; }
  double first_stamp() const { return samples_.empty() ? 0.0 : samples_.front().t; }
  double last_stamp() const { return samples_.empty() ? 0.0 : samples_.back().t; }
  /// Drops samples older than `stamp` (live use keeps memory bounded).
  void dropBefore(double stamp);
  const PairingOptions& options() const { return options_; }

 private:
  PairingOptions options_;
  PairingResult pairStill(double image_stamp, double exposure) const;
  PairingResult pairMoving(double image_stamp, double exposure, bool time_modelled) const;
  std::deque<EncoderSample> samples_;
  int duplicates_ = 0, out_of_order_ = 0, non_finite_ = 0;
};

}  // namespace turntable_calibration
