#include "turntable_calibration/joint_state_buffer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace turntable_calibration {

bool JointStateBuffer::add(double t, double outer, double inner, double vo, double vi) {
  if (!std::isfinite(t) || !std::isfinite(outer) || !std::isfinite(inner)) {
    ++non_finite_;
    return false;
  }
  if (!std::isfinite(vo)) vo = 0.0;
  if (!std::isfinite(vi)) vi = 0.0;
  const EncoderSample s{t, outer, inner, vo, vi};
  if (samples_.empty() || t > samples_.back().t) {
    samples_.push_back(s);
    return true;
  }
  auto it = std::lower_bound(samples_.begin(), samples_.end(), t, [](const EncoderSample& a, double b) { return a.t < b; });
  if (it != samples_.end() && it->t == t) {
    ++duplicates_;
    return false;
  }
  ++out_of_order_;
  samples_.insert(it, s);
  return true;
}

void JointStateBuffer::dropBefore(double stamp) {
  while (!samples_.empty() && samples_.front().t < stamp) samples_.pop_front();
}

const char* toString(PairingMode m) { return m == PairingMode::kMoving ? "moving" : "standstill"; }

InterpolationCriterion PairingOptions::interpolation() const {
  InterpolationCriterion c;
  c.window = moving_window;
  c.encoder_noise = standstill.encoder_noise;
  c.max_gap = max_gap;
  c.max_acceleration = max_acceleration;
  return c;
}

PairingResult JointStateBuffer::pair(double t, double exposure, bool time_modelled) const {
  if (samples_.empty()) {
    PairingResult r;
    r.reason = "no turntable joint states at all";
    return r;
  }
  if (!(exposure >= 0.0)) exposure = options_.exposure;
  return options_.mode == PairingMode::kMoving ? pairMoving(t, exposure, time_modelled) : pairStill(t, exposure);
}

PairingResult JointStateBuffer::pairMoving(double t, double exposure, bool time_modelled) const {
  // The samples the interpolation can reach: within its half window and max_gap of the exposure,
  // and two more on each side (the window holds at least two beyond each end of the exposure).
  InterpolationCriterion c = options_.interpolation();
  c.require_constant_speed = time_modelled;
  const double reach = 0.5 * c.window + c.max_gap;
  auto lo = std::lower_bound(samples_.begin(), samples_.end(), t - reach,
                             [](const EncoderSample& a, double b) { return a.t < b; });
  auto hi = std::upper_bound(samples_.begin(), samples_.end(), t + exposure + reach,
                             [](double b, const EncoderSample& a) { return b < a.t; });
  for (int k = 0; k < 2 && lo != samples_.begin(); ++k) --lo;
  for (int k = 0; k < 2 && hi != samples_.end(); ++k) ++hi;
  PairingResult r;
  r.interpolated = interpolateExposure(c, std::vector<EncoderSample>(lo, hi), t, exposure);
  const ExposureAngles& e = r.interpolated;
  r.samples = e.samples;
  if (!e.ok) {
    r.moving = e.moving;
    r.reason = e.reason;
    return r;
  }
  r.ok = true;
  r.outer = e.outer;
  r.inner = e.inner;
  r.outer_rate = e.outer_rate;
  r.inner_rate = e.inner_rate;
  r.outer_sigma = std::hypot(e.outer_sigma, options_.angle_accuracy);
  r.inner_sigma = std::hypot(e.inner_sigma, options_.angle_accuracy);
  return r;
}

PairingResult JointStateBuffer::pairStill(double t, double exposure) const {
  PairingResult r;
  char buf[256];
  const StandstillCriterion& c = options_.standstill;
  const double t0 = t - c.before, t1 = t + exposure;
  auto lo = std::lower_bound(samples_.begin(), samples_.end(), t0, [](const EncoderSample& a, double b) { return a.t < b; });
  auto hi = std::upper_bound(samples_.begin(), samples_.end(), t1, [](double b, const EncoderSample& a) { return b < a.t; });
  std::vector<EncoderSample> window(lo, hi);
  if (window.empty()) {
    // No sample inside the window: the nearest one, if it is within max_gap of the stamp.
    auto near = std::lower_bound(samples_.begin(), samples_.end(), t, [](const EncoderSample& a, double b) { return a.t < b; });
    auto best = samples_.end();
    double gap = 1e300;
    if (near != samples_.end()) { gap = near->t - t; best = near; }
    if (near != samples_.begin() && t - std::prev(near)->t < gap) { gap = t - std::prev(near)->t; best = std::prev(near); }
    if (gap > options_.max_gap) {
      std::snprintf(buf, sizeof(buf), "no turntable joint state within %.3f s of the image stamp (nearest %.3f s away; joint states cover %.3f .. %.3f)",
                    options_.max_gap, gap, samples_.front().t, samples_.back().t);
      r.reason = buf;
      return r;
    }
    window.push_back(*best);
  }
  const StandstillVerdict v = judgeWindow(c, window, t0, t1);
  r.samples = v.samples;
  r.spread = v.spread;
  r.threshold = v.threshold;
  r.outer = v.outer;
  r.inner = v.inner;
  r.outer_sigma = std::hypot(v.outer_sigma, options_.angle_accuracy);
  r.inner_sigma = std::hypot(v.inner_sigma, options_.angle_accuracy);
  if (!v.still) {
    r.moving = v.refused_by != StandstillEvidence::kNone;
    r.refused_by = v.refused_by;
    r.reason = v.reason;
    return r;
  }
  r.ok = true;
  return r;
}

}  // namespace turntable_calibration
