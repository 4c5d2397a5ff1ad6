#include "turntable_calibration_core/rig_preflight.h"

#include "turntable_calibration_core/exceptions.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>

namespace turntable_calibration {

namespace {

constexpr double kTwoPi = 6.283185307179586;

// Significance of the ringing: (drop of the residual sum of squares per added parameter) over the
// fit's residual variance. F(4, n) at 1e-4 is about 6 for the hundreds of samples of a trace.
constexpr double kRingingF = 6.0;
// An envelope below 0.01" is no ringing whatever the statistics say (an exact reading, an emulator).
constexpr double kMinAmplitude = 0.01 * 3.14159265358979323846 / (180.0 * 3600.0);

// angle(u) = rest + exp(-u/tau)·(a·sin(2πfu) + b·cos(2πfu)), in units of the noise.
struct RingingResidual {
  RingingResidual(double u, double x) : u_(u), x_(x) {}
  template <typename T>
  bool operator()(const T* const p, T* r) const {
    // p: rest, a, b, f, log(tau)
    const T e = ceres::exp(-T(u_) / ceres::exp(p[4]));
    const T w = T(kTwoPi) * p[3] * T(u_);
    r[0] = T(x_) - (p[0] + e * (p[1] * ceres::sin(w) + p[2] * ceres::cos(w)));
    return true;
  }
  double u_, x_;
};

// The fits here are small and well started: solved to the last digit.
ceres::Solver::Options preciseOptions() {
  ceres::Solver::Options opt;
  opt.max_num_iterations = 200;
  opt.function_tolerance = 1e-12;
  opt.parameter_tolerance = 1e-12;
  opt.logging_type = ceres::SILENT;
  return opt;
}

// Linear least squares of (rest, a, b) at one (f, tau): the residual sum of squares.
double linearFit(const std::vector<double>& u, const std::vector<double>& x, double f, double tau,
                 Eigen::Vector3d* coef) {
  Eigen::Matrix3d N = Eigen::Matrix3d::Zero();
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < u.size(); ++i) {
    const double e = std::exp(-u[i] / tau), w = kTwoPi * f * u[i];
    const Eigen::Vector3d row(1.0, e * std::sin(w), e * std::cos(w));
    N += row * row.transpose();
    g += row * x[i];
  }
  const Eigen::Vector3d c = N.ldlt().solve(g);
  if (!c.allFinite()) return std::numeric_limits<double>::infinity();
  double ssr = 0.0;
  for (size_t i = 0; i < u.size(); ++i) {
    const double e = std::exp(-u[i] / tau), w = kTwoPi * f * u[i];
    const double r = x[i] - (c[0] + e * (c[1] * std::sin(w) + c[2] * std::cos(w)));
    ssr += r * r;
  }
  *coef = c;
  return ssr;
}

}  // namespace

double RingingFit::envelope(double u) const {
  if (!resolved) return 0.0;
  return amplitude * std::exp(-std::max(u, 0.0) / time_constant_s);
}

double RingingFit::timeToDecayTo(double level) const {
  if (!resolved || !(level > 0.0) || amplitude <= level) return 0.0;
  return time_constant_s * std::log(amplitude / level);
}

RingingFit fitRinging(const std::vector<double>& t, const std::vector<double>& angle, double motion_end,
                      double noise_sigma) {
  if (t.size() != angle.size())
    throw InvalidInput("fitRinging: " + std::to_string(t.size()) + " stamps but " + std::to_string(angle.size()) +
                       " angles");
  if (!std::isfinite(motion_end) || !(noise_sigma > 0.0) || !std::isfinite(noise_sigma))
    throw InvalidInput("fitRinging: the end of the motion must be finite and the noise sigma finite and > 0");
  std::vector<double> u, x;
  for (size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i]) || !std::isfinite(angle[i]))
      throw InvalidInput("fitRinging: sample " + std::to_string(i) + " is not finite");
    if (t[i] >= motion_end) {
      u.push_back(t[i] - motion_end);
      x.push_back(angle[i] / noise_sigma);
    }
  }
  RingingFit fit;
  fit.samples = static_cast<int>(u.size());
  if (u.size() < 12) {
    fit.note = "only " + std::to_string(u.size()) + " samples after the end of the motion";
    return fit;
  }
  const double span = *std::max_element(u.begin(), u.end());
  const double dt = span / static_cast<double>(u.size() - 1);
  double mean = 0.0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(x.size());
  double ssr_null = 0.0;
  for (double v : x) ssr_null += (v - mean) * (v - mean);
  fit.rest = mean * noise_sigma;
  fit.residual_rms = std::sqrt(ssr_null / static_cast<double>(x.size() - 1)) * noise_sigma;

  // Grid start: tau from two samples to the whole trace, f from half a cycle over the trace to a
  // quarter of the sample rate.
  const double tau_lo = std::max(2.0 * dt, 1e-3), tau_hi = std::max(span, 2.0 * tau_lo);
  const double f_lo = 0.5 / span, f_hi = std::max(0.25 / dt, 2.0 * f_lo);
  double best = std::numeric_limits<double>::infinity(), best_f = f_lo, best_tau = tau_lo;
  Eigen::Vector3d best_c = Eigen::Vector3d::Zero();
  const int nt = 24, nf = 80;
  for (int i = 0; i < nt; ++i) {
    const double tau = tau_lo * std::pow(tau_hi / tau_lo, i / double(nt - 1));
    for (int j = 0; j < nf; ++j) {
      const double f = f_lo * std::pow(f_hi / f_lo, j / double(nf - 1));
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      const double s = linearFit(u, x, f, tau, &c);
      if (s < best) best = s, best_f = f, best_tau = tau, best_c = c;
    }
  }
  double p[5] = {best_c[0], best_c[1], best_c[2], best_f, std::log(best_tau)};
  ceres::Problem problem;
  for (size_t i = 0; i < u.size(); ++i)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RingingResidual, 1, 5>(new RingingResidual(u[i], x[i])),
                             nullptr, p);
  problem.SetParameterLowerBound(p, 3, 0.5 * f_lo);
  problem.SetParameterUpperBound(p, 3, 0.5 / dt);  // Nyquist
  problem.SetParameterLowerBound(p, 4, std::log(0.5 * tau_lo));
  problem.SetParameterUpperBound(p, 4, std::log(10.0 * tau_hi));
  ceres::Solver::Summary summary;
  ceres::Solve(preciseOptions(), &problem, &summary);
  double ssr = 2.0 * summary.final_cost;
  if (!std::isfinite(ssr) || ssr > best) {  // keep the grid's answer when the refinement got lost
    ssr = best;
    p[0] = best_c[0], p[1] = best_c[1], p[2] = best_c[2], p[3] = best_f, p[4] = std::log(best_tau);
  }
  const double n = static_cast<double>(u.size());
  const double F = ((ssr_null - ssr) / 4.0) / (ssr / std::max(n - 5.0, 1.0));
  const double tau = std::exp(p[4]);
  if (!(F > kRingingF)) {
    fit.note = "no oscillation above the noise (F " + std::to_string(F).substr(0, 6) + ")";
    return fit;
  }
  if (tau > 3.0 * span) {
    fit.note = "the angle drifts over the whole trace (time constant " + std::to_string(tau).substr(0, 6) +
               " s beyond the " + std::to_string(span).substr(0, 5) + " s recorded): creep, not ringing";
    return fit;
  }
  if (std::hypot(p[1], p[2]) * noise_sigma < kMinAmplitude) {
    fit.note = "no oscillation: its amplitude is below 0.01 arcsec";
    return fit;
  }
  fit.resolved = true;
  fit.rest = p[0] * noise_sigma;
  fit.amplitude = std::hypot(p[1], p[2]) * noise_sigma;
  fit.phase = std::atan2(p[2], p[1]);
  fit.frequency_hz = p[3];
  fit.time_constant_s = tau;
  fit.residual_rms = std::sqrt(ssr / std::max(n - 5.0, 1.0)) * noise_sigma;
  return fit;
}

namespace {
// One sample of trace k: shared (f, log tau), the trace's (rest, a, b); in units of the noise.
struct JointRingingResidual {
  JointRingingResidual(double u, double x) : u_(u), x_(x) {}
  template <typename T>
  bool operator()(const T* const shared, const T* const own, T* r) const {
    const T e = ceres::exp(-T(u_) / ceres::exp(shared[1]));
    const T w = T(kTwoPi) * shared[0] * T(u_);
    r[0] = T(x_) - (own[0] + e * (own[1] * ceres::sin(w) + own[2] * ceres::cos(w)));
    return true;
  }
  double u_, x_;
};
}  // namespace

std::vector<RingingFit> fitRingingJoint(const std::vector<RingingTrace>& traces, double noise_sigma) {
  std::vector<RingingFit> single;
  for (const auto& tr : traces) single.push_back(fitRinging(tr.t, tr.angle, tr.motion_end, noise_sigma));
  std::vector<double> fs, taus;
  for (const auto& f : single)
    if (f.resolved) fs.push_back(f.frequency_hz), taus.push_back(f.time_constant_s);
  if (fs.empty() || traces.size() < 2) return single;
  std::sort(fs.begin(), fs.end());
  std::sort(taus.begin(), taus.end());
  double shared[2] = {fs[fs.size() / 2], std::log(taus[taus.size() / 2])};
  std::vector<std::array<double, 3>> own(traces.size());
  std::vector<std::vector<double>> us(traces.size()), xs(traces.size());
  double span = 0.0, dt = 1.0;
  ceres::Problem problem;
  for (size_t k = 0; k < traces.size(); ++k) {
    const auto& tr = traces[k];
    for (size_t i = 0; i < tr.t.size(); ++i)
      if (tr.t[i] >= tr.motion_end) us[k].push_back(tr.t[i] - tr.motion_end), xs[k].push_back(tr.angle[i] / noise_sigma);
    if (us[k].size() < 12) continue;
    span = std::max(span, us[k].back());
    dt = std::min(dt, us[k].back() / static_cast<double>(us[k].size() - 1));
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    linearFit(us[k], xs[k], shared[0], std::exp(shared[1]), &c);
    own[k] = {c[0], c[1], c[2]};
    for (size_t i = 0; i < us[k].size(); ++i)
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<JointRingingResidual, 1, 2, 3>(
                                   new JointRingingResidual(us[k][i], xs[k][i])),
                               nullptr, shared, own[k].data());
  }
  if (problem.NumResidualBlocks() == 0) return single;
  problem.SetParameterLowerBound(shared, 0, 0.25 / span);
  problem.SetParameterUpperBound(shared, 0, 0.5 / dt);
  problem.SetParameterLowerBound(shared, 1, std::log(dt));
  problem.SetParameterUpperBound(shared, 1, std::log(10.0 * span));
  ceres::Solver::Summary summary;
  ceres::Solve(preciseOptions(), &problem, &summary);
  if (!summary.IsSolutionUsable()) return single;
  const double tau = std::exp(shared[1]);
  std::vector<RingingFit> out = single;
  for (size_t k = 0; k < traces.size(); ++k) {
    if (us[k].size() < 12) continue;
    RingingFit& f = out[k];
    double ssr = 0.0, mean = 0.0, ssr_null = 0.0;
    for (double v : xs[k]) mean += v;
    mean /= static_cast<double>(xs[k].size());
    for (size_t i = 0; i < us[k].size(); ++i) {
      const double e = std::exp(-us[k][i] / tau), w = kTwoPi * shared[0] * us[k][i];
      const double r = xs[k][i] - (own[k][0] + e * (own[k][1] * std::sin(w) + own[k][2] * std::cos(w)));
      ssr += r * r;
      ssr_null += (xs[k][i] - mean) * (xs[k][i] - mean);
    }
    const double n = static_cast<double>(us[k].size());
    // this trace's own evidence with the shared shape: 2 added parameters (its amplitude, phase)
    const double F = ((ssr_null - ssr) / 2.0) / (ssr / std::max(n - 3.0, 1.0));
    f.resolved = F > kRingingF && std::hypot(own[k][1], own[k][2]) * noise_sigma >= kMinAmplitude;
    f.note = f.resolved ? "" : "no oscillation above the noise with the axis' shared shape";
    f.frequency_hz = shared[0];
    f.time_constant_s = tau;
    f.rest = own[k][0] * noise_sigma;
    f.amplitude = std::hypot(own[k][1], own[k][2]) * noise_sigma;
    f.phase = std::atan2(own[k][2], own[k][1]);
    f.residual_rms = std::sqrt(ssr / std::max(n - 3.0, 1.0)) * noise_sigma;
    f.samples = static_cast<int>(n);
  }
  return out;
}

StandstillNoise measureStandstillNoise(const std::vector<std::vector<std::pair<double, double>>>& segments,
                                       double window_s) {
  if (!(window_s > 0.0) || !std::isfinite(window_s))
    throw InvalidInput("measureStandstillNoise: the window must be finite and > 0 s");
  StandstillNoise out;
  out.window_s = window_s;
  double ss = 0.0, dof = 0.0, wss = 0.0, wdof = 0.0, per_window = 0.0;
  for (const auto& seg : segments) {
    if (seg.size() < 2) continue;
    for (const auto& s : seg)
      if (!std::isfinite(s.first) || !std::isfinite(s.second))
        throw InvalidInput("measureStandstillNoise: a sample is not finite");
    const double n = static_cast<double>(seg.size());
    double mt = 0.0, mx = 0.0;
    for (const auto& s : seg) mt += s.first, mx += s.second;
    mt /= n, mx /= n;
    double stt = 0.0, stx = 0.0;
    for (const auto& s : seg) {
      ss += (s.second - mx) * (s.second - mx);
      stt += (s.first - mt) * (s.first - mt);
      stx += (s.first - mt) * (s.second - mx);
    }
    dof += n - 1.0;
    out.samples += static_cast<int>(seg.size());
    ++out.segments;
    if (stt > 0.0) out.drift_rate = std::max(out.drift_rate, std::abs(stx / stt));
    // consecutive windows from the segment's first sample
    std::vector<double> means;
    const double t0 = seg.front().first;
    std::map<long, std::pair<double, int>> w;
    for (const auto& s : seg) {
      auto& e = w[static_cast<long>(std::floor((s.first - t0) / window_s + 1e-9))];
      e.first += s.second, e.second += 1;
    }
    const double tlast = seg.back().first;
    for (const auto& kv : w) {
      if (t0 + (kv.first + 1) * window_s > tlast + 1e-9) continue;  // the last, incomplete window
      means.push_back(kv.second.first / kv.second.second);
      per_window += kv.second.second;
    }
    if (means.size() < 2) continue;
    double m = 0.0;
    for (double v : means) m += v;
    m /= static_cast<double>(means.size());
    for (double v : means) wss += (v - m) * (v - m);
    wdof += static_cast<double>(means.size()) - 1.0;
    out.windows += static_cast<int>(means.size());
  }
  if (out.windows < 2 || wdof < 1.0)
    throw InvalidInput("measureStandstillNoise: fewer than two whole windows of " + std::to_string(window_s) +
                       " s in the standstill segments");
  out.sample_sigma = std::sqrt(ss / dof);
  out.window_mean_sigma = std::sqrt(wss / wdof);
  out.white_window_mean_sigma = out.sample_sigma / std::sqrt(per_window / out.windows);
  return out;
}

CornerSpread measureCornerSpread(const std::vector<Observation>& images) {
  std::map<int, std::vector<std::pair<int, Eigen::Vector2d>>> by_id;  // id -> (image, corner)
  for (size_t k = 0; k < images.size(); ++k) {
    const auto& o = images[k];
    for (size_t i = 0; i < o.corners.size(); ++i) {
      if (!o.corners[i].allFinite())
        throw InvalidInput("measureCornerSpread: image " + o.image_id + " has a non-finite corner");
      const int id = o.corner_ids.size() == o.corners.size() ? o.corner_ids[i] : static_cast<int>(i);
      by_id[id].push_back({static_cast<int>(k), o.corners[i]});
    }
  }
  CornerSpread out;
  double ss = 0.0;
  std::vector<Eigen::Vector2d> shift(images.size(), Eigen::Vector2d::Zero());
  std::vector<int> count(images.size(), 0);
  for (const auto& kv : by_id) {
    if (kv.second.size() < 2) continue;
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    for (const auto& p : kv.second) m += p.second;
    m /= static_cast<double>(kv.second.size());
    for (const auto& p : kv.second) {
      ss += (p.second - m).squaredNorm();
      shift[p.first] += p.second - m;
      ++count[p.first];
    }
    out.dof += 2.0 * (static_cast<double>(kv.second.size()) - 1.0);
    ++out.corners;
  }
  for (size_t k = 0; k < images.size(); ++k) {
    if (count[k] == 0) continue;
    ++out.images;
    out.max_shift_px = std::max(out.max_shift_px, (shift[k] / count[k]).norm());
  }
  if (out.corners == 0 || out.images < 2)
    throw InvalidInput("measureCornerSpread: fewer than two images see a common corner");
  out.sigma_px = std::sqrt(ss / out.dof);
  return out;
}

}  // namespace turntable_calibration
