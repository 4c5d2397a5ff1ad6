// The renderer: frame format, region values, determinism, and corner accuracy against the truth.
#include "corner_check.h"
#include "rig_sim/renderer.h"

#include <gtest/gtest.h>

#include <memory>
#include <map>

using rig_sim::Renderer;
using rig_sim::SimWorld;

namespace {

constexpr double kDeg = M_PI / 180.0;

const SimWorld& world() {
  static const SimWorld w = SimWorld::loadFile(RIG_SIM_DEFAULT_WORLD);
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
