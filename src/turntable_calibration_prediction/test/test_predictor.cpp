// Tests of the sweep predictor against the calibration core (issue 9).
#include "turntable_calibration_prediction/predictor.h"
#include "turntable_calibration_prediction/rig_io.h"

#include "turntable_calibration_core/exposure_interpolation.h"
#include "turntable_calibration_core/pose.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace turntable_calibration_prediction;
namespace tc = turntable_calibration;

namespace {
constexpr double kDeg = M_PI / 180.0;
constexpr double kArcsec = M_PI / (180.0 * 3600.0);

// The paper's rig (as config/sim_world.yaml): two 1920x1080 cameras, the second turned 31°.
RigDescription paperRig() {
  RigDescription r;
  RigCamera c0;
  c0.name = "cam0";
  c0.intrinsics.width = 1920;
  c0.intrinsics.height = 1080;
  c0.intrinsics.fx = 1254.3;
  c0.intrinsics.fy = 1255.1;
  c0.intrinsics.cx = 963.2;
  c0.intrinsics.cy = 538.7;
  c0.intrinsics.dist = {-0.41, 0.24, 6e-4, -4e-4, -0.05};
  c0.T_platform_camera = tc::poseFromRpy(Eigen::Vector3d(0.032, -0.018, 0.045), 0.4 * kDeg, -0.3 * kDeg, 0.2 * kDeg);
  RigCamera c1 = c0;
  c1.name = "cam1";
  c1.intrinsics.fx = 1256.8;
  c1.intrinsics.fy = 1256.1;
  c1.T_platform_camera = c0.T_platform_camera *
                         tc::poseFromRpy(Eigen::Vector3d(-0.088, -0.0005, -0.019), 0.0, 31.0 * kDeg, 0.0);
  r.cameras = {c0, c1};
  RigPlacement p;
  p.T_base_board = tc::poseFromRpy(Eigen::Vector3d(-0.19878, -0.12672, 0.89258), 1.0 * kDeg, -1.5 * kDeg, 0.5 * kDeg);
  r.placements = {p};
  r.turntable.non_orthogonality = 20 * kArcsec;
  r.turntable.axis_offset = 2e-4;
  r.corner_sigma_px = 0.05;
  r.margin_px = 20.0;
  return r;
}

// n_o x n_i poses per camera at 3° around its centre (cam1: outer -31°).
std::vector<PlannedPose> grid(int n_o, int n_i) {
  std::vector<PlannedPose> out;
  for (int c = 0; c < 2; ++c)
    for (int a = 0; a < n_o; ++a)
      for (int b = 0; b < n_i; ++b) {
        PlannedPose p;
        p.camera = c;
        p.outer = (c == 0 ? 0.0 : -31.0 * kDeg) + (a - 0.5 * (n_o - 1)) * 3 * kDeg;
        p.inner = (b - 0.5 * (n_i - 1)) * 3 * kDeg;
        out.push_back(p);
      }
  return out;
}

std::vector<int> all(size_t n) {
  std::vector<int> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = static_cast<int>(i);
  return v;
}
}  // namespace

TEST(Predictor, VisibilityDropsPosesOutsideTheImageAndBehindTheBoard) {
  const RigDescription rig = paperRig();
  PlannedPose p;
  std::string why;
  EXPECT_EQ(exactObservation(rig, p, &why).corners.size(), 54u);
  EXPECT_TRUE(why.empty());
  p.outer = 30 * kDeg;  // board pushed off the side of cam0's image
  EXPECT_TRUE(exactObservation(rig, p, &why).corners.empty());
  EXPECT_NE(why.find("outside the image"), std::string::npos) << why;
  p.outer = 180 * kDeg;  // looking away
  EXPECT_TRUE(exactObservation(rig, p, &why).corners.empty());
  EXPECT_FALSE(why.empty());
}

TEST(Predictor, CorePredictionMatchesNoisySolveSigmas) {
  RigDescription rig = paperRig();
  const auto poses = grid(6, 4);
  const Prediction pred = predict(rig, poses);
  ASSERT_TRUE(pred.usable) << (pred.errors.empty() ? "" : pred.errors[0]);
  ASSERT_EQ(pred.pairs.size(), 1u);
  // A noisy solve from data-sheet values: its reported sigmas (a-posteriori scaled).
  SimulationRequest req;
  req.corner_noise_px = 0.05;
  req.seeds = {3, 4};
  const auto runs = simulate(rig, poses, req);
  for (const auto& run : runs) {
    ASSERT_TRUE(run.ok) << run.error;
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(run.pair_sigma[0].rotation_sigma[i] / pred.pairs[0].rotation_sigma[i], 1.0, 0.15) << i;
      EXPECT_NEAR(run.pair_sigma[0].translation_sigma[i] / pred.pairs[0].translation_sigma[i], 1.0, 0.15) << i;
    }
    for (size_t j = 0; j < run.intrinsic_sigma[0].size(); ++j)
      EXPECT_NEAR(run.intrinsic_sigma[0][j] / pred.cameras[0].sigma[j], 1.0, 0.15) << pred.cameras[0].names[j];
  }
}

TEST(Predictor, InformationModelEqualsTheCoreCovariance) {
  const RigDescription rig = paperRig();
  const auto poses = grid(5, 4);
  const Prediction core = predict(rig, poses);
  InformationModel m(rig, poses);
  const Prediction info = m.sigmasFrom(m.information(all(poses.size())));
  ASSERT_TRUE(core.usable && info.usable);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(info.pairs[0].rotation_sigma[i] / core.pairs[0].rotation_sigma[i], 1.0, 0.02);
    EXPECT_NEAR(info.pairs[0].translation_sigma[i] / core.pairs[0].translation_sigma[i], 1.0, 0.02);
  }
  for (size_t c = 0; c < 2; ++c)
    for (size_t j = 0; j < info.cameras[c].sigma.size(); ++j)
      EXPECT_NEAR(info.cameras[c].sigma[j] / core.cameras[c].sigma[j], 1.0, 0.02) << info.cameras[c].names[j];
}

TEST(Predictor, MorePosesGiveSmallerSigmasAndSigmaScalesWithNoise) {
  RigDescription rig = paperRig();
  const Prediction small = predict(rig, grid(4, 4));
  const Prediction large = predict(rig, grid(8, 6));
  ASSERT_TRUE(small.usable && large.usable);
  EXPECT_LT(large.pairs[0].rotationMax(), 0.7 * small.pairs[0].rotationMax());
  EXPECT_LT(large.pairs[0].translationMax(), 0.7 * small.pairs[0].translationMax());
  for (size_t j = 0; j < 9; ++j) EXPECT_LT(large.cameras[0].sigma[j], small.cameras[0].sigma[j]);
  rig.corner_sigma_px = 0.1;
  const Prediction noisier = predict(rig, grid(4, 4));
  EXPECT_NEAR(noisier.pairs[0].translationMax() / small.pairs[0].translationMax(), 2.0, 0.02);
}

TEST(Predictor, SingleAxisGridIsReportedUnobservable) {
  const RigDescription rig = paperRig();
  const Prediction p = predict(rig, grid(6, 1));
  EXPECT_FALSE(p.usable);
  EXPECT_FALSE(p.warnings.empty() && p.errors.empty());
}

TEST(Selection, MeetsAReachableTargetWithFewPoses) {
  const RigDescription rig = paperRig();
  const auto cand = grid(11, 7);
  InformationModel m(rig, cand);
  SelectionRequest req;
  const Prediction paper = predict(rig, grid(4, 4));
  // Target: what the paper's 32 poses give.
  req.target_rotation = paper.pairs[0].rotationMax();
  req.target_translation = paper.pairs[0].translationMax();
  const Selection s = selectGrid(m, req);
  EXPECT_TRUE(s.reachable);
  EXPECT_TRUE(s.target_met);
  EXPECT_LE(s.selected.pairs[0].rotationMax(), req.target_rotation * 1.0001);
  EXPECT_LE(s.selected.pairs[0].translationMax(), req.target_translation * 1.0001);
  EXPECT_LT(s.chosen.size(), 32u) << "a planned grid should beat the paper's with fewer poses";
  // The core agrees on the chosen grid.
  std::vector<PlannedPose> chosen;
  for (int k : s.chosen) chosen.push_back(cand[k]);
  const Prediction v = predict(rig, chosen);
  ASSERT_TRUE(v.usable);
  EXPECT_NEAR(v.pairs[0].translationMax() / s.selected.pairs[0].translationMax(), 1.0, 0.02);
}

TEST(Selection, UnreachableTargetAndBudget) {
  const RigDescription rig = paperRig();
  const auto cand = grid(11, 7);
  InformationModel m(rig, cand);
  SelectionRequest req;
  req.target_rotation = 0.1 * kArcsec;
  req.target_translation = 1e-6;
  const Selection s = selectGrid(m, req);
  EXPECT_FALSE(s.reachable);
  EXPECT_FALSE(s.target_met);
  SelectionRequest b;
  b.max_poses = 20;
  const Selection sb = selectGrid(m, b);
  EXPECT_EQ(sb.chosen.size(), 20u);
  EXPECT_TRUE(sb.selected.usable);
  // With the same budget the greedy grid beats the first 20 candidates taken in order.
  const Prediction naive = m.sigmasFrom(m.information(all(20)));
  EXPECT_TRUE(!naive.usable || sb.selected.pairs[0].translationMax() < naive.pairs[0].translationMax());
}

TEST(RequestIo, NamesTheBadKey) {
  YAML::Node doc = YAML::Load("{mode: predict, rig: {cameras: [{name: cam0, width: 10}], placements: []}, poses: []}");
  try {
    parseRequest(doc);
    FAIL() << "no exception";
  } catch (const tc::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("rig.cameras[0].height"), std::string::npos) << e.what();
  }
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

// Encoder noise (issue 19): the solve takes the angles as exact, so their noise reaches the
// estimates through every corner of an image at once. With small corner noise the encoders
// dominate: the prediction with RigDescription::encoder_sigma_rad matches the errors of noisy
// solves (angles and corners noisy), the prediction without it is several times too small.
TEST(Predictor, EncoderNoiseEntersThePrediction) {
  RigDescription rig = paperRig();
  rig.corner_sigma_px = 0.005;
  const auto poses = grid(6, 4);
  const Prediction quiet = predict(rig, poses);
  rig.encoder_sigma_rad = 2.0 * kArcsec;
  const Prediction loud = predict(rig, poses);
  ASSERT_TRUE(quiet.usable && loud.usable);
  InformationModel m(rig, poses);
  const Eigen::MatrixXd G = m.encoderTerm(all(poses.size()));
  const Prediction info = m.sigmasFrom(m.information(all(poses.size())), &G);
  SimulationRequest req;
  req.corner_noise_px = 0.005;
  req.encoder_noise_rad = 2.0 * kArcsec;
  for (unsigned s = 1; s <= 40; ++s) req.seeds.push_back(s);
  const auto runs = simulate(rig, poses, req);
  Eigen::Matrix<double, 6, 1> ss = Eigen::Matrix<double, 6, 1>::Zero();
  int n = 0;
  for (const auto& run : runs) {
    ASSERT_TRUE(run.ok) << run.error;
    ss += run.pair_error[0].cwiseProduct(run.pair_error[0]);
    ++n;
  }
  double ratio_ss = 0.0, quiet_max = 0.0;
  for (int i = 0; i < 6; ++i) {
    const double rms = std::sqrt(ss[i] / n);
    const double p = i < 3 ? loud.pairs[0].rotation_sigma[i] : loud.pairs[0].translation_sigma[i - 3];
    const double q = i < 3 ? quiet.pairs[0].rotation_sigma[i] : quiet.pairs[0].translation_sigma[i - 3];
    const double pi = i < 3 ? info.pairs[0].rotation_sigma[i] : info.pairs[0].translation_sigma[i - 3];
    EXPECT_NEAR(pi / p, 1.0, 0.03) << i;          // the core's path adds the same term
    EXPECT_NEAR(rms / p, 1.0, 0.45) << i;         // 40 seeds: an RMS within about +-25 % (2 sigma)
    ratio_ss += (rms / p) * (rms / p);
    quiet_max = std::max(quiet_max, rms / q);
  }
  EXPECT_NEAR(std::sqrt(ratio_ss / 6), 1.0, 0.2);  // over the six axes
  EXPECT_GT(quiet_max, 2.0);                        // without the term: far too optimistic
}

// The moving pairing's weights (issue 32): read from the core's fit, they reproduce a constant and
// a ramp at the exposure's midpoint (an unbiased fit at constant speed), and their Σw² is the
// noise the core's fit reports for its angles.
TEST(Predictor, MovingPairingWeightsAreTheCoresFit) {
  RigDescription::MovingPairing mv;
  mv.joint_state_rate_hz = 100.0;
  mv.window = 0.2;
  mv.exposure = 0.002;
  const double t = 1.2345;
  const auto w = movingAngleWeights(mv, t);
  ASSERT_GE(w.size(), 20u);
  double s0 = 0.0, s1 = 0.0, s2 = 0.0;
  for (const auto& x : w) {
    s0 += x.second;
    s1 += x.second * (x.first / mv.joint_state_rate_hz);
    s2 += x.second * x.second;
  }
  EXPECT_NEAR(s0, 1.0, 1e-9);
  EXPECT_NEAR(s1, t + 0.5 * mv.exposure, 1e-9);
  // The core's own noise figure of the same fit.
  tc::InterpolationCriterion c;
  c.encoder_noise = kArcsec;
  std::vector<tc::EncoderSample> s;
  for (int m = 100; m <= 150; ++m) s.push_back({m / 100.0, 0.01 * m / 100.0, 0.0, 0.01, 0.0});
  const tc::ExposureAngles r = tc::interpolateExposure(c, s, t, mv.exposure);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_NEAR(std::sqrt(s2) * kArcsec, r.outer_noise_sigma, 1e-3 * r.outer_noise_sigma);
  mv.joint_state_rate_hz = 0.0;
  EXPECT_THROW(movingAngleWeights(mv, t), tc::InvalidInput);
}

// Timed poses' encoder term is the double sum Σ_k Σ_l B_k C_kl B_lᵀ, C_kl = σ_s² Σ_m w_k,m w_l,m I:
// consecutive 30 Hz images share most of their joint states, and the term says so; a pose without
// a time keeps its own error (the standstill term); the core's solve and the greedy refuse timed poses.
TEST(Predictor, TimedPosesShareTheirAngleErrors) {
  RigDescription rig = paperRig();
  rig.encoder_sigma_rad = 1.0 * kArcsec;
  rig.moving.joint_state_rate_hz = 100.0;
  rig.moving.exposure = 0.002;
  rig.moving.encoder_noise_rad = 1.0 * kArcsec;
  std::vector<PlannedPose> poses = grid(4, 4);  // standstill poses (both cameras)
  const size_t n_still = poses.size();
  for (int k = 0; k < 12; ++k) {                // a row of cam0 at 6°/s, 30 Hz
    PlannedPose p;
    p.camera = 0;
    p.outer = -4.5 * kDeg + k * (6.0 * kDeg / 30.0);
    p.inner = 1.5 * kDeg;
    p.time = 10.0 + k / 30.0;
    poses.push_back(p);
  }
  InformationModel m(rig, poses);
  const std::vector<int> every = all(poses.size());
  const Eigen::MatrixXd G = m.encoderTerm(every);
  const int p = m.numParameters();
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(p, p);
  const double s2 = rig.encoder_sigma_rad * rig.encoder_sigma_rad, m2 = s2;
  for (size_t k = 0; k < poses.size(); ++k) {
    if (!poses[k].timed()) {
      E += s2 * m.encoderResponse(k) * m.encoderResponse(k).transpose();
      continue;
    }
    for (size_t l = n_still; l < poses.size(); ++l) {
      double c = 0.0;
      for (const auto& a : m.movingWeights(k))
        for (const auto& b : m.movingWeights(l))
          if (a.first == b.first) c += a.second * b.second;
      E += m2 * c * m.encoderResponse(k) * m.encoderResponse(l).transpose();
    }
  }
  EXPECT_LT((G - E).norm(), 1e-9 * E.norm());
  // Consecutive images: correlated far beyond independence.
  double ab = 0.0, aa = 0.0;
  for (const auto& a : m.movingWeights(n_still)) {
    aa += a.second * a.second;
    for (const auto& b : m.movingWeights(n_still + 1))
      if (a.first == b.first) ab += a.second * b.second;
  }
  EXPECT_GT(ab / aa, 0.5);
  // The standstill poses alone: the term as before (each image its own error).
  std::vector<int> still(n_still);
  for (size_t k = 0; k < n_still; ++k) still[k] = static_cast<int>(k);
  RigDescription plain = paperRig();
  plain.encoder_sigma_rad = rig.encoder_sigma_rad;
  const std::vector<PlannedPose> still_poses(poses.begin(), poses.begin() + static_cast<long>(n_still));
  InformationModel m0(plain, still_poses);
  EXPECT_LT((m.encoderTerm(still) - m0.encoderTerm(still)).norm(), 1e-9 * m0.encoderTerm(still).norm());
  EXPECT_THROW(predict(rig, poses), tc::InvalidInput);
  SelectionRequest sr;
  sr.max_poses = 10;
  EXPECT_THROW(selectGrid(m, sr), tc::InvalidInput);
}
