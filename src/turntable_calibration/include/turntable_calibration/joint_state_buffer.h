// Pairs image stamps with the turntable's settled angles (one implementation for the calibration
// node and the offline bag tool).
#pragma once

#include <deque>
#include <string>
#include <vector>

namespace turntable_calibration {

struct PairingOptions {
  double window = 0.05;              // s: joint states within ±window of the image stamp are used
  double max_gap = 0.1;              // s: the nearest joint state must be this close to the stamp
  double max_velocity = 1e-3;        // rad/s (~0.06°/s): a reported velocity above this means "moving"
  double max_spread = 1e-4;          // rad (~20 arcsec): angle spread within the window above this means "moving"
};

struct PairingResult {
  bool ok = false;
  bool moving = false;     // rejected because the turntable moved around the stamp
  std::string reason;      // why not paired, in words
  double outer = 0.0, inner = 0.0;  // mean of the encoder angles within the window, rad
  int samples = 0;
};

/// A time-ordered buffer of joint states. Out-of-order samples are inserted in order; samples
/// with a duplicate stamp are dropped and counted; NaN or infinite samples are refused and counted.
class JointStateBuffer {
 public:
  explicit JointStateBuffer(PairingOptions options = PairingOptions()) : options_(options) {}

  /// Returns false (and counts it) if the sample is not usable.
  bool add(double stamp, double outer, double inner, double outer_velocity = 0.0, double inner_velocity = 0.0);
  PairingResult pair(double image_stamp) const;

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
  struct Sample {
    double t, outer, inner, v_outer, v_inner;
  };
  PairingOptions options_;
  std::deque<Sample> samples_;
  int duplicates_ = 0, out_of_order_ = 0, non_finite_ = 0;
};

}  // namespace turntable_calibration
