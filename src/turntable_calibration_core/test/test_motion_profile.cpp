// The turntable's motion model (motion_profile.h): closed-form durations, a continuous profile whose
// velocity is the derivative of its position, and the ringing's rate the derivative of its offset
// (independent oracles: the textbook durations, central differences).
#include "turntable_calibration_core/motion_profile.h"

#include "turntable_calibration_core/exceptions.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

using namespace turntable_calibration;

TEST(MotionProfile, DurationsAreTheTrapezoidsAndTheTrianglesClosedForm) {
  // vmax 10 deg/s, 20 deg/s²: a trapezoid beyond vmax²/amax = 5 deg, a triangle below.
  EXPECT_DOUBLE_EQ(trapezoidMoveSeconds(30.0, 10.0, 20.0), 30.0 / 10.0 + 10.0 / 20.0);
  EXPECT_DOUBLE_EQ(trapezoidMoveSeconds(-30.0, 10.0, 20.0), 3.5);
  EXPECT_DOUBLE_EQ(trapezoidMoveSeconds(3.0, 10.0, 20.0), 2.0 * std::sqrt(3.0 / 20.0));
  EXPECT_NEAR(trapezoidMoveSeconds(5.0, 10.0, 20.0), 1.0, 1e-12);  // both forms meet at vmax²/amax
  EXPECT_EQ(trapezoidMoveSeconds(0.0, 10.0, 20.0), 0.0);
  EXPECT_THROW(trapezoidMoveSeconds(1.0, 0.0, 20.0), InvalidInput);
  EXPECT_THROW(trapezoidMoveSeconds(1.0, 10.0, -1.0), InvalidInput);
}

TEST(MotionProfile, StateIsContinuousAndItsVelocityIsTheDerivative) {
  for (const double to : {0.3, -0.02, 0.05}) {  // rad: a trapezoid and two triangles at 0.17 rad/s, 0.35 rad/s²
    const TrapezoidMove m(2.0, 0.1, to, 0.17, 0.35);
    double q, v;
    m.state(1.0, &q, &v);
    EXPECT_EQ(q, 0.1);
    EXPECT_EQ(v, 0.0);
    m.state(m.end() + 1.0, &q, &v);
    EXPECT_EQ(q, to);
    EXPECT_EQ(v, 0.0);
    double peak = 0.0;
    for (double t = 2.0; t < m.end(); t += m.duration / 97.0) {
      const double h = 1e-6;
      double qa, qb, va, vb;
      m.state(t - h, &qa, &va);
      m.state(t + h, &qb, &vb);
      m.state(t, &q, &v);
      EXPECT_NEAR((qb - qa) / (2 * h), v, 1e-6) << t;
      EXPECT_LE(std::abs(v), 0.17 + 1e-12);
      peak = std::max(peak, std::abs(v));
    }
    EXPECT_NEAR(peak, m.peak_velocity, 0.01);
  }
}

TEST(MotionProfile, RingingDecaysAndItsRateIsTheDerivative) {
  const Ringing r{2e-5, 3.0, 0.4};
  double o, rate;
  r.at(0.0, &o, &rate);
  EXPECT_EQ(o, 0.0);
  r.at(-1.0, &o, &rate);
  EXPECT_EQ(o, 0.0);
  for (double u = 0.01; u < 2.0; u += 0.037) {
    const double h = 1e-7;
    double oa, ob, ra, rb;
    r.at(u - h, &oa, &ra);
    r.at(u + h, &ob, &rb);
    r.at(u, &o, &rate);
    EXPECT_NEAR((ob - oa) / (2 * h), rate, 1e-9) << u;
    EXPECT_NEAR(o, 2e-5 * std::exp(-u / 0.4) * std::sin(2 * M_PI * 3.0 * u), 1e-18);
  }
}
