// The standstill definition (standstill.h): angles as the main evidence, the reported velocity as
// a second witness, the window [t - before, t + exposure].
#include "turntable_calibration_core/standstill.h"

#include "turntable_calibration_core/exceptions.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

using namespace turntable_calibration;

namespace {

constexpr double kArcsec = M_PI / (180.0 * 3600.0);

// 100 Hz samples from t0 to t1 of angle(t) with Gaussian encoder noise; reported velocity v(t).
template <class Angle, class Velocity>
std::vector<EncoderSample> samples(double t0, double t1, Angle angle, Velocity velocity, double noise, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise);
  std::vector<EncoderSample> out;
  for (int k = 0; t0 + 0.01 * k <= t1 + 1e-9; ++k) {
    const double t = t0 + 0.01 * k;
    out.push_back({t, 0.1 + angle(t) + n(rng), -0.2 + angle(t) + n(rng), velocity(t), velocity(t)});
  }
  return out;
}

}  // namespace

TEST(Standstill, StillWithEncoderNoiseAndDitheringVelocityIsStill) {
  StandstillCriterion c;  // 1 arcsec noise, 8 sigmas, 1e-3 rad/s
  // A servo reporting a velocity dither of ±0.05°/s (above max_velocity) while the angles stand.
  const double dither = 0.05 * M_PI / 180.0;
  int refused = 0;
  for (unsigned seed = 1; seed <= 200; ++seed) {
    const auto s = samples(0.0, 2.0, [](double) { return 0.0; },
                           [&](double t) { return dither * std::sin(2 * M_PI * 7.0 * t); }, 1.0 * kArcsec, seed);
    const StandstillVerdict v = judgeStandstill(c, s, 1.0, 0.02);
    refused += !v.still;
    ASSERT_GE(v.samples, 12);  // 0.90 .. 1.02
    EXPECT_NEAR(v.outer, 0.1, 1.5 * kArcsec);
    EXPECT_NEAR(v.inner, -0.2, 1.5 * kArcsec);
  }
  EXPECT_EQ(refused, 0);
}

TEST(Standstill, SamplesAfterTheExposureAreNotEvidence) {
  StandstillCriterion c;
  // Still until 1.015 s, then the next move accelerates at 20°/s².
  const double acc = 20.0 * M_PI / 180.0;
  auto angle = [&](double t) { return t > 1.015 ? 0.5 * acc * (t - 1.015) * (t - 1.015) : 0.0; };
  auto vel = [&](double t) { return t > 1.015 ? acc * (t - 1.015) : 0.0; };
  const auto s = samples(0.0, 2.0, angle, vel, 0.5 * kArcsec);
  // Exposure 1.000 .. 1.010: still, whatever comes 5 ms later.
  EXPECT_TRUE(judgeStandstill(c, s, 1.0, 0.01).still);
  // An exposure that lasts into the move is refused by the angles.
  const StandstillVerdict v = judgeStandstill(c, s, 1.0, 0.2);
  EXPECT_FALSE(v.still);
  EXPECT_EQ(v.refused_by, StandstillEvidence::kAngles);
  EXPECT_NE(v.reason.find("evidence: angles"), std::string::npos) << v.reason;
}

TEST(Standstill, DuringAMoveIsRefusedByTheAngles) {
  StandstillCriterion c;
  const double w = 10.0 * M_PI / 180.0;  // 10°/s
  const auto s = samples(0.0, 2.0, [&](double t) { return w * t; }, [&](double) { return w; }, 1.0 * kArcsec);
  const StandstillVerdict v = judgeStandstill(c, s, 1.0);
  EXPECT_FALSE(v.still);
  EXPECT_EQ(v.refused_by, StandstillEvidence::kAngles);
  EXPECT_NEAR(v.spread, w * 0.1, 5 * kArcsec);
  EXPECT_NEAR(v.threshold, c.noise_sigmas * c.encoder_noise + c.max_velocity * 0.1, 1e-12);
}

TEST(Standstill, SlowCreepAtTheThresholdRate) {
  StandstillCriterion c;
  c.encoder_noise = 0.0;  // noise-free encoder: only the drift allowance remains
  for (double rate : {0.5e-3, 2e-3}) {
    const auto s = samples(0.0, 2.0, [&](double t) { return rate * t; }, [](double) { return 0.0; }, 0.0);
    EXPECT_EQ(judgeStandstill(c, s, 1.0).still, rate < c.max_velocity) << rate;
  }
}

TEST(Standstill, VelocityWitnessDecidesOnlyWhenTheAnglesCannot) {
  StandstillCriterion c;
  // One sample in the window (a 10 Hz controller), reporting 0.2°/s.
  std::vector<EncoderSample> s{{0.95, 0.1, 0.2, 0.2 * M_PI / 180, 0.0}};
  StandstillVerdict v = judgeStandstill(c, s, 1.0);
  EXPECT_FALSE(v.still);
  EXPECT_EQ(v.refused_by, StandstillEvidence::kVelocity);
  EXPECT_NE(v.reason.find("evidence: reported velocity"), std::string::npos) << v.reason;
  s[0].v_outer = 0.0;
  EXPECT_TRUE(judgeStandstill(c, s, 1.0).still);
  // No sample at all in the window.
  v = judgeStandstill(c, s, 3.0);
  EXPECT_FALSE(v.still);
  EXPECT_EQ(v.refused_by, StandstillEvidence::kNone);
  EXPECT_NE(v.reason.find("no turntable joint state"), std::string::npos);
}

TEST(Standstill, ValidateNamesTheParameter) {
  StandstillCriterion c;
  c.before = -1;
  try {
    c.validate();
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("before"), std::string::npos);
  }
  c = StandstillCriterion();
  c.encoder_noise = 0;
  c.max_velocity = 0;
  EXPECT_THROW(c.validate(), InvalidInput);
}

TEST(Standstill, AnglesSigmaIsTheMeansErrorAtTheExposure) {
  // The mean's 1-sigma as the exposure's angles (StandstillVerdict::outer_sigma): over many
  // windows it matches the actual error of the mean against the true angle at the exposure,
  // with noise alone and with a ringing inside the window (which the mean does not remove).
  StandstillCriterion c;  // 1 arcsec noise
  // motion 0: none; 1: a 4 arcsec ringing at 5 Hz; 2: a drift of 60 arcsec/s (6 arcsec over W).
  for (const int motion : {0, 1, 2}) {
    double s2_err = 0.0, s2_sigma = 0.0;
    const int n = 400;
    for (int k = 0; k < n; ++k) {
      const double phase = 2 * M_PI * k / 37.0, sign = k % 2 ? 1.0 : -1.0;
      auto angle = [&](double t) {
        return motion == 1 ? 4.0 * kArcsec * std::sin(2 * M_PI * 5.0 * t + phase)
                           : motion == 2 ? sign * 60.0 * kArcsec * (t - 1.0) : 0.0;
      };
      const auto s = samples(0.0, 2.0, angle, [](double) { return 0.0; }, 1.0 * kArcsec, 50 + k);
      const StandstillVerdict v = judgeStandstill(c, s, 1.0, 0.0);
      ASSERT_TRUE(v.still);
      s2_err += std::pow(v.outer - (0.1 + angle(1.0)), 2);
      s2_sigma += v.outer_sigma * v.outer_sigma;
    }
    const double ratio = std::sqrt(s2_err / s2_sigma);
    std::cout << (motion == 0 ? "still" : motion == 1 ? "ringing" : "drift") << ": actual error / sigma RMS " << ratio << ", sigma RMS "
              << std::sqrt(s2_sigma / n) / kArcsec << " arcsec\n";
    EXPECT_GT(ratio, 0.75);
    EXPECT_LT(ratio, 1.33);
  }
}
