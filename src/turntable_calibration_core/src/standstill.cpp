#include "turntable_calibration_core/standstill.h"

#include "turntable_calibration_core/exceptions.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace turntable_calibration {

namespace {
constexpr double kArcsec = M_PI / (180.0 * 3600.0);
}

void StandstillCriterion::validate() const {
  const struct {
    const char* name;
    double value;
  } params[] = {{"before", before}, {"encoder_noise", encoder_noise}, {"noise_sigmas", noise_sigmas},
                {"max_velocity", max_velocity}};
  for (const auto& p : params)
    if (!std::isfinite(p.value) || p.value < 0)
      throw InvalidInput(std::string("standstill criterion: ") + p.name + " must be finite and >= 0, got " +
                         std::to_string(p.value));
  if (min_samples < 1) throw InvalidInput("standstill criterion: min_samples must be >= 1, got " + std::to_string(min_samples));
  if (threshold(0.0) <= 0 && max_velocity <= 0)
    throw InvalidInput("standstill criterion: encoder_noise * noise_sigmas and max_velocity are both 0: nothing would "
                       "count as standing still");
}

const char* toString(StandstillEvidence e) {
  switch (e) {
    case StandstillEvidence::kNone: return "none";
    case StandstillEvidence::kAngles: return "angles";
    case StandstillEvidence::kVelocity: return "velocity";
  }
  return "?";
}

double chiSquare99PerDof(double k) {
  const double z = 2.326, h = 2.0 / (9.0 * k);
  return std::pow(1.0 - h + z * std::sqrt(h), 3);
}

StandstillVerdict judgeWindow(const StandstillCriterion& c, const std::vector<EncoderSample>& window,
                              double window_start, double window_end) {
  StandstillVerdict v;
  v.window_start = window_start;
  v.window_end = window_end;
  v.samples = static_cast<int>(window.size());
  v.threshold = c.threshold(std::max(0.0, window_end - window_start));
  char buf[320];
  if (window.empty()) {
    std::snprintf(buf, sizeof(buf), "no turntable joint state in the exposure window %.3f .. %.3f", window_start,
                  window_end);
    v.reason = buf;
    return v;
  }
  double omin = 1e300, omax = -1e300, imin = 1e300, imax = -1e300, so = 0.0, si = 0.0;
  for (const auto& s : window) {
    omin = std::min(omin, s.outer); omax = std::max(omax, s.outer);
    imin = std::min(imin, s.inner); imax = std::max(imax, s.inner);
    so += s.outer;
    si += s.inner;
    v.velocity = std::max({v.velocity, std::abs(s.v_outer), std::abs(s.v_inner)});
  }
  v.outer = so / v.samples;
  v.inner = si / v.samples;
  v.spread = std::max(omax - omin, imax - imin);
  const char* axis = (omax - omin) >= (imax - imin) ? "outer" : "inner";
  if (v.spread > v.threshold) {
    v.refused_by = StandstillEvidence::kAngles;
    std::snprintf(buf, sizeof(buf),
                  "the turntable moved during the exposure window (evidence: angles): the %s angle spans %.2f arcsec "
                  "over %d samples in %.3f .. %.3f s, above the standstill threshold %.2f arcsec "
                  "(%.1f x %.2f arcsec encoder noise + %.2e rad/s over %.3f s); reported velocity up to %.2e rad/s",
                  axis, v.spread / kArcsec, v.samples, window_start, window_end, v.threshold / kArcsec, c.noise_sigmas,
                  c.encoder_noise / kArcsec, c.max_velocity, window_end - window_start, v.velocity);
    v.reason = buf;
    return v;
  }
  if (v.samples < c.min_samples && v.velocity > c.max_velocity) {
    v.refused_by = StandstillEvidence::kVelocity;
    std::snprintf(buf, sizeof(buf),
                  "the turntable moved during the exposure window (evidence: reported velocity %.2e rad/s above "
                  "%.2e rad/s; only %d angle sample(s) in %.3f .. %.3f s, fewer than the %d the angles need)",
                  v.velocity, c.max_velocity, v.samples, window_start, window_end, c.min_samples);
    v.reason = buf;
    return v;
  }
  v.still = true;
  // The uncertainty of the mean angles as the exposure's (see StandstillVerdict).
  double vo = 0.0, vi = 0.0;
  for (const auto& s : window) {
    vo += (s.outer - v.outer) * (s.outer - v.outer);
    vi += (s.inner - v.inner) * (s.inner - v.inner);
  }
  const double n = v.samples, e2 = c.encoder_noise * c.encoder_noise;
  double excess_o = 0.0, excess_i = 0.0;
  if (v.samples > 1) {
    vo /= n - 1;
    vi /= n - 1;
    // The spread beyond which it is not noise (over n - 1 degrees of freedom).
    const double q = chiSquare99PerDof(n - 1);
    // A smooth motion inside W puts the exposure's angle further from the mean than the samples'
    // spread: a drift √3 standard deviations at the end of W, the end of a half-period ringing
    // about 1.3: counted as twice its variance.
    if (vo > q * e2) excess_o = 2.0 * (vo - e2);
    if (vi > q * e2) excess_i = 2.0 * (vi - e2);
  }
  v.outer_sigma = std::sqrt(e2 / n + excess_o);
  v.inner_sigma = std::sqrt(e2 / n + excess_i);
  return v;
}

StandstillVerdict judgeStandstill(const StandstillCriterion& c, const std::vector<EncoderSample>& samples, double t,
                                  double exposure) {
  const double t0 = t - c.before, t1 = t + std::max(0.0, exposure);
  auto lo = std::lower_bound(samples.begin(), samples.end(), t0, [](const EncoderSample& a, double b) { return a.t < b; });
  auto hi = std::upper_bound(samples.begin(), samples.end(), t1, [](double b, const EncoderSample& a) { return b < a.t; });
  return judgeWindow(c, std::vector<EncoderSample>(lo, hi), t0, t1);
}

}  // namespace turntable_calibration
