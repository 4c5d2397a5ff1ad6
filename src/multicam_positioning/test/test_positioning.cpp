// Unit tests of the ROS-free positioning library on synthetic data with known truth.
#include <turntable_calibration_io/calibration_file.h>
#include "multicam_positioning/multi_camera_pnp.h"
#include "multicam_positioning/targets.h"
#include "synthetic_rig.h"

#include <turntable_calibration_core/pose.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

using namespace multicam_positioning;
using turntable_calibration::poseFromRpy;
using turntable_calibration::rotationVector;
using namespace multicam_positioning::test;  // synthetic_rig.h

TEST(MultiCameraPnp, NoiseFreeRecoveryToNumericalPrecision) {
  Scene s;
  std::mt19937 rng(1);
  const auto obs = s.observe(kTruth, 0.0, &rng);
  ASSERT_GT(obs[0].pixels.size(), 50u);
  ASSERT_GT(obs[1].pixels.size(), 50u);
  const auto r = solveRigPose(obs);
  const auto e = poseError(r.T_world_rig, kTruth);
  EXPECT_LT(e.head<3>().norm(), 1e-9);
  EXPECT_LT(e.tail<3>().norm(), 1e-10);
  EXPECT_LT(r.rms_px, 1e-6);
  EXPECT_EQ(r.num_points, static_cast<int>(obs[0].pixels.size() + obs[1].pixels.size()));
}

TEST(MultiCameraPnp, ErrorsConsistentWithCovariance) {
  Scene s;
  std::mt19937 rng(7);
  const double sigma = 0.1;
  PnpOptions o;
  o.pixel_sigma = sigma;
  o.robust_loss = "none";
  double chi2 = 0.0;
  const int trials = 60;
  for (int t = 0; t < trials; ++t) {
    const auto r = solveRigPose(s.observe(kTruth, sigma, &rng), o);
    const auto e = poseError(r.T_world_rig, kTruth);
    chi2 += e.dot(r.covariance.ldlt().solve(e));
  }
  chi2 /= trials;  // expected 6 (the dimension)
  EXPECT_GT(chi2, 4.0);
  EXPECT_LT(chi2, 8.5);
}

TEST(MultiCameraPnp, RobustLossResistsGrossOutliers) {
  Scene s;
  std::mt19937 rng(11);
  auto obs = s.observe(kTruth, 0.1, &rng);
  for (auto& c : obs)
    for (std::size_t i = 0; i < c.pixels.size(); i += 10) c.pixels[i] += Eigen::Vector2d(25.0, -18.0);
  PnpOptions robust;
  robust.robust_loss = "cauchy";
  robust.robust_scale_px = 0.5;
  PnpOptions plain = robust;
  plain.robust_loss = "none";
  const auto er = poseError(solveRigPose(obs, robust).T_world_rig, kTruth);
  const auto ep = poseError(solveRigPose(obs, plain).T_world_rig, kTruth);
  EXPECT_LT(er.head<3>().norm(), 0.5e-3);
  EXPECT_GT(ep.head<3>().norm(), 2.0 * er.head<3>().norm());
}

TEST(MultiCameraPnp, JointSolveBeatsEitherCameraAlone) {
  // Each camera alone has a poorly determined depth; together they constrain it better.
  Scene s;
  std::mt19937 rng(5);
  const auto obs = s.observe(kTruth, 0.1, &rng);
  const auto joint = solveRigPose(obs);
  const auto single = solveRigPose({obs[0]});
  const double tj = joint.covariance.topLeftCorner<3, 3>().trace();
  const double ts = single.covariance.topLeftCorner<3, 3>().trace();
  EXPECT_LT(tj, ts);
}

TEST(MultiCameraPnp, StartsFromTheCameraThatSeesEnough) {
  Scene s;
  std::mt19937 rng(2);
  auto obs = s.observe(kTruth, 0.0, &rng);
  obs[0].pixels.resize(2);
  obs[0].world_points.resize(2);
  const auto r = solveRigPose(obs);
  EXPECT_EQ(r.initial_camera, 1);
  EXPECT_LT(poseError(r.T_world_rig, kTruth).norm(), 1e-8);
}

TEST(MultiCameraPnp, TooFewTargetsIsATypedError) {
  Scene s;
  std::mt19937 rng(2);
  auto obs = s.observe(kTruth, 0.0, &rng);
  for (auto& c : obs) {
    c.pixels.resize(3);
    c.world_points.resize(3);
  }
  try {
    solveRigPose(obs);
    FAIL() << "expected InsufficientTargets";
  } catch (const InsufficientTargets& e) {
    EXPECT_NE(std::string(e.what()).find("cam0: 3, cam1: 3"), std::string::npos) << e.what();
  }
  for (auto& c : obs) {
    c.pixels.clear();
    c.world_points.clear();
  }
  EXPECT_THROW(solveRigPose(obs), InsufficientTargets);
  EXPECT_THROW(solveRigPose({}), InvalidInput);
  obs = s.observe(kTruth, 0.0, &rng);
  obs[1].pixels.pop_back();
  EXPECT_THROW(solveRigPose(obs), InvalidInput);
  obs = s.observe(kTruth, 0.0, &rng);
  obs[0].pixels[0].x() = std::nan("");
  EXPECT_THROW(solveRigPose(obs), InvalidInput);
}

TEST(MultiCameraPnp, DegenerateTargetsAreRefused) {
  // Five points on one line cannot fix the rotation about that line.
  Scene s;
  std::vector<CameraObservations> obs(1);
  obs[0].name = "cam0";
  obs[0].intrinsics = s.K[0];
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d X(-0.5 + 0.15 * i, 0.1, 3.0);
    Eigen::Vector2d uv;
    s.K[0].project(X, &uv);
    obs[0].world_points.push_back(X);
    obs[0].pixels.push_back(uv);
  }
  EXPECT_THROW(solveRigPose(obs), turntable_calibration::CalibrationError);
}

TEST(CalibrationFile, RoundTripAndCameraToCamera) {
  Scene s;
  turntable_calibration::CalibrationFile c;
  c.platform_frame = "cam0";
  c.method = "control_field";
  for (int i = 0; i < 2; ++i) {
    turntable_calibration::CalibrationFileCamera cc;
    cc.name = "cam" + std::to_string(i);
    cc.intrinsics = s.K[i];
    cc.T_platform_camera = s.T_R_C[i];
    c.cameras.push_back(cc);
  }
  const auto back = turntable_calibration::parseCalibrationYaml(turntable_calibration::calibrationFileYaml(c, "# test\n"));
  EXPECT_EQ(back.platform_frame, "cam0");
  EXPECT_EQ(back.method, "control_field");
  ASSERT_EQ(back.cameras.size(), 2u);
  EXPECT_DOUBLE_EQ(back.cameras[1].intrinsics.fx, s.K[1].fx);
  EXPECT_DOUBLE_EQ(back.cameras[1].intrinsics.dist[4], s.K[1].dist[4]);
  EXPECT_LT(poseError(back.cameraToCamera("cam0", "cam1"), s.T_R_C[1]).norm(), 1e-10);
  EXPECT_THROW(back.cameraToCamera("cam0", "cam7"), InvalidInput);
  // The turntable calibration's layout (extra keys ignored).
  const std::string turntable =
      "turntable_frame: turntable_platform\ncameras:\n  cam0:\n    image_width: 1920\n    image_height: 1080\n"
      "    camera_matrix: [1200, 0, 960, 0, 1200, 540, 0, 0, 1]\n    distortion_model: plumb_bob\n"
      "    distortion_coefficients: [0, 0, 0, 0, 0]\n    T_platform_camera: [1,0,0,0.1, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n"
      "    rms_px: 0.1\n";
  const auto t = turntable_calibration::parseCalibrationYaml(turntable);
  EXPECT_EQ(t.platform_frame, "turntable_platform");
  EXPECT_DOUBLE_EQ(t.cameras[0].T_platform_camera.translation().x(), 0.1);
  try {
    turntable_calibration::parseCalibrationYaml("cameras:\n  cam0:\n    image_width: 1920\n");
    FAIL();
  } catch (const turntable_calibration::FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("cameras.cam0.image_height"), std::string::npos) << e.what();
  }
  EXPECT_THROW(turntable_calibration::parseCalibrationYaml(
                   std::string(turntable).replace(turntable.find("1,0,0,0.1"), 9, "2,0,0,0.1")),
               turntable_calibration::FileFormatError);
}

TEST(Targets, LoadsPointsAndBoardsAndNamesBadKeys) {
  const std::string text =
      "frame_id: world\ncontrol_points:\n  sigma_m: 0.0001\n  points:\n    - [1, 0.0, 1.0, 2.0]\n"
      "    - [7, 1.0, 2.0, 3.0]\ncheckerboards:\n  - name: b\n    inner_corners: [9, 6]\n    square_size: 0.05\n"
      "    T_world_board:\n      translation: [1, 2, 3]\n      rpy_deg: [0, 0, 90]\n";
  const auto t = loadTargetsFromString(text, "t.yaml");
  ASSERT_EQ(t.points.size(), 2u);
  ASSERT_NE(t.point(7), nullptr);
  EXPECT_DOUBLE_EQ(t.point(7)->position.z(), 3.0);
  EXPECT_EQ(t.point(2), nullptr);
  ASSERT_EQ(t.boards.size(), 1u);
  EXPECT_LT((t.boards[0].corner(1) - Eigen::Vector3d(1, 2.05, 3)).norm(), 1e-12);  // x → y by the yaw
  const auto back = loadTargetsFromString(targetsToYaml(t));
  EXPECT_EQ(back.points.size(), 2u);
  EXPECT_LT((back.boards[0].corner(10) - t.boards[0].corner(10)).norm(), 1e-9);
  auto expectKey = [](const std::string& y, const std::string& key) {
    try {
      loadTargetsFromString(y, "t.yaml");
      ADD_FAILURE() << "no error for " << y;
    } catch (const TargetFileError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  expectKey("control_points:\n  points:\n    - [1, 0, 0, 1]\n    - [1, 0, 0, 2]\n", "t.yaml.control_points.points[1]");
  expectKey("control_points:\n  points:\n    - [1, 0, 0]\n", "t.yaml.control_points.points[0]");
  expectKey("control_points:\n  points:\n    - [1, 0, .nan, 1]\n", "points[0][2]");
  expectKey("frame_id: world\n", "no targets");
  expectKey("checkerboards:\n  - inner_corners: [6, 6]\n    square_size: 0.05\n    T_world_board: {matrix: "
            "[1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]}\n",
            "symmetric");
  EXPECT_THROW(loadTargets("/nonexistent/targets.yaml"), TargetFileError);
}
