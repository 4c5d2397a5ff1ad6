// Checkerboard detection on drawn boards and on real photographs, and an intrinsic-only
// calibration of the OpenCV sample images against OpenCV's reference.
#include "../bench/corner_accuracy.h"
#include "../src/detection_internal.h"
#include "turntable_calibration_core/calibration.h"
#include "turntable_calibration_core/detection.h"
#include "turntable_calibration_core/exceptions.h"

#include <gtest/gtest.h>
#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>

using namespace turntable_calibration;

namespace {

const std::string kData = std::string(TEST_DATA_DIR) + "/opencv-samples/";

// Draws a board (cols x rows inner corners, black square at corner (0,0) per board.h) seen
// through homography H (board units of one square → pixels), ss x ss supersampled.
cv::Mat drawBoard(int cols, int rows, const cv::Matx33d& H, cv::Size size, std::vector<cv::Point2d>* truth,
                  int ss = 4) {
  const cv::Matx33d Hi = H.inv();
  cv::Mat img(size, CV_8U);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      int acc = 0;
      for (int sy = 0; sy < ss; ++sy)
        for (int sx = 0; sx < ss; ++sx) {
          const cv::Vec3d p = Hi * cv::Vec3d(x - 0.5 + (sx + 0.5) / ss, y - 0.5 + (sy + 0.5) / ss, 1.0);
          const double bx = p[0] / p[2], by = p[1] / p[2];
          int v = 128;  // background
          if (bx > -1.6 && bx < cols + 0.6 && by > -1.6 && by < rows + 0.6) v = 235;  // white margin
          if (bx > -1 && bx < cols && by > -1 && by < rows) {
            const int c = static_cast<int>(std::floor(bx)), r = static_cast<int>(std::floor(by));
            v = BoardSpec::isBlackSquare(r, c) ? 25 : 235;
          }
          acc += v;
        }
      img.at<uchar>(y, x) = static_cast<uchar>((acc + ss * ss / 2) / (ss * ss));
    }
  if (truth) {
    truth->clear();
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const cv::Vec3d p = H * cv::Vec3d(c, r, 1.0);
        truth->emplace_back(p[0] / p[2], p[1] / p[2]);
      }
  }
  return img;
}

cv::Matx33d viewHomography() {
  // A mildly perspective view of the board, ~40 px squares.
  return cv::Matx33d(40.0, 4.0, 140.0, -3.0, 41.0, 120.0, 0.00004, 0.00012, 1.0);
}

}  // namespace

TEST(Detection, FindsOrderedSubpixelCorners) {
  BoardSpec board;
  std::vector<cv::Point2d> truth;
  const cv::Mat img = drawBoard(9, 6, viewHomography(), cv::Size(640, 480), &truth);
  const auto det = detectCheckerboard(img, board);
  ASSERT_TRUE(det.found) << det.reason;
  ASSERT_EQ(det.corners.size(), 54u);
  double s2 = 0.0;
  for (int i = 0; i < 54; ++i) s2 += (det.corners[i] - Eigen::Vector2d(truth[i].x, truth[i].y)).squaredNorm();
  EXPECT_LT(std::sqrt(s2 / 54), 0.1);
}

namespace {

// A drawn board (8x8 supersampled) through Gaussian blur, then Gaussian noise (seeded).
cv::Mat blurredNoisyBoard(double blur, double noise, unsigned seed, std::vector<cv::Point2d>* truth) {
  cv::Mat img = drawBoard(9, 6, viewHomography(), cv::Size(640, 480), truth, 8);
  cv::Mat f;
  img.convertTo(f, CV_32F);
  cv::GaussianBlur(f, f, cv::Size(0, 0), blur);
  cv::Mat n(f.size(), CV_32F);
  cv::theRNG().state = seed;
  cv::randn(n, 0.0, noise);
  f += n;
  f.convertTo(img, CV_8U);
  return img;
}

struct CornerErrors {
  double rms = 0.0;        // px, |found − true|
  double z_rms = 0.0;      // error per coordinate / reported sigma
  double mean_sigma = 0.0;
};

CornerErrors cornerErrors(const Detection& det, const std::vector<cv::Point2d>& truth) {
  CornerErrors e;
  double s2 = 0.0, z2 = 0.0;
  for (size_t i = 0; i < det.corners.size(); ++i) {
    const Eigen::Vector2d d = det.corners[i] - Eigen::Vector2d(truth[i].x, truth[i].y);
    s2 += d.squaredNorm();
    if (i < det.corner_sigmas.size()) {
      z2 += d.squaredNorm() / (det.corner_sigmas[i] * det.corner_sigmas[i]);
      e.mean_sigma += det.corner_sigmas[i] / det.corner_sigmas.size();
    }
  }
  e.rms = std::sqrt(s2 / det.corners.size());
  e.z_rms = std::sqrt(z2 / (2.0 * det.corners.size()));
  return e;
}

}  // namespace

TEST(Detection, EdgeModelCornersAreAccurateAndTheirSigmasHonest) {
  // Over several noise draws: the edge-model fit is well inside 0.03 px of the truth and beats
  // cornerSubPix alone; its per-corner sigmas match the actual errors (error/sigma RMS ~1) and
  // grow with blur, so a blurred view is weighted less.
  BoardSpec board;
  DetectionOptions subpix;
  subpix.refinement = CornerRefinement::kCornerSubPix;
  double rms_fit = 0, rms_subpix = 0, z = 0, sigma_sharp = 0, sigma_blurred = 0;
  const int draws = 4;
  for (int k = 0; k < draws; ++k) {
    std::vector<cv::Point2d> truth;
    const cv::Mat img = blurredNoisyBoard(0.8, 2.0, 100 + k, &truth);
    const Detection fit = detectCheckerboard(img, board);
    const Detection sp = detectCheckerboard(img, board, subpix);
    ASSERT_TRUE(fit.found && sp.found) << fit.reason << sp.reason;
    ASSERT_EQ(fit.corner_sigmas.size(), fit.corners.size());
    EXPECT_EQ(fit.refinement_failures, 0);
    EXPECT_TRUE(sp.corner_sigmas.empty());
    const CornerErrors ef = cornerErrors(fit, truth), es = cornerErrors(sp, truth);
    rms_fit += ef.rms / draws;
    rms_subpix += es.rms / draws;
    z += ef.z_rms / draws;
    sigma_sharp += ef.mean_sigma / draws;
    const Detection blurred = detectCheckerboard(blurredNoisyBoard(2.0, 2.0, 200 + k, nullptr), board);
    ASSERT_TRUE(blurred.found) << blurred.reason;
    sigma_blurred += cornerErrors(blurred, truth).mean_sigma / draws;
  }
  std::cout << "edge model " << rms_fit << " px (error/sigma " << z << ", sigma " << sigma_sharp << " px; blurred "
            << sigma_blurred << " px), cornerSubPix " << rms_subpix << " px\n";
  EXPECT_LT(rms_fit, 0.03);
  EXPECT_LT(rms_fit, 0.7 * rms_subpix);
  EXPECT_GT(z, 0.6);
  EXPECT_LT(z, 1.6);
  EXPECT_GT(sigma_blurred, 1.2 * sigma_sharp);
}

TEST(Detection, RotatedViewKeepsTheIds) {
  // Turned by 180°, the same physical corner keeps its id (colour convention of board.h).
  BoardSpec board;
  std::vector<cv::Point2d> truth;
  const cv::Mat img = drawBoard(9, 6, viewHomography(), cv::Size(640, 480), &truth);
  cv::Mat rot;
  cv::rotate(img, rot, cv::ROTATE_180);
  const auto det = detectCheckerboard(rot, board);
  ASSERT_TRUE(det.found) << det.reason;
  for (int i = 0; i < 54; ++i) {
    const Eigen::Vector2d expected(639.0 - truth[i].x, 479.0 - truth[i].y);
    EXPECT_LT((det.corners[i] - expected).norm(), 0.2) << "corner " << i;
  }
  // A mirrored image (seen from behind) is ordered so the board's face points at the camera.
  cv::Mat flipped;
  cv::flip(img, flipped, 1);
  const auto detf = detectCheckerboard(flipped, board);
  ASSERT_TRUE(detf.found) << detf.reason;
  const Eigen::Vector2d ex = detf.corners[8] - detf.corners[0], ey = detf.corners[45] - detf.corners[0];
  EXPECT_GT(ex.x() * ey.y() - ex.y() * ey.x(), 0.0);
}

TEST(Detection, RefusesABoardOfAnotherSize) {
  std::vector<cv::Point2d> truth;
  const cv::Mat img = drawBoard(11, 8, cv::Matx33d(32.0, 2.0, 110.0, -2.0, 33.0, 100.0, 0.0, 0.0001, 1.0),
                                cv::Size(640, 480), &truth);
  BoardSpec nine_by_six;
  const auto det = detectCheckerboard(img, nine_by_six);
  EXPECT_FALSE(det.found) << "an 11x8 board was returned as 9x6";
  EXPECT_FALSE(det.reason.empty());
  BoardSpec right;
  right.cols = 11;
  right.rows = 8;
  EXPECT_TRUE(detectCheckerboard(img, right).found);
}

TEST(Detection, DarkBlurredAndEmptyImages) {
  BoardSpec board;
  const cv::Mat img = drawBoard(9, 6, viewHomography(), cv::Size(640, 480), nullptr);
  cv::Mat dark = img / 40;
  const auto d = detectCheckerboard(dark, board);
  EXPECT_FALSE(d.found);
  EXPECT_NE(d.reason.find("dark"), std::string::npos) << d.reason;
  cv::Mat blurred;
  cv::GaussianBlur(img, blurred, cv::Size(0, 0), 12.0);
  EXPECT_FALSE(detectCheckerboard(blurred, board).found);
  EXPECT_FALSE(detectCheckerboard(cv::Mat(), board).found);
  BoardSpec symmetric;
  symmetric.cols = 7;
  symmetric.rows = 7;
  EXPECT_THROW(detectCheckerboard(img, symmetric), BoardSizeError);
}

TEST(Detection, RealPhotographs) {
  BoardSpec board;
  int found = 0;
  for (const char* n : {"01", "02", "03", "04", "05", "06", "07", "08", "09", "11", "12", "13", "14"}) {
    const cv::Mat img = cv::imread(kData + "left" + n + ".jpg", cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(img.empty()) << n;
    const auto det = detectCheckerboard(img, board);
    if (det.found) ++found;
    else std::cout << "left" << n << ": " << det.reason << "\n";
  }
  EXPECT_EQ(found, 13);
}

namespace {

CalibrationResult calibrateLeftImages(const DetectionOptions& dopt) {
  // Intrinsic-only: a still camera (pose fixed), each image its own board placement, no turntable.
  BoardSpec board;
  board.square_size = 0.025;
  CameraSetup cam;
  cam.name = "left";
  cam.model = CameraModelKind::kPlumbBobSingleF;  // fixed aspect ratio, as OpenCV's reference
  cam.initial = CameraIntrinsics::fromFieldOfView(640, 480, 60.0 * M_PI / 180.0);
  cam.pose_fixed = true;
  std::vector<PlacementSetup> placements;
  std::vector<Observation> obs;
  for (const char* n : {"01", "02", "03", "04", "05", "06", "07", "08", "09", "11", "12", "13", "14"}) {
    const cv::Mat img = cv::imread(kData + "left" + n + ".jpg", cv::IMREAD_GRAYSCALE);
    const auto det = detectCheckerboard(img, board, dopt);
    if (!det.found) throw std::runtime_error(std::string("left") + n + ": " + det.reason);
    PlacementSetup p;
    p.name = std::string("view") + n;
    p.board = board;
    placements.push_back(p);
    Observation o;
    o.image_id = std::string("left") + n + ".jpg";
    o.placement = static_cast<int>(placements.size()) - 1;
    o.corners = det.corners;
    o.corner_ids = det.ids;
    obs.push_back(o);
  }
  SolveOptions opt;
  opt.estimate_non_orthogonality = false;
  opt.estimate_axis_offset = false;
  return calibrate({cam}, placements, obs, opt);
}

}  // namespace

TEST(IntrinsicCalibration, OpenCvSampleImagesMatchTheReference) {
  cv::FileStorage fs(kData + "left_intrinsics.yml", cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat Kref;
  double rms_ref = 0.0;
  fs["camera_matrix"] >> Kref;
  fs["avg_reprojection_error"] >> rms_ref;
  // The reference's corners: findChessboardCorners + cornerSubPix with an 11 px half-window.
  DetectionOptions classic;
  classic.use_sector_based = false;
  classic.refine_half_window = 11;
  classic.max_search_dimension = 0;  // at full resolution, as the reference
  classic.refinement = CornerRefinement::kCornerSubPix;  // the reference's refinement alone
  const auto res = calibrateLeftImages(classic);
  ASSERT_TRUE(res.usable()) << (res.errors.empty() ? "" : res.errors[0]);
  const auto& K = res.cameras[0].intrinsics;
  std::cout << "left: f " << K.fx << " cx " << K.cx << " cy " << K.cy << " k " << K.dist[0] << " " << K.dist[1]
            << " " << K.dist[4] << " rms " << res.rms_px << " (reference f " << Kref.at<double>(0, 0) << " cx "
            << Kref.at<double>(0, 2) << " cy " << Kref.at<double>(1, 2) << " rms " << rms_ref << ")\n";
  EXPECT_NEAR(K.fx / Kref.at<double>(0, 0), 1.0, 0.005);
  EXPECT_NEAR(K.cx, Kref.at<double>(0, 2), 2.0);
  EXPECT_NEAR(K.cy, Kref.at<double>(1, 2), 2.0);
  EXPECT_NEAR(res.rms_px / rms_ref, 1.0, 0.10);
  // The goodness-of-fit check passes these right calibrations of real photographs, whose
  // residuals are far above any corner sigma (issue 29: no false alarm on real data).
  ASSERT_TRUE(res.fit.checked);
  ASSERT_EQ(res.fit.cameras.size(), 1u);
  std::cout << res.fit.cameras[0].summary << "\n";
  EXPECT_TRUE(res.fit.passed()) << res.fit.cameras[0].summary;
  EXPECT_TRUE(res.fit.left_out.empty());
}

TEST(IntrinsicCalibration, SectorBasedCornersFitAtLeastAsWell) {
  // With the default detector (findChessboardCornersSB, accuracy flag) the fit is tighter than
  // the reference's and the intrinsics stay close to it.
  cv::FileStorage fs(kData + "left_intrinsics.yml", cv::FileStorage::READ);
  cv::Mat Kref;
  double rms_ref = 0.0;
  fs["camera_matrix"] >> Kref;
  fs["avg_reprojection_error"] >> rms_ref;
  const auto res = calibrateLeftImages(DetectionOptions());
  ASSERT_TRUE(res.usable());
  const auto& K = res.cameras[0].intrinsics;
  std::cout << "left (SB corners): f " << K.fx << " cx " << K.cx << " cy " << K.cy << " rms " << res.rms_px << "\n";
  EXPECT_LT(res.rms_px, rms_ref);
  EXPECT_NEAR(K.fx / Kref.at<double>(0, 0), 1.0, 0.01);
  EXPECT_NEAR(K.cx, Kref.at<double>(0, 2), 4.0);
  EXPECT_NEAR(K.cy, Kref.at<double>(1, 2), 4.0);
  ASSERT_TRUE(res.fit.checked);
  std::cout << res.fit.cameras[0].summary << "\n";
  EXPECT_TRUE(res.fit.passed()) << res.fit.cameras[0].summary;
  EXPECT_TRUE(res.fit.left_out.empty());
}

TEST(Detection, CornersOffTheirNeighboursAreDropped) {
  // detail::consistentCorners on a 9x6 grid seen in perspective through a barrel lens: a corner
  // at another junction's distance (3 px) inside the grid and one at the board's corner (4 px)
  // are dropped, one 0.2 px off is kept, as is every other; five corners alone cannot be judged.
  std::vector<Eigen::Vector2d> P, uv;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 9; ++c) {
      P.emplace_back(c, r);
      const Eigen::Vector3d h = Eigen::Vector3d(40.0 * c + 3.0 * r + 200.0, -2.0 * c + 38.0 * r + 150.0, 1.0 + 0.01 * c + 0.02 * r);
      Eigen::Vector2d p = h.head<2>() / h.z() - Eigen::Vector2d(320, 240);
      p *= 1.0 - 0.25 * p.squaredNorm() / (400.0 * 400.0);
      uv.push_back(p + Eigen::Vector2d(320, 240));
    }
  uv[22] += Eigen::Vector2d(3.0, 0.0);
  uv[0] += Eigen::Vector2d(0.0, -4.0);
  uv[40] += Eigen::Vector2d(0.2, 0.0);
  int off = 0, lone = 0;
  const std::vector<char> kept = detail::consistentCorners(P, uv, 1.0, std::vector<double>(P.size(), 0.5), &off, &lone);
  EXPECT_EQ(off, 2);
  EXPECT_EQ(lone, 0);
  for (size_t i = 0; i < kept.size(); ++i) EXPECT_EQ(kept[i] != 0, i != 22 && i != 0) << "corner " << i;
  const std::vector<Eigen::Vector2d> few_P(P.begin(), P.begin() + 5), few_uv(uv.begin(), uv.begin() + 5);
  const std::vector<char> none = detail::consistentCorners(few_P, few_uv, 1.0, std::vector<double>(5, 0.5), &off, &lone);
  EXPECT_EQ(lone, 5);
  EXPECT_EQ(std::count(none.begin(), none.end(), 1), 0);
}

TEST(Detection, TiltedFineBoardHasNoWrongCorner) {
  // benchmark_core's render of the 11x8 / 30 mm board tilted up to 50° (its seed, frame 1),
  // where the search at 480 px put a corner 26 px off: every corner at its junction now.
  using namespace turntable_calibration::bench;
  const OracleCamera cam;
  const OracleRenderer renderer(cam);
  BoardSpec board;
  board.cols = 11;
  board.rows = 8;
  board.square_size = 0.03;
  RenderVariant v;
  v.tilt_deg = 50.0;
  std::mt19937 rng(1234);
  cv::Mat img;
  std::vector<Eigen::Vector2d> truth;
  for (int f = 0; f < 2; ++f) {
    cv::Vec3d rvec, tvec;
    renderer.randomPose(board, v, rng, &rvec, &tvec);
    img = renderer.render(board, rvec, tvec, v, rng, &truth);
  }
  const Detection d = detectCheckerboard(img, board);
  ASSERT_TRUE(d.found) << d.reason;
  EXPECT_GE(d.ids.size(), 84u);
  double worst = 0.0;
  for (size_t i = 0; i < d.ids.size(); ++i) worst = std::max(worst, (d.corners[i] - truth.at(d.ids[i])).norm());
  EXPECT_LT(worst, 0.15);
}

// The lens bends the board's lines: the edge-model fit takes each edge's curvature from the grid's
// neighbouring corners. A board seen through a strong barrel distortion (rendered at 1/4 px,
// blurred there by 0.6 px, averaged over each pixel, no noise): with straight edges the corners
// come out towards the image centre (measured -0.013 px on average, the same in every frame of the
// same view); with the curvature the mean radial error is a quarter of that at most (-0.0018 px).
TEST(Detection, EdgeModelFollowsLinesBentByTheLens) {
  const int W = 640, H = 480, F = 4;
  const double f = 300.0, cx = 319.5, cy = 239.5, k = 0.7;  // image -> scene: q' = q (1 + k |q|²)
  const cv::Matx33d Hb(38.0, 2.0, 60.0, -1.5, 38.5, 170.0, 0.0, 0.0, 1.0);  // board squares -> scene px
  const cv::Matx33d Hi = Hb.inv();
  const int cols = 9, rows = 6;
  cv::Mat hi(H * F, W * F, CV_32F);
  for (int y = 0; y < H * F; ++y)
    for (int x = 0; x < W * F; ++x) {
      const double qx = ((x + 0.5) / F - 0.5 - cx) / f, qy = ((y + 0.5) / F - 0.5 - cy) / f;
      const double s = 1.0 + k * (qx * qx + qy * qy);
      const cv::Vec3d p = Hi * cv::Vec3d(cx + f * qx * s, cy + f * qy * s, 1.0);
      const double bx = p[0] / p[2], by = p[1] / p[2];
      float v = 0.5f;
      if (bx > -1.6 && bx < cols + 0.6 && by > -1.6 && by < rows + 0.6) v = 0.9f;
      if (bx > -1 && bx < cols && by > -1 && by < rows)
        v = BoardSpec::isBlackSquare(static_cast<int>(std::floor(by)), static_cast<int>(std::floor(bx))) ? 0.1f : 0.9f;
      hi.at<float>(y, x) = v;
    }
  cv::GaussianBlur(hi, hi, cv::Size(21, 21), 0.6 * F, 0.6 * F, cv::BORDER_REPLICATE);
  cv::Mat lo, img;
  cv::resize(hi, lo, cv::Size(W, H), 0, 0, cv::INTER_AREA);
  lo.convertTo(img, CV_8U, 255.0);
  // The truth: the image point whose scene point is the board corner (fixed-point inverse).
  std::vector<cv::Point2d> truth;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const cv::Vec3d p = Hb * cv::Vec3d(c, r, 1.0);
      const double ux = (p[0] / p[2] - cx) / f, uy = (p[1] / p[2] - cy) / f;
      double qx = ux, qy = uy;
      for (int it = 0; it < 100; ++it) {
        const double s = 1.0 + k * (qx * qx + qy * qy);
        qx = ux / s;
        qy = uy / s;
      }
      truth.emplace_back(cx + f * qx, cy + f * qy);
    }
  const Detection det = detectCheckerboard(img, BoardSpec());
  ASSERT_TRUE(det.found) << det.reason;
  ASSERT_EQ(det.corners.size(), truth.size());
  // Straight edges: the same fit from the same starts with the curvatures at 0.
  std::vector<cv::Point2f> starts;
  for (const auto& c : det.corners) starts.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
  std::vector<CornerHint> hints(starts.size());
  const std::vector<RefinedCorner> bent = refineCornersEdgeModel(img, starts, cols, rows);
  for (size_t i = 0; i < starts.size(); ++i) {
    const int r = static_cast<int>(i) / cols, c = static_cast<int>(i) % cols;
    const cv::Point2f a = starts[r * cols + std::max(0, c - 1)], b = starts[r * cols + std::min(cols - 1, c + 1)];
    const cv::Point2f d = starts[std::min(rows - 1, r + 1) * cols + c], e = starts[std::max(0, r - 1) * cols + c];
    hints[i].uv = starts[i];
    hints[i].angle1 = std::atan2(b.y - a.y, b.x - a.x);
    hints[i].angle2 = std::atan2(d.y - e.y, d.x - e.x);
    hints[i].half_window = 7;
  }
  const std::vector<RefinedCorner> straight = refineCornersEdgeModel(img, hints);
  double radial_bent = 0.0, radial_straight = 0.0;
  int n = 0;
  for (size_t i = 0; i < truth.size(); ++i) {
    ASSERT_TRUE(bent[i].converged && straight[i].converged) << bent[i].reason << straight[i].reason;
    const Eigen::Vector2d t(truth[i].x, truth[i].y), out = (t - Eigen::Vector2d(cx, cy)).normalized();
    radial_bent += (bent[i].uv - t).dot(out);
    radial_straight += (straight[i].uv - t).dot(out);
    ++n;
  }
  radial_bent /= n;
  radial_straight /= n;
  std::cout << "mean radial corner error: straight edges " << radial_straight << " px, bent edges " << radial_bent
            << " px\n";
  EXPECT_LT(radial_straight, -0.01);  // the bias this test is about exists in this view
  EXPECT_LT(std::abs(radial_bent), 0.25 * std::abs(radial_straight));
}

// A frame without a board (or with only a board of fewer corners) is refused after the first
// search by the X-junction count (DetectionOptions::early_rejection), not the whole ladder;
// boards the first search misses
// (small and far, blurred, vignetted towards the image corner: benchmark_core's renders) pass the
// count and are still found.
TEST(Detection, FrameWithoutABoardIsRefusedEarlyAndBoardsAreStillFound) {
  using namespace turntable_calibration::bench;
  const OracleCamera cam;
  const OracleRenderer renderer(cam);
  BoardSpec board;  // 9x6 / 50 mm
  BoardSpec fine;   // 11x8 / 30 mm
  fine.cols = 11;
  fine.rows = 8;
  fine.square_size = 0.03;
  std::mt19937 rng(1234);
  std::vector<Eigen::Vector2d> truth;
  {
    const RenderVariant v;
    const cv::Mat empty = renderer.render(board, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, -1.0), v, rng, &truth);
    EXPECT_EQ(detail::countXJunctions(empty, 1000), 0);
    for (const BoardSpec& b : {board, fine}) {
      const Detection d = detectCheckerboard(empty, b);
      EXPECT_FALSE(d.found);
      EXPECT_NE(d.reason.find("X-junctions"), std::string::npos) << d.reason;
    }
  }
  struct Case {
    const char* name;
    BoardSpec board;
    RenderVariant v;
  };
  std::vector<Case> cases;
  {
    Case c{"11x8 at 2 m (squares of ~19 px)", fine, RenderVariant()};
    c.v.distance = 2.0;
    cases.push_back(c);
    c = Case{"9x6 at 2 m", board, RenderVariant()};
    c.v.distance = 2.0;
    cases.push_back(c);
    c = Case{"9x6 defocused (3 px pillbox)", board, RenderVariant()};
    c.v.defocus_radius = 3.0;
    cases.push_back(c);
    c = Case{"11x8 vignetted, off-centre", fine, RenderVariant()};
    c.v.vignetting = 1.5;
    c.v.offset_frac = 0.55;
    c.v.distance = 1.2;
    cases.push_back(c);
  }
  for (const Case& c : cases) {
    cv::Vec3d rvec, tvec;
    renderer.randomPose(c.board, c.v, rng, &rvec, &tvec);
    const cv::Mat img = renderer.render(c.board, rvec, tvec, c.v, rng, &truth);
    const Detection d = detectCheckerboard(img, c.board);
    EXPECT_TRUE(d.found) << c.name << ": " << d.reason;
    if (!d.found) continue;
    EXPECT_EQ(d.ids.size(), static_cast<size_t>(c.board.numCorners())) << c.name;
    double worst = 0.0;
    for (size_t i = 0; i < d.ids.size(); ++i) worst = std::max(worst, (d.corners[i] - truth.at(d.ids[i])).norm());
    EXPECT_LT(worst, 0.1) << c.name;
    // The count passes it with room: at least the board's corners are X-junctions.
    cv::Mat copy;
    cv::resize(img, copy, cv::Size(960, 540), 0, 0, cv::INTER_AREA);
    EXPECT_GE(detail::countXJunctions(copy, c.board.numCorners()), c.board.numCorners()) << c.name;
    // A 9x6 board searched for as the 11x8 (more corners than in view): refused by the count too.
    if (c.board.cols == 9) {
      const Detection wrong = detectCheckerboard(img, fine);
      EXPECT_FALSE(wrong.found) << c.name;
      EXPECT_NE(wrong.reason.find("X-junctions"), std::string::npos) << c.name << ": " << wrong.reason;
    }
  }
}
