// Re-verification of a stored calibration (verification.h) on the synthetic paper rig with known
// truth: nothing changed, a knocked camera, a shifted camera, a refocused lens, the minimum
// detectable change, and the bad-input checks.
//
// Independent oracle (named as such): the non-central chi-square of the minimum detectable change
// is checked by drawing Gaussian vectors here (oracleDetectionRate), not with Boost.
#include "synthetic_rig.h"

#include "turntable_calibration_core/exceptions.h"
#include "turntable_calibration_core/verification.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <random>

using namespace turntable_calibration;
using namespace turntable_calibration::testing;

namespace {

StoredCalibration storedFrom(const SyntheticRig& rig, double sigma0 = 0.05) {
  StoredCalibration s;
  for (size_t c = 0; c < rig.intrinsics.size(); ++c) {
    CameraSetup cs;
    cs.name = "cam" + std::to_string(c);
    cs.initial = rig.intrinsics[c];
    cs.T_platform_camera = rig.T_P_C[c];
    s.cameras.push_back(cs);
  }
  s.turntable = rig.turntable;
  s.sigma0_px = sigma0;
  return s;
}

std::vector<PlacementSetup> placementsOf(const SyntheticRig& rig) {
  PlacementSetup p;
  p.board = rig.board;
  return {p};
}

// T_now = T_stored · Exp(δ) (verification.h's convention).
Eigen::Isometry3d moved(const Eigen::Isometry3d& T, const Eigen::Vector3d& w, const Eigen::Vector3d& v) {
  Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
  if (w.norm() > 0) D.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  D.translation() = v;
  return T * D;
}

// The verdicts of several verifications of an unchanged rig, summed (χ²(6) statistics average 6).
struct Tally {
  double statistic = 0.0;
  int verdicts = 0, changed = 0;
  void add(const VerificationResult& R) {
    for (const auto& v : R.cameras) {
      ASSERT_TRUE(v.verified) << v.name << ": " << v.note;
      statistic += v.statistic;
      changed += v.changed;
      ++verdicts;
    }
  }
  double mean() const { return statistic / std::max(1, verdicts); }
};

// The verification grid of the tests: 3x3 poses per camera at 3°.
std::vector<Observation> verificationData(const SyntheticRig& truth, double noise, unsigned seed) {
  return testOnlyObservations(truth, noise, seed, 3, 3, 3.0 * kDeg);
}

}  // namespace

TEST(Verification, ChiSquareThresholdMatchesTables) {
  EXPECT_NEAR(chiSquareThreshold(6, 0.01), 16.8119, 1e-3);
  EXPECT_NEAR(chiSquareThreshold(6, 0.05), 12.5916, 1e-3);
  EXPECT_THROW(chiSquareThreshold(6, 0.0), InvalidInput);
  EXPECT_THROW(chiSquareThreshold(6, 1.5), InvalidInput);
}

TEST(Verification, NoiseFreeUnchangedRigGivesZeroChangeAndTheBoardPose) {
  SyntheticRig rig = paperRig();
  const auto stored = storedFrom(rig);
  // The board has been moved since the calibration: its pose is estimated again.
  rig.T_B_W = poseFromRpy(Eigen::Vector3d(-0.19, -0.12, 0.92), 0.9 * kDeg, -0.2 * kDeg, 0.1 * kDeg);
  const auto obs = verificationData(rig, 0.0, 1);
  VerificationOptions opt;
  opt.corner_sigma_px = 0.05;
  const auto R = verifyCalibration(stored, placementsOf(rig), obs, opt);
  ASSERT_EQ(R.cameras.size(), 2u);
  for (const auto& c : R.cameras) {
    ASSERT_TRUE(c.verified) << c.name << ": " << c.note;
    EXPECT_FALSE(c.changed) << c.name;
    EXPECT_LT(c.statistic, 1e-6) << c.name;
    EXPECT_LT(c.rotation_change, 1e-3 * kArcsec) << c.name;
    EXPECT_LT(c.translation_change, 1e-9) << c.name;
    EXPECT_LT(c.rms_px, 1e-6) << c.name;
    EXPECT_NEAR(c.threshold, 16.8119, 1e-3);
  }
  EXPECT_LT((R.T_base_board[0].translation() - rig.T_B_W.translation()).norm(), 1e-8);
  EXPECT_LT(rotationVector(R.T_base_board[0].linear() * rig.T_B_W.linear().transpose()).norm(), 1e-8);
  EXPECT_FALSE(R.anyChanged());
}

TEST(Verification, KnockedCameraIsFlaggedWithItsChangeAndTheOtherStaysUnchanged) {
  SyntheticRig rig = paperRig();
  const auto stored = storedFrom(rig);
  const Eigen::Vector3d w = Eigen::Vector3d(60.0, -40.0, 30.0) * kArcsec;  // a knock: ~78"
  rig.T_P_C[1] = moved(rig.T_P_C[1], w, Eigen::Vector3d::Zero());
  const auto R = verifyCalibration(stored, placementsOf(rig), verificationData(rig, 0.05, 7));
  const auto* c0 = R.camera("cam0");
  const auto* c1 = R.camera("cam1");
  ASSERT_TRUE(c0 && c1);
  ASSERT_TRUE(c0->verified && c1->verified);
  EXPECT_FALSE(c0->changed) << c0->statistic;
  EXPECT_TRUE(c1->changed) << c1->statistic;
  EXPECT_GT(c1->statistic, c1->threshold);
  // The estimated change within 3 sigma of the truth, per component.
  for (int i = 0; i < 3; ++i) {
    const double s = std::sqrt(c1->pose_change_covariance(i, i));
    EXPECT_LT(std::abs(c1->pose_change[i] - w[i]), 3.0 * s) << i;
    const double st = std::sqrt(c1->pose_change_covariance(3 + i, 3 + i));
    EXPECT_LT(std::abs(c1->pose_change[3 + i]), 3.0 * st) << i;
  }
  EXPECT_LT(std::abs(c1->rotation_change - w.norm()), 3.0 * c1->rotation_change_sigma);
  EXPECT_TRUE(R.anyChanged());
}

TEST(Verification, ShiftedCameraIsFlagged) {
  SyntheticRig rig = paperRig();
  const auto stored = storedFrom(rig);
  const Eigen::Vector3d v(0.0004, -0.0003, 0.0);  // 0.5 mm
  rig.T_P_C[0] = moved(rig.T_P_C[0], Eigen::Vector3d::Zero(), v);
  const auto R = verifyCalibration(stored, placementsOf(rig), verificationData(rig, 0.05, 3));
  EXPECT_TRUE(R.camera("cam0")->changed) << R.camera("cam0")->statistic;
  EXPECT_FALSE(R.camera("cam1")->changed) << R.camera("cam1")->statistic;
  EXPECT_LT(std::abs(R.camera("cam0")->translation_change - v.norm()), 3.0 * R.camera("cam0")->translation_change_sigma);
}

TEST(Verification, RefocusedLensIsFlaggedAndItsFocalChangeEstimated) {
  SyntheticRig rig = paperRig();
  const auto stored = storedFrom(rig);
  rig.intrinsics[1].fx += 4.0;  // a refocus: 0.3 %
  rig.intrinsics[1].fy += 4.0;
  // A wider verification grid, so that the focal length separates from the pose.
  const auto obs = testOnlyObservations(rig, 0.05, 11, 4, 4, 3.0 * kDeg);
  const auto R = verifyCalibration(stored, placementsOf(rig), obs);
  const auto* c1 = R.camera("cam1");
  EXPECT_TRUE(c1->changed) << c1->statistic;
  EXPECT_FALSE(R.camera("cam0")->changed) << R.camera("cam0")->statistic;
  ASSERT_TRUE(c1->intrinsics_estimated) << c1->note;
  ASSERT_EQ(c1->intrinsics_change.size(), 4u);
  EXPECT_EQ(c1->intrinsics_change[0].name, "fx");
  EXPECT_LT(std::abs(c1->intrinsics_change[0].value - 4.0), 3.0 * c1->intrinsics_change[0].sigma + 1e-9);
}

// Independent oracle: the rate at which |z + μ|² (z ~ N(0, I6), |μ|² = λ) exceeds c.
double oracleDetectionRate(double lambda, double c, int draws, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  int hits = 0;
  for (int k = 0; k < draws; ++k) {
    double s = 0.0;
    for (int i = 0; i < 6; ++i) {
      const double x = g(rng) + (i == 0 ? std::sqrt(lambda) : 0.0);
      s += x * x;
    }
    hits += s > c;
  }
  return static_cast<double>(hits) / draws;
}

TEST(Verification, MinimumDetectableChangeIsDetectedWithTheStatedProbability) {
  // Independent axes: rotation sigma 5", translation sigma 0.02 mm.
  Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Zero();
  for (int i = 0; i < 3; ++i) cov(i, i) = std::pow(5.0 * kArcsec, 2);
  for (int i = 3; i < 6; ++i) cov(i, i) = std::pow(2e-5, 2);
  double rot = 0, trans = 0;
  minimumDetectableChange(cov, 0.01, 0.95, &rot, &trans);
  const double lambda_rot = std::pow(rot / (5.0 * kArcsec), 2);
  const double lambda_trans = std::pow(trans / 2e-5, 2);
  EXPECT_NEAR(lambda_rot, lambda_trans, 1e-6 * lambda_rot);
  EXPECT_NEAR(oracleDetectionRate(lambda_rot, chiSquareThreshold(6, 0.01), 40000, 5), 0.95, 0.006);
  // A larger false-alarm rate or a lower detection probability gives a smaller MDC.
  double rot2 = 0, trans2 = 0;
  minimumDetectableChange(cov, 0.05, 0.9, &rot2, &trans2);
  EXPECT_LT(rot2, rot);
  // The worst direction of a correlated covariance is what counts.
  Eigen::Matrix<double, 6, 6> corr = cov;
  corr(0, 0) = std::pow(20.0 * kArcsec, 2);
  double rot3 = 0, trans3 = 0;
  minimumDetectableChange(corr, 0.01, 0.95, &rot3, &trans3);
  EXPECT_NEAR(rot3 / rot, 4.0, 1e-6);
  EXPECT_NEAR(trans3, trans, 1e-12);
}

TEST(Verification, PredictionMatchesTheVerificationsCovariance) {
  SyntheticRig rig = paperRig();
  const auto stored = storedFrom(rig);
  const auto obs = verificationData(rig, 0.0, 1);
  VerificationOptions opt;
  opt.corner_sigma_px = 0.05;
  const auto R = verifyCalibration(stored, placementsOf(rig), obs, opt);
  const auto P = predictVerification(stored, placementsOf(rig), {rig.T_B_W}, obs, 0.05, opt);
  ASSERT_EQ(P.cameras.size(), 2u);
  for (int c = 0; c < 2; ++c) {
    EXPECT_LT((P.covariance[c] - R.cameras[c].pose_change_covariance).norm(), 1e-3 * P.covariance[c].norm()) << c;
    EXPECT_NEAR(P.mdc_rotation[c], R.cameras[c].mdc_rotation, 1e-3 * P.mdc_rotation[c]);
    EXPECT_GT(P.mdc_rotation[c], 0.0);
    EXPECT_GT(P.mdc_translation[c], 0.0);
  }
}

// The stored model calibrated from a small grid (its own errors well above the verification's
// MDC): held as exact, nothing changed is called "changed"; with the calibration's model
// covariance the statistic follows χ²(6) over calibrations and verifications drawn anew, and
// the MDC grows accordingly.
TEST(Verification, StoredCalibrationsUncertaintyEntersTheTestAndTheMdc) {
  const SyntheticRig truth = paperRig();
  SyntheticRig now = truth;  // the board moved since the calibration
  now.T_B_W = poseFromRpy(Eigen::Vector3d(-0.19, -0.12, 0.92), 0.9 * kDeg, -0.2 * kDeg, 0.1 * kDeg);
  VerificationOptions opt;
  opt.estimate_intrinsics_change = false;
  const int K = 12;
  Tally with_cov, held_exact;
  for (int k = 0; k < K; ++k) {
    const auto cal = calibrate(dataSheetSetups(truth), placementsOf(truth),
                               testOnlyObservations(truth, 0.05, 100 + k, 3, 3, 3.0 * kDeg));
    ASSERT_TRUE(cal.usable()) << cal.errors.front();
    ASSERT_EQ(cal.model_covariance.rows(), static_cast<int>(cal.model_covariance_parameters.size()));
    ASSERT_GE(cal.model_covariance_parameters.size(), 30u);  // 2 x (9 intrinsics + 6 pose) + turntable
    StoredCalibration exact;
    for (const auto& c : cal.cameras) {
      CameraSetup cs;
      cs.name = c.name;
      cs.initial = c.intrinsics;
      cs.T_platform_camera = c.T_platform_camera;
      exact.cameras.push_back(cs);
    }
    exact.turntable = cal.turntable;
    exact.sigma0_px = cal.covariance_sigma_px;
    StoredCalibration with = exact;
    with.covariance_parameters = cal.model_covariance_parameters;
    with.covariance = cal.model_covariance;
    const auto obs = verificationData(now, 0.05, 500 + k);
    const auto Rw = verifyCalibration(with, placementsOf(now), obs, opt);
    const auto Re = verifyCalibration(exact, placementsOf(now), obs, opt);
    for (const auto& w : Rw.warnings) EXPECT_EQ(w.find("taken as exact"), std::string::npos) << w;
    bool warned = false;
    for (const auto& w : Re.warnings) warned = warned || w.find("taken as exact") != std::string::npos;
    EXPECT_TRUE(warned);
    with_cov.add(Rw);
    held_exact.add(Re);
    if (k == 0) {  // the plan's prediction counts it too
      const auto Pw = predictVerification(with, placementsOf(now), {now.T_B_W}, verificationData(now, 0.0, 1), 0.05, opt);
      const auto Pe = predictVerification(exact, placementsOf(now), {now.T_B_W}, verificationData(now, 0.0, 1), 0.05, opt);
      for (int c = 0; c < 2; ++c) {
        EXPECT_GT(Pw.mdc_rotation[c], 1.2 * Pe.mdc_rotation[c]) << c;  // measured: 1.4x
        EXPECT_NEAR(Pw.mdc_rotation[c], Rw.cameras[c].mdc_rotation, 0.2 * Pw.mdc_rotation[c]) << c;
      }
    }
  }
  // Held as exact: the calibration's errors are called changes (measured: mean 21.7, 9 of 24).
  EXPECT_GT(held_exact.mean(), 15.0);
  EXPECT_GE(held_exact.changed, held_exact.verdicts / 4);
  // With its covariance: the mean of χ²(6) is 6 (its sd over 24 verdicts 0.7).
  EXPECT_NEAR(with_cov.mean(), 6.0, 2.5) << "exact: " << held_exact.mean();
  EXPECT_LE(with_cov.changed, 2);
}

// The paired angles' errors move each whole view, so they do not average over its corners: a
// test that took them as exact would call them a change. With their sigmas (as the pairing gives
// them) the statistic of an unchanged rig follows χ²(6). Sharp corners (0.02 px) and 4" per angle,
// the regime where the angles are most of the uncertainty; the truth as the stored model.
TEST(Verification, PairedAnglesUncertaintyEntersTheTest) {
  const SyntheticRig rig = paperRig();
  const StoredCalibration stored = storedFrom(rig, 0.02);
  VerificationOptions opt;
  opt.estimate_intrinsics_change = false;
  const double a = 4.0 * kArcsec;
  Tally with_sigmas, as_exact;
  double s2_told = 0.0, s2_untold = 0.0;
  for (int k = 0; k < 12; ++k) {
    auto obs = verificationData(rig, 0.02, 700 + k);
    std::mt19937 rng(1700 + k);
    std::normal_distribution<double> g(0.0, 1.0);
    for (auto& o : obs) {
      o.outer += a * g(rng);
      o.inner += a * g(rng);
      o.outer_sigma = o.inner_sigma = a;
    }
    const auto told = verifyCalibration(stored, placementsOf(rig), obs, opt);
    for (auto& o : obs) o.outer_sigma = o.inner_sigma = 0.0;
    const auto untold = verifyCalibration(stored, placementsOf(rig), obs, opt);
    with_sigmas.add(told);
    as_exact.add(untold);
    s2_told += told.sigma_posterior_px * told.sigma_posterior_px / 12;
    s2_untold += untold.sigma_posterior_px * untold.sigma_posterior_px / 12;
  }
  std::printf("unchanged rig, 4\" per angle: mean statistic %.1f with the angles' sigmas (%d of %d changed), "
              "%.1f taken as exact (%d changed); a-posteriori corner noise %.4f px (%.4f px taken as exact)\n",
              with_sigmas.mean(), with_sigmas.changed, with_sigmas.verdicts, as_exact.mean(), as_exact.changed,
              std::sqrt(s2_told),
              std::sqrt(s2_untold));
  // The a-posteriori corner noise is the corners' alone (0.02 px): the angles' expected share of
  // the residuals is taken out (one seed's share scatters by ~25 %: few angles, many corners).
  EXPECT_NEAR(std::sqrt(s2_told), 0.02, 0.003);
  EXPECT_GT(std::sqrt(s2_untold), 0.027);
  EXPECT_NEAR(with_sigmas.mean(), 6.0, 2.5);
  EXPECT_LE(with_sigmas.changed, 2);
  EXPECT_GT(as_exact.mean(), 12.0);  // the test can fail: without the term, far from χ²(6)
}

TEST(Verification, MalformedStoredCovarianceIsRefused) {
  SyntheticRig rig = paperRig();
  auto stored = storedFrom(rig);
  stored.covariance_parameters = {"cam0.fx", "cam0.fy"};
  stored.covariance = Eigen::MatrixXd::Identity(3, 3);
  const auto obs = verificationData(rig, 0.05, 1);
  try {
    verifyCalibration(stored, placementsOf(rig), obs);
    FAIL() << "a 3x3 covariance for 2 parameters was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("3x3 for 2 parameters"), std::string::npos) << e.what();
  }
  stored.covariance = Eigen::MatrixXd::Identity(2, 2);
  stored.covariance(0, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(verifyCalibration(stored, placementsOf(rig), obs), InvalidInput);
}

TEST(Verification, CameraWithoutImagesGetsNoVerdict) {
  SyntheticRig rig = paperRig();
  const auto stored = storedFrom(rig);
  auto obs = verificationData(rig, 0.05, 2);
  obs.erase(std::remove_if(obs.begin(), obs.end(), [](const Observation& o) { return o.camera == 1; }), obs.end());
  const auto R = verifyCalibration(stored, placementsOf(rig), obs);
  EXPECT_TRUE(R.camera("cam0")->verified);
  EXPECT_FALSE(R.camera("cam1")->verified);
  EXPECT_NE(R.camera("cam1")->note.find("no verification image"), std::string::npos);
  obs.clear();
  EXPECT_THROW(verifyCalibration(stored, placementsOf(rig), obs), InvalidInput);
}

TEST(Verification, BadInputIsRefusedWithAClearMessage) {
  SyntheticRig rig = paperRig();
  const auto stored = storedFrom(rig);
  std::vector<CameraSetup> data = stored.cameras;
  const auto board = placementsOf(rig);
  // Same cameras in another order: mapped by name.
  std::swap(data[0], data[1]);
  const auto map = checkVerificationInput(stored, {rig.board}, data, board, "calib.yaml");
  EXPECT_EQ(map, (std::vector<int>{1, 0}));
  // Another rig's cameras.
  auto other = data;
  other[0].name = "left";
  try {
    checkVerificationInput(stored, {rig.board}, other, board, "calib.yaml");
    FAIL() << "no error";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("calib.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("left"), std::string::npos) << e.what();
  }
  // Another image size.
  auto binned = stored.cameras;
  binned[1].initial.width = 960;
  binned[1].initial.height = 540;
  try {
    checkVerificationInput(stored, {rig.board}, binned, board, "calib.yaml");
    FAIL() << "no error";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("960x540"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("cam1"), std::string::npos) << e.what();
  }
  // Another board.
  auto other_board = board;
  other_board[0].board.square_size = 0.03;
  try {
    checkVerificationInput(stored, {rig.board}, stored.cameras, other_board, "calib.yaml");
    FAIL() << "no error";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("30 mm"), std::string::npos) << e.what();
  }
  // Corner ids off the board, NaN angles.
  auto obs = verificationData(rig, 0.0, 1);
  obs[0].corner_ids[0] = 999;
  EXPECT_THROW(verifyCalibration(stored, board, obs), InvalidInput);
  obs = verificationData(rig, 0.0, 1);
  obs[1].outer = std::nan("");
  EXPECT_THROW(verifyCalibration(stored, board, obs), InvalidInput);
}

// Verification images that repeat each other's errors (each pose of the 3x3 grid taken 6 times,
// every copy with its own noise and, with `bias_px`, the same per-corner error): the fit check's
// test 5 finds them and the change test counts them as the fewer independent images they are
// worth, so an unchanged rig keeps its chi-square(6) statistic (mean 6) and its false-alarm rate;
// counted as independent the same data give statistics about 5x larger (nearly every camera
// "changed"). Independent copies are left alone.
namespace {
struct RepeatTally {
  Tally tally;
  int warned = 0;
};
RepeatTally repeatedVerification(double bias_px, int seeds) {
  const SyntheticRig rig = paperRig();
  const auto stored = storedFrom(rig, 0.02);
  constexpr int kCopies = 6;
  RepeatTally out;
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937 rng(7300 + seed);
    std::normal_distribution<double> n01(0.0, 1.0);
    std::vector<Observation> obs;
    for (const auto& exact : verificationData(rig, 0.0, 1)) {
      std::vector<Eigen::Vector2d> bias(exact.corners.size());
      for (auto& b : bias) b = bias_px * Eigen::Vector2d(n01(rng), n01(rng));
      for (int k = 0; k < kCopies; ++k) {
        Observation o = exact;
        o.image_id += "#" + std::to_string(k);
        o.stamp = static_cast<double>(obs.size());
        for (size_t j = 0; j < o.corners.size(); ++j) o.corners[j] += bias[j] + 0.02 * Eigen::Vector2d(n01(rng), n01(rng));
        obs.push_back(o);
      }
    }
    VerificationOptions opt;
    opt.corner_sigma_px = 0.02;
    const auto R = verifyCalibration(stored, placementsOf(rig), obs, opt);
    out.tally.add(R);
    for (const auto& w : R.warnings) out.warned += w.find("repeat each other's errors") != std::string::npos;
  }
  return out;
}
}  // namespace

TEST(Verification, ImagesRepeatingTheirErrorsKeepTheFalseAlarmRate) {
  const int seeds = 8;
  const RepeatTally shared = repeatedVerification(0.04, seeds), independent = repeatedVerification(0.0, seeds);
  std::cout << "unchanged rig, 6 copies a pose: shared errors mean statistic " << shared.tally.mean() << ", "
            << shared.tally.changed << " of " << shared.tally.verdicts << " changed, " << shared.warned
            << " warnings; independent copies " << independent.tally.mean() << ", " << independent.tally.changed
            << " changed, " << independent.warned << " warnings\n";
  EXPECT_EQ(shared.warned, 2 * seeds);
  EXPECT_GT(shared.tally.mean(), 3.5);
  EXPECT_LT(shared.tally.mean(), 9.0);
  EXPECT_LE(shared.tally.changed, 2);
  EXPECT_EQ(independent.warned, 0);
  EXPECT_GT(independent.tally.mean(), 3.5);
  EXPECT_LT(independent.tally.mean(), 9.0);
}
