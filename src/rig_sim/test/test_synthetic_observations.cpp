// The suite's generator of noisy synthetic observations (synthetic_observations.h).
#include "rig_sim/synthetic_observations.h"

#include <gtest/gtest.h>

#include <cmath>

using rig_sim::NoisyObservations;
using rig_sim::ObservationNoise;
using rig_sim::SimWorld;
namespace tc = turntable_calibration;

namespace {
constexpr double kDeg = M_PI / 180.0;

std::vector<tc::Observation> grid(const SimWorld& w) {
  std::vector<tc::Observation> out;
  for (int a = -2; a <= 2; ++a)
    for (int i = -2; i <= 2; ++i) out.push_back(rig_sim::exactSimObservation(w, 0, 0, a * 3 * kDeg, i * 3 * kDeg));
  return out;
}
}  // namespace

TEST(SyntheticObservations, ExactObservationIsTheSimWorldsProjection) {
  const SimWorld w = SimWorld::loadFile(RIG_SIM_DEFAULT_WORLD);
  const auto o = rig_sim::exactSimObservation(w, 0, 0, 0.0, 0.0);
  EXPECT_EQ(o.camera, 0);
  EXPECT_EQ(o.placement, 0);
  const auto truth = w.projectCorners(w.cameras()[0], 0.0, 0.0, 0);
  size_t k = 0;
  for (const auto& p : truth) {
    if (!p.in_image) continue;
    ASSERT_LT(k, o.corners.size());
    EXPECT_EQ(o.corner_ids[k], p.row * w.placements()[0].board.cols + p.col);
    EXPECT_EQ(o.corners[k], p.uv);
    ++k;
  }
  EXPECT_EQ(k, o.corners.size());
  EXPECT_GT(k, 20u);
}

TEST(SyntheticObservations, NoiseHasTheGivenSpreadAndKeepsTheTrueCorners) {
  const SimWorld w = SimWorld::loadFile(RIG_SIM_DEFAULT_WORLD);
  const auto exact = grid(w);
  // Without noise: unchanged.
  const auto same = NoisyObservations(ObservationNoise(), 7)(exact);
  for (size_t i = 0; i < exact.size(); ++i) {
    EXPECT_EQ(same[i].corners, exact[i].corners);
    EXPECT_EQ(same[i].outer, exact[i].outer);
  }
  ObservationNoise n;
  n.corner_px = 0.2;
  n.encoder_rad = 1e-5;
  const auto noisy = NoisyObservations(n, 7)(exact);
  double s2 = 0.0, e2 = 0.0;
  int nc = 0, ne = 0;
  for (size_t i = 0; i < exact.size(); ++i) {
    ASSERT_EQ(noisy[i].corners.size(), exact[i].corners.size());
    EXPECT_EQ(noisy[i].corner_ids, exact[i].corner_ids);
    for (size_t k = 0; k < exact[i].corners.size(); ++k) {
      s2 += (noisy[i].corners[k] - exact[i].corners[k]).squaredNorm();
      nc += 2;
    }
    e2 += std::pow(noisy[i].outer - exact[i].outer, 2) + std::pow(noisy[i].inner - exact[i].inner, 2);
    ne += 2;
  }
  EXPECT_NEAR(std::sqrt(s2 / nc), 0.2, 0.01);
  EXPECT_NEAR(std::sqrt(e2 / ne), 1e-5, 0.3e-5);
  // Same seed, same noise; another seed, other noise.
  EXPECT_EQ(NoisyObservations(n, 7)(exact)[3].corners, noisy[3].corners);
  EXPECT_NE(NoisyObservations(n, 8)(exact)[3].corners, noisy[3].corners);
}

TEST(SyntheticObservations, DrawsImageAfterImage) {
  // The noise of an image does not depend on the images after it: one at a time or all at
  // once from the same seed give the same sequence.
  const SimWorld w = SimWorld::loadFile(RIG_SIM_DEFAULT_WORLD);
  const auto exact = grid(w);
  ObservationNoise n;
  n.corner_px = 0.1;
  n.encoder_rad = 2e-6;
  const auto all = NoisyObservations(n, 3)(exact);
  NoisyObservations one(n, 3);
  for (size_t i = 0; i < exact.size(); ++i) {
    const auto o = one(exact[i]);
    EXPECT_EQ(o.corners, all[i].corners);
    EXPECT_EQ(o.outer, all[i].outer);
    EXPECT_EQ(o.inner, all[i].inner);
  }
}
