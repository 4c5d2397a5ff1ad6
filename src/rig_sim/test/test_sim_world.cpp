// The sim world loader: the default file, and every kind of bad input named by its key.
#include "rig_sim/sim_world.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>
#include "build_paths.h"

using rig_sim::SimWorld;

namespace {

constexpr double kDeg = M_PI / 180.0;

YAML::Node defaultYaml() { return YAML::LoadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml")); }

std::string dump(const YAML::Node& n) {
  YAML::Emitter e;
  e << n;
  return e.c_str();
}

// Loads the default file edited by `edit`; expects an error of type E whose message holds `key`.
template <typename E>
void expectError(const std::function<void(YAML::Node&)>& edit, const std::string& key,
                 const std::string& also = "") {
  YAML::Node n = defaultYaml();
  edit(n);
  try {
    SimWorld::loadString(dump(n), "edited.yaml");
    FAIL() << "no error for edited key " << key;
  } catch (const E& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("edited.yaml: " + key), std::string::npos) << what;
    if (!also.empty()) EXPECT_NE(what.find(also), std::string::npos) << what;
  }
}

}  // namespace

TEST(SimWorld, LoadsTheDefaultFile) {
  const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  ASSERT_EQ(w.cameras().size(), 2u);
  EXPECT_EQ(w.cameras()[0].name, "cam0");
  EXPECT_EQ(w.cameras()[1].name, "cam1");
  for (const auto& c : w.cameras()) {
    EXPECT_EQ(c.intrinsics.width, 1920);
    EXPECT_EQ(c.intrinsics.height, 1080);
    EXPECT_NEAR(c.intrinsics.fx, 1255.0, 20.0);
    EXPECT_NEAR(c.intrinsics.dist[0], -0.41, 0.02);
    EXPECT_NEAR(c.intrinsics.dist[4], -0.05, 0.01);
    EXPECT_TRUE(c.intrinsics.isDistortionMonotonicInImage());
  }
  EXPECT_EQ(w.board().cols, 9);
  EXPECT_EQ(w.board().rows, 6);
  EXPECT_DOUBLE_EQ(w.board().square_size, 0.05);
  // Board centre about 0.9 m in front along base +Z.
  const Eigen::Vector3d centre =
      w.board().T_base_board * Eigen::Vector3d(4 * 0.05, 2.5 * 0.05, 0.0);
  EXPECT_NEAR(centre.x(), 0.0, 0.01);
  EXPECT_NEAR(centre.y(), 0.0, 0.01);
  EXPECT_NEAR(centre.z(), 0.9, 0.01);
  // Turntable section in SI units.
  EXPECT_NEAR(w.turntable().error_model.non_orthogonality, 20.0 / 3600.0 * kDeg, 1e-12);
  EXPECT_NEAR(w.turntable().error_model.axis_offset, 0.2e-3, 1e-12);
  EXPECT_NEAR(w.turntable().encoder_noise, 1.0 / 3600.0 * kDeg, 1e-12);
}

TEST(SimWorld, SecondCameraMountRelativeToTheFirst) {
  const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  const Eigen::Isometry3d T_C0_C1 =
      w.cameras()[0].T_platform_camera.inverse() * w.cameras()[1].T_platform_camera;
  const Eigen::AngleAxisd aa(T_C0_C1.linear());
  EXPECT_NEAR(aa.angle(), 31.0 * kDeg, 0.01 * kDeg);
  EXPECT_GT(std::abs(aa.axis().y()), 0.9999);
  EXPECT_NEAR(T_C0_C1.translation().x(), -0.088, 1e-5);
  EXPECT_NEAR(T_C0_C1.translation().y(), -0.0005, 1e-5);
  EXPECT_NEAR(T_C0_C1.translation().z(), -0.019, 1e-5);
  // cam0 looks along platform +Z, a few cm from the axes' intersection.
  const auto& T0 = w.cameras()[0].T_platform_camera;
  EXPECT_GT(T0.linear().col(2).z(), 0.999);
  EXPECT_LT(T0.translation().norm(), 0.1);
}

TEST(SimWorld, TruePosesUseTheCoreKinematicsWithTheTrueErrors) {
  const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  const double outer = 4.5 * kDeg, inner = -3.0 * kDeg;
  const Eigen::Isometry3d T = w.T_base_platform(outer, inner);
  const Eigen::Isometry3d expected =
      turntable_calibration::platformPose(outer, inner, w.turntable().error_model);
  EXPECT_TRUE(T.isApprox(expected, 1e-14));
  // The imperfections are really there: differs from the ideal table.
  const Eigen::Isometry3d ideal = turntable_calibration::platformPose(outer, inner);
  EXPECT_GT((T.translation() - ideal.translation()).norm(), 1e-4);
  const auto& cam = w.camera("cam1");
  EXPECT_TRUE(w.T_base_camera(cam, outer, inner).isApprox(T * cam.T_platform_camera, 1e-14));
  // Projections agree with the core's camera model.
  const auto proj = w.projectCorners(cam, -31.0 * kDeg, 0.0);
  ASSERT_EQ(proj.size(), 54u);
  const Eigen::Isometry3d T_C_W = w.T_camera_board(cam, -31.0 * kDeg, 0.0);
  for (const auto& p : proj) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(cam.intrinsics.project(T_C_W * w.board().corner(p.row, p.col), &uv));
    EXPECT_NEAR((uv - p.uv).norm(), 0.0, 1e-9);
    EXPECT_TRUE(p.in_image);
  }
}

TEST(SimWorld, BothCamerasSeeTheWholeBoardAtTheirPoses) {
  const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  for (double da : {-4.5, 0.0, 4.5}) {
    for (double db : {-4.5, 0.0, 4.5}) {
      for (const auto& p : w.projectCorners(w.camera("cam0"), da * kDeg, db * kDeg))
        EXPECT_TRUE(p.in_image);
      for (const auto& p : w.projectCorners(w.camera("cam1"), (-31.0 + da) * kDeg, db * kDeg))
        EXPECT_TRUE(p.in_image);
    }
  }
}

TEST(SimWorld, RefusesThePapersFoldingDistortion) {
  // k3 = -0.09 with k1 = -0.41, k2 = 0.24 folds back about 960 px from the centre.
  expectError<rig_sim::NonMonotonicDistortionError>(
      [](YAML::Node& n) { n["cameras"][1]["distortion"][4] = -0.09; }, "cameras[1].distortion",
      "folds back");
  // The core agrees on the radius.
  turntable_calibration::CameraIntrinsics c = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml")).cameras()[0].intrinsics;
  c.dist = {{-0.41, 0.24, 0.0, 0.0, -0.09}};
  EXPECT_FALSE(c.isDistortionMonotonicInImage());
  EXPECT_NEAR(c.foldBackRadiusPixels(), 960.0, 40.0);
}

TEST(SimWorld, MissingKeysAreNamed) {
  expectError<rig_sim::MissingKeyError>([](YAML::Node& n) { n["cameras"][0].remove("fx"); },
                                        "cameras[0].fx", "missing");
  expectError<rig_sim::MissingKeyError>([](YAML::Node& n) { n.remove("board"); }, "board");
  expectError<rig_sim::MissingKeyError>(
      [](YAML::Node& n) { n["board"]["T_base_board"].remove("rpy_deg"); },
      "board.T_base_board.rpy_deg");
  expectError<rig_sim::MissingKeyError>(
      [](YAML::Node& n) { n["turntable"].remove("axis_offset_mm"); }, "turntable.axis_offset_mm");
  expectError<rig_sim::MissingKeyError>(
      [](YAML::Node& n) { n["cameras"][1]["image"].remove("noise_sigma"); },
      "cameras[1].image.noise_sigma");
}

TEST(SimWorld, WrongTypesAreNamed) {
  expectError<rig_sim::WrongTypeError>([](YAML::Node& n) { n["cameras"][0]["fx"] = "abc"; },
                                       "cameras[0].fx", "expected a number");
  expectError<rig_sim::WrongTypeError>([](YAML::Node& n) { n["cameras"][0]["width"] = 1920.5; },
                                       "cameras[0].width", "integer");
  expectError<rig_sim::WrongTypeError>(
      [](YAML::Node& n) { n["cameras"][0]["distortion"] = std::vector<double>{-0.4, 0.2, 0.0, 0.0}; },
      "cameras[0].distortion", "list of 5");
  expectError<rig_sim::WrongTypeError>(
      [](YAML::Node& n) { n["board"]["square_size"] = std::vector<double>{0.05}; },
      "board.square_size", "expected a number");
  expectError<rig_sim::WrongTypeError>([](YAML::Node& n) { n["cameras"] = "none"; }, "cameras");
}

TEST(SimWorld, NonFiniteAndOutOfRangeValuesAreNamed) {
  expectError<rig_sim::InvalidValueError>(
      [](YAML::Node& n) { n["cameras"][0]["fy"] = std::nan(""); }, "cameras[0].fy", "finite");
  expectError<rig_sim::InvalidValueError>(
      [](YAML::Node& n) { n["board"]["T_base_board"]["translation"][2] = ".inf"; },
      "board.T_base_board.translation[2]", "finite");
  expectError<rig_sim::InvalidValueError>([](YAML::Node& n) { n["cameras"][0]["fx"] = -5.0; },
                                          "cameras[0].fx", "positive");
  expectError<rig_sim::InvalidValueError>([](YAML::Node& n) { n["cameras"][0]["cx"] = 5000.0; },
                                          "cameras[0].cx");
  expectError<rig_sim::InvalidValueError>([](YAML::Node& n) { n["cameras"][1]["name"] = "cam0"; },
                                          "cameras[1].name", "duplicate");
  expectError<rig_sim::InvalidValueError>([](YAML::Node& n) { n["cameras"][1]["name"] = "cam 1"; },
                                          "cameras[1].name");
  expectError<rig_sim::InvalidValueError>(
      [](YAML::Node& n) { n["cameras"][0]["image"]["white_level"] = 10; },
      "cameras[0].image.white_level");
  expectError<rig_sim::InvalidValueError>(
      [](YAML::Node& n) { n["board"]["inner_corners"][0] = 1; }, "board.inner_corners[0]");
}

TEST(SimWorld, FileAndCameraLookupErrors) {
  EXPECT_THROW(SimWorld::loadFile("/nonexistent/sim_world.yaml"), rig_sim::SimWorldFileError);
  EXPECT_THROW(SimWorld::loadString("board: [unclosed", "bad.yaml"), rig_sim::SimWorldFileError);
  const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  try {
    w.camera("cam7");
    FAIL();
  } catch (const rig_sim::UnknownCameraError& e) {
    EXPECT_NE(std::string(e.what()).find("cam0, cam1"), std::string::npos) << e.what();
  }
  // All errors are the core's typed FileFormatError.
  EXPECT_THROW(SimWorld::loadFile("/nonexistent.yaml"), turntable_calibration::FileFormatError);
}

TEST(SimWorld, ACameraKnockedOrRefocusedSinceTheCalibration) {
  const SimWorld base = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  // The file's `change` key and changeCamera() give the same camera: T_P_C · Exp(ω, v), f + df.
  YAML::Node n = defaultYaml();
  YAML::Node ch;
  ch["rotation_arcsec"].push_back(30.0);
  ch["rotation_arcsec"].push_back(0.0);
  ch["rotation_arcsec"].push_back(-10.0);
  ch["translation_mm"].push_back(0.0);
  ch["translation_mm"].push_back(0.2);
  ch["translation_mm"].push_back(0.0);
  ch["focal_px"] = 2.5;
  n["cameras"][1]["change"] = ch;
  const SimWorld changed = SimWorld::loadString(dump(n), "changed.yaml");
  SimWorld moved = base;
  const double as = M_PI / (180.0 * 3600.0);
  moved.changeCamera("cam1", Eigen::Vector3d(30.0, 0.0, -10.0) * as, Eigen::Vector3d(0.0, 2e-4, 0.0), 2.5);
  const SimWorld* worlds[] = {&changed, &moved};
  for (const SimWorld* w : worlds) {
    const auto& c0 = w->cameras()[0];
    const auto& c1 = w->cameras()[1];
    EXPECT_TRUE(c0.T_platform_camera.isApprox(base.cameras()[0].T_platform_camera, 1e-15));
    const Eigen::Isometry3d D = base.cameras()[1].T_platform_camera.inverse() * c1.T_platform_camera;
    const Eigen::AngleAxisd aa(D.linear());
    EXPECT_NEAR(aa.angle() / as, std::hypot(30.0, 10.0), 1e-6);
    EXPECT_NEAR((aa.axis() * aa.angle() / as - Eigen::Vector3d(30.0, 0.0, -10.0)).norm(), 0.0, 1e-6);
    EXPECT_NEAR((D.translation() - Eigen::Vector3d(0.0, 2e-4, 0.0)).norm(), 0.0, 1e-15);
    EXPECT_DOUBLE_EQ(c1.intrinsics.fx, base.cameras()[1].intrinsics.fx + 2.5);
    EXPECT_DOUBLE_EQ(c1.intrinsics.fy, base.cameras()[1].intrinsics.fy + 2.5);
  }
  EXPECT_THROW(moved.changeCamera("cam9", Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()), rig_sim::UnknownCameraError);
  expectError<rig_sim::WrongTypeError>([](YAML::Node& y) { y["cameras"][0]["change"]["rotation_arcsec"] = 3.0; },
                                       "cameras[0].change.rotation_arcsec");
}

// Any camera can have any lens model (issue 16): the fisheye world's cam2 is equidistant with a
// >= 150° diagonal; the model's coefficient count and name are checked by key.
TEST(SimWorld, LensModelsPerCamera) {
  const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world_fisheye.yaml"));
  ASSERT_EQ(w.cameras().size(), 3u);
  using turntable_calibration::DistortionModel;
  EXPECT_EQ(w.cameras()[0].intrinsics.distortion_model, DistortionModel::kPlumbBob);
  const auto& f = w.cameras()[2].intrinsics;
  EXPECT_EQ(f.distortion_model, DistortionModel::kEquidistant);
  EXPECT_EQ(f.distortionCoefficients(), (std::vector<double>{-0.013, 0.0042, -0.0011, 0.0002}));
  EXPECT_GE(f.diagonalFieldOfViewDeg(), 150.0);
  expectError<rig_sim::WrongTypeError>(
      [](YAML::Node& n) { n["cameras"][0]["distortion_model"] = "equidistant"; }, "cameras[0].distortion",
      "list of 4");
  expectError<rig_sim::InvalidValueError>(
      [](YAML::Node& n) { n["cameras"][0]["distortion_model"] = "fisheye"; }, "cameras[0].distortion_model",
      "unknown distortion model 'fisheye'");
  expectError<rig_sim::NonMonotonicDistortionError>(
      [](YAML::Node& n) {
        n["cameras"][0]["distortion_model"] = "rational_polynomial";
        n["cameras"][0]["distortion"] = std::vector<double>{-0.3, 0.0, 0.0, 0.0, 0.0, 0.6, 0.0, 0.0};
      },
      "cameras[0].distortion", "folds back");
}
