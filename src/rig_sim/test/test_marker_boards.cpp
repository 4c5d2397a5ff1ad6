// ChArUco boards and AprilGrids rendered through the true lens and detected by the core
// (detectMarkerBoard): corner ids and positions against the sim truth, whole views, partial
// views that overfill the image, and bad input (mirrored print, wrong dictionary, wrong size).
#include "rig_sim/renderer.h"
#include "turntable_calibration_core/detection.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <tuple>
#include "build_paths.h"

using rig_sim::Renderer;
using rig_sim::SimWorld;
namespace tc = turntable_calibration;

namespace {

// The default sim world with its board replaced by `board_yaml`, centred `distance` m in front
// of the turntable (SimWorld::withBoard).
SimWorld worldWith(const std::string& board_yaml, double distance, double width, double height) {
  return SimWorld::withBoard(rig_sim::build_paths::sourceConfig("sim_world.yaml"), board_yaml, distance, width, height,
                             "test world");
}

struct Errors {
  double rms = 0.0, max = 0.0;
  int n = 0;
};

// Detected corners against the true projections of the same ids.
Errors against(const SimWorld& w, const tc::Detection& det) {
  const auto& cam = w.camera("cam0");
  const auto truth = w.projectCorners(cam, 0.0, 0.0);
  Errors e;
  double sum = 0.0;
  for (size_t i = 0; i < det.ids.size(); ++i) {
    const double d = (det.corners[i] - truth.at(det.ids[i]).uv).norm();
    sum += d * d;
    e.max = std::max(e.max, d);
    ++e.n;
  }
  e.rms = e.n ? std::sqrt(sum / e.n) : 0.0;
  return e;
}

std::string reasons(const tc::Detection& d) {
  std::string s = d.reason;
  for (const auto& w : d.warnings) s += " | " + w;
  return s;
}

const char* kCharuco = "{type: charuco, squares: [12, 9], square_size: 0.05, marker_size: 0.0375, dictionary: DICT_5X5_1000}";
const char* kAprilGrid = "{type: aprilgrid, tags: [6, 5], tag_size: 0.07, tag_spacing: 0.3}";

}  // namespace

TEST(MarkerBoards, CharucoWholeViewMatchesTheTruth) {
  const SimWorld w = worldWith(kCharuco, 0.9, 0.6, 0.45);
  Renderer r(w, "cam0");
  const cv::Mat img = r.renderMono8(0.0, 0.0);
  const auto t0 = std::chrono::steady_clock::now();
  const tc::Detection det = tc::detectBoard(img, w.board().core());
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%s: detection %.0f ms\n", w.board().describe().c_str(), ms);
  ASSERT_TRUE(det.found) << reasons(det);
  EXPECT_EQ(det.markers, 54);
  EXPECT_EQ(static_cast<int>(det.ids.size()), w.board().numCorners()) << reasons(det);
  const Errors e = against(w, det);
  std::printf("charuco whole view: %d corners, RMS %.4f px, max %.4f px\n", e.n, e.rms, e.max);
  EXPECT_LT(e.rms, 0.03);
  EXPECT_LT(e.max, 0.1);
}

TEST(MarkerBoards, AprilGridWholeViewMatchesTheTruth) {
  const SimWorld w = worldWith(kAprilGrid, 0.9, 6 * 1.3 * 0.07, -5 * 1.3 * 0.07);
  Renderer r(w, "cam0");
  const cv::Mat img = r.renderMono8(0.0, 0.0);
  const auto t0 = std::chrono::steady_clock::now();
  const tc::Detection det = tc::detectBoard(img, w.board().core());
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%s: detection %.0f ms\n", w.board().describe().c_str(), ms);
  ASSERT_TRUE(det.found) << reasons(det);
  EXPECT_EQ(det.markers, 30);
  EXPECT_EQ(static_cast<int>(det.ids.size()), w.board().numCorners()) << reasons(det);
  const Errors e = against(w, det);
  std::printf("aprilgrid whole view: %d corners, RMS %.4f px, max %.4f px\n", e.n, e.rms, e.max);
  EXPECT_LT(e.rms, 0.03);
  EXPECT_LT(e.max, 0.1);
}

TEST(MarkerBoards, OverfilledCharucoReachesTheImageCorners) {
  // An A0-size board (1.15 x 0.8 m) 0.5 m away: it overfills the 1920x1080 view.
  const char* a0 = "{type: charuco, squares: [23, 16], square_size: 0.05, marker_size: 0.0375, dictionary: DICT_5X5_1000}";
  const SimWorld w = worldWith(a0, 0.5, 1.15, 0.8);
  Renderer r(w, "cam0");
  const cv::Mat img = r.renderMono8(0.0, 0.0);
  const auto t0 = std::chrono::steady_clock::now();
  const tc::Detection det = tc::detectBoard(img, w.board().core());
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%s: detection %.0f ms\n", w.board().describe().c_str(), ms);
  ASSERT_TRUE(det.found) << reasons(det);
  EXPECT_LT(static_cast<int>(det.ids.size()), w.board().numCorners());  // a partial view
  const Errors e = against(w, det);
  // A corner within 1.5 squares (at the image centre's scale, 1.5 x 125 px) of every image corner.
  const std::vector<Eigen::Vector2d> ic = {{0, 0}, {1919, 0}, {0, 1079}, {1919, 1079}};
  for (const auto& c : ic) {
    double best = 1e9;
    for (const auto& p : det.corners) best = std::min(best, (p - c).norm());
    EXPECT_LT(best, 1.5 * 0.05 * 1254.3 / 0.5) << "no corner near image corner " << c.transpose();
  }
  // Of the true corners in the image (20 px inside its border), the share detected.
  int inside = 0;
  for (const auto& p : w.projectCorners(w.camera("cam0"), 0.0, 0.0))
    inside += p.in_image && p.uv.x() > 20 && p.uv.y() > 20 && p.uv.x() < 1899 && p.uv.y() < 1059;
  for (const auto& wmsg : det.warnings) std::printf("  (%s)\n", wmsg.c_str());
  std::printf("charuco overfilled view: %d corners of %d in the image, RMS %.4f px, max %.4f px\n", e.n, inside, e.rms, e.max);
  EXPECT_GE(e.n, 0.95 * inside);
  EXPECT_LT(e.rms, 0.04);
  EXPECT_LT(e.max, 0.2);
}

// The lens bends the board's lines over a corner's fit window; a marker board's corners take each
// line's curvature from their neighbours on it, as a checkerboard's do. Noise-free overfilled
// views (the corners out to the image corners, where the distortion is strongest): the mean error
// of the corners beyond 500 px from the centre along the radius. With straight edges it was
// -0.0023 px (ChArUco) and -0.0024 px (AprilGrid), a pull towards the centre in every frame alike;
// now -0.0002 and -0.0001 px.
TEST(MarkerBoards, EdgeModelFollowsLinesBentByTheLens) {
  const char* a0 = "{type: charuco, squares: [23, 16], square_size: 0.05, marker_size: 0.0375, dictionary: DICT_5X5_1000}";
  const char* grid = "{type: aprilgrid, tags: [13, 9], tag_size: 0.07, tag_spacing: 0.3}";  // 1.18 x 0.82 m
  for (const auto& [yaml, width, height] : {std::tuple<const char*, double, double>{a0, 1.15, 0.8},
                                            std::tuple<const char*, double, double>{grid, 1.18, -0.82}}) {
    const SimWorld w = worldWith(yaml, 0.5, width, height);
    Renderer r(w, "cam0");
    r.setSensorEffects(true, true, false);
    const tc::Detection det = tc::detectBoard(r.renderMono8(0.0, 0.0), w.board().core());
    ASSERT_TRUE(det.found) << reasons(det);
    const auto truth = w.projectCorners(w.camera("cam0"), 0.0, 0.0);
    const Eigen::Vector2d centre(w.camera("cam0").intrinsics.cx, w.camera("cam0").intrinsics.cy);
    double radial = 0.0;
    int n = 0;
    for (size_t k = 0; k < det.ids.size(); ++k) {
      const Eigen::Vector2d t = truth[det.ids[k]].uv;
      if ((t - centre).norm() < 500.0) continue;
      radial += (det.corners[k] - t).dot((t - centre).normalized());
      ++n;
    }
    ASSERT_GT(n, 50);
    std::printf("%s: mean radial error of %d corners beyond 500 px: %+.4f px\n", w.board().describe().c_str(), n,
                radial / n);
    EXPECT_LT(std::abs(radial / n), 0.0008) << w.board().describe();
  }
}

TEST(MarkerBoards, PartialAprilGridKeepsKalibrIds) {
  // The grid shifted so that only part of it is in view.
  const SimWorld w = worldWith(kAprilGrid, 0.5, 0.1, -0.1);
  Renderer r(w, "cam0");
  const cv::Mat img = r.renderMono8(0.0, 0.0);
  const auto t0 = std::chrono::steady_clock::now();
  const tc::Detection det = tc::detectBoard(img, w.board().core());
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%s: detection %.0f ms\n", w.board().describe().c_str(), ms);
  ASSERT_TRUE(det.found) << reasons(det);
  EXPECT_LT(static_cast<int>(det.ids.size()), w.board().numCorners());
  const Errors e = against(w, det);
  std::printf("aprilgrid partial view: %d corners, RMS %.4f px, max %.4f px\n", e.n, e.rms, e.max);
  EXPECT_LT(e.rms, 0.04);
  EXPECT_LT(e.max, 0.2);
}

TEST(MarkerBoards, MirroredPrintIsRefusedInWords) {
  const SimWorld w = worldWith(kCharuco, 0.9, 0.6, 0.45);
  Renderer r(w, "cam0");
  cv::Mat img = r.renderMono8(0.0, 0.0), mirrored;
  cv::flip(img, mirrored, 1);
  const tc::Detection det = tc::detectBoard(mirrored, w.board().core());
  EXPECT_FALSE(det.found);
  EXPECT_NE(det.reason.find("MIRRORED"), std::string::npos) << det.reason;
  EXPECT_TRUE(det.ids.empty());
}

TEST(MarkerBoards, WrongDictionaryIsNamed) {
  const SimWorld w = worldWith(kCharuco, 0.9, 0.6, 0.45);
  Renderer r(w, "cam0");
  const cv::Mat img = r.renderMono8(0.0, 0.0);
  tc::BoardSpec wrong = w.board().core();
  wrong.dictionary = "DICT_4X4_1000";
  const tc::Detection det = tc::detectBoard(img, wrong);
  EXPECT_FALSE(det.found);
  EXPECT_NE(det.reason.find("DICT_5X5"), std::string::npos) << det.reason;
}

TEST(MarkerBoards, WrongSizeUsesNothingWrongly) {
  const SimWorld w = worldWith(kCharuco, 0.9, 0.6, 0.45);
  Renderer r(w, "cam0");
  const cv::Mat img = r.renderMono8(0.0, 0.0);
  // Configured with 10 instead of 12 squares along x: the marker ids land on other squares.
  tc::BoardSpec wrong = tc::BoardSpec::charuco(10, 9, 0.05, 0.0375, "DICT_5X5_1000");
  const tc::Detection det = tc::detectBoard(img, wrong);
  EXPECT_FALSE(det.found) << det.ids.size() << " corners used";
  EXPECT_NE(det.reason.find("layout"), std::string::npos) << reasons(det);
  // Configured smaller (fewer rows): the extra ids are named, the corners that are used are right.
  tc::BoardSpec smaller = tc::BoardSpec::charuco(12, 6, 0.05, 0.0375, "DICT_5X5_1000");
  const tc::Detection part = tc::detectBoard(img, smaller);
  ASSERT_FALSE(part.warnings.empty());
  if (part.found) {
    const Errors e = against(w, part);
    EXPECT_LT(e.max, 0.2);
  }
}

// The renderer's shortcuts for marker boards (a pixel or blur bin inside a box of print cells of
// one colour takes it unsampled; a cell found from a bucket grid; runs of tiles blurred as one
// window) against the renderer without them (Renderer::setExhaustiveSampling, the oracle: the
// renderer as it was): the same frames, noise and all, for an A0 ChArUco filling the view and a
// whole AprilGrid on the background. On a 640 x 400 crop of cam0 (the oracle takes ~10 s for a
// full ChArUco frame).
TEST(MarkerBoards, ShortcutsRenderTheSameFrames) {
  struct Case {
    const char* name;
    std::string board;
    double distance, width, height;
  };
  const std::vector<Case> cases = {
      {"charuco A0", "{type: charuco, squares: [23, 16], square_size: 0.05, marker_size: 0.0375, dictionary: DICT_5X5_1000}",
       0.5, 1.15, 0.8},
      {"aprilgrid", kAprilGrid, 0.9, 6 * 1.3 * 0.07, -5 * 1.3 * 0.07},
  };
  for (const auto& c : cases) {
    // worldWith's world with cam0 cut to its central 640 x 400 pixels.
    std::ifstream in(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
    std::stringstream ss;
    ss << in.rdbuf();
    YAML::Node root = YAML::Load(ss.str());
    YAML::Node cam = root["cameras"][0];
    cam["width"] = 640;
    cam["height"] = 400;
    cam["cx"] = cam["cx"].as<double>() - 640.0;
    cam["cy"] = cam["cy"].as<double>() - 340.0;
    YAML::Node board = YAML::Load(c.board);
    board["margin"] = 0.03;
    YAML::Node pose;
    pose["translation"] = std::vector<double>{-0.5 * c.width, -0.5 * c.height, c.distance};
    pose["rpy_deg"] = std::vector<double>{1.0, -1.5, 0.5};
    board["T_base_board"] = pose;
    root["board"] = board;
    YAML::Emitter e;
    e << root;
    const SimWorld w = SimWorld::loadString(e.c_str(), "cropped test world");
    Renderer r(w, "cam0");
    r.setNoiseSeed(7);
    const cv::Mat fast = r.renderMono8(0.0, 0.0);
    const cv::Mat fast_irr = r.renderIrradiance(0.0, 0.0);
    r.setExhaustiveSampling(true);
    r.setNoiseSeed(7);
    const cv::Mat oracle = r.renderMono8(0.0, 0.0);
    const cv::Mat oracle_irr = r.renderIrradiance(0.0, 0.0);
    const double grey = cv::norm(fast, oracle, cv::NORM_INF), irr = cv::norm(fast_irr, oracle_irr, cv::NORM_INF);
    // Grey-level steps between board cells in the frame: the comparison is not of flat images.
    cv::Mat dx;
    cv::Sobel(fast, dx, CV_32F, 1, 0);
    const int steps = cv::countNonZero(cv::abs(dx) > 200.0);
    std::printf("%s: max |shortcuts - oracle| %.0f grey levels, irradiance %.3g; %d edge pixels\n", c.name, grey, irr,
                steps);
    EXPECT_GT(steps, 2000) << c.name;
    EXPECT_EQ(grey, 0.0) << c.name;
    EXPECT_EQ(irr, 0.0) << c.name;
  }
}
