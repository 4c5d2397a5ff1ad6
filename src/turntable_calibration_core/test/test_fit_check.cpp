// The goodness-of-fit check (fit_check.h) inside calibrate(), on synthetic corners with known
// truth: a right model passes over seeds (its pose ratio about 1); each deliberate misfit is
// refused with its cause named (a camera knocked halfway, the outer encoder reading 1 % large, a
// fisheye solved as plumb_bob); one image of a moved board is left out and named; accept_misfit
// writes the misfit with the warning first.
#include "synthetic_rig.h"
#include "turntable_calibration_core/exceptions.h"
#include "turntable_calibration_core/fit_check.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

using namespace turntable_calibration;
using namespace turntable_calibration::testing;

namespace {

constexpr double kEncoderSigma = 1.0 * kArcsec;

// One image of `camera` at the encoder angles (outer, inner) as the turntable reports them, seen by
// `truth` (its true angles `outer_true`, `inner_true`), with Gaussian corner noise and the
// reported angles' sigma.
Observation observe(const SyntheticRig& truth, int camera, double outer, double inner, double outer_true,
                    double inner_true, double noise_px, std::mt19937& rng, int index) {
  std::normal_distribution<double> n01(0.0, 1.0);
  Observation o;
  o.camera = camera;
  o.placement = 0;
  o.outer = outer;
  o.inner = inner;
  o.outer_sigma = o.inner_sigma = kEncoderSigma;
  o.image_id = "cam" + std::to_string(camera) + "@" + std::to_string(index);
  o.stamp = index;
  std::vector<int> ids(truth.board.numCorners());
  for (int i = 0; i < truth.board.numCorners(); ++i) ids[i] = i;
  const auto uv = projectBoardCorners(truth.intrinsics[camera], truth.T_P_C[camera], truth.T_B_W, truth.turntable,
                                      outer_true, inner_true, truth.board, ids);
  const auto& K = truth.intrinsics[camera];
  for (int k = 0; k < truth.board.numCorners(); ++k) {
    if (!uv[k].allFinite() || uv[k].x() < 0 || uv[k].y() < 0 || uv[k].x() > K.width - 1 || uv[k].y() > K.height - 1)
      continue;
    o.corners.push_back(uv[k] + noise_px * Eigen::Vector2d(n01(rng), n01(rng)));
    o.corner_ids.push_back(k);
    o.corner_sigmas.push_back(noise_px);
  }
  return o;
}

// What can go wrong between the truth and what the solve assumes.
struct Fault {
  int knock_after = -1;       // cam0's mount turns by knock_rad about its y axis from this image on
  double knock_rad = 0.0;
  int move_board_image = -1;  // this one image (overall index) sees the board moved by move_m along x
  double move_m = 0.0;
  double outer_scale = 0.0;   // the reading is (1 + outer_scale) x the true outer angle
};

// n_outer x n_inner poses per camera at `step` around its centre (serpentine), the encoder noise
// in the reported angles, corner noise `noise_px`.
std::vector<Observation> sweep(const SyntheticRig& rig, unsigned seed, const Fault& f = Fault(), int n_outer = 4,
                               int n_inner = 4, double step = 3.0 * kDeg, double noise_px = 0.05,
                               double step_cam1 = 0.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<Observation> out;
  int index = 0;
  for (size_t c = 0; c < rig.intrinsics.size(); ++c) {
    int own = 0;
    const double st = c == 1 && step_cam1 > 0 ? step_cam1 : step;
    for (int b = 0; b < n_inner; ++b)
      for (int a0 = 0; a0 < n_outer; ++a0, ++own, ++index) {
        const int a = b % 2 ? n_outer - 1 - a0 : a0;
        const double outer_true = rig.centres[c].first + (a - 0.5 * (n_outer - 1)) * st;
        const double inner_true = rig.centres[c].second + (b - 0.5 * (n_inner - 1)) * st;
        SyntheticRig truth = rig;
        if (c == 0 && f.knock_after >= 0 && own >= f.knock_after)
          truth.T_P_C[0] = truth.T_P_C[0] * Eigen::Isometry3d(Eigen::AngleAxisd(f.knock_rad, Eigen::Vector3d::UnitY()));
        if (index == f.move_board_image) truth.T_B_W.translation().x() += f.move_m;
        const double outer = outer_true * (1.0 + f.outer_scale) + kEncoderSigma * n01(rng);
        const double inner = inner_true + kEncoderSigma * n01(rng);
        Observation o = observe(truth, static_cast<int>(c), outer, inner, outer_true, inner_true, noise_px, rng, index);
        if (o.corners.size() >= 12) out.push_back(o);
      }
  }
  return out;
}

std::vector<CameraSetup> setups(const SyntheticRig& rig) {
  std::vector<CameraSetup> s;
  for (size_t c = 0; c < rig.intrinsics.size(); ++c) {
    CameraSetup cs;
    cs.name = "cam" + std::to_string(c);
    cs.model = cameraModelKindOf(rig.intrinsics[c].distortion_model);
    const auto& T = rig.intrinsics[c];
    cs.initial = CameraIntrinsics::fromDataSheet(T.width, T.height, 1.03 * T.fx * 3e-6, 3e-6);
    s.push_back(cs);
  }
  return s;
}

std::vector<PlacementSetup> placement(const SyntheticRig& rig) {
  PlacementSetup p;
  p.board = rig.board;
  return {p};
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}

}  // namespace

TEST(FitCheck, RightModelPassesOverSeeds) {
  const auto rig = paperRig();
  double sum = 0.0;
  int n = 0;
  for (unsigned seed = 1; seed <= 6; ++seed) {
    const auto res = calibrate(setups(rig), placement(rig), sweep(rig, seed));
    ASSERT_TRUE(res.usable()) << joined(res.errors);
    ASSERT_TRUE(res.fit.checked);
    EXPECT_TRUE(res.fit.passed()) << joined(res.fit.failures());
    EXPECT_TRUE(res.fit.left_out.empty());
    for (const auto& c : res.fit.cameras) {
      std::cout << c.summary << " pose ratio " << c.pose_ratio << " (angles " << c.angle_share << ")\n";
      sum += c.pose_ratio;
      ++n;
    }
  }
  // The ratio is what noise explains: about 1, the paired angles' share included.
  EXPECT_NEAR(sum / n, 1.0, 0.25);
}

TEST(FitCheck, KnockedCameraIsRefusedWithTheStep) {
  const auto rig = paperRig();
  Fault f;
  f.knock_after = 8;
  f.knock_rad = 360.0 * kArcsec;
  const auto res = calibrate(setups(rig), placement(rig), sweep(rig, 3, f));
  ASSERT_FALSE(res.usable());
  ASSERT_FALSE(res.fit.passed());
  const CameraFit& c0 = res.fit.cameras[0];
  EXPECT_TRUE(c0.pose_misfit);
  ASSERT_FALSE(c0.causes.empty()) << c0.summary;
  // cam1 saw the board only after the knock: a knock and a moved board fit alike, both are named.
  EXPECT_EQ(c0.explanation, "camera_or_board_moved") << c0.causes[0];
  EXPECT_NE(c0.causes[0].find("moved between cam0@7 and cam0@8"), std::string::npos) << c0.causes[0];
  EXPECT_NEAR(c0.step_rotation_rad / kArcsec, 360.0, 30.0) << c0.causes[0];
  EXPECT_NE(res.fit.advice().find("mount"), std::string::npos) << res.fit.advice();
  std::cout << joined(res.errors);
}

TEST(FitCheck, EncoderScaleErrorNamesTheOuterAxis) {
  const auto rig = paperRig();
  Fault f;
  f.outer_scale = 0.01;
  // At 0.01 px corners (the sim's renders give 0.005): at 0.05 px the absorbed scale hides in the noise.
  const auto res = calibrate(setups(rig), placement(rig), sweep(rig, 4, f, 5, 4, 3.0 * kDeg, 0.01));
  ASSERT_FALSE(res.usable());
  bool named = false;
  for (const auto& c : res.fit.cameras) {
    named = named || c.explanation == "outer_scale";
    if (c.explanation == "outer_scale") EXPECT_NEAR(c.scale_error, -0.0099, 0.0005);  // true = reading / 1.01
  }
  EXPECT_TRUE(named) << joined(res.fit.failures());
  EXPECT_NE(res.fit.advice().find("estimate_outer_scale"), std::string::npos) << res.fit.advice();
  // With the scale estimated the same data fit.
  SolveOptions o;
  o.estimate_outer_scale = true;
  const auto fixed = calibrate(setups(rig), placement(rig), sweep(rig, 4, f, 5, 4, 3.0 * kDeg, 0.01), o);
  EXPECT_TRUE(fixed.usable()) << joined(fixed.errors);
}

TEST(FitCheck, FisheyeSolvedAsPlumbBobIsALensMisfit) {
  SyntheticRig rig = paperRig();
  rig.intrinsics[1] = modelLens(DistortionModel::kEquidistant);
  auto cams = setups(rig);
  cams[1].model = CameraModelKind::kPlumbBob;  // forced on the fisheye
  cams[1].initial.distortion_model = DistortionModel::kPlumbBob;
  // cam1's grid wide (13°): the board reaches ~60° off its axis, not its image corners.
  const auto obs = sweep(rig, 5, Fault(), 7, 5, 3.0 * kDeg, 0.02, 13.0 * kDeg);
  const auto res = calibrate(cams, placement(rig), obs);
  ASSERT_FALSE(res.usable());
  ASSERT_GE(res.fit.cameras.size(), 2u);
  const CameraFit& c1 = res.fit.cameras[1];
  EXPECT_TRUE(c1.lens_misfit) << c1.summary;
  EXPECT_EQ(c1.alternative_model, "equidistant");
  EXPECT_NE(res.fit.advice().find("model: equidistant"), std::string::npos) << res.fit.advice();
  // The failure names cam1 first, whatever cam0's fit suffered with it.
  ASSERT_FALSE(res.fit.failures().empty());
  EXPECT_EQ(res.fit.failures()[0].rfind("cam1", 0), 0u) << joined(res.fit.failures());
  // The right model passes.
  const auto right = calibrate(setups(rig), placement(rig), obs);
  EXPECT_TRUE(right.usable()) << joined(right.errors);
}

TEST(FitCheck, OneImageOfAMovedBoardIsLeftOutAndNamed) {
  const auto rig = paperRig();
  Fault f;
  f.move_board_image = 5;
  f.move_m = 0.005;
  const auto obs = sweep(rig, 6, f);
  const auto res = calibrate(setups(rig), placement(rig), obs);
  ASSERT_TRUE(res.usable()) << joined(res.errors);
  ASSERT_EQ(res.fit.left_out.size(), 1u) << joined(res.warnings);
  EXPECT_EQ(res.fit.left_out[0], obs[5].image_id);
  EXPECT_TRUE(res.fit.passed()) << joined(res.fit.failures());
  ASSERT_FALSE(res.warnings.empty());
  EXPECT_NE(res.warnings[0].find("left out"), std::string::npos) << res.warnings[0];
  // The result's residuals refer to the input observations (the left-out one has none).
  for (const auto& im : res.images) EXPECT_NE(im.observation, 5);
  EXPECT_EQ(res.images.size() + 1, obs.size());
}

TEST(FitCheck, AcceptMisfitWritesItWithTheWarningFirst) {
  const auto rig = paperRig();
  Fault f;
  f.knock_after = 8;
  f.knock_rad = 360.0 * kArcsec;
  SolveOptions o;
  o.accept_misfit = true;
  const auto res = calibrate(setups(rig), placement(rig), sweep(rig, 3, f), o);
  ASSERT_TRUE(res.usable()) << joined(res.errors);
  EXPECT_FALSE(res.fit.passed());
  ASSERT_FALSE(res.warnings.empty());
  EXPECT_EQ(res.warnings[0].rfind("MISFIT", 0), 0u) << res.warnings[0];
}

// Test 5: images that repeat each other's errors. Every pose of a 4 x 4 grid is taken `copies`
// times, each copy with its own corner noise and encoder noise; with `bias_px` every copy of a
// pose also carries the same per-corner error (a detector's error that depends on the image, as
// a sweep that retraces its path shows it). Independent copies: no inflation, the sigmas hold.
// Shared errors: the images count as fewer, the correlation is found (for copies alone
// 1 + (copies − 1) ρ, ρ = bias² / (bias² + noise²)) and the sigmas that hold come from it; without
// the test the same data give sigmas far too small.
namespace {
struct RepeatOutcome {
  double error_over_sigma = 0.0;  // RMS over seeds and the 6 camera-to-camera axes
  double inflation = 0.0;         // mean variance_inflation over seeds and cameras
  int inflated_cameras = 0;
};
RepeatOutcome repeatedPoses(double bias_px, bool test5, int seeds) {
  const auto rig = paperRig();
  constexpr int kCopies = 6;
  constexpr double kNoise = 0.02;
  RepeatOutcome out;
  double s2 = 0.0, infl = 0.0;
  int n = 0, ni = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937 rng(4100 + seed);
    std::normal_distribution<double> n01(0.0, 1.0);
    std::vector<Observation> obs;
    int index = 0;
    for (size_t c = 0; c < rig.intrinsics.size(); ++c)
      for (int b = 0; b < 4; ++b)
        for (int a = 0; a < 4; ++a) {
          const double outer_true = rig.centres[c].first + (a - 1.5) * 3.0 * kDeg;
          const double inner_true = rig.centres[c].second + (b - 1.5) * 3.0 * kDeg;
          std::vector<Eigen::Vector2d> bias(rig.board.numCorners());
          for (auto& e : bias) e = bias_px * Eigen::Vector2d(n01(rng), n01(rng));
          for (int k = 0; k < kCopies; ++k, ++index) {
            const double outer = outer_true + kEncoderSigma * n01(rng), inner = inner_true + kEncoderSigma * n01(rng);
            Observation o = observe(rig, static_cast<int>(c), outer, inner, outer_true, inner_true, kNoise, rng, index);
            for (size_t j = 0; j < o.corners.size(); ++j) o.corners[j] += bias[o.corner_ids[j]];
            if (o.corners.size() >= 12) obs.push_back(o);
          }
        }
    SolveOptions so;
    if (!test5) so.fit_check.correlation_radii_px.clear();
    const auto res = calibrate(setups(rig), placement(rig), obs, so);
    EXPECT_TRUE(res.usable()) << joined(res.errors);
    if (!res.usable()) continue;
    EXPECT_TRUE(res.fit.passed()) << joined(res.fit.failures());
    for (const auto& cf : res.fit.cameras) {
      infl += cf.variance_inflation;
      ++ni;
      if (cf.variance_inflation > 1.0) ++out.inflated_cameras;
    }
    const auto err = relativeError(res.camera_to_camera[0], rig, 1);
    for (int i = 0; i < 3; ++i) {
      s2 += std::pow(err[i] / res.camera_to_camera[0].rotation_sigma[i], 2) +
            std::pow(err[3 + i] / res.camera_to_camera[0].translation_sigma[i], 2);
      n += 2;
    }
  }
  out.error_over_sigma = std::sqrt(s2 / std::max(1, n));
  out.inflation = infl / std::max(1, ni);
  return out;
}
}  // namespace

TEST(FitCheck, ImagesRepeatingTheirErrorsCountAsFewer) {
  const int seeds = 6;
  const RepeatOutcome independent = repeatedPoses(0.0, true, seeds);
  const RepeatOutcome shared = repeatedPoses(0.04, true, seeds);
  const RepeatOutcome unchecked = repeatedPoses(0.04, false, seeds);
  std::cout << "error / sigma RMS (camera-to-camera): independent copies " << independent.error_over_sigma
            << " (inflation " << independent.inflation << ", " << independent.inflated_cameras
            << " cameras inflated); copies sharing their errors " << shared.error_over_sigma << " (inflation "
            << shared.inflation << "), without test 5 " << unchecked.error_over_sigma << "\n";
  // Independent images: nothing found, nothing changed, the sigmas hold.
  EXPECT_EQ(independent.inflated_cameras, 0);
  EXPECT_GT(independent.error_over_sigma, 0.6);
  EXPECT_LT(independent.error_over_sigma, 1.4);
  // Shared errors: found in every camera at about 1 + 5 x 0.8 (the grid's poses lie 3 deg, ~65 px,
  // apart: only the copies are neighbours), and the sigmas hold again.
  EXPECT_EQ(shared.inflated_cameras, 2 * seeds);
  EXPECT_NEAR(shared.inflation, 5.0, 0.8);
  EXPECT_GT(shared.error_over_sigma, 0.6);
  EXPECT_LT(shared.error_over_sigma, 1.4);
  // Unchecked, the same data give sigmas far too small.
  EXPECT_GT(unchecked.error_over_sigma, 1.7);
}
