// Time in the joint solve (issue 32): a camera's clock offset δ and rolling-shutter line delay ℓ
// estimated through its images' angular rates, on a synthetic constant-speed serpentine sweep of
// the paper's two-camera rig (synthetic_sweep.h). The per-image residual block's interpolation of
// a rolling shutter against the exact per-corner angles; a 20 ms offset estimated within 0.2 ms and
// 3 sigma with the calibration as good as without it; a 15 us/row line delay within 3 sigma; a 20 ms
// offset NOT estimated flagged by the fit check; standstill images leave δ unobservable (said, and
// the result unchanged). And the covariance's angle term on a dense sweep whose images share
// joint-state samples (covariance.h AngleNoise): its sigmas against a Monte-Carlo spread.
#include "synthetic_sweep.h"
#include "turntable_calibration_core/cost_functions.h"
#include "turntable_calibration_core/exceptions.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <thread>

using namespace turntable_calibration;
using namespace turntable_calibration::testing;

namespace {

// Starting values near the truth, as the data sheet and a first solve would give them.
std::vector<CameraSetup> setups(const SyntheticRig& rig) { return dataSheetSetups(rig); }

SolveOptions quickOptions() {
  SolveOptions o;
  o.num_threads = 2;
  o.projection_uncertainty_limit_px = 0.0;
  return o;
}

std::vector<PlacementSetup> placementsOf(const SyntheticRig& rig) {
  PlacementSetup p;
  p.board = rig.board;
  return {p};
}

// The camera-to-camera error of cam1 in its own sigmas (largest component).
double c2cErrorSigmas(const CalibrationResult& r, const SyntheticRig& rig) {
  const auto e = relativeError(r.camera_to_camera[0], rig, 1);
  double worst = 0.0;
  for (int i = 0; i < 3; ++i) {
    worst = std::max(worst, std::abs(e[i]) / r.camera_to_camera[0].rotation_sigma[i]);
    worst = std::max(worst, std::abs(e[3 + i]) / r.camera_to_camera[0].translation_sigma[i]);
  }
  return worst;
}

}  // namespace

// The per-image block (ImageReprojectionError: the chain composed at the first and the last corner
// row, interpolated per corner) against the exact per-corner angles (ReprojectionError): the
// difference is of the second order in the angle change over the image.
TEST(TimeOffset, ImageBlockInterpolationIsSecondOrder) {
  const SyntheticRig rig = paperRig();
  SweepOptions s;
  s.corner_noise_px = 0.0;
  s.angle_noise_rad = 0.0;
  s.line_delay_us = {15.0, 15.0};
  s.inner_rows = false;
  s.offsets = {0.0};
  const auto obs = sweepObservations(rig, s, 1);
  ASSERT_FALSE(obs.empty());
  const Observation& o = obs[obs.size() / 4];
  std::vector<double> K = toParameters(CameraModelKind::kPlumbBob, rig.intrinsics[0]);
  const Pose6 tpc = toPose6(rig.T_P_C[0]), tbw = toPose6(rig.T_B_W);
  std::array<double, TurntableErrorModel::kNumParams> tt{};
  rig.turntable.toArray(tt.data());
  std::vector<Eigen::Vector3d> X;
  for (int id : o.corner_ids) X.push_back(rig.board.cornerPosition(id));
  auto maxDifference = [&](double rate_scale, double* span_rad) {
    const double time[2] = {0.02, 15.0};
    ImageReprojectionError<PlumbBobModel> img(o.corners, X, o.outer, o.inner);
    img.withRates(rate_scale * o.outer_rate, rate_scale * o.inner_rate, true);
    std::vector<double> r(2 * o.corners.size());
    EXPECT_TRUE(img.evaluateTimed(K.data(), tpc.data(), tbw.data(), tt.data(), 1.0, o.outer, o.inner, time, r.data()));
    double worst = 0.0;
    for (size_t k = 0; k < o.corners.size(); ++k) {
      ReprojectionError<PlumbBobModel> one(o.corners[k], X[k], o.outer, o.inner);
      one.withRates(rate_scale * o.outer_rate, rate_scale * o.inner_rate);
      double rk[2];
      EXPECT_TRUE(one.evaluateTimed(K.data(), tpc.data(), tbw.data(), tt.data(), 1.0, o.outer, o.inner, time, rk));
      worst = std::max(worst, std::hypot(rk[0] - r[2 * k], rk[1] - r[2 * k + 1]));
    }
    *span_rad = rate_scale * std::hypot(o.outer_rate, o.inner_rate) * (img.row_max_ - img.row_min_) * 15e-6;
    return worst;
  };
  double span1 = 0.0, span10 = 0.0;
  const double d1 = maxDifference(1.0, &span1), d10 = maxDifference(10.0, &span10);
  std::cout << "rolling shutter, per-image block vs per-corner angles: angle change over the image "
            << span1 / kArcsec << " arcsec -> max difference " << d1 << " px; x10 the rate ("
            << span10 / kArcsec << " arcsec) -> " << d10 << " px (ratio " << d10 / d1 << ", second order: ~100)\n";
  EXPECT_GT(span1, 20.0 * kArcsec);  // the shutter matters here: tens of arcsec over the image
  EXPECT_LT(d1, 1e-4);
  EXPECT_GT(d10 / d1, 50.0);
  EXPECT_LT(d10 / d1, 200.0);
}

// A 20 ms clock offset of cam1, estimated: within 0.2 ms and 3 sigma, and the calibration as good as
// with no offset (the camera-to-camera errors within 3 sigma; the sigmas barely larger).
TEST(TimeOffset, TwentyMillisecondsEstimated) {
  const SyntheticRig rig = paperRig();
  SweepOptions s;
  const auto clean = sweepObservations(rig, s, 7);
  s.time_offset_s = {0.0, 0.020};
  const auto off = sweepObservations(rig, s, 7);
  SolveOptions o = quickOptions();
  o.estimate_time_offset = true;
  const auto placements = placementsOf(rig);
  const CalibrationResult r0 = calibrate(setups(rig), placements, clean, o);
  const CalibrationResult r = calibrate(setups(rig), placements, off, o);
  ASSERT_TRUE(r0.usable()) << (r0.errors.empty() ? "" : r0.errors[0]);
  ASSERT_TRUE(r.usable()) << (r.errors.empty() ? "" : r.errors[0]);
  for (const auto& line : r.observability_report)
    if (line.find("clock offset") != std::string::npos) std::cout << line << "\n";
  const ParameterEstimate& d1 = r.cameras[1].time_offset;
  const ParameterEstimate& d0 = r.cameras[0].time_offset;
  EXPECT_EQ(d1.name, "cam1.time_offset");
  EXPECT_FALSE(d1.fixed);
  ASSERT_TRUE(std::isfinite(d1.sigma));
  EXPECT_LT(std::abs(d1.value - 0.020), 2e-4);
  EXPECT_LT(std::abs(d1.value - 0.020), 3.0 * d1.sigma);
  EXPECT_LT(std::abs(d0.value), 3.0 * d0.sigma);
  EXPECT_LT(d1.sigma, 1e-4);
  // The calibration as good as with no offset.
  EXPECT_LT(c2cErrorSigmas(r, rig), 3.0);
  EXPECT_LT(c2cErrorSigmas(r0, rig), 3.0);
  const double ratio_rot = r.camera_to_camera[0].rotation_sigma.norm() / r0.camera_to_camera[0].rotation_sigma.norm();
  const double ratio_tr =
      r.camera_to_camera[0].translation_sigma.norm() / r0.camera_to_camera[0].translation_sigma.norm();
  std::cout << "c2c sigma with the offset / without: rotation " << ratio_rot << ", translation " << ratio_tr << "\n";
  EXPECT_LT(ratio_rot, 1.2);
  EXPECT_LT(ratio_tr, 1.2);
  EXPECT_TRUE(r.fit.passed());
}

// A rolling shutter of 15 us per row on both cameras (cam1 with a 20 ms offset too), estimated.
TEST(TimeOffset, LineDelayEstimated) {
  const SyntheticRig rig = paperRig();
  SweepOptions s;
  s.time_offset_s = {0.0, 0.020};
  s.line_delay_us = {15.0, 15.0};
  const auto obs = sweepObservations(rig, s, 11);
  SolveOptions o = quickOptions();
  o.estimate_time_offset = true;
  o.estimate_rolling_shutter = true;
  const CalibrationResult r = calibrate(setups(rig), placementsOf(rig), obs, o);
  ASSERT_TRUE(r.usable()) << (r.errors.empty() ? "" : r.errors[0]);
  for (int c = 0; c < 2; ++c) {
    const ParameterEstimate& l = r.cameras[c].line_delay;
    EXPECT_EQ(l.unit, "us");
    ASSERT_TRUE(std::isfinite(l.sigma));
    std::cout << r.cameras[c].name << ": line delay " << l.value << " +- " << l.sigma << " us/row, clock offset "
              << r.cameras[c].time_offset.value * 1e3 << " +- " << r.cameras[c].time_offset.sigma * 1e3 << " ms\n";
    EXPECT_LT(std::abs(l.value - 15.0), 3.0 * l.sigma);
    EXPECT_LT(std::abs(r.cameras[c].time_offset.value - s.time_offset_s[c]), 3.0 * r.cameras[c].time_offset.sigma);
  }
  EXPECT_LT(c2cErrorSigmas(r, rig), 3.0);
  EXPECT_TRUE(r.fit.passed());
}

// The same 20 ms offset with the estimation off: the fit check must not let it pass as a confident
// wrong result.
TEST(TimeOffset, UnestimatedOffsetIsAMisfit) {
  const SyntheticRig rig = paperRig();
  SweepOptions s;
  s.time_offset_s = {0.0, 0.020};
  const auto obs = sweepObservations(rig, s, 7);
  const CalibrationResult r = calibrate(setups(rig), placementsOf(rig), obs, quickOptions());
  EXPECT_FALSE(r.fit.passed());
  EXPECT_FALSE(r.usable());
  // The cause named: cam1's clock, with the advice to estimate it.
  bool named = false;
  for (const auto& e : r.errors)
    named = named || e.find("cam1's clock is off the turntable's by 20.0 ms") != std::string::npos;
  EXPECT_TRUE(named);
  EXPECT_NE(r.fit.advice().find("solver.estimate_time_offset: true"), std::string::npos) << r.fit.advice();
  for (const auto& e : r.errors) std::cout << e << "\n";
}

// Given, not estimated: a known 20 ms offset held, the calibration fits.
TEST(TimeOffset, GivenOffsetIsHeld) {
  const SyntheticRig rig = paperRig();
  SweepOptions s;
  s.time_offset_s = {0.0, 0.020};
  const auto obs = sweepObservations(rig, s, 7);
  auto cams = setups(rig);
  cams[1].time_offset_s = 0.020;
  const CalibrationResult r = calibrate(cams, placementsOf(rig), obs, quickOptions());
  ASSERT_TRUE(r.usable()) << (r.errors.empty() ? "" : r.errors[0]);
  EXPECT_TRUE(r.cameras[1].time_offset.fixed);
  EXPECT_DOUBLE_EQ(r.cameras[1].time_offset.value, 0.020);
  EXPECT_TRUE(r.cameras[0].time_offset.name.empty());  // not modelled: nothing given or estimated
  EXPECT_LT(c2cErrorSigmas(r, rig), 3.0);
}

// Standstill images (no rates): δ changes no angle, so it is not estimated (a warning says why)
// and the result is that of the solve without the key.
TEST(TimeOffset, StandstillLeavesItUnobservable) {
  const SyntheticRig rig = paperRig();
  auto obs = testOnlyObservations(rig, 0.1, 3);
  SolveOptions o = quickOptions();
  const CalibrationResult plain = calibrate(setups(rig), placementsOf(rig), obs, o);
  o.estimate_time_offset = true;
  const CalibrationResult r = calibrate(setups(rig), placementsOf(rig), obs, o);
  ASSERT_TRUE(plain.usable());
  ASSERT_TRUE(r.usable());
  EXPECT_TRUE(r.cameras[1].time_offset.fixed);
  EXPECT_FALSE(std::isfinite(r.cameras[1].time_offset.sigma));
  bool said = false;
  for (const auto& w : r.warnings) said = said || w.find("cannot be estimated") != std::string::npos;
  EXPECT_TRUE(said);
  for (size_t c = 0; c < 2; ++c) {
    EXPECT_NEAR(r.cameras[c].intrinsics.fx, plain.cameras[c].intrinsics.fx, 1e-9);
    EXPECT_NEAR(r.cameras[c].pose_parameters[3].sigma, plain.cameras[c].pose_parameters[3].sigma, 1e-12);
  }
  EXPECT_NEAR(r.rms_px, plain.rms_px, 1e-12);
}

// One direction only, on the inner axis: δ·rate is then a constant rotation about the inner axis,
// which the camera's mount absorbs: δ is not constrained, and the result says so (an error), not a
// meaningless sigma.
TEST(TimeOffset, OneWaySweepOfTheInnerAxisIsUnobservable) {
  const SyntheticRig rig = paperRig();
  SweepOptions s;
  auto obs = sweepObservations(rig, s, 5);
  // Keep the inner-axis columns swept forwards only (two outer angles per camera).
  std::vector<Observation> one_way;
  for (const auto& o : obs)
    if (o.outer_rate == 0.0 && o.inner_rate > 0.0) one_way.push_back(o);
  ASSERT_GT(one_way.size(), 20u);
  SolveOptions o = quickOptions();
  o.estimate_time_offset = true;
  o.check_fit = false;
  const CalibrationResult r = calibrate(setups(rig), placementsOf(rig), one_way, o);
  EXPECT_FALSE(r.usable());
  bool said = false;
  for (const auto& e : r.errors) said = said || e.find("time_offset") != std::string::npos;
  EXPECT_TRUE(said);
  EXPECT_FALSE(std::isfinite(r.cameras[0].time_offset.sigma));
}

// The angles of a dense sweep (30 Hz images, joint states at 100 Hz with 2 arcsec noise, each
// image's angles fitted over 0.2 s by the pairing: consecutive images share ~85 % of their samples):
// the reported 1-sigma of the quantities the angle noise dominates (the cameras' positions, most of
// their variance from the angles) matches their spread over 40 Monte-Carlo repetitions, where the
// images' angle errors counted as independent make it clearly too small (~0.65 of the spread).
// (At 40 repetitions the spread itself is known to ~11 %: every quantity is held to 0.7 .. 1.5, the
// positions to 0.8 .. 1.25; at 80 repetitions all twelve pose parameters come out at 0.95 .. 1.08.)
TEST(CorrelatedAngles, DenseSweepSigmasMatchTheMonteCarloSpread) {
  const SyntheticRig rig = paperRig();
  SweepOptions s;
  s.rate_hz = 30.0;
  s.joint_state_rate_hz = 100.0;
  s.window_s = 0.2;
  s.angle_noise_rad = 2.0 * kArcsec;
  s.corner_noise_px = 0.005;
  s.half_span = 2.5 * kDeg;
  s.offsets = {0.0};
  std::vector<CameraSetup> cams = setups(rig);
  for (size_t c = 0; c < cams.size(); ++c) cams[c].initial = rig.intrinsics[c];
  SolveOptions o = quickOptions();
  o.init_with_calibrate_camera = false;
  o.check_fit = false;
  o.covariance_sigma_px = s.corner_noise_px;
  o.num_threads = 1;
  const auto placements = placementsOf(rig);
  // The quantities: every camera pose parameter (cam0 rx ry rz tx ty tz, then cam1's).
  auto poseOf = [](const CalibrationResult& r, bool sigma) {
    std::vector<double> q;
    for (const auto& c : r.cameras)
      for (const auto& e : c.pose_parameters) q.push_back(sigma ? e.sigma : e.value);
    return q;
  };
  const auto first = sweepObservations(rig, s, 1000);
  const CalibrationResult reported = calibrate(cams, placements, first, o);
  ASSERT_TRUE(reported.usable()) << (reported.errors.empty() ? "" : reported.errors[0]);
  // The same images, their angle errors taken as independent (no samples), and without any angle
  // error (the corners' share alone).
  auto independent_obs = first, exact_obs = first;
  for (auto& ob : independent_obs) ob.angle_sample_stamps.clear(), ob.angle_sample_weights.clear();
  for (auto& ob : exact_obs) ob.angle_sample_stamps.clear(), ob.angle_sample_weights.clear(), ob.outer_sigma = ob.inner_sigma = 0.0;
  const CalibrationResult independent = calibrate(cams, placements, independent_obs, o);
  const CalibrationResult corners_only = calibrate(cams, placements, exact_obs, o);
  ASSERT_TRUE(independent.usable());
  ASSERT_TRUE(corners_only.usable());
  std::cout << first.size() << " images, solve " << reported.solve_seconds << " s\n";
  // The repetitions (no covariance), in two threads.
  const int kReps = std::getenv("TC_REPS") ? std::atoi(std::getenv("TC_REPS")) : 40;
  std::vector<std::vector<double>> est(kReps);
  SolveOptions quiet = o;
  quiet.compute_covariance = false;
  auto run = [&](int from) {
    for (int k = from; k < kReps; k += 2)
      est[k] = poseOf(calibrate(cams, placements, sweepObservations(rig, s, k + 1), quiet), false);
  };
  std::thread t1(run, 0), t2(run, 1);
  t1.join();
  t2.join();
  const auto sr = poseOf(reported, true), si = poseOf(independent, true), sc = poseOf(corners_only, true);
  const char* names[6] = {"rx", "ry", "rz", "tx", "ty", "tz"};
  double independent_ratio = 0.0;  // the mean over the positions of independent / spread
  for (size_t j = 0; j < sr.size(); ++j) {
    double mean = 0.0, var = 0.0;
    for (const auto& e : est) mean += e[j] / kReps;
    for (const auto& e : est) var += (e[j] - mean) * (e[j] - mean) / (kReps - 1);
    const double spread = std::sqrt(var), share = 1.0 - (sc[j] * sc[j]) / (sr[j] * sr[j]);
    const bool position = j % 6 >= 3;
    std::printf("cam%zu %s: reported/spread %.3f, independent/spread %.3f (angles' share of the variance %.0f %%)\n",
                j / 6, names[j % 6], sr[j] / spread, si[j] / spread, 100.0 * share);
    EXPECT_GT(sr[j] / spread, 0.7);
    EXPECT_LT(sr[j] / spread, 1.5);
    if (position) {
      EXPECT_GT(share, 0.5);
      EXPECT_GT(sr[j] / spread, 0.8);
      EXPECT_LT(sr[j] / spread, 1.25);
      // The independent treatment: clearly too small, against the correlated one and the spread.
      EXPECT_LT(si[j] / sr[j], 0.75);
      independent_ratio += si[j] / spread / 6.0;
    }
  }
  EXPECT_LT(independent_ratio, 0.8);
}

// The pairing's weights (ExposureAngles::sample_weights): the angles are their weighted sum of the
// samples, and the encoder noise through them is the sigma the pairing reports.
TEST(CorrelatedAngles, FitWeightsReproduceTheAnglesAndTheirSigma) {
  std::mt19937 rng(4);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<EncoderSample> js;
  for (double t = 10.0; t < 11.0; t += 0.01) {
    EncoderSample e;
    e.t = t;
    e.outer = 0.1 + 0.035 * (t - 10.0) + 2.0 * kArcsec * g(rng);
    e.inner = -0.2 + 0.3 * kArcsec * g(rng);
    js.push_back(e);
  }
  InterpolationCriterion c;
  c.encoder_noise = 2.0 * kArcsec;
  const ExposureAngles a = interpolateExposure(c, js, 10.5013, 0.002);
  ASSERT_TRUE(a.ok) << a.reason;
  ASSERT_EQ(a.sample_times.size(), a.sample_weights.size());
  ASSERT_EQ(static_cast<int>(a.sample_times.size()), a.samples);
  double outer = 0.0, inner = 0.0, w2 = 0.0, sum = 0.0;
  for (size_t j = 0; j < a.sample_times.size(); ++j) {
    const auto it = std::find_if(js.begin(), js.end(), [&](const EncoderSample& e) { return e.t == a.sample_times[j]; });
    ASSERT_NE(it, js.end());
    outer += a.sample_weights[j] * it->outer;
    inner += a.sample_weights[j] * it->inner;
    w2 += a.sample_weights[j] * a.sample_weights[j];
    sum += a.sample_weights[j];
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_NEAR(outer, a.outer, 1e-12);
  EXPECT_NEAR(inner, a.inner, 1e-12);
  EXPECT_NEAR(c.encoder_noise * std::sqrt(w2), a.outer_noise_sigma, 1e-15);
}
