// Several board placements in the sim world (issue 10): loading `placements:`, switching the
// boards that stand, rendering several at once, and telling them apart by size in one image.
#include "rig_sim/renderer.h"
#include "turntable_calibration_core/detection.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include "build_paths.h"

using rig_sim::Renderer;
using rig_sim::SimWorld;

namespace {

std::string fileText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The default world plus a smaller 7x4 board of 40 mm squares beside the 9x6 one, both up.
SimWorld twoBoardsWorld() {
  std::string text = fileText(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  text += R"(
placements:
  - name: small
    inner_corners: [7, 4]
    square_size: 0.04
    T_base_board: {translation: [0.35, -0.08, 0.95], rpy_deg: [0, 10, 0]}
placements_up: [board0, small]
)";
  return SimWorld::loadString(text, "two_boards");
}

double maxError(const turntable_calibration::Detection& d, const std::vector<rig_sim::CornerProjection>& truth) {
  double mx = 0.0;
  for (size_t i = 0; i < d.corners.size(); ++i) mx = std::max(mx, (d.corners[i] - truth[d.ids[i]].uv).norm());
  return mx;
}

}  // namespace

TEST(SimPlacements, LoadsPlacementsBesideTheBoard) {
  const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world_placements.yaml"));
  ASSERT_EQ(w.placements().size(), 7u);
  EXPECT_EQ(w.upPlacementNames(), "near");
  EXPECT_EQ(w.placementIndex("far_left"), 5);
  EXPECT_EQ(w.placementIndex("nope"), -1);
  // Each placement's board centre is on the base +Z axis at its distance.
  for (const auto& [name, d] : std::vector<std::pair<std::string, double>>{{"near_right", 0.6}, {"far_left", 1.2}}) {
    const auto& b = w.placements()[w.placementIndex(name)].board;
    const Eigen::Vector3d c = b.T_base_board * Eigen::Vector3d(4 * 0.05, 2.5 * 0.05, 0.0);
    EXPECT_LT((c - Eigen::Vector3d(0, 0, d)).norm(), 1e-4) << name;
  }
  // The single-board file still loads as one placement, board0.
  const SimWorld one = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  ASSERT_EQ(one.placements().size(), 1u);
  EXPECT_EQ(one.placements()[0].name, "board0");
  EXPECT_EQ(&one.board(), &one.placements()[0].board);
}

TEST(SimPlacements, BadPlacementKeysAreNamed) {
  const std::string base = fileText(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  try {
    SimWorld::loadString(base + "\nplacements_up: [nowhere]\n", "w");
    FAIL() << "unknown placements_up accepted";
  } catch (const rig_sim::InvalidValueError& e) {
    EXPECT_NE(std::string(e.what()).find("placements_up[0]"), std::string::npos) << e.what();
  }
  try {
    SimWorld::loadString(base + "\nplacements:\n  - {name: board0, inner_corners: [7, 4], square_size: 0.04, "
                                "T_base_board: {translation: [0, 0, 1], rpy_deg: [0, 0, 0]}}\n", "w");
    FAIL() << "duplicate placement name accepted";
  } catch (const rig_sim::InvalidValueError& e) {
    EXPECT_NE(std::string(e.what()).find("duplicate placement name"), std::string::npos) << e.what();
  }
  SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world_placements.yaml"));
  EXPECT_THROW(w.setUpPlacements({"near", "moon"}), rig_sim::UnknownPlacementError);
  EXPECT_THROW(w.setUpPlacements({}), rig_sim::UnknownPlacementError);
  EXPECT_EQ(w.upPlacementNames(), "near");  // unchanged after a refused change
  w.setUpPlacements({"far", "mid"});
  EXPECT_EQ(w.upPlacementNames(), "far,mid");
}

TEST(SimPlacements, MovingTheBoardChangesTheFrame) {
  SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world_placements.yaml"));
  Renderer r(w, "cam0");
  r.setSensorEffects(false, false, false);
  const cv::Mat near = r.renderMono8(0.0, 0.0);
  r.setUpPlacements({"far"});
  const cv::Mat far = r.renderMono8(0.0, 0.0);
  EXPECT_GT(cv::norm(near, far, cv::NORM_L1) / near.total(), 5.0);
  // Detected corners follow the placement up.
  turntable_calibration::BoardSpec spec;
  const auto det = turntable_calibration::detectCheckerboard(far, spec);
  ASSERT_TRUE(det.found) << det.reason;
  EXPECT_LT(maxError(det, r.world().projectCorners(r.camera(), 0.0, 0.0, w.placementIndex("far"))), 0.3);
  EXPECT_EQ(r.world().upPlacementNames(), "far");
}

TEST(SimPlacements, TwoBoardsInOneViewAreToldApartBySize) {
  const SimWorld w = twoBoardsWorld();
  Renderer r(w, "cam0");
  const cv::Mat img = r.renderMono8(0.0, 0.0);
  // Both boards are in cam0's view.
  for (int p = 0; p < 2; ++p) {
    int in = 0;
    for (const auto& c : w.projectCorners(r.camera(), 0.0, 0.0, p)) in += c.in_image;
    ASSERT_EQ(in, w.placements()[p].board.numCorners()) << w.placements()[p].name;
  }
  turntable_calibration::BoardSpec big, small;
  small.cols = 7;
  small.rows = 4;
  small.square_size = 0.04;
  // Listed small first: detectBoards still searches the larger size first.
  const auto found = turntable_calibration::detectBoards(img, {small, big});
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[0].board, 1);  // the 9x6
  EXPECT_EQ(found[1].board, 0);  // the 7x4
  const int placement_of[2] = {1, 0};  // board index -> the world's placement (small, board0)
  for (const auto& f : found) {
    EXPECT_EQ(static_cast<int>(f.detection.corners.size()), (f.board == 0 ? small : big).numCorners());
    EXPECT_LT(maxError(f.detection, w.projectCorners(r.camera(), 0.0, 0.0, placement_of[f.board])), 0.3);
  }
  // Same sizes cannot be told apart.
  EXPECT_THROW(turntable_calibration::detectBoards(img, {big, big}), turntable_calibration::BoardSizeError);
}

TEST(SimPlacements, NearerBoardHidesTheOneBehind) {
  std::string text = fileText(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  text += R"(
placements:
  - name: front
    inner_corners: [7, 4]
    square_size: 0.02
    T_base_board: {translation: [-0.06, -0.03, 0.5], rpy_deg: [0, 0, 0]}
placements_up: [board0, front]
)";
  const SimWorld w = SimWorld::loadString(text, "occluded");
  Renderer r(w, "cam0");
  r.setSensorEffects(false, false, false);
  const cv::Mat e = r.renderIrradiance(0.0, 0.0);
  // The centre pixel of the front board's first black square is black although the big board
  // behind it may be white there.
  const auto& b = w.placements()[1].board;
  Eigen::Vector2d uv;
  ASSERT_TRUE(r.camera().intrinsics.project(
      w.T_camera_board(r.camera(), 0.0, 0.0, 1) * Eigen::Vector3d(0.5 * b.square_size, 0.5 * b.square_size, 0), &uv));
  EXPECT_NEAR(e.at<float>(static_cast<int>(std::lround(uv.y())), static_cast<int>(std::lround(uv.x()))), 0.0f, 1e-6);
  ASSERT_TRUE(r.camera().intrinsics.project(
      w.T_camera_board(r.camera(), 0.0, 0.0, 1) * Eigen::Vector3d(1.5 * b.square_size, 0.5 * b.square_size, 0), &uv));
  EXPECT_NEAR(e.at<float>(static_cast<int>(std::lround(uv.y())), static_cast<int>(std::lround(uv.x()))), 1.0f, 1e-6);
}
