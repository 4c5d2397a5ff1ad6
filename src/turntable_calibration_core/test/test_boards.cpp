// Board types (board.h): layouts against OpenCV's own ChArUco board (the oracle for ids), Kalibr's
// AprilGrid numbering, the board YAML reader and Kalibr target files, bad input; detection of a
// board OpenCV drew itself, whole and cut to a strip; AprilGrids of small and tilted tags.
#include "../bench/corner_accuracy.h"
#include "turntable_calibration_core/board.h"
#include "turntable_calibration_core/board_yaml.h"
#include "turntable_calibration_core/detection.h"
#include "turntable_calibration_core/visibility.h"

#include <gtest/gtest.h>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgproc.hpp>

using namespace turntable_calibration;

namespace {

BoardSpec boardFromYaml(const std::string& text) { return readBoard(yaml_keys::parse(text, "test.yaml")); }

std::string errorOf(const std::string& text) {
  try {
    boardFromYaml(text);
  } catch (const CalibrationError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Boards, CharucoLayoutIsOpenCVs) {
  for (const auto& [sx, sy] : {std::pair<int, int>{5, 4}, {5, 5}, {12, 9}, {6, 8}}) {
    const BoardSpec b = BoardSpec::charuco(sx, sy, 0.04, 0.03, "DICT_4X4_250");
    const auto cv_board = cv::aruco::CharucoBoard::create(sx, sy, 0.04f, 0.03f,
                                                          cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_250));
    ASSERT_EQ(b.numCorners(), static_cast<int>(cv_board->chessboardCorners.size()));
    for (int id = 0; id < b.numCorners(); ++id) {
      const cv::Point3f& p = cv_board->chessboardCorners[id];
      EXPECT_LT((b.cornerPosition(id) - Eigen::Vector3d(p.x, p.y, p.z)).norm(), 1e-6) << sx << "x" << sy << " id " << id;
    }
    const auto markers = b.markers();
    ASSERT_EQ(markers.size(), cv_board->ids.size());
    for (size_t k = 0; k < markers.size(); ++k) {
      EXPECT_EQ(markers[k].id, cv_board->ids[k]);
      for (int j = 0; j < 4; ++j) {
        const cv::Point3f& p = cv_board->objPoints[k][j];
        EXPECT_LT((markers[k].corners[j] - Eigen::Vector2d(p.x, p.y)).norm(), 1e-6) << "marker " << k << " corner " << j;
      }
    }
  }
}

TEST(Boards, CharucoLegacyLayoutDiffersOnlyForEvenRows) {
  const BoardSpec even = BoardSpec::charuco(5, 4, 0.04, 0.03, "DICT_4X4_50", CharucoLayout::kOpenCVLegacy);
  EXPECT_FALSE(even.charucoSquareIsBlack(0, 0));  // white top-left square: marker 0 there
  EXPECT_LT((even.markers()[0].corners[0] - Eigen::Vector2d(0.005, 0.005)).norm(), 1e-12);
  const BoardSpec odd = BoardSpec::charuco(5, 5, 0.04, 0.03, "DICT_4X4_50", CharucoLayout::kOpenCVLegacy);
  const BoardSpec odd_new = BoardSpec::charuco(5, 5, 0.04, 0.03, "DICT_4X4_50");
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 5; ++x) EXPECT_EQ(odd.charucoSquareIsBlack(x, y), odd_new.charucoSquareIsBlack(x, y));
}

TEST(Boards, AprilGridIdsAreKalibrs) {
  // Kalibr's 2x2 example: tag 0's corners are points 0, 1, 5, 4; tag 3's 10, 11, 15, 14.
  const BoardSpec b = BoardSpec::aprilgrid(2, 2, 0.1, 0.3);
  EXPECT_EQ(b.cols, 4);
  EXPECT_EQ(b.rows, 4);
  const auto m = b.markers();
  ASSERT_EQ(m.size(), 4u);
  auto sorted = [](std::array<int, 4> a) {
    std::sort(a.begin(), a.end());
    return a;
  };
  EXPECT_EQ(sorted(m[0].corner_ids), (std::array<int, 4>{0, 1, 4, 5}));
  EXPECT_EQ(sorted(m[3].corner_ids), (std::array<int, 4>{10, 11, 14, 15}));
  // Kalibr's point positions (y up), ours with y negated; every marker corner is its corner id's.
  for (int id = 0; id < b.numCorners(); ++id) {
    const int r = id / 4, c = id % 4;
    const double x = (c / 2) * 1.3 * 0.1 + (c % 2) * 0.1, y = (r / 2) * 1.3 * 0.1 + (r % 2) * 0.1;
    EXPECT_LT((b.cornerPosition(id) - Eigen::Vector3d(x, -y, 0)).norm(), 1e-12) << id;
  }
  for (const auto& t : m)
    for (int j = 0; j < 4; ++j) EXPECT_LT((b.cornerPosition(t.corner_ids[j]).head<2>() - t.corners[j]).norm(), 1e-12);
  // The print: tag 0 at the bottom-left, the gap crossings black, the gaps beside tags white.
  BoardPattern p(b);
  EXPECT_TRUE(p.isBlack(0.005, -0.005));    // tag 0's border, next to its bottom-left corner
  EXPECT_TRUE(p.isBlack(-0.01, 0.01));      // the square in the gap crossing below-left of it
  EXPECT_FALSE(p.isBlack(-0.01, -0.05));    // the gap left of tag 0
  EXPECT_FALSE(p.isBlack(0.05, 0.01));      // the gap below tag 0
}

TEST(Boards, YamlTypesAndKalibrTargets) {
  const BoardSpec c = boardFromYaml(
      "{type: charuco, squares: [12, 9], square_size: 0.06, marker_size: 0.045, dictionary: DICT_5X5_1000, "
      "layout: opencv_legacy, first_marker_id: 100}");
  EXPECT_EQ(c.type, BoardType::kCharuco);
  EXPECT_EQ(c.cols, 11);
  EXPECT_EQ(c.rows, 8);
  EXPECT_EQ(c.layout, CharucoLayout::kOpenCVLegacy);
  EXPECT_EQ(c.markers().front().id, 100);
  // Kalibr's aprilgrid.yaml, as its wiki gives it.
  const BoardSpec a = boardFromYaml(
      "target_type: 'aprilgrid' #gridtype\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\ntagSpacing: 0.3\n");
  EXPECT_EQ(a.type, BoardType::kAprilGrid);
  EXPECT_EQ(a.numCorners(), 144);
  EXPECT_DOUBLE_EQ(a.square_size, 0.088);
  EXPECT_DOUBLE_EQ(a.tag_spacing, 0.3);
  const BoardSpec k = boardFromYaml(
      "target_type: 'checkerboard'\ntargetCols: 6\ntargetRows: 7\nrowSpacingMeters: 0.06\ncolSpacingMeters: 0.06\n");
  EXPECT_EQ(k.type, BoardType::kCheckerboard);
  EXPECT_EQ(k.cols, 6);
  EXPECT_EQ(k.rows, 7);
  EXPECT_EQ(boardFromYaml("{inner_corners: [9, 6], square_size: 0.05}").cols, 9);  // the original keys
}

TEST(Boards, BadBoardsAreRefusedInWords) {
  EXPECT_NE(errorOf("{type: charuco, squares: [5, 4], square_size: 0.04, marker_size: 0.03, dictionary: DICT_9X9_50}")
                .find("unknown dictionary 'DICT_9X9_50'"),
            std::string::npos);
  EXPECT_NE(errorOf("{type: charuco, squares: [12, 9], square_size: 0.04, marker_size: 0.03, dictionary: DICT_4X4_50}")
                .find("do not fit in DICT_4X4_50"),
            std::string::npos);
  EXPECT_NE(errorOf("{type: charuco, squares: [5, 4], square_size: 0.04, marker_size: 0.05, dictionary: DICT_4X4_50}")
                .find("marker_size"),
            std::string::npos);
  EXPECT_NE(errorOf("{type: charuco, squares: [5, 4], square_size: 0.04, marker_size: 0.03, dictionary: DICT_4X4_50, "
                    "layout: opencv_4_9}")
                .find("test.yaml: layout: must be opencv or opencv_legacy"),
            std::string::npos);
  EXPECT_NE(errorOf("{type: circles}").find("test.yaml: type: unknown board type 'circles'"), std::string::npos);
  EXPECT_NE(errorOf("target_type: circlegrid\ntargetCols: 6\ntargetRows: 7\n").find("target_type 'circlegrid'"),
            std::string::npos);
  EXPECT_NE(errorOf("target_type: checkerboard\ntargetCols: 6\ntargetRows: 7\nrowSpacingMeters: 0.06\ncolSpacingMeters: 0.05\n")
                .find("non-square"),
            std::string::npos);
  EXPECT_NE(errorOf("target_type: aprilgrid\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\n").find("tagSpacing"),
            std::string::npos);
  EXPECT_NE(errorOf("{type: aprilgrid, tags: [30, 30], tag_size: 0.02, tag_spacing: 0.3}").find("587"), std::string::npos);
}

TEST(Boards, DetectsTheBoardOpenCVDraws) {
  // OpenCV's own drawing of a 7x5 board (100 px squares): every corner found with OpenCV's id at
  // its place (the corner between pixels 99 and 100 is at 99.5 with pixel centres at integers).
  const BoardSpec b = BoardSpec::charuco(7, 5, 0.04, 0.03, "DICT_4X4_50");
  const auto cv_board = cv::aruco::CharucoBoard::create(7, 5, 0.04f, 0.03f,
                                                        cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50));
  cv::Mat drawn, img;
  cv_board->draw(cv::Size(700, 500), drawn, 0, 1);
  cv::copyMakeBorder(drawn, img, 60, 60, 60, 60, cv::BORDER_CONSTANT, cv::Scalar(255));
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.8);
  const Detection det = detectBoard(img, b);
  ASSERT_TRUE(det.found) << det.reason;
  ASSERT_EQ(static_cast<int>(det.ids.size()), b.numCorners());
  double worst = 0.0;
  for (size_t i = 0; i < det.ids.size(); ++i) {
    const Eigen::Vector3d P = b.cornerPosition(det.ids[i]);
    const Eigen::Vector2d expected(60 + P.x() / 0.04 * 100 - 0.5, 60 + P.y() / 0.04 * 100 - 0.5);
    worst = std::max(worst, (det.corners[i] - expected).norm());
  }
  EXPECT_LT(worst, 0.05);
  // Cut to a strip one corner row high: enough corners, but on one line.
  const cv::Mat strip = img(cv::Rect(0, 60, img.cols, 125)).clone();  // corner row 0 and the row-0 markers
  cv::Mat padded;
  cv::copyMakeBorder(strip, padded, 100, 100, 0, 0, cv::BORDER_CONSTANT, cv::Scalar(128));
  DetectionOptions o;
  o.min_corners = 4;
  const Detection line = detectBoard(padded, b, o);
  EXPECT_FALSE(line.found);
  EXPECT_NE(line.reason.find("near one line"), std::string::npos) << line.reason;
  // Too few corners for the configured minimum.
  o.min_corners = 1000;
  const Detection few = detectBoard(img, b, o);
  EXPECT_FALSE(few.found);
  EXPECT_NE(few.reason.find("detection.min_corners"), std::string::npos) << few.reason;
}

TEST(Boards, VisibilityTakesPartialViewsOfBoardsWithIds) {
  // A board larger than the view, 0.5 m in front of a 1920x1080 camera: the checkerboard is
  // not a view (its detector needs it whole), the ChArUco board of the same size is.
  CameraIntrinsics K;
  K.width = 1920;
  K.height = 1080;
  K.fx = K.fy = 1250;
  K.cx = 959.5;
  K.cy = 539.5;
  const BoardSpec charuco = BoardSpec::charuco(23, 16, 0.05, 0.0375, "DICT_5X5_1000");
  BoardSpec checker;
  checker.cols = 22;
  checker.rows = 15;
  checker.square_size = 0.05;
  for (const BoardSpec& b : {charuco, checker}) {
    Eigen::Isometry3d T_C_W = Eigen::Isometry3d::Identity();
    T_C_W.translation() = Eigen::Vector3d(0, 0, 0.5) - boardCentre(b);
    const BoardView v = boardView(K, b, T_C_W, VisibilityOptions());
    EXPECT_EQ(v.visible, b.partialViews()) << b.describe() << ": " << v.reason;
    EXPECT_GT(v.num_outside, 0);
  }
  EXPECT_LT((boardCentre(charuco) - Eigen::Vector3d(0.575, 0.4, 0)).norm(), 1e-12);
}

TEST(Boards, AprilGridSmallAndTiltedTagsGiveNoWrongCorners) {
  // benchmark_core's renders (its oracle renderer and seeds) where the AprilGrid detection used
  // to go wrong: tags of ~47 px at 1.6 m (refused, or corners a tag bit off) and up to 50° of
  // tilt (corners up to 7 px off). Now: most corners found, none off.
  using namespace turntable_calibration::bench;
  const OracleCamera cam;
  const OracleRenderer renderer(cam);
  const BoardSpec board = BoardSpec::aprilgrid(6, 6, 0.06, 0.3);
  for (const auto& [name, distance, tilt, frame] :
       {std::tuple<const char*, double, double, int>{"far", 1.6, 15.0, 0}, {"tilted", 0.9, 50.0, 1}}) {
    RenderVariant v;
    v.distance = distance;
    v.tilt_deg = tilt;
    std::mt19937 rng(4321);
    cv::Mat img;
    std::vector<Eigen::Vector2d> truth;
    for (int f = 0; f <= frame; ++f) {
      cv::Vec3d rvec, tvec;
      renderer.randomPose(board, v, rng, &rvec, &tvec);
      img = renderer.render(board, rvec, tvec, v, rng, &truth);
    }
    const Detection d = detectBoard(img, board);
    ASSERT_TRUE(d.found) << name << ": " << d.reason;
    EXPECT_GE(d.ids.size(), 100u) << name;
    double worst = 0.0;
    for (size_t i = 0; i < d.ids.size(); ++i) worst = std::max(worst, (d.corners[i] - truth.at(d.ids[i])).norm());
    EXPECT_LT(worst, 0.15) << name << ": a corner " << worst << " px from the truth";
  }
}
