// The renderer: frame format, region values, determinism, and corner accuracy against the truth.
#include "corner_check.h"
#include "rig_sim/renderer.h"
#include "turntable_calibration_core/detection.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <map>
#include <string>
#include <utility>
#include "build_paths.h"

using rig_sim::Renderer;
using rig_sim::SimWorld;

namespace {

constexpr double kDeg = M_PI / 180.0;

const SimWorld& world() {
  static const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  return w;
}

Renderer& renderer(const std::string& name) {
  static std::map<std::string, std::unique_ptr<Renderer>> cache;
  auto& r = cache[name];
  if (!r) r = std::make_unique<Renderer>(world(), name);
  return *r;
}

}  // namespace

TEST(Renderer, FrameFormat) {
  Renderer& r = renderer("cam0");
  const cv::Mat mono = r.renderMono8(0.0, 0.0);
  EXPECT_EQ(mono.type(), CV_8UC1);
  EXPECT_EQ(mono.cols, 1920);
  EXPECT_EQ(mono.rows, 1080);
  const cv::Mat bgr = r.renderBgr8(0.0, 0.0);
  EXPECT_EQ(bgr.type(), CV_8UC3);
  EXPECT_EQ(bgr.size(), mono.size());
}

TEST(Renderer, RegionValuesAndSensorLevels) {
  Renderer& r = renderer("cam0");
  const auto& cam = r.camera();
  const cv::Mat e = r.renderIrradiance(0.0, 0.0);
  const Eigen::Isometry3d T_C_W = world().T_camera_board(cam, 0.0, 0.0);
  auto at = [&](double bx, double by) {
    Eigen::Vector2d uv;
    EXPECT_TRUE(cam.intrinsics.project(T_C_W * Eigen::Vector3d(bx, by, 0.0), &uv));
    return e.at<float>(static_cast<int>(std::lround(uv.y())), static_cast<int>(std::lround(uv.x())));
  };
  const double s = world().board().square_size;
  EXPECT_FLOAT_EQ(at(-0.5 * s, -0.5 * s), 0.0f);  // square (0, 0): black
  EXPECT_FLOAT_EQ(at(0.5 * s, -0.5 * s), 1.0f);   // its neighbour: white
  EXPECT_FLOAT_EQ(at(0.5 * s, 0.5 * s), 0.0f);
  EXPECT_FLOAT_EQ(at(-s - 0.5 * world().board().margin, 0.1), 1.0f);  // white margin
  EXPECT_NEAR(at(-s - world().board().margin - 0.05, 0.1), cam.image.background_level, 1e-5);
  EXPECT_FLOAT_EQ(e.at<float>(5, 5), static_cast<float>(cam.image.background_level));  // far corner
  // Area coverage: a pixel straddling an edge is a mixture, never outside [0, 1].
  double mn, mx;
  cv::minMaxLoc(e, &mn, &mx);
  EXPECT_GE(mn, 0.0);
  EXPECT_LE(mx, 1.0);
  cv::Mat mixed = (e > 0.05f) & (e < 0.95f) & (e != static_cast<float>(cam.image.background_level));
  EXPECT_GT(cv::countNonZero(mixed), 1000);

  // Without noise and vignetting, levels map exactly; the noise has the configured sigma.
  r.setSensorEffects(false, false, false);
  const cv::Mat clean = r.renderMono8(0.0, 0.0);
  r.setSensorEffects(false, false, true);
  const cv::Mat noisy = r.renderMono8(0.0, 0.0);
  r.setSensorEffects(true, true, true);
  Eigen::Vector2d uv;
  cam.intrinsics.project(T_C_W * Eigen::Vector3d(-0.5 * s, -0.5 * s, 0.0), &uv);
  EXPECT_EQ(clean.at<unsigned char>(std::lround(uv.y()), std::lround(uv.x())),
            static_cast<unsigned char>(std::lround(cam.image.black_level)));
  cv::Mat diff;
  cv::subtract(noisy, clean, diff, cv::noArray(), CV_32F);
  cv::Scalar mean, stddev;
  // On the integer levels (black squares, white squares) rounding adds no bias.
  const cv::Mat on_levels = (clean == static_cast<int>(cam.image.black_level)) |
                            (clean == static_cast<int>(cam.image.white_level));
  ASSERT_GT(cv::countNonZero(on_levels), 100000);
  cv::meanStdDev(diff, mean, stddev, on_levels);
  EXPECT_NEAR(stddev[0], std::sqrt(cam.image.noise_sigma * cam.image.noise_sigma + 1.0 / 12.0), 0.1);
  EXPECT_NEAR(mean[0], 0.0, 0.05);
}

TEST(Renderer, NoiseIsSeededAndFresh) {
  Renderer a(world(), "cam1"), b(world(), "cam1");
  const cv::Mat a1 = a.renderMono8(-31.0 * kDeg, 0.0), b1 = b.renderMono8(-31.0 * kDeg, 0.0);
  EXPECT_EQ(cv::norm(a1, b1, cv::NORM_INF), 0.0);  // same seed, same frame
  const cv::Mat a2 = a.renderMono8(-31.0 * kDeg, 0.0);
  EXPECT_GT(cv::norm(a1, a2, cv::NORM_INF), 0.0);  // fresh noise each frame
}

TEST(Renderer, MovesWithTheTurntable) {
  Renderer& r = renderer("cam0");
  r.setSensorEffects(false, false, false);
  const cv::Mat a = r.renderMono8(0.0, 0.0), b = r.renderMono8(0.1 * kDeg, 0.0);
  r.setSensorEffects(true, true, true);
  EXPECT_GT(cv::norm(a, b, cv::NORM_L1), 1000.0);
  // Turned 70° away, cam0 sees no corner, and the frame is all background.
  for (const auto& p : world().projectCorners(r.camera(), 70.0 * kDeg, 0.0)) EXPECT_FALSE(p.in_image);
  const cv::Mat away = r.renderIrradiance(70.0 * kDeg, 0.0);
  double mn, mx;
  cv::minMaxLoc(away, &mn, &mx);
  EXPECT_NEAR(mn, r.camera().image.background_level, 1e-5);
  EXPECT_NEAR(mx, r.camera().image.background_level, 1e-5);
}

// The core requirement: corners detected on rendered frames match the true projections.
TEST(Renderer, DetectedCornersMatchTheTrueProjections) {
  for (const auto& pose : rig_sim::test::testPoses()) {
    Renderer& r = renderer(pose.camera);
    const double outer = pose.outer_deg * kDeg, inner = pose.inner_deg * kDeg;
    const cv::Mat img = r.renderMono8(outer, inner);
    const auto truth = world().projectCorners(r.camera(), outer, inner);
    double max_err = 0.0;
    const double rms = rig_sim::test::cornerRms(img, truth, world().board(),
                                                rig_sim::test::Detector::kSectorBased, &max_err);
    ASSERT_FALSE(std::isnan(rms)) << pose.camera << " at (" << pose.outer_deg << ", "
                                  << pose.inner_deg << ") deg: board not detected";
    EXPECT_LE(rms, 0.1) << pose.camera << " at (" << pose.outer_deg << ", " << pose.inner_deg << ")";
    std::printf("%s at (%.1f, %.1f) deg: corner RMS %.4f px, max %.4f px\n", pose.camera,
                pose.outer_deg, pose.inner_deg, rms, max_err);
  }
}

// A wrong truth must fail the check: the same frame against projections shifted by 0.2 px.
TEST(Renderer, CornerCheckCanFail) {
  Renderer& r = renderer("cam0");
  const cv::Mat img = r.renderMono8(0.0, 0.0);
  auto truth = world().projectCorners(r.camera(), 0.0, 0.0);
  for (auto& p : truth) p.uv.x() += 0.2;
  const double rms = rig_sim::test::cornerRms(img, truth, world().board(),
                                              rig_sim::test::Detector::kSectorBased);
  EXPECT_GT(rms, 0.1);
}

// The fisheye of sim_world_fisheye.yaml (equidistant lens, >= 150° diagonal): the renderer draws
// it through the core's camera model, and the project's detector finds the strongly distorted
// board from the image centre out to the image corners, its corners on the true projections.
TEST(Renderer, FisheyeBoardIsDetectedOutToTheImageCorners) {
  const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world_fisheye.yaml"));
  Renderer r(w, "cam2");
  const auto& K = r.camera().intrinsics;
  ASSERT_EQ(K.distortion_model, turntable_calibration::DistortionModel::kEquidistant);
  EXPECT_GE(K.diagonalFieldOfViewDeg(), 150.0);
  // The poses where the whole board is inside the image (15 px margin): the one nearest the
  // principal point and, per image quadrant, the one whose board lies farthest from it.
  struct Pick {
    double outer, inner, dist;
  };
  Pick centre{0, 0, 1e9}, far[4] = {{0, 0, -1}, {0, 0, -1}, {0, 0, -1}, {0, 0, -1}};
  for (double o = -30.0; o <= 100.0; o += 2.5)
    for (double i = -60.0; i <= 60.0; i += 2.5) {
      const auto pc = w.projectCorners(r.camera(), o * kDeg, i * kDeg);
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      bool inside = !pc.empty();
      for (const auto& p : pc) {
        inside = inside && p.in_front && p.uv.x() > 15 && p.uv.y() > 15 && p.uv.x() < K.width - 16 &&
                 p.uv.y() < K.height - 16;
        mean += p.uv / pc.size();
      }
      if (!inside) continue;
      const Eigen::Vector2d d = mean - Eigen::Vector2d(K.cx, K.cy);
      if (d.norm() < centre.dist) centre = {o, i, d.norm()};
      const int q = (d.x() > 0) + 2 * (d.y() > 0);
      if (d.norm() > far[q].dist) far[q] = {o, i, d.norm()};
    }
  ASSERT_LT(centre.dist, 60.0) << "the board never reaches the fisheye's centre";
  std::vector<Pick> picks{centre};
  for (const auto& f : far) {
    ASSERT_GT(f.dist, 0.55 * std::hypot(K.width / 2.0, K.height / 2.0)) << "a quadrant's corner is never reached";
    picks.push_back(f);
  }
  const auto board = w.board().core();
  for (const auto& p : picks) {
    const cv::Mat img = r.renderMono8(p.outer * kDeg, p.inner * kDeg);
    const auto truth = w.projectCorners(r.camera(), p.outer * kDeg, p.inner * kDeg);
    const auto det = turntable_calibration::detectCheckerboard(img, board);
    ASSERT_TRUE(det.found) << "fisheye at (" << p.outer << ", " << p.inner << ") deg: " << det.reason;
    double sum = 0.0, mx = 0.0;
    for (size_t k = 0; k < det.ids.size(); ++k) {
      const auto& t = truth[det.ids[k]];
      ASSERT_EQ(t.row * board.cols + t.col, det.ids[k]);
      const double e = (det.corners[k] - t.uv).norm();
      sum += e * e;
      mx = std::max(mx, e);
    }
    const double rms = std::sqrt(sum / det.ids.size());
    std::printf("fisheye at (%.1f, %.1f) deg, board %.0f px from the centre: corner RMS %.4f px, max %.4f px\n",
                p.outer, p.inner, p.dist, rms, mx);
    EXPECT_EQ(det.ids.size(), truth.size());
    EXPECT_LE(rms, 0.1) << "fisheye at (" << p.outer << ", " << p.inner << ")";
  }
}

// No pixel locking: on noise-free frames (blur and vignetting on), the project's detector finds
// the corners on their true projections whatever their position within the pixel. The mean error
// per quarter of the sub-pixel phase is a bias common to every noise seed of a sweep (the same
// poses give the same phases); it was up to 0.016 px when the blur was applied to the pixel
// values with a kernel sampled at whole pixels (corner error 0.018 px RMS against an image-noise
// part of 0.0035 px).
TEST(Renderer, CornersShowNoPixelLocking) {
  Renderer& r = renderer("cam0");
  r.setSensorEffects(true, true, false);
  const auto board = world().board().core();
  double sum[2][4] = {}, sum2 = 0.0;
  int count[2][4] = {}, n = 0;
  for (const auto& pose : rig_sim::test::testPoses()) {
    if (std::string(pose.camera) != "cam0") continue;
    const double outer = pose.outer_deg * kDeg, inner = pose.inner_deg * kDeg;
    const cv::Mat img = r.renderMono8(outer, inner);
    const auto truth = world().projectCorners(r.camera(), outer, inner);
    const auto det = turntable_calibration::detectCheckerboard(img, board);
    ASSERT_TRUE(det.found) << "cam0 at (" << pose.outer_deg << ", " << pose.inner_deg << "): " << det.reason;
    for (size_t k = 0; k < det.ids.size(); ++k) {
      const auto& t = truth[det.ids[k]];
      const Eigen::Vector2d e = det.corners[k] - t.uv;
      for (int a = 0; a < 2; ++a) {
        const double phase = t.uv[a] - std::round(t.uv[a]);  // [-0.5, 0.5]
        const int bin = std::clamp(static_cast<int>(std::floor((phase + 0.5) * 4.0)), 0, 3);
        sum[a][bin] += e[a];
        ++count[a][bin];
        sum2 += e[a] * e[a];
        ++n;
      }
    }
  }
  r.setSensorEffects(true, true, true);
  const double rms = std::sqrt(sum2 / n);
  std::printf("noise-free frames: corner error %.4f px RMS per coordinate over %d coordinates\n", rms, n);
  // 0.0011 px with the print's coverage exact; 0.0025 px when it was sampled (9 samples per
  // 1/3-px bin), a fixed pattern that sigma0 counted as noise while the seeds could not average it.
  EXPECT_LE(rms, 0.002);
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 4; ++b) {
      ASSERT_GT(count[a][b], 10);
      const double mean = sum[a][b] / count[a][b];
      std::printf("  %c, phase [%+.2f, %+.2f): mean error %+.4f px (%d corners)\n", a ? 'v' : 'u', -0.5 + 0.25 * b,
                  -0.25 + 0.25 * b, mean, count[a][b]);
      EXPECT_LT(std::abs(mean), 0.004) << (a ? 'v' : 'u') << " phase bin " << b;
    }
}

// A pixel that straddles an edge of the print takes its exact area coverage. The oracle is
// independent of the renderer's: 1024 rows across the pixel, on each the edge's crossing found by
// bisection on rays unprojected through the true lens and intersected with the board, the white
// share integrated over the rows. Sampled coverage (8 x 8 samples per pixel) was off by up to
// 1/16; the exact one agrees to the board coordinates' float precision.
TEST(Renderer, EdgePixelsTakeTheirExactAreaCoverage) {
  const auto& board = world().board();
  const double s = board.square_size;
  int checked = 0;
  double worst = 0.0;
  for (const auto& pose : rig_sim::test::testPoses()) {
    Renderer& r = renderer(pose.camera);
    const auto& cam = r.camera();
    const double outer = pose.outer_deg * kDeg, inner = pose.inner_deg * kDeg;
    const cv::Mat e = r.renderIrradiance(outer, inner);
    const Eigen::Isometry3d T_W_C = world().T_camera_board(cam, outer, inner).inverse();
    // Oracle: white (1) or black (0) where the ray through pixel point (u, v) meets the board.
    auto white = [&](double u, double v) {
      const Eigen::Vector3d ray = T_W_C.linear() * cam.intrinsics.unproject(Eigen::Vector2d(u, v));
      const double lambda = -T_W_C.translation().z() / ray.z();
      const Eigen::Vector3d p = T_W_C.translation() + lambda * ray;
      return !rig_sim::BoardSpec::isBlackSquare(static_cast<int>(std::floor(p.y() / s)),
                                                static_cast<int>(std::floor(p.x() / s)));
    };
    const auto truth = world().projectCorners(cam, outer, inner);
    // Pixels on the middle part of an edge between two corners, along a row and along a column
    // of the board: a straight edge, 2 px or more from any corner.
    for (const auto& [a, b] : {std::pair<int, int>{0, 1}, {board.cols, 2 * board.cols},
                               {2 * board.cols + 3, 2 * board.cols + 4}, {board.cols + 4, 2 * board.cols + 4}}) {
      // Along the middle of the edge, the pixel whose centre is nearest to it.
      const Eigen::Vector2d pa = truth[a].uv, dir = (truth[b].uv - pa).normalized();
      int px = -1, py = -1;
      double nearest = 1.0;
      for (double t = 0.3; t <= 0.7; t += 0.01) {
        const Eigen::Vector2d at = pa + t * (truth[b].uv - pa);
        const int x = static_cast<int>(std::lround(at.x())), y = static_cast<int>(std::lround(at.y()));
        const Eigen::Vector2d d = Eigen::Vector2d(x, y) - pa;
        const double off = std::abs(d.x() * dir.y() - d.y() * dir.x());
        if (off < nearest) nearest = off, px = x, py = y;
      }
      constexpr int kRows = 1024;
      double sum = 0.0;
      for (int k = 0; k < kRows; ++k) {
        const double v = py - 0.5 + (k + 0.5) / kRows;
        const bool left = white(px - 0.5, v), right = white(px + 0.5, v);
        if (left == right) {
          sum += left ? 1.0 : 0.0;
          continue;
        }
        double lo = px - 0.5, hi = px + 0.5;  // white(lo) == left, white(hi) == right
        for (int i = 0; i < 40; ++i) {
          const double m = 0.5 * (lo + hi);
          (white(m, v) == left ? lo : hi) = m;
        }
        const double x = 0.5 * (lo + hi);
        sum += left ? x - (px - 0.5) : (px + 0.5) - x;
      }
      const double exact = sum / kRows, rendered = e.at<float>(py, px);
      ASSERT_GT(exact, 0.02) << pose.camera << " pixel (" << px << ", " << py << "): not on an edge";
      ASSERT_LT(exact, 0.98) << pose.camera << " pixel (" << px << ", " << py << "): not on an edge";
      EXPECT_NEAR(rendered, exact, 3e-4) << pose.camera << " at (" << pose.outer_deg << ", " << pose.inner_deg
                                         << ") deg, pixel (" << px << ", " << py << ")";
      worst = std::max(worst, std::abs(rendered - exact));
      ++checked;
    }
  }
  std::printf("%d edge pixels: rendered coverage within %.1e of the exact one\n", checked, worst);
}

// The blurred frames do not depend on the number of samples: the print's edges are integrated,
// not sampled (supersampling acts only across the board's outline). Sampled, 2 x 2 and 32 x 32
// samples moved every corner by a different fixed pattern.
TEST(Renderer, PrintIsNotSampled) {
  const std::string path = rig_sim::build_paths::sourceConfig("sim_world.yaml");
  const SimWorld coarse = rig_sim::test::worldWithSupersampling(path, 2),
                 fine = rig_sim::test::worldWithSupersampling(path, 32);
  ASSERT_EQ(coarse.camera("cam0").image.supersampling, 2);
  ASSERT_EQ(fine.camera("cam0").image.supersampling, 32);
  Renderer a(coarse, "cam0"), b(fine, "cam0");
  a.setSensorEffects(true, true, false);
  b.setSensorEffects(true, true, false);
  const cv::Mat fa = a.renderMono8(4.5 * kDeg, -3.0 * kDeg), fb = b.renderMono8(4.5 * kDeg, -3.0 * kDeg);
  // The print: 30 px around the inner corners, within the outer squares (about 70 px), far from
  // the board's outline (blur 0.6 px).
  const auto truth = world().projectCorners(a.camera(), 4.5 * kDeg, -3.0 * kDeg);
  std::vector<cv::Point2f> inner;
  for (const auto& t : truth) inner.emplace_back(static_cast<float>(t.uv.x()), static_cast<float>(t.uv.y()));
  const cv::Rect box = cv::boundingRect(inner);
  const cv::Rect print(box.x - 30, box.y - 30, box.width + 60, box.height + 60);  // within a square of the corners
  EXPECT_EQ(cv::norm(fa(print), fb(print), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(fa, fb, cv::NORM_INF), 0.0);  // the outline is sampled: the frames differ there
}
