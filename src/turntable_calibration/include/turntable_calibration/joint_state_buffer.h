// Pairs image exposures with the turntable's settled angles (one implementation for the calibration
// node and the offline bag tool). Whether the turntable stood still at an exposure is the core's one
// definition (turntable_calibration_core/standstill.h), which the driver's settle criterion uses too.
#pragma once

#include <turntable_calibration_core/standstill.h>

#include <deque>
#include <string>
#include <vector>

namespace turntable_calibration {

struct PairingOptions {
  /// The standstill definition: evidence window [stamp - standstill.before, stamp + exposure].
  StandstillCriterion standstill;
  double max_gap = 0.1;   // s: with no joint state in the window, the nearest one must be this close to the stamp
  double exposure = 0.0;  // s: exposure time of an image when its camera's is not known
  // rad: 1-sigma of the encoders' reading at a standstill that no averaging removes (the
  // turntable's accuracy: scale and interpolation errors, repeatability); added in quadrature to
  // the window's own uncertainty (StandstillVerdict::outer_sigma). 0: the encoders are exact.
  double angle_accuracy = 0.0;
};

struct PairingResult {
  bool ok = false;
  bool moving = false;     // rejected because the turntable moved during the exposure window
  StandstillEvidence refused_by = StandstillEvidence::kNone;  // which evidence said "moving"
  std::string reason;      // why not paired, in words
  double outer = 0.0, inner = 0.0;  // mean of the encoder angles within the window, rad
  // rad: their 1-sigma as the exposure's angles (the window's, StandstillVerdict, and the
  // options' angle_accuracy in quadrature)
  double outer_sigma = 0.0, inner_sigma = 0.0;
  int samples = 0;
  double spread = 0.0, threshold = 0.0;  // rad: the angle range over the window and the range allowed
};

/// A time-ordered buffer of joint states. Out-of-order samples are inserted in order; samples
/// with a duplicate stamp are dropped and counted; NaN or infinite samples are refused and counted.
class JointStateBuffer {
 public:
  explicit JointStateBuffer(PairingOptions options = PairingOptions()) : options_(options) {}

  /// Returns false (and counts it) if the sample is not usable.
  bool add(double stamp, double outer, double inner, double outer_velocity = 0.0, double inner_velocity = 0.0);
  /// The angles of an exposure that starts at `image_stamp` and lasts `exposure` s (< 0: the
  /// options' default exposure). Samples after the end of the exposure are not used.
  PairingResult pair(double image_stamp, double exposure = -1.0) const;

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
  std::deque<EncoderSample> samples_;
  int duplicates_ = 0, out_of_order_ = 0, non_finite_ = 0;
};

}  // namespace turntable_calibration
