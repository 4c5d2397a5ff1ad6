// Unit tests of the control-field calibration (the paper's comparison method) on the synthetic rig
// of the positioning tests, with known truth.
#include "calibration_validation/control_field_calibration.h"

#include "synthetic_rig.h"  // multicam_positioning/test: the paper's rig in a field of points

#include <gtest/gtest.h>

#include <random>

using namespace calibration_validation;
using namespace multicam_positioning::test;
using multicam_positioning::InsufficientTargets;
using multicam_positioning::PnpOptions;

TEST(ControlFieldCalibration, RecoversTheExtrinsicsOverSeveralPoses) {
  Scene s(4, 600);
  std::mt19937 rng(9);
  std::vector<ControlFieldView> views;
  for (int v = 0; v < 6; ++v) {
    const Eigen::Isometry3d T = poseFromRpy(Eigen::Vector3d(0.1 * v, 0.05, -0.2), 0, (3.0 * v - 8) * kDeg, 0);
    views.push_back({s.observe(T, 0.0, &rng)});
  }
  const auto cal = calibrateFromControlField(views, PnpOptions(), 3);
  ASSERT_EQ(cal.cameras.size(), 2u);
  EXPECT_EQ(cal.platform_frame, "cam0");
  EXPECT_EQ(cal.method, "control_field");
  EXPECT_TRUE(cal.cameras[0].T_platform_camera.isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_LT(poseError(cal.cameras[1].T_platform_camera, s.T_R_C[1]).norm(), 1e-8);
  EXPECT_EQ(cal.cameras[1].num_views, 6);
  EXPECT_LT(cal.cameras[1].translation_spread_m.norm(), 1e-8);
  // With noise the spread is reported and the mean is close.
  views.clear();
  for (int v = 0; v < 6; ++v) {
    const Eigen::Isometry3d T = poseFromRpy(Eigen::Vector3d(0.1 * v, 0.05, -0.2), 0, (3.0 * v - 8) * kDeg, 0);
    views.push_back({s.observe(T, 0.1, &rng)});
  }
  const auto noisy = calibrateFromControlField(views);
  EXPECT_LT(poseError(noisy.cameras[1].T_platform_camera, s.T_R_C[1]).head<3>().norm(), 2e-3);
  EXPECT_GT(noisy.cameras[1].translation_spread_m.norm(), 1e-6);
  EXPECT_THROW(calibrateFromControlField(views, PnpOptions(), 7), InsufficientTargets);
  EXPECT_THROW(calibrateFromControlField({}), InsufficientTargets);
}
