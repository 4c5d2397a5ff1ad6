// Pairing, configuration and result files of the shared calibration library (no ROS master).
#include "turntable_calibration/calibration_config.h"
#include "turntable_calibration/calibration_session.h"
#include "turntable_calibration/joint_state_buffer.h"
#include "turntable_calibration/results_io.h"

#include <turntable_calibration_core/exceptions.h>

#include <camera_calibration_parsers/parse.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

using namespace turntable_calibration;

TEST(Pairing, SettledMovingAndMissing) {
  JointStateBuffer b;
  // Settled at (0.1, 0.2) from t = 0 to 1 s at 100 Hz, then moving.
  for (int i = 0; i <= 100; ++i) b.add(i * 0.01, 0.1, 0.2, 0.0, 0.0);
  for (int i = 101; i <= 200; ++i) b.add(i * 0.01, 0.1 + 0.01 * (i - 100), 0.2, 1.0, 0.0);
  const auto ok = b.pair(0.5);
  ASSERT_TRUE(ok.ok) << ok.reason;
  EXPECT_DOUBLE_EQ(ok.outer, 0.1);
  EXPECT_DOUBLE_EQ(ok.inner, 0.2);
  EXPECT_GT(ok.samples, 5);
  const auto moving = b.pair(1.5);
  EXPECT_FALSE(moving.ok);
  EXPECT_TRUE(moving.moving);
  EXPECT_NE(moving.reason.find("moved"), std::string::npos);
  const auto late = b.pair(5.0);
  EXPECT_FALSE(late.ok);
  EXPECT_FALSE(late.moving);
  EXPECT_NE(late.reason.find("no turntable joint state"), std::string::npos) << late.reason;
}

TEST(Pairing, OutOfOrderDuplicateAndNaN) {
  JointStateBuffer b;
  EXPECT_TRUE(b.add(1.0, 0, 0));
  EXPECT_TRUE(b.add(0.5, 0, 0));   // out of order: inserted in order
  EXPECT_FALSE(b.add(1.0, 0, 0));  // duplicate stamp
  EXPECT_FALSE(b.add(2.0, std::nan(""), 0));
  EXPECT_EQ(b.size(), 2u);
  EXPECT_EQ(b.duplicates(), 1);
  EXPECT_EQ(b.out_of_order(), 1);
  EXPECT_EQ(b.non_finite(), 1);
  EXPECT_DOUBLE_EQ(b.first_stamp(), 0.5);
}

TEST(Config, MinimalConfigAndDefaults) {
  const auto c = parseCalibrationConfig(R"(
board:
  inner_corners: [9, 6]
  square_size: 0.05
turntable:
  joint_states_topic: /turntable/joint_states
  outer_joint: turntable_outer
  inner_joint: turntable_inner
cameras:
  - name: cam0
    image_topic: /cam0/image_raw
  - name: cam1
    image_topic: /cam1/image_raw
)", "test");
  ASSERT_EQ(c.cameras.size(), 2u);
  EXPECT_EQ(c.cameras[1].camera_info_topic, "/cam1/camera_info");
  EXPECT_EQ(c.placements.size(), 1u);
  EXPECT_EQ(c.placements[0].board.cols, 9);
  EXPECT_EQ(c.turntable_frame, "turntable_platform");
}

TEST(Config, ErrorsNameTheKey) {
  auto expectError = [](const std::string& text, const std::string& key) {
    try {
      parseCalibrationConfig(text, "cfg.yaml");
      FAIL() << "accepted: " << text;
    } catch (const FileFormatError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  const std::string cams = "cameras:\n  - {name: cam0, image_topic: /cam0/image_raw}\n";
  expectError("board: {inner_corners: [9, 6], square_size: 0.05}\n" + cams + "boardd: 1\n", "boardd");
  expectError("board: {inner_corners: [9, 6], square_size: 0.05}\ncameras:\n  - {name: cam0, image_topc: x}\n",
              "cameras[0].image_topc");
  expectError("board: {inner_corners: [9, 6], square_size: fifty}\n" + cams, "board.square_size");
  expectError("board: {inner_corners: [6, 6], square_size: 0.05}\n" + cams, "symmetric");
  expectError("board: {inner_corners: [9, 6], square_size: 0.05}\n", "cameras");
  expectError("board: {inner_corners: [9, 6], square_size: 0.05}\n" + cams + "solver: {robust_loss: tukey}\n",
              "solver.robust_loss");
}

TEST(ResultsIo, AtomicWriteKeepsThePrevious) {
  char tmpl[] = "/tmp/tc_results_XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const std::string p = dir + "/calibration.yaml";
  EXPECT_EQ(writeFileAtomically(p, "first\n", true), "");
  const std::string kept = writeFileAtomically(p, "second\n", true);
  ASSERT_FALSE(kept.empty());
  std::ifstream a(p), b(kept);
  std::string sa, sb;
  std::getline(a, sa);
  std::getline(b, sb);
  EXPECT_EQ(sa, "second");
  EXPECT_EQ(sb, "first");
}

TEST(Intrinsics, SourcesInOrder) {
  CameraConfig cam;
  cam.name = "cam0";
  std::string src;
  std::array<double, 9> K{1250, 0, 960, 0, 1251, 540, 0, 0, 1};
  auto c = initialIntrinsics(cam, 1920, 1080, &K, nullptr, &src);
  EXPECT_EQ(src, "camera_info");
  EXPECT_DOUBLE_EQ(c.fx, 1250);
  std::array<double, 9> zero{};
  cam.focal_length_mm = 3.6;
  cam.pixel_size_um = 3.0;
  c = initialIntrinsics(cam, 1920, 1080, &zero, nullptr, &src);
  EXPECT_EQ(src, "data sheet");
  EXPECT_NEAR(c.fx, 1200.0, 1e-9);
  cam.focal_length_mm = cam.pixel_size_um = 0;
  c = initialIntrinsics(cam, 1920, 1080, nullptr, nullptr, &src);
  EXPECT_NE(src.find("field of view"), std::string::npos);
  EXPECT_NEAR(c.fx, 960.0 / std::tan(30.0 * M_PI / 180.0), 1e-6);
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
