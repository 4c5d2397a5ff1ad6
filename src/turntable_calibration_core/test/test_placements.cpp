// Several board placements in one solve (issue 10): recovery with boards of different sizes at
// different depths, the per-placement observability report, and the printed-scale prior.
#include "synthetic_rig.h"
#include "turntable_calibration_core/exceptions.h"

#include <gtest/gtest.h>

#include <random>

using namespace turntable_calibration;
using namespace turntable_calibration::testing;

namespace {

// A board whose centre is on the base +Z axis at `distance`, turned by `yaw` about the base Y
// axis (the outer axis), facing the rig.
Eigen::Isometry3d centredBoard(const BoardSpec& b, double distance, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d centre_W(0.5 * (b.cols - 1) * b.square_size, 0.5 * (b.rows - 1) * b.square_size, 0.0);
  T.translation() = Eigen::Vector3d(0.0, 0.0, distance) - T.linear() * centre_W;
  return T;
}

struct Placement {
  PlacementSetup setup;
  Eigen::Isometry3d T_B_W;
  double true_scale = 1.0;  // the printed board is this much larger than setup.board says
};

// Test-only generator (as synthetic_rig.h's; the suite's is rig_sim's): n_outer x n_inner poses
// at 3° per camera per placement; corners projected from the truth (board coordinates times
// true_scale) plus noise; corners outside the image dropped.
std::vector<Observation> testOnlyObservations(const SyntheticRig& rig, const std::vector<Placement>& pls, double noise_px,
                                 unsigned seed, int n_outer = 7, int n_inner = 5) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<Observation> out;
  for (size_t p = 0; p < pls.size(); ++p) {
    BoardSpec printed = pls[p].setup.board;
    printed.square_size *= pls[p].true_scale;
    std::vector<int> ids(printed.numCorners());
    for (int i = 0; i < printed.numCorners(); ++i) ids[i] = i;
    for (size_t c = 0; c < rig.intrinsics.size(); ++c)
      for (int a = 0; a < n_outer; ++a)
        for (int b = 0; b < n_inner; ++b) {
          Observation o;
          o.camera = static_cast<int>(c);
          o.placement = static_cast<int>(p);
          o.outer = rig.centres[c].first + (a - 0.5 * (n_outer - 1)) * 3.0 * kDeg;
          o.inner = rig.centres[c].second + (b - 0.5 * (n_inner - 1)) * 3.0 * kDeg;
          o.image_id = pls[p].setup.name + "/cam" + std::to_string(c) + "/" + std::to_string(out.size());
          const auto uv = projectBoardCorners(rig.intrinsics[c], rig.T_P_C[c], pls[p].T_B_W, rig.turntable, o.outer,
                                              o.inner, printed, ids);
          for (int k = 0; k < printed.numCorners(); ++k) {
            if (!uv[k].allFinite() || uv[k].x() < 0 || uv[k].y() < 0 || uv[k].x() > rig.intrinsics[c].width - 1 ||
                uv[k].y() > rig.intrinsics[c].height - 1)
              continue;
            o.corners.push_back(uv[k] + noise_px * Eigen::Vector2d(noise(rng), noise(rng)));
            o.corner_ids.push_back(k);
          }
          if (o.corners.size() >= 4) out.push_back(o);
        }
  }
  return out;
}

std::vector<PlacementSetup> setups(const std::vector<Placement>& pls) {
  std::vector<PlacementSetup> s;
  for (const auto& p : pls) s.push_back(p.setup);
  return s;
}

Placement placement(const std::string& name, int cols, int rows, double square, double distance, double yaw = 0.0) {
  Placement p;
  p.setup.name = name;
  p.setup.board.cols = cols;
  p.setup.board.rows = rows;
  p.setup.board.square_size = square;
  p.T_B_W = centredBoard(p.setup.board, distance, yaw);
  return p;
}

double translationError(const CalibrationResult& r, const SyntheticRig& rig) {
  return relativeError(r.camera_to_camera.at(0), rig, 1).tail<3>().norm();
}

}  // namespace

TEST(Placements, TwoBoardsOfDifferentSizesRecoveredExactly) {
  const auto rig = paperRig();
  const std::vector<Placement> pls = {placement("near", 9, 6, 0.05, 0.6), placement("far", 7, 4, 0.08, 1.2)};
  const auto obs = testOnlyObservations(rig, pls, 0.0, 1);
  const auto r = calibrate(dataSheetSetups(rig), setups(pls), obs);
  ASSERT_TRUE(r.usable()) << (r.errors.empty() ? "" : r.errors[0]);
  ASSERT_EQ(r.placements.size(), 2u);
  EXPECT_LT(r.rms_px, 1e-6);
  for (int c = 0; c < 2; ++c) {
    const Eigen::Isometry3d d = rig.T_P_C[c].inverse() * r.cameras[c].T_platform_camera;
    EXPECT_LT(d.translation().norm(), 1e-8);
    EXPECT_NEAR(r.cameras[c].intrinsics.fx, rig.intrinsics[c].fx, 1e-5);
  }
  for (int p = 0; p < 2; ++p) {
    EXPECT_EQ(r.placements[p].name, pls[p].setup.name);
    EXPECT_EQ(r.placements[p].cameras.size(), 2u);
    EXPECT_LT((r.placements[p].T_base_board.translation() - pls[p].T_B_W.translation()).norm(), 1e-8);
    EXPECT_TRUE(r.placements[p].scale_error.fixed);
    EXPECT_DOUBLE_EQ(r.placements[p].square_size, pls[p].setup.board.square_size);
  }
}

TEST(Placements, ReportSaysWhatEachPlacementBrings) {
  const auto rig = paperRig();
  SolveOptions o;
  o.covariance_sigma_px = 0.05;  // predicted sigmas from exact corners
  // One board: the report says it is the only one.
  {
    const std::vector<Placement> one = {placement("board0", 9, 6, 0.05, 0.9)};
    const auto r = calibrate(dataSheetSetups(rig), setups(one), testOnlyObservations(rig, one, 0.0, 1), o);
    ASSERT_TRUE(r.usable());
    ASSERT_EQ(r.observability_report.size(), 1u);
    EXPECT_NE(r.observability_report[0].find("the only placement"), std::string::npos) << r.observability_report[0];
  }
  const std::vector<Placement> two = {placement("near", 9, 6, 0.05, 0.6), placement("far", 9, 6, 0.05, 1.2)};
  const auto r1 = calibrate(dataSheetSetups(rig), setups({two[0]}), testOnlyObservations(rig, {two[0]}, 0.0, 1), o);
  const auto r2 = calibrate(dataSheetSetups(rig), setups(two), testOnlyObservations(rig, two, 0.0, 1), o);
  ASSERT_TRUE(r1.usable());
  ASSERT_TRUE(r2.usable());
  const double t1 = r1.camera_to_camera[0].translation_sigma.norm();
  const double t2 = r2.camera_to_camera[0].translation_sigma.norm();
  EXPECT_LT(t2, 0.3 * t1) << "a second depth must break the focal length / optical-axis offset trade";
  ASSERT_EQ(r2.placements.size(), 2u);
  for (const auto& p : r2.placements) {
    ASSERT_EQ(p.c2c_translation_sigma.size(), 1u);
    ASSERT_EQ(p.c2c_translation_sigma_without.size(), 1u);
    // The sigma of the report agrees with camera_to_camera (same normal matrix).
    EXPECT_NEAR(p.c2c_translation_sigma[0], t2, 0.02 * t2);
    EXPECT_GT(p.c2c_translation_sigma_without[0], 2.0 * p.c2c_translation_sigma[0]);
    EXPECT_NE(p.summary.find(p.name), std::string::npos);
    EXPECT_NE(p.summary.find("without it"), std::string::npos) << p.summary;
  }
  // Leaving out "near" leaves the one-board design at 1.2 m: the same as solving "far" alone.
  const auto rfar = calibrate(dataSheetSetups(rig), setups({two[1]}), testOnlyObservations(rig, {two[1]}, 0.0, 1), o);
  ASSERT_TRUE(rfar.usable());
  const double tfar = rfar.camera_to_camera[0].translation_sigma.norm();
  EXPECT_NEAR(r2.placements[0].c2c_translation_sigma_without[0], tfar, 0.05 * tfar);
  EXPECT_EQ(r2.observability_report.size(), 2u);
}

TEST(Placements, PlacementSeenByOneCameraOnly) {
  // Several boards standing at once, each in another camera's view: still one joint solve,
  // with each board pose constrained by the camera that saw it and the turntable.
  const auto rig = paperRig();
  std::vector<Placement> pls = {placement("left", 9, 6, 0.05, 0.9), placement("right", 7, 4, 0.07, 0.9)};
  auto obs = testOnlyObservations(rig, {pls[0]}, 0.0, 1);
  auto obs_b = testOnlyObservations(rig, {pls[1]}, 0.0, 2);
  std::vector<Observation> all;
  for (auto& o : obs)
    if (o.camera == 0) all.push_back(o);
  for (auto& o : obs_b)
    if (o.camera == 1) { o.placement = 1; all.push_back(o); }
  const auto r = calibrate(dataSheetSetups(rig), setups(pls), all);
  ASSERT_EQ(r.placements.size(), 2u);
  EXPECT_EQ(r.placements[0].cameras, std::vector<int>{0});
  EXPECT_EQ(r.placements[1].cameras, std::vector<int>{1});
  // Each camera's pose on the platform comes from its own board and the encoders, so the rig
  // is connected through the platform although no board was seen by both cameras.
  ASSERT_TRUE(r.usable()) << (r.errors.empty() ? "" : r.errors[0]);
  EXPECT_LT(translationError(r, rig), 1e-8);
  EXPECT_LT((r.placements[1].T_base_board.translation() - pls[1].T_B_W.translation()).norm(), 1e-8);
}

TEST(Placements, PrintedScalePriorIsEstimatedAndReportedWhenItDominates) {
  const auto rig = paperRig();
  std::vector<Placement> pls = {placement("near", 9, 6, 0.05, 0.6), placement("far", 9, 6, 0.05, 1.2)};
  SolveOptions o;
  o.covariance_sigma_px = 0.05;
  // A print tolerance of 1e-3 (~90 µm over the 90 mm baseline) dominates the two-depth design's
  // ~0.02 mm.
  for (auto& p : pls) p.setup.square_size_sigma = 1e-3;
  const auto r = calibrate(dataSheetSetups(rig), setups(pls), testOnlyObservations(rig, pls, 0.0, 1), o);
  ASSERT_TRUE(r.usable()) << (r.errors.empty() ? "" : r.errors[0]);
  bool warned = false;
  for (const auto& w : r.warnings) warned = warned || w.find("printed scale of the boards dominates") != std::string::npos;
  EXPECT_TRUE(warned);
  bool reported = false;
  for (const auto& l : r.observability_report) reported = reported || l.find("printed board scale") != std::string::npos;
  EXPECT_TRUE(reported);
  for (const auto& p : r.placements) {
    EXPECT_FALSE(p.scale_error.fixed);
    // The common scale of the world is not measured by the images (scaling every length
    // about the axes changes no pixel): its sigma comes from the prior.
    EXPECT_GT(p.scale_error.sigma, 0.5e-3);
    EXPECT_LT(p.scale_error.sigma, 1.01e-3);
  }
  // A tolerance 1000x smaller does not dominate.
  for (auto& p : pls) p.setup.square_size_sigma = 1e-6;
  const auto r2 = calibrate(dataSheetSetups(rig), setups(pls), testOnlyObservations(rig, pls, 0.0, 1), o);
  for (const auto& w : r2.warnings) EXPECT_EQ(w.find("printed scale of the boards dominates"), std::string::npos) << w;
  EXPECT_LT(r2.camera_to_camera[0].translation_sigma.norm(), r.camera_to_camera[0].translation_sigma.norm());
}

TEST(Placements, ScaleErrorOfTheBoardsIsCoveredBySigma) {
  // Boards printed 1e-3 too large against a config that says 50 mm, prior 1e-3: the fixed
  // square size biases the camera-to-camera translation by ~90 µm unreported; with the prior
  // the error stays within the reported sigma. Noise 0.05 px.
  const auto rig = paperRig();
  std::vector<Placement> pls = {placement("near", 9, 6, 0.05, 0.6), placement("far", 9, 6, 0.05, 1.2)};
  for (auto& p : pls) p.true_scale = 1.0 + 1e-3;
  const auto obs = testOnlyObservations(rig, pls, 0.05, 7);
  SolveOptions o;
  const auto fixed = calibrate(dataSheetSetups(rig), setups(pls), obs, o);
  for (auto& p : pls) p.setup.square_size_sigma = 1e-3;
  const auto prior = calibrate(dataSheetSetups(rig), setups(pls), obs, o);
  ASSERT_TRUE(fixed.usable());
  ASSERT_TRUE(prior.usable());
  const double e_fixed = translationError(fixed, rig), s_fixed = fixed.camera_to_camera[0].translation_sigma.norm();
  const double e_prior = translationError(prior, rig), s_prior = prior.camera_to_camera[0].translation_sigma.norm();
  EXPECT_GT(e_fixed, 3.0 * s_fixed) << "the scale error should show as an unreported bias";
  EXPECT_LT(e_prior, 3.0 * s_prior);
  EXPECT_GT(s_prior, 2.0 * s_fixed);
}
