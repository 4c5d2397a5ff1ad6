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
  const Sample s{t, outer, inner, vo, vi};
  if (samples_.empty() || t > samples_.back().t) {
    samples_.push_back(s);
    return true;
  }
  auto it = std::lower_bound(samples_.begin(), samples_.end(), t, [](const Sample& a, double b) { return a.t < b; });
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

PairingResult JointStateBuffer::pair(double t) const {
  PairingResult r;
  char buf[256];
  if (samples_.empty()) {
    r.reason = "no turntable joint states at all";
    return r;
  }
  auto lo = std::lower_bound(samples_.begin(), samples_.end(), t - options_.window,
                             [](const Sample& a, double b) { return a.t < b; });
  auto hi = std::upper_bound(samples_.begin(), samples_.end(), t + options_.window,
                             [](double b, const Sample& a) { return b < a.t; });
  // Nearest sample to the stamp.
  auto near = std::lower_bound(samples_.begin(), samples_.end(), t, [](const Sample& a, double b) { return a.t < b; });
  double gap = 1e300;
  if (near != samples_.end()) gap = std::min(gap, near->t - t);
  if (near != samples_.begin()) gap = std::min(gap, t - std::prev(near)->t);
  if (gap > options_.max_gap) {
    std::snprintf(buf, sizeof(buf), "no turntable joint state within %.3f s of the image stamp (nearest %.3f s away; joint states cover %.3f .. %.3f)",
                  options_.max_gap, gap, samples_.front().t, samples_.back().t);
    r.reason = buf;
    return r;
  }
  if (lo == hi) {
    // No sample inside the window but one within max_gap: use the nearest.
    lo = (near != samples_.end() && (near == samples_.begin() || near->t - t < t - std::prev(near)->t)) ? near : std::prev(near);
    hi = std::next(lo);
  }
  double omin = 1e300, omax = -1e300, imin = 1e300, imax = -1e300, so = 0.0, si = 0.0, vmax = 0.0;
  for (auto it = lo; it != hi; ++it) {
    omin = std::min(omin, it->outer); omax = std::max(omax, it->outer);
    imin = std::min(imin, it->inner); imax = std::max(imax, it->inner);
    so += it->outer;
    si += it->inner;
    vmax = std::max({vmax, std::abs(it->v_outer), std::abs(it->v_inner)});
    ++r.samples;
  }
  const double spread = std::max(omax - omin, imax - imin);
  if (vmax > options_.max_velocity || spread > options_.max_spread) {
    r.moving = true;
    std::snprintf(buf, sizeof(buf), "the turntable moved around the image stamp (velocity up to %.2e rad/s, angle spread %.1f arcsec within ±%.3f s)",
                  vmax, spread * 180.0 / M_PI * 3600.0, options_.window);
    r.reason = buf;
    return r;
  }
  r.ok = true;
  r.outer = so / r.samples;
  r.inner = si / r.samples;
  return r;
}

}  // namespace turntable_calibration
