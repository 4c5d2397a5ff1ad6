// Pairing, configuration and result files of the shared calibration library (no ROS master).
#include "turntable_calibration/calibration_config.h"
#include "turntable_calibration/calibration_session.h"
#include "turntable_calibration/joint_state_buffer.h"
#include "turntable_calibration/results_io.h"

#include <turntable_calibration_core/exceptions.h>

#include <camera_calibration_parsers/parse.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include <opencv2/imgproc.hpp>
#include <cstdio>
#include <fstream>
#include <unistd.h>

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

TEST(Pairing, TheNextMoveRightAfterTheExposureIsNotEvidence) {
  // Issue 21: still at (0.1, 0.2) until 1.03 s, then the next move starts (20°/s², velocity
  // reported); the image was exposed at 1.00 s for 10 ms. The old ±50 ms window took in the move.
  JointStateBuffer b;
  const double acc = 20.0 * M_PI / 180.0;
  for (int i = 0; i <= 200; ++i) {
    const double t = i * 0.01, m = std::max(0.0, t - 1.03);
    b.add(t, 0.1 + 0.5 * acc * m * m, 0.2, acc * m, 0.0);
  }
  const auto ok = b.pair(1.0, 0.01);
  ASSERT_TRUE(ok.ok) << ok.reason;
  EXPECT_DOUBLE_EQ(ok.outer, 0.1);
  // An exposure of 0.1 s reaches into the move: refused by the angles, and the reason says so.
  const auto blurred = b.pair(1.0, 0.1);
  EXPECT_FALSE(blurred.ok);
  EXPECT_TRUE(blurred.moving);
  EXPECT_EQ(blurred.refused_by, StandstillEvidence::kAngles);
  EXPECT_NE(blurred.reason.find("evidence: angles"), std::string::npos) << blurred.reason;
  // The default exposure comes from the options.
  PairingOptions o;
  o.exposure = 0.1;
  JointStateBuffer b2(o);
  for (int i = 0; i <= 200; ++i) {
    const double t = i * 0.01, m = std::max(0.0, t - 1.03);
    b2.add(t, 0.1 + 0.5 * acc * m * m, 0.2, acc * m, 0.0);
  }
  EXPECT_FALSE(b2.pair(1.0).ok);
  EXPECT_TRUE(b2.pair(1.0, 0.0).ok);
}

TEST(Pairing, DitheringVelocityAtStandstillIsNotMotion) {
  // A servo reporting ±0.2°/s of velocity dither while the encoders stand (well above max_velocity).
  JointStateBuffer b;
  const double dither = 0.2 * M_PI / 180.0;
  for (int i = 0; i <= 200; ++i) b.add(i * 0.01, 0.1, 0.2, (i % 2 ? 1 : -1) * dither, -(i % 2 ? 1 : -1) * dither);
  const auto ok = b.pair(1.0);
  EXPECT_TRUE(ok.ok) << ok.reason;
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

TEST(Config, PairingIsTheStandstillDefinition) {
  const std::string head = "board: {inner_corners: [9, 6], square_size: 0.05}\n";
  const std::string cams = "cameras:\n  - {name: cam0, image_topic: /cam0/image_raw, exposure_s: 0.02}\n"
                           "  - {name: cam1, image_topic: /cam1/image_raw}\n";
  const auto c = parseCalibrationConfig(head + cams + "pairing: {window: 0.2, encoder_noise_arcsec: 0.5, noise_sigmas: 6, "
                                        "max_velocity: 2.0e-3, min_samples: 4, exposure_s: 0.01}\n", "cfg.yaml");
  const double arcsec = M_PI / (180.0 * 3600.0);
  EXPECT_DOUBLE_EQ(c.pairing.standstill.before, 0.2);
  EXPECT_NEAR(c.pairing.standstill.encoder_noise, 0.5 * arcsec, 1e-15);
  EXPECT_DOUBLE_EQ(c.pairing.standstill.noise_sigmas, 6.0);
  EXPECT_DOUBLE_EQ(c.pairing.standstill.max_velocity, 2e-3);
  EXPECT_EQ(c.pairing.standstill.min_samples, 4);
  EXPECT_DOUBLE_EQ(c.pairing.exposure, 0.01);
  EXPECT_DOUBLE_EQ(c.cameras[0].exposure, 0.02);
  EXPECT_LT(c.cameras[1].exposure, 0.0);  // the pairing's default
  // The old key: a fixed band.
  const auto old = parseCalibrationConfig(head + cams + "pairing: {window: 0.05, max_spread_arcsec: 20.0}\n", "cfg.yaml");
  EXPECT_NEAR(old.pairing.standstill.threshold(0.0), 20.0 * arcsec, 1e-15);
  auto expectError = [&](const std::string& pairing, const std::string& key) {
    try {
      parseCalibrationConfig(head + cams + pairing, "cfg.yaml");
      FAIL() << "accepted: " << pairing;
    } catch (const FileFormatError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  expectError("pairing: {max_spread_arcsec: 20.0, encoder_noise_arcsec: 1.0}\n", "pairing.max_spread_arcsec");
  expectError("pairing: {exposure_s: -0.1}\n", "pairing.exposure_s");
  expectError("pairing: {noise_sigmas: -1}\n", "noise_sigmas");
  expectError("pairing: {min_samples: 0}\n", "pairing.min_samples");
}

TEST(Config, AResultFileIsRefusedAsTheSolverConfig) {
  // calibration.yaml as the solver writes it (results_io), and the control-field calibration's.
  const std::string result =
      "turntable_frame: turntable_platform\ncameras:\n  cam0:\n    image_width: 1920\n    image_height: 1080\n"
      "    camera_matrix: [1200, 0, 960, 0, 1200, 540, 0, 0, 1]\n    distortion_model: plumb_bob\n"
      "    distortion_coefficients: [0, 0, 0, 0, 0]\n    T_platform_camera: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n";
  for (const std::string& text : {result, result.substr(result.find("cameras:"))}) {
    try {
      parseCalibrationConfig(text, "out/calibration.yaml");
      FAIL() << "accepted a result file as the solver configuration";
    } catch (const FileFormatError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("out/calibration.yaml: this is a calibration result"), std::string::npos) << what;
      EXPECT_NE(what.find("not a solver configuration"), std::string::npos) << what;
      EXPECT_NE(what.find("config/solver.yaml"), std::string::npos) << what;
    }
  }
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

namespace {

// Draws a cols x rows board (black square at inner corner (0,0), board.h) of `sq` px squares with
// its first inner corner at (x0, y0), into a grey image.
void drawBoard(cv::Mat& img, int cols, int rows, double sq, double x0, double y0) {
  cv::rectangle(img, cv::Point2d(x0 - 1.6 * sq, y0 - 1.6 * sq), cv::Point2d(x0 + (cols + 0.6) * sq, y0 + (rows + 0.6) * sq),
                cv::Scalar(235), cv::FILLED);
  for (int r = -1; r < rows; ++r)
    for (int c = -1; c < cols; ++c)
      if (BoardSpec::isBlackSquare(r, c))
        cv::rectangle(img, cv::Point2d(x0 + c * sq, y0 + r * sq), cv::Point2d(x0 + (c + 1) * sq - 1, y0 + (r + 1) * sq - 1),
                      cv::Scalar(25), cv::FILLED);
}

}  // namespace

TEST(DetectionPool, BoardsOfDifferentSizesInOneImageBecomeTheirPlacements) {
  cv::Mat img(720, 1280, CV_8U, cv::Scalar(120));
  drawBoard(img, 9, 6, 50.0, 110.0, 150.0);
  drawBoard(img, 7, 4, 40.0, 820.0, 300.0);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.8);
  std::vector<PlacementSetup> placements(2);
  placements[0].name = "big";
  placements[1].name = "small";
  placements[1].board.cols = 7;
  placements[1].board.rows = 4;
  placements[1].board.square_size = 0.04;
  DetectionPool pool(placements, DetectionOptions(), 1);
  pool.submit(0, 10.0, "cam0@10", img);
  pool.waitIdle();
  auto recs = pool.takeResults();
  ASSERT_EQ(recs.size(), 2u);
  std::sort(recs.begin(), recs.end(), [](const DetectionRecord& a, const DetectionRecord& b) { return a.placement < b.placement; });
  EXPECT_EQ(recs[0].placement, 0);
  EXPECT_EQ(recs[0].corners.size(), 54u);
  EXPECT_EQ(recs[1].placement, 1);
  EXPECT_EQ(recs[1].corners.size(), 28u);
  EXPECT_NEAR(recs[0].corners[0].x(), 110.0 - 0.5, 1.0);
  EXPECT_NEAR(recs[1].corners[0].x(), 820.0 - 0.5, 1.0);
  // Paired and assigned to their placements.
  CalibrationConfig cfg = parseCalibrationConfig(R"(
board: {inner_corners: [9, 6], square_size: 0.05, name: big}
placements:
  - {name: small, inner_corners: [7, 4], square_size: 0.04}
cameras:
  - {name: cam0, image_topic: /cam0/image_raw}
)", "test");
  CalibrationSession session(cfg);
  for (int i = 0; i <= 200; ++i) session.joints().add(9.0 + 0.01 * i, 0.0, 0.0);
  for (const auto& r : recs) session.addDetection(r);
  const auto data = session.prepare();
  ASSERT_EQ(data.observations.size(), 2u);
  std::set<int> got{data.observations[0].placement, data.observations[1].placement};
  EXPECT_EQ(got, (std::set<int>{0, 1}));
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

// The keys a configuration needs besides its board(s): one camera and the turntable's joints.
const char* const kOneCameraRest = R"(
turntable: {joint_states_topic: /turntable/joint_states, outer_joint: turntable_outer, inner_joint: turntable_inner}
cameras:
  - {name: cam0, image_topic: /cam0/image_raw}
)";

TEST(Config, BoardTypesAndKalibrTargetFiles) {
  const std::string rest = kOneCameraRest;
  // A Kalibr target YAML given as is, relative to the configuration's folder.
  const std::string dir = ::testing::TempDir() + "board_types_" + std::to_string(::getpid());
  ASSERT_EQ(::system(("mkdir -p " + dir).c_str()), 0);
  {
    std::ofstream f(dir + "/april_6x6.yaml");
    f << "target_type: 'aprilgrid' #gridtype\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\ntagSpacing: 0.3\n";
  }
  const auto k = parseCalibrationConfig("board: {kalibr_target: april_6x6.yaml, name: grid}\n" + rest, dir + "/solver.yaml");
  EXPECT_EQ(k.placements[0].board.type, BoardType::kAprilGrid);
  EXPECT_EQ(k.placements[0].board.numCorners(), 144);
  EXPECT_EQ(k.placements[0].name, "grid");
  // A ChArUco placement beside the checkerboard.
  const auto c = parseCalibrationConfig(
      "board: {inner_corners: [9, 6], square_size: 0.05}\n"
      "placements:\n  - {name: near, type: charuco, squares: [23, 16], square_size: 0.05, marker_size: 0.0375, "
      "dictionary: DICT_5X5_1000}\n"
      "detection: {min_corners: 12, min_line_spread: 0.5}\n" + rest,
      "cfg.yaml");
  ASSERT_EQ(c.placements.size(), 2u);
  EXPECT_EQ(c.placements[1].board.type, BoardType::kCharuco);
  EXPECT_EQ(c.placements[1].board.cols, 22);
  EXPECT_EQ(c.detection.min_corners, 12);
  // Errors name the file and the key.
  try {
    parseCalibrationConfig("board: {kalibr_target: missing.yaml}\n" + rest, dir + "/solver.yaml");
    FAIL() << "a missing Kalibr target was accepted";
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.yaml"), std::string::npos) << e.what();
  }
  try {
    parseCalibrationConfig("board: {type: charuco, squares: [5, 4], square_size: 0.04, marker_size: 0.03, "
                           "dictionary: DICT_4X4}\n" + rest, "cfg.yaml");
    FAIL() << "an unknown dictionary was accepted";
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("cfg.yaml: board"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("unknown dictionary 'DICT_4X4'"), std::string::npos) << e.what();
  }
}

TEST(Config, MarkerBoardsSharingIdsAreRefusedNamingBoth) {
  const std::string rest = kOneCameraRest;
  const std::string near = "type: charuco, squares: [23, 16], square_size: 0.05, marker_size: 0.0375, "
                           "dictionary: DICT_5X5_1000";
  // Two ChArUco boards of one dictionary, both from id 0: refused at start, naming both placements.
  try {
    parseCalibrationConfig("board: {name: wall, type: charuco, squares: [12, 9], square_size: 0.06, marker_size: 0.045, "
                           "dictionary: DICT_5X5_1000}\nplacements:\n  - {name: near, " + near + "}\n" + rest,
                           "cfg.yaml");
    FAIL() << "two boards sharing marker ids were accepted";
  } catch (const FileFormatError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("cfg.yaml: placements[0]"), std::string::npos) << w;
    EXPECT_NE(w.find("'near'"), std::string::npos) << w;
    EXPECT_NE(w.find("'wall'"), std::string::npos) << w;
    EXPECT_NE(w.find("ids 0..183"), std::string::npos) << w;  // 23 x 16 squares: 184 markers
    EXPECT_NE(w.find("ids 0..53"), std::string::npos) << w;   // 12 x 9: 54 markers
  }
  // The same board moved (one print) is one board; a second board from id 184 on, another dictionary,
  // or a checkerboard beside it are told apart.
  EXPECT_NO_THROW(parseCalibrationConfig("board: {name: a, " + near + "}\nplacements:\n  - {name: b, " + near + "}\n" + rest,
                                         "cfg.yaml"));
  EXPECT_NO_THROW(parseCalibrationConfig("board: {name: a, " + near + "}\nplacements:\n  - {name: b, " + near +
                                             ", first_marker_id: 184}\n" + rest, "cfg.yaml"));
  EXPECT_NO_THROW(parseCalibrationConfig("board: {name: a, type: charuco, squares: [23, 16], square_size: 0.05, "
                                         "marker_size: 0.0375, dictionary: DICT_6X6_250}\nplacements:\n  - {name: b, " +
                                             near + "}\n" + rest, "cfg.yaml"));
  EXPECT_NO_THROW(parseCalibrationConfig("board: {inner_corners: [9, 6], square_size: 0.05}\nplacements:\n  - {name: b, " +
                                             near + "}\n" + rest, "cfg.yaml"));
  // Two AprilGrids (tag36h11 ids from 0) of different sizes.
  try {
    parseCalibrationConfig("board: {name: big, type: aprilgrid, tags: [6, 6], tag_size: 0.088, tag_spacing: 0.3}\n"
                           "placements:\n  - {name: small, type: aprilgrid, tags: [4, 3], tag_size: 0.04, tag_spacing: 0.3}\n" +
                               rest, "cfg.yaml");
    FAIL() << "two AprilGrids were accepted";
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("'small'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'big'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("(ids 0..11)"), std::string::npos) << e.what();  // 4 x 3 tags
  }
}
