// The suite's generator of noisy synthetic observations (synthetic_observations.h).
#include "rig_sim/synthetic_observations.h"
#include "turntable_calibration_core/pose.h"
#include "turntable_calibration_core/visibility.h"

#include <gtest/gtest.h>

#include <cstdio>

#include <cmath>
#include "build_paths.h"

using rig_sim::NoisyObservations;
using rig_sim::ObservationNoise;
using rig_sim::SimWorld;
namespace tc = turntable_calibration;

namespace {
constexpr double kDeg = M_PI / 180.0;

std::vector<tc::Observation> grid(const SimWorld& w) {
  std::vector<tc::Observation> out;
  for (int a = -2; a <= 2; ++a)
    for (int i = -2; i <= 2; ++i) out.push_back(rig_sim::exactSimObservation(w, 0, 0, a * 3 * kDeg, i * 3 * kDeg));
  return out;
}
}  // namespace

TEST(SyntheticObservations, ExactObservationIsTheSimWorldsProjection) {
  const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  const auto o = rig_sim::exactSimObservation(w, 0, 0, 0.0, 0.0);
  EXPECT_EQ(o.camera, 0);
  EXPECT_EQ(o.placement, 0);
  const auto truth = w.projectCorners(w.cameras()[0], 0.0, 0.0, 0);
  size_t k = 0;
  for (const auto& p : truth) {
    if (!p.in_image) continue;
    ASSERT_LT(k, o.corners.size());
    EXPECT_EQ(o.corner_ids[k], p.row * w.placements()[0].board.cols + p.col);
    EXPECT_EQ(o.corners[k], p.uv);
    ++k;
  }
  EXPECT_EQ(k, o.corners.size());
  EXPECT_GT(k, 20u);
}

TEST(SyntheticObservations, NoiseHasTheGivenSpreadAndKeepsTheTrueCorners) {
  const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  const auto exact = grid(w);
  // Without noise: unchanged.
  const auto same = NoisyObservations(ObservationNoise(), 7)(exact);
  for (size_t i = 0; i < exact.size(); ++i) {
    EXPECT_EQ(same[i].corners, exact[i].corners);
    EXPECT_EQ(same[i].outer, exact[i].outer);
  }
  ObservationNoise n;
  n.corner_px = 0.2;
  n.encoder_rad = 1e-5;
  const auto noisy = NoisyObservations(n, 7)(exact);
  double s2 = 0.0, e2 = 0.0;
  int nc = 0, ne = 0;
  for (size_t i = 0; i < exact.size(); ++i) {
    ASSERT_EQ(noisy[i].corners.size(), exact[i].corners.size());
    EXPECT_EQ(noisy[i].corner_ids, exact[i].corner_ids);
    for (size_t k = 0; k < exact[i].corners.size(); ++k) {
      s2 += (noisy[i].corners[k] - exact[i].corners[k]).squaredNorm();
      nc += 2;
    }
    e2 += std::pow(noisy[i].outer - exact[i].outer, 2) + std::pow(noisy[i].inner - exact[i].inner, 2);
    ne += 2;
  }
  EXPECT_NEAR(std::sqrt(s2 / nc), 0.2, 0.01);
  EXPECT_NEAR(std::sqrt(e2 / ne), 1e-5, 0.3e-5);
  // Same seed, same noise; another seed, other noise.
  EXPECT_EQ(NoisyObservations(n, 7)(exact)[3].corners, noisy[3].corners);
  EXPECT_NE(NoisyObservations(n, 8)(exact)[3].corners, noisy[3].corners);
}

TEST(SyntheticObservations, DrawsImageAfterImage) {
  // The noise of an image does not depend on the images after it: one at a time or all at
  // once from the same seed give the same sequence.
  const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  const auto exact = grid(w);
  ObservationNoise n;
  n.corner_px = 0.1;
  n.encoder_rad = 2e-6;
  const auto all = NoisyObservations(n, 3)(exact);
  NoisyObservations one(n, 3);
  for (size_t i = 0; i < exact.size(); ++i) {
    const auto o = one(exact[i]);
    EXPECT_EQ(o.corners, all[i].corners);
    EXPECT_EQ(o.outer, all[i].outer);
    EXPECT_EQ(o.inner, all[i].inner);
  }
}

// End to end in the fisheye world (sim_world_fisheye.yaml): the two paper cameras and the 154°
// fisheye, each swept over a wide grid about its centred pose, solved jointly with each camera's
// own model: the fisheye's intrinsics and its camera-to-camera transform recover the sim truth
// within their reported uncertainty (0.1 px corner noise, 1 arcsec encoder noise).
TEST(SyntheticObservations, FisheyeWorldRecoversEachCamerasModel) {
  const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world_fisheye.yaml"));
  const auto& board = w.placements()[0];
  std::vector<tc::Observation> exact;
  for (size_t c = 0; c < w.cameras().size(); ++c) {
    const auto& cam = w.cameras()[c];
    const bool fisheye = cam.intrinsics.distortion_model == tc::DistortionModel::kEquidistant;
    const Eigen::Vector3d centre(0.5 * (board.board.cols - 1) * board.board.square_size,
                                 0.5 * (board.board.rows - 1) * board.board.square_size, 0.0);
    const tc::TurntableAngles a = tc::centredPose(cam.T_platform_camera, board.board.T_base_board, centre);
    const int n = fisheye ? 11 : 7;
    const double step = (fisheye ? 9.0 : 5.0) * kDeg;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        tc::Observation o = exactSimObservation(w, static_cast<int>(c), 0, a.outer + (i - (n - 1) / 2.0) * step,
                                                a.inner + (j - (n - 1) / 2.0) * step);
        if (o.corners.size() < 12) continue;
        o.image_id = cam.name + "_" + std::to_string(i) + "_" + std::to_string(j);
        exact.push_back(o);
      }
  }
  const auto obs = rig_sim::NoisyObservations({0.1, 1.0 / 206265.0}, 7)(exact);
  std::vector<tc::CameraSetup> setups;
  for (const auto& cam : w.cameras()) {
    tc::CameraSetup s;
    s.name = cam.name;
    s.model = tc::cameraModelKindOf(cam.intrinsics.distortion_model);
    s.initial = tc::CameraIntrinsics::fromDataSheet(cam.intrinsics.width, cam.intrinsics.height,
                                                    1.03 * cam.intrinsics.fx * 3e-6, 3e-6);
    setups.push_back(s);
  }
  tc::PlacementSetup p;
  p.board = board.board.core();
  const auto res = tc::calibrate(setups, {p}, obs);
  ASSERT_TRUE(res.usable()) << (res.errors.empty() ? "" : res.errors[0]);
  const auto& f = res.cameras[2];
  EXPECT_EQ(f.intrinsics.distortion_model, tc::DistortionModel::kEquidistant);
  const auto truth = tc::toParameters(f.model, w.cameras()[2].intrinsics);
  for (size_t j = 0; j < truth.size(); ++j) {
    const auto& e = f.intrinsic_parameters[j];
    EXPECT_LT(std::abs(e.value - truth[j]), 4.0 * e.sigma) << e.name << " " << e.value << " truth " << truth[j];
  }
  const Eigen::Isometry3d T_true = w.cameras()[0].T_platform_camera.inverse() * w.cameras()[2].T_platform_camera;
  const auto& rp = res.camera_to_camera[1];
  ASSERT_EQ(rp.to, "cam2");
  const Eigen::Vector3d dr = tc::rotationVector(rp.T_from_to.linear() * T_true.linear().transpose());
  const Eigen::Vector3d dt = rp.T_from_to.translation() - T_true.translation();
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(dr[i]), 4.0 * rp.rotation_sigma[i]) << "rotation " << i;
    EXPECT_LT(std::abs(dt[i]), 4.0 * rp.translation_sigma[i]) << "translation " << i;
  }
  std::printf("fisheye world: %zu images, RMS %.3f px; cam0->cam2 error %.2f\" (sigma %.2f\"), %.3f mm (sigma %.3f mm)\n",
              obs.size(), res.rms_px, dr.norm() * 206265.0, rp.rotation_sigma.norm() * 206265.0, dt.norm() * 1e3,
              rp.translation_sigma.norm() * 1e3);
}
