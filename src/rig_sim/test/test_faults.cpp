// The faults of rig_sim/faults.h (issue 29): each changes the truth it says, from the image it says,
// and nothing else. The rendering side (make_sim_bag renders each image with its world) is
// test/test_sim_faults.py.
#include "rig_sim/faults.h"

#include "turntable_calibration_core/kinematics.h"
#include "turntable_calibration_core/pose.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include "build_paths.h"

using rig_sim::SimWorld;

namespace {

constexpr double kArcsec = M_PI / (180.0 * 3600.0);

SimWorld paperWorld() { return SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml")); }

// A bag of three cam0 images, then three of cam1, all on the world's board.
const std::vector<std::string> kCameras{"cam0", "cam0", "cam0", "cam1", "cam1", "cam1"};
const std::vector<std::string> kSegments(6, "board0");

bool samePose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff() == 0.0;
}

}  // namespace

TEST(Faults, ParsesTheCommandLineFormsAndRefusesOthers) {
  const rig_sim::BoardMove m = rig_sim::parseBoardMove("8:1,2,3,5,0,-1.5");
  EXPECT_EQ(m.after_image, 8);
  EXPECT_EQ(m.change.rotation_arcsec, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(m.change.translation_mm, Eigen::Vector3d(5, 0, -1.5));
  EXPECT_NEAR(m.change.shift().x(), 0.005, 1e-15);
  const rig_sim::CameraKnock k = rig_sim::parseCameraKnock("cam0:8:360,0,0,0,0,0");
  EXPECT_EQ(k.camera, "cam0");
  EXPECT_EQ(k.after_image, 8);
  EXPECT_NEAR(k.change.rotation().x(), 360 * kArcsec, 1e-15);
  const rig_sim::EncoderScale e = rig_sim::parseEncoderScale("inner:-0.002");
  EXPECT_EQ(e.axis, 1);
  EXPECT_DOUBLE_EQ(e.scale, -0.002);
  for (const char* bad : {"8:1,2,3,4,5", "-1:0,0,0,0,0,0", "x:0,0,0,0,0,0", "8:0,0,0,0,0,0,", "8", "8:0,0,0,nan,0,0"})
    EXPECT_THROW(rig_sim::parseBoardMove(bad), std::invalid_argument) << bad;
  for (const char* bad : {"cam0:0,0,0,0,0,0", ":1:0,0,0,0,0,0", "cam0:a:0,0,0,0,0,0", "cam0:1:0,0,0"})
    EXPECT_THROW(rig_sim::parseCameraKnock(bad), std::invalid_argument) << bad;
  for (const char* bad : {"outer", "middle:0.01", "outer:-1", "outer:0.01,0.02", "outer:x"})
    EXPECT_THROW(rig_sim::parseEncoderScale(bad), std::invalid_argument) << bad;
}

TEST(Faults, TheBoardMovesInItsOwnFrameFromTheImageGiven) {
  const SimWorld w = paperWorld();
  const auto s = rig_sim::scheduleFaults(w, kCameras, kSegments, {rig_sim::parseBoardMove("2:0,0,0,5,0,0")}, {}, {});
  ASSERT_EQ(s.worlds.size(), 2u);
  EXPECT_EQ(s.world_of_image, (std::vector<int>{0, 0, 1, 1, 1, 1}));
  EXPECT_TRUE(samePose(s.worlds[0].board().T_base_board, w.board().T_base_board));
  // Every corner moved by 5 mm along the board's x axis (in the base frame: its first column).
  const Eigen::Isometry3d& before = s.worlds[0].board().T_base_board;
  const Eigen::Isometry3d& after = s.worlds[1].board().T_base_board;
  const Eigen::Vector3d expected = before.linear().col(0) * 0.005;
  for (const auto& X : w.board().corners()) EXPECT_LT(((after * X - before * X) - expected).norm(), 1e-12);
  // The cameras and the turntable are untouched.
  for (int c = 0; c < 2; ++c)
    EXPECT_TRUE(samePose(s.worlds[1].cameras()[c].T_platform_camera, w.cameras()[c].T_platform_camera));
  // What the truth file records.
  ASSERT_EQ(s.applied.size(), 1u);
  EXPECT_EQ(s.applied[0].kind, "move_board");
  EXPECT_EQ(s.applied[0].placement, "board0");
  EXPECT_EQ(s.applied[0].from_image, 2);
  EXPECT_TRUE(samePose(s.applied[0].pose_after, after));
  // The projection in the image moves (about 5 mm at 0.9 m through f = 1255 px: ~7 px).
  const auto p0 = s.worlds[0].projectCorners(w.cameras()[0], 0.0, 0.0);
  const auto p1 = s.worlds[1].projectCorners(w.cameras()[0], 0.0, 0.0);
  EXPECT_NEAR((p1[0].uv - p0[0].uv).norm(), 1255.0 * 0.005 / 0.9, 1.5);
}

TEST(Faults, TheCameraIsKnockedFromItsOwnImageGiven) {
  const SimWorld w = paperWorld();
  // cam1's image 1 is image 4 of the bag.
  const auto s = rig_sim::scheduleFaults(w, kCameras, kSegments, {},
                                         {rig_sim::parseCameraKnock("cam1:1:360,0,0,0,2,0")}, {});
  ASSERT_EQ(s.worlds.size(), 2u);
  EXPECT_EQ(s.world_of_image, (std::vector<int>{0, 0, 0, 0, 1, 1}));
  const Eigen::Isometry3d& before = w.cameras()[1].T_platform_camera;
  const Eigen::Isometry3d& after = s.worlds[1].camera("cam1").T_platform_camera;
  // The change, seen in the camera's own frame: 360" about its x axis, 2 mm along its y axis.
  const Eigen::Isometry3d D = before.inverse() * after;
  const Eigen::Vector3d rv = turntable_calibration::rotationVector(D.linear());
  EXPECT_NEAR(rv.x(), 360 * kArcsec, 1e-12);
  EXPECT_NEAR(rv.y(), 0.0, 1e-12);
  EXPECT_NEAR(rv.z(), 0.0, 1e-12);
  EXPECT_LT((D.translation() - Eigen::Vector3d(0, 0.002, 0)).norm(), 1e-12);
  // The same as --change-camera (SimWorld::changeCamera) on the whole bag.
  SimWorld changed = w;
  changed.changeCamera("cam1", Eigen::Vector3d(360 * kArcsec, 0, 0), Eigen::Vector3d(0, 0.002, 0));
  EXPECT_TRUE(samePose(changed.camera("cam1").T_platform_camera, after));
  EXPECT_TRUE(samePose(s.worlds[1].camera("cam0").T_platform_camera, w.camera("cam0").T_platform_camera));
  EXPECT_TRUE(samePose(s.worlds[1].board().T_base_board, w.board().T_base_board));
  ASSERT_EQ(s.applied.size(), 1u);
  EXPECT_EQ(s.applied[0].from_image, 4);
  EXPECT_EQ(s.applied[0].from_camera_image, 1);
}

TEST(Faults, AnEncoderReadingLargeMeansTheTrueAngleIsSmaller) {
  const SimWorld w = paperWorld();
  const auto s = rig_sim::scheduleFaults(w, kCameras, kSegments, {}, {}, {rig_sim::parseEncoderScale("outer:0.01")});
  ASSERT_EQ(s.worlds.size(), 1u);
  EXPECT_EQ(s.world_of_image, std::vector<int>(6, 0));
  // A reported (planned) outer angle q is the true angle q / 1.01: the platform stands where the
  // clean world's stands at q / 1.01 (its own, unscaled, error model).
  const double q = 20.0 * M_PI / 180.0, inner = 0.05;
  const Eigen::Isometry3d faulty = s.worlds[0].T_base_platform(q, inner);
  const Eigen::Isometry3d clean = w.T_base_platform(q / 1.01, inner);
  EXPECT_LT((faulty.matrix() - clean.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  // In the core's convention (true = reading · (1 + outer_scale)): outer_scale = 1/1.01 - 1.
  EXPECT_NEAR(s.worlds[0].turntable().error_model.outer_scale, 1.0 / 1.01 - 1.0, 1e-15);
  EXPECT_EQ(s.worlds[0].turntable().error_model.inner_scale, 0.0);
  ASSERT_EQ(s.applied.size(), 1u);
  EXPECT_NEAR(s.applied[0].true_per_reading, 1.0 / 1.01, 1e-15);
  // A world's own outer_scale s is the same fault the other way round: reading = true / (1 + s).
  SimWorld world_scale = w;
  world_scale.scaleEncoderReading(0, 1.0 / 1.01 - 1.0);
  EXPECT_NEAR(world_scale.turntable().error_model.outer_scale, 0.01, 1e-12);
}

TEST(Faults, SeveralFaultsTakeEffectInTheOrderOfTheImages) {
  const SimWorld w = paperWorld();
  const auto s = rig_sim::scheduleFaults(w, kCameras, kSegments, {rig_sim::parseBoardMove("4:0,0,0,0,0,3")},
                                         {rig_sim::parseCameraKnock("cam0:1:0,60,0,0,0,0")}, {});
  ASSERT_EQ(s.worlds.size(), 3u);
  EXPECT_EQ(s.world_of_image, (std::vector<int>{0, 1, 1, 1, 2, 2}));
  EXPECT_EQ(s.applied[0].kind, "knock_camera");
  EXPECT_EQ(s.applied[1].kind, "move_board");
  // The last world has both.
  EXPECT_FALSE(samePose(s.worlds[2].camera("cam0").T_platform_camera, w.camera("cam0").T_platform_camera));
  EXPECT_FALSE(samePose(s.worlds[2].board().T_base_board, w.board().T_base_board));
  EXPECT_FALSE(samePose(s.worlds[1].camera("cam0").T_platform_camera, w.camera("cam0").T_platform_camera));
  EXPECT_TRUE(samePose(s.worlds[1].board().T_base_board, w.board().T_base_board));
}

TEST(Faults, AFaultThatWouldNeverTakeEffectIsRefused) {
  const SimWorld w = paperWorld();
  EXPECT_THROW(rig_sim::scheduleFaults(w, kCameras, kSegments, {rig_sim::parseBoardMove("6:0,0,0,5,0,0")}, {}, {}),
               std::invalid_argument);
  EXPECT_THROW(rig_sim::scheduleFaults(w, kCameras, kSegments, {},
                                       {rig_sim::parseCameraKnock("cam1:3:360,0,0,0,0,0")}, {}),
               std::invalid_argument);
  EXPECT_THROW(rig_sim::scheduleFaults(w, kCameras, kSegments, {},
                                       {rig_sim::parseCameraKnock("cam7:0:360,0,0,0,0,0")}, {}),
               rig_sim::UnknownCameraError);
}

TEST(Faults, TheWideFisheyeWorldLoads) {
  const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world_wide_fisheye.yaml"));
  ASSERT_EQ(w.cameras().size(), 2u);
  const auto& fe = w.camera("cam1").intrinsics;
  EXPECT_EQ(fe.distortion_model, turntable_calibration::DistortionModel::kEquidistant);
  EXPECT_EQ(fe.width, 1280);
  EXPECT_EQ(fe.height, 1024);
  EXPECT_NEAR(fe.diagonalFieldOfViewDeg(), 157.0, 1.0);
  const Eigen::Isometry3d T_C0_C1 = w.camera("cam0").T_platform_camera.inverse() * w.camera("cam1").T_platform_camera;
  EXPECT_NEAR(Eigen::AngleAxisd(T_C0_C1.linear()).angle() * 180.0 / M_PI, 50.0, 0.1);
}
