// The exposure over the turntable's motion (issue 32): the renderer's time integral (global and
// rolling shutter) against what the motion predicts, and the joint-state history it is fed from.
#include "rig_sim/joint_path.h"
#include "rig_sim/renderer.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <sstream>
#include <string>
#include "build_paths.h"

using rig_sim::Exposure;
using rig_sim::JointAngles;
using rig_sim::Renderer;
using rig_sim::SampledJointPath;
using rig_sim::SimWorld;

namespace {

constexpr double kDeg = M_PI / 180.0;

// The default sim world with cam0 cut down to a 640 x 480 window about its principal point (the
// same lens, focal length and mount): the middle of the board, rendered in a few ms.
const SimWorld& smallWorld() {
  static const SimWorld w = [] {
    YAML::Node root = YAML::LoadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
    YAML::Node cam = root["cameras"][0];
    cam["width"] = 640;
    cam["height"] = 480;
    cam["cx"] = 319.3;
    cam["cy"] = 239.6;
    std::stringstream text;
    text << root;
    return SimWorld::loadString(text.str(), "sim_world.yaml (cam0 640x480)");
  }();
  return w;
}

// Where the board's vertical edge x = col·s (between two squares) crosses image row `row` at the
// angles a: the line through two of its points, at y = (r ± 0.3)·s, intersected with the row.
double edgeColumn(const SimWorld& world, const rig_sim::CameraSpec& cam, const JointAngles& a, int col, double r,
                  double row) {
  const double s = world.board().square_size;
  const Eigen::Isometry3d T = world.T_camera_board(cam, a.outer, a.inner);
  Eigen::Vector2d p, q;
  EXPECT_TRUE(cam.intrinsics.project(T * Eigen::Vector3d(col * s, (r - 0.3) * s, 0.0), &p));
  EXPECT_TRUE(cam.intrinsics.project(T * Eigen::Vector3d(col * s, (r + 0.3) * s, 0.0), &q));
  return p.x() + (row - p.y()) * (q.x() - p.x()) / (q.y() - p.y());
}

// The centroid and variance (px, px²) of |dI/du| along row `row` of an irradiance image over
// [u0, u1]: an edge's position and the square of its width.
void edgeMoments(const cv::Mat& e, int row, int u0, int u1, double* centroid, double* variance) {
  double w = 0.0, m1 = 0.0, m2 = 0.0;
  for (int u = u0; u < u1; ++u) {
    const double d = std::abs(e.at<float>(row, u + 1) - e.at<float>(row, u));
    const double x = u + 0.5;  // the difference sits between the two pixel centres
    w += d;
    m1 += d * x;
    m2 += d * x * x;
  }
  *centroid = m1 / w;
  *variance = m2 / w - (*centroid) * (*centroid);
}

}  // namespace

TEST(MotionExposure, WorldKeysDefaultToAnInstant) {
  const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  EXPECT_EQ(w.cameras()[0].image.exposure_s, 0.0);
  EXPECT_EQ(w.cameras()[0].image.rolling_shutter_line_delay_us, 0.0);
  Renderer r(smallWorld(), "cam0");
  EXPECT_TRUE(r.exposure().instantaneous());

  YAML::Node root = YAML::LoadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  root["cameras"][1]["image"]["exposure_s"] = 0.004;
  root["cameras"][1]["image"]["rolling_shutter_line_delay_us"] = 15.0;
  std::stringstream text;
  text << root;
  const SimWorld rs = SimWorld::loadString(text.str());
  EXPECT_DOUBLE_EQ(rs.cameras()[1].image.exposure_s, 0.004);
  EXPECT_DOUBLE_EQ(rs.cameras()[1].image.rolling_shutter_line_delay_us, 15.0);
  EXPECT_EQ(rs.cameras()[0].image.exposure_s, 0.0);

  root["cameras"][1]["image"]["exposure_s"] = -0.001;
  text.str("");
  text << root;
  try {
    SimWorld::loadString(text.str());
    FAIL() << "a negative exposure was accepted";
  } catch (const rig_sim::InvalidValueError& e) {
    EXPECT_NE(std::string(e.what()).find("cameras[1].image.exposure_s"), std::string::npos) << e.what();
  }
}

// An instant, or an exposure of a turntable at rest, is today's frame bit for bit (noise and all).
TEST(MotionExposure, StillExposureEqualsTheInstantFrame) {
  Renderer a(smallWorld(), "cam0"), b(smallWorld(), "cam0");
  const double outer = 0.6 * kDeg, inner = -0.4 * kDeg;
  a.setNoiseSeed(7);
  b.setNoiseSeed(7);
  const cv::Mat instant = a.renderMono8(outer, inner);
  Exposure x;
  x.duration = 0.01;
  const cv::Mat still = b.renderMono8(rig_sim::stillPath(outer, inner), x);
  EXPECT_EQ(b.lastSubframes(), 1);
  EXPECT_EQ(cv::norm(instant, still, cv::NORM_INF), 0.0);

  Exposure rolling;
  rolling.duration = 0.002;
  rolling.line_delay = 20e-6;
  EXPECT_EQ(cv::norm(a.renderMono8(outer, inner), b.renderMono8(rig_sim::constantRatePath(outer, inner, 0, 0), rolling),
                     cv::NORM_INF), 0.0);
  // An instantaneous exposure of a moving turntable: the frame at its start.
  EXPECT_EQ(cv::norm(a.renderMono8(outer, inner),
                     b.renderMono8(rig_sim::constantRatePath(outer, inner, 5 * kDeg, 1 * kDeg), Exposure()),
                     cv::NORM_INF), 0.0);
}

// A settling turntable's last ringing (hundredths of an arcsec a second) moves the board less than
// kStillTravelPx over a rolling shutter's frame: the one frame at the span's midpoint. A motion a
// hundred times as fast is integrated over sub-frames.
TEST(MotionExposure, AnAllButStillRollingShutterFrameIsTheFrameAtItsMidpoint) {
  Renderer a(smallWorld(), "cam0"), b(smallWorld(), "cam0");
  const double outer = 0.6 * kDeg, inner = -0.4 * kDeg;
  Exposure rolling;
  rolling.duration = 0.002;
  rolling.line_delay = 20e-6;
  const double span = rolling.span(smallWorld().camera("cam0").intrinsics.height);
  const double creep = 0.05 / 3600 * kDeg;  // rad/s: 0.05"/s, ~4e-6 px over the 11.6 ms span
  const auto path = rig_sim::constantRatePath(outer, inner, creep, 0.0);
  EXPECT_LT(b.peakImageTravel(path, 0.0, span), Renderer::kStillTravelPx);
  a.setNoiseSeed(3);
  b.setNoiseSeed(3);
  const cv::Mat mid = a.renderMono8(outer + creep * 0.5 * span, inner);
  EXPECT_EQ(cv::norm(mid, b.renderMono8(path, rolling), cv::NORM_INF), 0.0);
  EXPECT_EQ(b.lastSubframes(), 1);
  const auto faster = rig_sim::constantRatePath(outer, inner, 2000 * creep, 0.0);  // 100"/s: 0.01 px
  EXPECT_GT(b.peakImageTravel(faster, 0.0, span), Renderer::kStillTravelPx);
  b.renderMono8(faster, rolling);
  EXPECT_GE(b.lastSubframes(), 2);
}

// A long exposure of a moving edge: its profile along a row is the pixel's box widened by the box
// of the motion, of the width L the motion predicts, centred on the edge's position at the
// exposure's midpoint. (The pixel differences along the row are samples of box(1) * box(1) *
// box(L): their variance is (L² + 2) / 12 px².)
TEST(MotionExposure, MovingEdgeHasTheBlurWidthOfItsMotion) {
  const SimWorld& w = smallWorld();
  Renderer r(w, "cam0");
  const auto& cam = r.camera();
  Exposure x;
  x.duration = 0.01;
  const auto path = rig_sim::constantRatePath(0.0, 0.0, 28.0 * kDeg, 2.0 * kDeg);  // ~6 px in 10 ms
  const cv::Mat e = r.renderIrradiance(path, x);
  EXPECT_GE(r.lastSubframes(), 50);
  const JointAngles mid = path(0.5 * x.duration);
  const cv::Mat sharp = r.renderIrradiance(mid.outer, mid.inner);
  const double s = w.board().square_size;
  int checked = 0;
  for (int col = 0; col < w.board().cols; ++col)
    for (int k = 0; k <= w.board().rows; ++k) {
      // The row through the middle of the vertical edge x = col·s of square row k.
      Eigen::Vector2d uv;
      cam.intrinsics.project(w.T_camera_board(cam, mid.outer, mid.inner) * Eigen::Vector3d(col * s, (k - 0.5) * s, 0.0),
                             &uv);
      if (uv.x() < 30 || uv.x() > 609 || uv.y() < 10 || uv.y() > 469) continue;
      const double row = std::round(uv.y());
      const double u0 = edgeColumn(w, cam, path(0.0), col, k - 0.5, row);
      const double u1 = edgeColumn(w, cam, path(x.duration), col, k - 0.5, row);
      const double um = edgeColumn(w, cam, mid, col, k - 0.5, row);
      const double L = std::abs(u1 - u0);
      ASSERT_GT(L, 5.0);
      double c, var, c_sharp, var_sharp;
      const int a = static_cast<int>(um) - 15, b = static_cast<int>(um) + 15;
      edgeMoments(e, static_cast<int>(row), a, b, &c, &var);
      edgeMoments(sharp, static_cast<int>(row), a, b, &c_sharp, &var_sharp);
      EXPECT_NEAR(std::sqrt(12.0 * var - 2.0), L, 0.03 * L) << "edge " << col << ", " << k << ": the motion's " << L << " px";
      EXPECT_NEAR(c, c_sharp, 0.02) << "edge " << col << ", " << k << ": centred on the midpoint's edge";
      EXPECT_NEAR(c, um, 0.05) << "edge " << col << ", " << k;
      ++checked;
    }
  EXPECT_GE(checked, 6);
}

// Rolling shutter: row r is the scene at r·line_delay, so the rows of a vertical edge are sheared
// by line_delay × the image velocity per row.
TEST(MotionExposure, RollingShutterShiftsRowsByLineDelayTimesVelocity) {
  const SimWorld& w = smallWorld();
  Renderer r(w, "cam0");
  const auto& cam = r.camera();
  Exposure x;
  x.line_delay = 40e-6;  // 19 ms over 480 rows
  const double rate = 15.0 * kDeg;
  const auto path = rig_sim::constantRatePath(0.0, 0.0, rate, 0.0);
  const cv::Mat e = r.renderIrradiance(path, x);
  const double s = w.board().square_size;
  int checked = 0;
  for (int col = 3; col <= 6; ++col) {
    for (int k = 0; k <= 5; ++k) {
      // Two rows 40 px apart inside square row k, along the vertical edge x = col·s.
      Eigen::Vector2d top, bottom;
      cam.intrinsics.project(w.T_camera_board(cam, 0, 0) * Eigen::Vector3d(col * s, (k + 0.2) * s, 0.0), &top);
      cam.intrinsics.project(w.T_camera_board(cam, 0, 0) * Eigen::Vector3d(col * s, (k + 0.8) * s, 0.0), &bottom);
      const int r1 = static_cast<int>(std::ceil(top.y())), r2 = static_cast<int>(std::floor(bottom.y()));
      if (r1 < 5 || r2 > 474 || top.x() < 30 || top.x() > 609 || r2 - r1 < 30) continue;
      double c1, c2, v;
      edgeMoments(e, r1, static_cast<int>(top.x()) - 12, static_cast<int>(top.x()) + 12, &c1, &v);
      edgeMoments(e, r2, static_cast<int>(bottom.x()) - 12, static_cast<int>(bottom.x()) + 12, &c2, &v);
      // Each row is the instant frame of its own time.
      const double t1 = r1 * x.line_delay, t2 = r2 * x.line_delay;
      const cv::Mat f1 = r.renderIrradiance(path(t1).outer, path(t1).inner);
      const cv::Mat f2 = r.renderIrradiance(path(t2).outer, path(t2).inner);
      double i1, i2;
      edgeMoments(f1, r1, static_cast<int>(top.x()) - 12, static_cast<int>(top.x()) + 12, &i1, &v);
      edgeMoments(f2, r2, static_cast<int>(bottom.x()) - 12, static_cast<int>(bottom.x()) + 12, &i2, &v);
      EXPECT_NEAR(c1, i1, 0.01);
      EXPECT_NEAR(c2, i2, 0.01);
      // The shear: the difference to a global-shutter frame at t1 grows by line_delay·(r2 - r1)·du/dt.
      const double du_dt = (edgeColumn(w, cam, path(t2 + 1e-3), col, k + 0.5, r2) -
                            edgeColumn(w, cam, path(t2 - 1e-3), col, k + 0.5, r2)) / 2e-3;
      double g2;
      edgeMoments(f1, r2, static_cast<int>(bottom.x()) - 12, static_cast<int>(bottom.x()) + 12, &g2, &v);
      const double predicted = x.line_delay * (r2 - r1) * du_dt;
      EXPECT_GT(std::abs(predicted), 0.3);
      EXPECT_NEAR(c2 - g2, predicted, 0.02) << "rows " << r1 << ".." << r2;
      ++checked;
    }
  }
  EXPECT_GE(checked, 3);
}

// A rolling shutter with an exposure: row r is the global-shutter exposure of the motion from
// r·line_delay on.
TEST(MotionExposure, RollingShutterRowsAreExposuresOfTheirOwnTime) {
  const SimWorld& w = smallWorld();
  Renderer r(w, "cam0");
  const auto& cam = r.camera();
  Exposure x;
  x.line_delay = 40e-6;
  x.duration = 0.004;
  const auto path = rig_sim::constantRatePath(0.0, 0.0, 15.0 * kDeg, 0.0);
  const cv::Mat e = r.renderIrradiance(path, x);
  const double s = w.board().square_size;
  int checked = 0;
  for (int col = 2; col <= 7; col += 5)
    for (int k = 1; k <= 5; k += 2) {
      Eigen::Vector2d uv;
      cam.intrinsics.project(w.T_camera_board(cam, 0, 0) * Eigen::Vector3d(col * s, (k - 0.5) * s, 0.0), &uv);
      const int row = static_cast<int>(std::round(uv.y()));
      if (row < 5 || row > 474 || uv.x() < 30 || uv.x() > 609) continue;
      const double t = row * x.line_delay;
      Exposure global;
      global.duration = x.duration;
      const cv::Mat g = r.renderIrradiance([&](double q) { return path(t + q); }, global);
      double c, v, cg, vg;
      edgeMoments(e, row, static_cast<int>(uv.x()) - 15, static_cast<int>(uv.x()) + 15, &c, &v);
      edgeMoments(g, row, static_cast<int>(uv.x()) - 15, static_cast<int>(uv.x()) + 15, &cg, &vg);
      EXPECT_NEAR(c, cg, 0.01) << "row " << row;
      EXPECT_NEAR(std::sqrt(v), std::sqrt(vg), 0.01 * std::sqrt(vg)) << "row " << row;
      EXPECT_GT(std::sqrt(12.0 * vg - 2.0), 1.0);  // the exposure's blur is there
      ++checked;
    }
  EXPECT_GE(checked, 4);
}

// The automatic sub-frame step (a third of the optical blur) against one three times finer: the
// frames agree to a grey level, and the number of sub-frames follows the image travel.
TEST(MotionExposure, SubframesConvergeAndFollowTheTravel) {
  Renderer r(smallWorld(), "cam0");
  r.setSensorEffects(true, true, false);
  Exposure x;
  x.duration = 0.005;
  const auto path = rig_sim::constantRatePath(0.0, 0.0, 10.0 * kDeg, -3.0 * kDeg);
  const double travel = r.peakImageTravel(path, 0.0, x.duration);
  EXPECT_NEAR(travel, 1255 * std::hypot(10.0, 3.0) * kDeg * x.duration, 0.15 * travel);
  const cv::Mat coarse = r.renderMono8(path, x);
  EXPECT_EQ(r.lastSubframes(), static_cast<int>(std::ceil(travel / (r.camera().image.blur_sigma / 3.0))));
  x.max_step_px = r.camera().image.blur_sigma / 9.0;
  const cv::Mat fine = r.renderMono8(path, x);
  EXPECT_EQ(r.lastSubframes(), static_cast<int>(std::ceil(travel / x.max_step_px)));
  EXPECT_LE(cv::norm(coarse, fine, cv::NORM_INF), 1.0);
}

TEST(SampledJointPath, InterpolatesStatesWithAndWithoutVelocities) {
  // Constant acceleration: the Hermite curve through angles and velocities is exact.
  auto q = [](double t) { return 0.1 + 0.3 * t + 0.5 * 2.0 * t * t; };
  auto v = [](double t) { return 0.3 + 2.0 * t; };
  SampledJointPath h;
  for (int i = 0; i <= 10; ++i) {
    const double t = 100.0 + 0.01 * i;
    EXPECT_TRUE(h.add({t, {q(t - 100.0), -q(t - 100.0)}, {v(t - 100.0), -v(t - 100.0)}, true}));
  }
  EXPECT_FALSE(h.add({100.05, {0, 0}, {0, 0}, true}));  // not after the last: dropped
  for (double t = 100.0; t <= 100.1; t += 0.0037) {
    EXPECT_NEAR(h.at(t).outer, q(t - 100.0), 1e-12);
    EXPECT_NEAR(h.at(t).inner, -q(t - 100.0), 1e-12);
  }
  EXPECT_DOUBLE_EQ(h.at(99.0).outer, q(0.0));                         // before: the first state
  EXPECT_NEAR(h.at(100.12).outer, q(0.1) + v(0.1) * 0.02, 1e-12);      // after: on at the last velocity
  EXPECT_NEAR(h.at(101.0).outer, q(0.1) + v(0.1) * 0.05, 1e-12);       // for at most 50 ms
  // A frame's path: s after its start, from a copy of the states it needs.
  const rig_sim::JointPath p = h.framePath(100.031, 0.02);
  h.clear();
  EXPECT_NEAR(p(0.0).outer, q(0.031), 1e-12);
  EXPECT_NEAR(p(0.02).outer, q(0.051), 1e-12);

  // Without velocities: linear; forgetBefore keeps the state before the cut.
  SampledJointPath l;
  l.add({1.0, {0.0, 1.0}, {}, false});
  l.add({2.0, {1.0, 3.0}, {}, false});
  l.add({3.0, {1.0, 3.0}, {}, false});
  EXPECT_DOUBLE_EQ(l.at(1.25).outer, 0.25);
  EXPECT_DOUBLE_EQ(l.at(1.25).inner, 1.5);
  EXPECT_DOUBLE_EQ(l.at(5.0).outer, 1.0);  // no velocity: held
  l.forgetBefore(2.5);
  EXPECT_EQ(l.size(), 2u);
  EXPECT_DOUBLE_EQ(l.front().stamp, 2.0);
  const SampledJointPath part = l.slice(2.2, 2.4);
  EXPECT_EQ(part.size(), 2u);
}
