#include "turntable_calibration_core/exposure_interpolation.h"

#include "turntable_calibration_core/exceptions.h"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

namespace turntable_calibration {

namespace {

constexpr double kDeg = M_PI / 180.0;
// The noise the tests assume when the encoders are declared exact (encoder_noise 0): rounding only.
constexpr double kNoiseFloor = 1e-10;

// One axis's fits over a window.
struct AxisFit {
  // The fit: quadratic from four samples, else linear (untested).
  int degree = 1;
  double value = 0.0, rate = 0.0;   // its value and slope at t_m
  double noise_weight = 0.0;        // Σ w_j² of its weights at t_m
  double rate_weight = 0.0;         // the same for its slope, 1/s²
  double acceleration = 0.0;        // 2 x the quadratic's coefficient, rad/s² (four samples or more)
  double linear_curvature_weight = 0.0;  // Σ v_j τ_j² of the LINEAR fit's weights v: its bias per unit of a / 2
  double residual_variance = 0.0;   // the fit's residuals' s²
  bool curved = false;              // |acceleration| > z sigma_a
  bool described = true;            // the quadratic describes the axis's samples (no cubic term, residuals noise)
  bool noisy = false;               // its residuals beyond noise (chi-square 99 %)
  double misfit = 0.0;              // the quadratic's test statistics over their limits (the larger)
};

struct WindowFit {
  int lo = 0, hi = -1;  // sample indices, inclusive
  int n = 0;
  double acceleration_sigma = 0.0;   // 1-sigma of the acceleration (four samples or more)
  std::array<AxisFit, 2> axis;
  bool testable() const { return n >= 4; }
  bool described() const { return axis[0].described && axis[1].described; }
  double misfit() const { return std::max(axis[0].misfit, axis[1].misfit); }
  double noiseWeight() const { return std::max(axis[0].noise_weight, axis[1].noise_weight); }
};

double angleOf(const EncoderSample& s, int k) { return k == 0 ? s.outer : s.inner; }

// Least squares of a polynomial of `degree` in u over the window: the inverse normal matrix and,
// per axis, the coefficients and the residuals' sum of squares.
struct Poly {
  Eigen::MatrixXd Minv;
  std::array<Eigen::VectorXd, 2> beta;
  std::array<double, 2> rss{{0.0, 0.0}};
};

Poly polyFit(const std::vector<EncoderSample>& s, int lo, int hi, double tm, double scale, int degree) {
  const int p = degree + 1;
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(p, p);
  std::array<Eigen::VectorXd, 2> Xty{{Eigen::VectorXd::Zero(p), Eigen::VectorXd::Zero(p)}};
  const double ref[2] = {s[lo].outer, s[lo].inner};  // for the conditioning of the sums
  Eigen::VectorXd x(p);
  for (int j = lo; j <= hi; ++j) {
    const double u = (s[j].t - tm) / scale;
    x(0) = 1.0;
    for (int d = 1; d < p; ++d) x(d) = x(d - 1) * u;
    M += x * x.transpose();
    for (int k = 0; k < 2; ++k) Xty[k] += x * (angleOf(s[j], k) - ref[k]);
  }
  Poly P;
  P.Minv = M.inverse();
  for (int k = 0; k < 2; ++k) {
    P.beta[k] = P.Minv * Xty[k];
    for (int j = lo; j <= hi; ++j) {
      const double u = (s[j].t - tm) / scale;
      double y = 0.0;
      for (int d = p - 1; d >= 0; --d) y = y * u + P.beta[k](d);
      const double r = angleOf(s[j], k) - ref[k] - y;
      P.rss[k] += r * r;
    }
    P.beta[k](0) += ref[k];
  }
  return P;
}

WindowFit fitWindow(const InterpolationCriterion& c, const std::vector<EncoderSample>& s, int lo, int hi, double tm) {
  WindowFit f;
  f.lo = lo;
  f.hi = hi;
  f.n = hi - lo + 1;
  // τ scaled to about ±1 for the conditioning of the normal equations.
  double scale = 0.0;
  for (int j = lo; j <= hi; ++j) scale = std::max(scale, std::abs(s[j].t - tm));
  if (!(scale > 0)) scale = 1.0;
  const double sigma = std::max(c.encoder_noise, kNoiseFloor), s2 = sigma * sigma;
  const Poly line = polyFit(s, lo, hi, tm, scale, 1);
  // The linear fit's weights at t_m, v_j = e0ᵀ (XᵀX)⁻¹ x_j: its bias under an acceleration a is a/2 Σ v_j τ_j².
  double linear_cw = 0.0;
  for (int j = lo; j <= hi; ++j) {
    const double u = (s[j].t - tm) / scale, tau = s[j].t - tm;
    linear_cw += (line.Minv(0, 0) + line.Minv(0, 1) * u) * tau * tau;
  }
  const bool testable = f.testable(), with_cubic = f.n >= 5;
  Poly quad, cubic;
  if (testable) quad = polyFit(s, lo, hi, tm, scale, 2);
  if (with_cubic) cubic = polyFit(s, lo, hi, tm, scale, 3);
  if (testable) f.acceleration_sigma = 2.0 * sigma * std::sqrt(std::max(0.0, quad.Minv(2, 2))) / (scale * scale);
  const double cubic_sigma = with_cubic ? sigma * std::sqrt(std::max(0.0, cubic.Minv(3, 3))) : 0.0;
  for (int k = 0; k < 2; ++k) {
    AxisFit& a = f.axis[k];
    a.linear_curvature_weight = linear_cw;
    if (testable) {
      a.degree = 2;
      a.acceleration = 2.0 * quad.beta[k](2) / (scale * scale);
      a.curved = std::abs(a.acceleration) > c.significance * f.acceleration_sigma;
      a.residual_variance = quad.rss[k] / (f.n - 3);
      const double chi = a.residual_variance / (chiSquare99PerDof(f.n - 3) * s2);
      const double cub = with_cubic ? std::abs(cubic.beta[k](3)) / (c.significance * cubic_sigma) : 0.0;
      a.noisy = chi > 1.0;
      a.described = chi <= 1.0 && cub <= 1.0;
      a.misfit = std::max(chi, cub);
    } else if (f.n > 2) {
      a.residual_variance = line.rss[k] / (f.n - 2);
    }
    const Poly& P = a.degree == 1 ? line : quad;
    a.value = P.beta[k](0);
    a.rate = P.beta[k](1) / scale;
    a.noise_weight = P.Minv(0, 0);
    a.rate_weight = P.Minv(1, 1) / (scale * scale);
  }
  return f;
}

}  // namespace

void InterpolationCriterion::validate() const {
  const struct {
    const char* name;
    double value;
    bool positive;
  } params[] = {{"window", window, false},
                {"encoder_noise", encoder_noise, false},
                {"max_gap", max_gap, true},
                {"max_acceleration", max_acceleration, false},
                {"significance", significance, true}};
  for (const auto& p : params)
    if (!std::isfinite(p.value) || p.value < 0 || (p.positive && !(p.value > 0)))
      throw InvalidInput(std::string("interpolation criterion: ") + p.name + " must be finite and " +
                         (p.positive ? "> 0" : ">= 0") + ", got " + std::to_string(p.value));
}

const char* toString(InterpolationWindow w) {
  switch (w) {
    case InterpolationWindow::kNone: return "none";
    case InterpolationWindow::kFull: return "full";
    case InterpolationWindow::kBefore: return "before";
    case InterpolationWindow::kAfter: return "after";
  }
  return "?";
}

ExposureAngles interpolateExposure(const InterpolationCriterion& c, const std::vector<EncoderSample>& s, double t,
                                   double exposure) {
  ExposureAngles r;
  exposure = std::max(0.0, exposure);
  const double ts = t, te = t + exposure, tm = t + 0.5 * exposure;
  r.midpoint = tm;
  char buf[400];
  const int N = static_cast<int>(s.size());
  if (N == 0) {
    r.gap = true;
    r.reason = "no turntable joint states at all";
    return r;
  }
  // a: the last sample at or before the start of the exposure; b: the first at or after its end.
  const int b = static_cast<int>(
      std::lower_bound(s.begin(), s.end(), te, [](const EncoderSample& x, double v) { return x.t < v; }) - s.begin());
  const int a = static_cast<int>(
                    std::upper_bound(s.begin(), s.end(), ts, [](double v, const EncoderSample& x) { return v < x.t; }) -
                    s.begin()) - 1;
  if (a < 0 || b >= N) {
    r.gap = true;
    std::snprintf(buf, sizeof(buf),
                  "no turntable joint state %s the exposure %.3f .. %.3f s (joint states cover %.3f .. %.3f s): "
                  "at speed the angles are interpolated between the joint states around the exposure",
                  a < 0 ? "at or before the start of" : "at or after the end of", ts, te, s.front().t, s.back().t);
    r.reason = buf;
    return r;
  }
  // The gaps between the samples that bracket the exposure.
  for (int j = a; j < b; ++j) {
    const double g = s[j + 1].t - s[j].t;
    if (g > r.largest_gap) r.largest_gap = g;
    if (g > c.max_gap) {
      r.gap = true;
      std::snprintf(buf, sizeof(buf),
                    "a gap of %.3f s in the turntable joint states around the exposure (%.3f .. %.3f s; exposure "
                    "%.3f .. %.3f s), above pairing.max_gap %.3f s: the angles at its midpoint cannot be interpolated",
                    g, s[j].t, s[j + 1].t, ts, te, c.max_gap);
      r.reason = buf;
      return r;
    }
  }
  // F: within ± window / 2 of the midpoint, at least two samples on each side of the exposure,
  // never across a gap above max_gap.
  int lo = a, hi = b;
  while (lo > 0 && s[lo].t - s[lo - 1].t <= c.max_gap && (lo > a - 1 || s[lo - 1].t >= tm - 0.5 * c.window)) --lo;
  while (hi < N - 1 && s[hi + 1].t - s[hi].t <= c.max_gap && (hi < b + 1 || s[hi + 1].t <= tm + 0.5 * c.window)) ++hi;
  for (int j = lo; j < hi; ++j) r.largest_gap = std::max(r.largest_gap, s[j + 1].t - s[j].t);
  if (hi == lo) {
    r.gap = true;
    std::snprintf(buf, sizeof(buf),
                  "only one turntable joint state (%.3f s) within pairing.max_gap %.3f s of the exposure %.3f .. %.3f s: "
                  "no velocity to interpolate with",
                  s[lo].t, c.max_gap, ts, te);
    r.reason = buf;
    return r;
  }
  const WindowFit full = fitWindow(c, s, lo, hi, tm);
  r.full_acceleration_outer = full.axis[0].acceleration;
  r.full_acceleration_inner = full.axis[1].acceleration;

  // The window: F when the quadratic describes it. Else the acceleration changes somewhere in F:
  // the one-sided windows, F's samples up to the first at or after the end of the exposure and
  // from the last at or before its start (a velocity change next to the exposure is then outside
  // the one on the other side); the one the quadratic describes, with the smaller sigma; when
  // neither is described, the one with the smaller misfit, its sigma widened.
  WindowFit before, after;
  const WindowFit* used = &full;
  r.window = InterpolationWindow::kFull;
  r.described = full.described();
  if (!r.described) {
    const int b_hi = std::min(hi, b), a_lo = std::max(lo, a);
    const WindowFit* best = nullptr;
    auto better = [&](const WindowFit& w) {
      if (!best) return true;
      if (w.described() != best->described()) return w.described();
      return w.described() ? w.noiseWeight() < best->noiseWeight() : w.misfit() < best->misfit();
    };
    if (b_hi < hi && b_hi - lo + 1 >= 4) {
      before = fitWindow(c, s, lo, b_hi, tm);
      if (better(before)) {
        best = &before;
        r.window = InterpolationWindow::kBefore;
      }
    }
    if (a_lo > lo && hi - a_lo + 1 >= 4) {
      after = fitWindow(c, s, a_lo, hi, tm);
      if (better(after)) {
        best = &after;
        r.window = InterpolationWindow::kAfter;
      }
    }
    if (best) {
      used = best;
      r.described = best->described();
    }
  }
  const WindowFit& f = *used;
  r.samples = f.n;
  r.window_start = s[f.lo].t;
  r.window_end = s[f.hi].t;
  r.acceleration_sigma = f.acceleration_sigma;
  r.outer_acceleration = f.axis[0].acceleration;
  r.inner_acceleration = f.axis[1].acceleration;
  // The acceleration at the exposure: beyond max_acceleration by more than its noise refuses it.
  for (int k = 0; k < 2; ++k) {
    const AxisFit& ax = f.axis[k];
    if (std::abs(ax.acceleration) - c.significance * f.acceleration_sigma > c.max_acceleration) {
      r.moving = true;
      std::snprintf(buf, sizeof(buf),
                    "the turntable's velocity changes during the exposure %.3f .. %.3f s: the %s axis accelerates at "
                    "%.3f deg/s^2 (1-sigma %.3f) over the %d joint states %.3f .. %.3f s, above pairing.max_acceleration "
                    "%.3f deg/s^2",
                    ts, te, k == 0 ? "outer" : "inner", ax.acceleration / kDeg, f.acceleration_sigma / kDeg, f.n,
                    s[f.lo].t, s[f.hi].t, c.max_acceleration / kDeg);
      r.reason = buf;
      return r;
    }
  }
  if (c.require_constant_speed && !(r.window == InterpolationWindow::kFull && r.described)) {
    r.moving = true;
    std::snprintf(buf, sizeof(buf),
                  "paired next to a change of the turntable's speed (the %s window of %d joint states %.3f .. %.3f s%s): "
                  "with the camera's time modelled (clock offset, rolling shutter) its angles at another moment than "
                  "the exposure's midpoint cannot be taken from this fit",
                  toString(r.window), f.n, s[f.lo].t, s[f.hi].t,
                  r.described ? "" : ", not one constant acceleration");
    r.reason = buf;
    return r;
  }
  r.ok = true;
  double sig[2], curv[2], noise[2];
  for (int k = 0; k < 2; ++k) {
    const AxisFit& ax = f.axis[k];
    noise[k] = c.encoder_noise * std::sqrt(ax.noise_weight);
    double var = noise[k] * noise[k];
    curv[k] = 0.0;
    if (!r.described) {
      // The acceleration changes inside the window and no window avoids it: the quadratic's error
      // is bounded by what the curvature seen in it would do to a linear fit, |a|/2 Σ v τ².
      if (ax.curved) curv[k] = 0.5 * std::abs(ax.acceleration * ax.linear_curvature_weight);
      // Residuals beyond the encoder noise (a ringing), counted as standstill.h counts them.
      if (ax.noisy) var += 2.0 * std::max(0.0, ax.residual_variance - c.encoder_noise * c.encoder_noise);
    }
    var += curv[k] * curv[k];
    sig[k] = std::sqrt(var);
  }
  r.outer = f.axis[0].value;
  r.inner = f.axis[1].value;
  r.outer_rate = f.axis[0].rate;
  r.inner_rate = f.axis[1].rate;
  r.outer_sigma = sig[0];
  r.inner_sigma = sig[1];
  r.outer_noise_sigma = noise[0];
  r.inner_noise_sigma = noise[1];
  r.outer_rate_sigma = c.encoder_noise * std::sqrt(f.axis[0].rate_weight);
  r.inner_rate_sigma = c.encoder_noise * std::sqrt(f.axis[1].rate_weight);
  r.outer_degree = f.axis[0].degree;
  r.inner_degree = f.axis[1].degree;

  r.outer_curvature_sigma = curv[0];
  r.inner_curvature_sigma = curv[1];
  // The fit's weights at t_m: w_j = e0ᵀ (XᵀX)⁻¹ x_j over the window used (one degree for both axes).
  {
    const int p = f.axis[0].degree + 1;
    double scale = 0.0;
    for (int j = f.lo; j <= f.hi; ++j) scale = std::max(scale, std::abs(s[j].t - tm));
    if (!(scale > 0)) scale = 1.0;
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(p, p);
    Eigen::VectorXd x(p);
    auto basis = [&](int j) {
      const double u = (s[j].t - tm) / scale;
      x(0) = 1.0;
      for (int d = 1; d < p; ++d) x(d) = x(d - 1) * u;
    };
    for (int j = f.lo; j <= f.hi; ++j) {
      basis(j);
      M += x * x.transpose();
    }
    const Eigen::VectorXd e0 = M.inverse().col(0);
    for (int j = f.lo; j <= f.hi; ++j) {
      basis(j);
      r.sample_times.push_back(s[j].t);
      r.sample_weights.push_back(e0.dot(x));
    }
  }
  return r;
}

}  // namespace turntable_calibration
