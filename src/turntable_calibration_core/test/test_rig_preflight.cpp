// What the preflight measures (rig_preflight.h), on traces and corners made here with known truth:
// the ringing of motion_profile.h's model (the sim turntable's) plus white noise, correlated noise,
// and corners scattered by a known sigma.
#include "turntable_calibration_core/rig_preflight.h"

#include "turntable_calibration_core/exceptions.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace turntable_calibration;

namespace {
constexpr double kArcsec = M_PI / (180.0 * 3600.0);

// A 100 Hz trace from the end of a move: rest + the core's ringing (optionally with a phase by
// starting it `lead` s before the end of the motion) + white noise.
void trace(double amp_arcsec, double f, double tau, double noise_arcsec, double seconds, unsigned seed,
           std::vector<double>* t, std::vector<double>* x, double lead = 0.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise_arcsec > 0.0 ? noise_arcsec * kArcsec : 1.0);
  const double on = noise_arcsec > 0.0 ? 1.0 : 0.0;
  Ringing r;
  r.amplitude = amp_arcsec * kArcsec, r.frequency_hz = f, r.time_constant_s = tau;
  t->clear(), x->clear();
  for (double u = 0.0; u <= seconds; u += 0.01) {
    double o, v;
    r.at(u + lead, &o, &v);
    t->push_back(10.0 + u);
    x->push_back(0.3 + o + on * n(rng));
  }
}
}  // namespace

TEST(RigPreflight, RingingOfTheSimTurntableIsRecoveredFromItsTrace) {
  // config/turntable.yaml's sim ringing: 30" at 5 Hz decaying with 0.15 s, 1" encoder noise.
  for (unsigned seed = 1; seed <= 5; ++seed) {
    std::vector<double> t, x;
    trace(30.0, 5.0, 0.15, 1.0, 1.5, seed, &t, &x);
    const RingingFit f = fitRinging(t, x, 10.0, 1.0 * kArcsec);
    ASSERT_TRUE(f.resolved) << f.note;
    EXPECT_NEAR(f.amplitude / kArcsec, 30.0, 1.5) << seed;
    EXPECT_NEAR(f.frequency_hz, 5.0, 0.05) << seed;
    EXPECT_NEAR(f.time_constant_s, 0.15, 0.01) << seed;
    EXPECT_NEAR(f.rest, 0.3, 0.3 * kArcsec) << seed;
    EXPECT_NEAR(f.residual_rms / kArcsec, 1.0, 0.1) << seed;  // what is left is the noise
    // the envelope left after 0.47 s (a 0.2 s dwell entered at 5"): 30·exp(-0.47/0.15) = 1.31"
    EXPECT_NEAR(f.envelope(0.47) / kArcsec, 30.0 * std::exp(-0.47 / 0.15), 0.2) << seed;
    EXPECT_NEAR(f.timeToDecayTo(0.1 * kArcsec), 0.15 * std::log(300.0), 0.05) << seed;
  }
}

TEST(RigPreflight, RingingWithAPhaseAndOtherFrequencies) {
  // A mount that started ringing before the profile ended, slower and faster than the sim's.
  for (const double f0 : {2.0, 12.0}) {
    std::vector<double> t, x;
    trace(12.0, f0, 0.3, 0.5, 2.0, 7, &t, &x, 0.04);
    const RingingFit f = fitRinging(t, x, 10.0, 0.5 * kArcsec);
    ASSERT_TRUE(f.resolved) << f.note;
    EXPECT_NEAR(f.frequency_hz, f0, 0.02 * f0);
    EXPECT_NEAR(f.time_constant_s, 0.3, 0.045) << f0 << " Hz";  // 1-sigma about 4 % here (8 seeds: 0.287-0.337)
    // envelope at u = 0: the amplitude 12" decayed by the 0.04 s lead
    EXPECT_NEAR(f.amplitude / kArcsec, 12.0 * std::exp(-0.04 / 0.3), 0.6);
  }
}

TEST(RigPreflight, SeveralMovesFittedTogetherTellTheEnvelopeAtTheSettle) {
  // 2" noise, 20" at 6 Hz with 0.2 s: the envelope 0.6 s after the motion (1.0") is an
  // extrapolation; six moves with one shape pin it down far better than each alone.
  double worst_single = 0.0, worst_joint = 0.0;
  for (unsigned seed = 1; seed <= 6; ++seed) {
    std::vector<RingingTrace> traces(6);
    for (unsigned k = 0; k < traces.size(); ++k) {
      trace(20.0, 6.0, 0.2, 2.0, 2.5, 100 * seed + k, &traces[k].t, &traces[k].angle);
      traces[k].motion_end = 10.0;
    }
    const auto joint = fitRingingJoint(traces, 2.0 * kArcsec);
    const double truth = 20.0 * std::exp(-0.6 / 0.2);
    for (size_t k = 0; k < traces.size(); ++k) {
      const RingingFit one = fitRinging(traces[k].t, traces[k].angle, 10.0, 2.0 * kArcsec);
      ASSERT_TRUE(joint[k].resolved) << joint[k].note;
      worst_single = std::max(worst_single, std::abs(one.envelope(0.6) / kArcsec / truth - 1.0));
      worst_joint = std::max(worst_joint, std::abs(joint[k].envelope(0.6) / kArcsec / truth - 1.0));
      EXPECT_NEAR(joint[k].time_constant_s, 0.2, 0.02);
      EXPECT_NEAR(joint[k].frequency_hz, 6.0, 0.1);
    }
  }
  EXPECT_LT(worst_joint, 0.2) << "single traces: " << worst_single;
  EXPECT_LT(worst_joint, worst_single);
}

TEST(RigPreflight, NoRingingIsNotInventedFromNoise) {
  for (unsigned seed = 1; seed <= 10; ++seed) {
    std::vector<double> t, x;
    trace(0.0, 5.0, 0.15, 1.0, 1.5, seed, &t, &x);
    const RingingFit f = fitRinging(t, x, 10.0, 1.0 * kArcsec);
    EXPECT_FALSE(f.resolved) << seed << ": " << f.amplitude / kArcsec << "\" at " << f.frequency_hz << " Hz";
    EXPECT_EQ(f.envelope(0.2), 0.0);
    EXPECT_NEAR(f.residual_rms / kArcsec, 1.0, 0.15);
  }
  // an exact reading (an emulator): nothing, not a ringing of 0"
  {
    std::vector<double> t, x;
    trace(0.0, 5.0, 0.15, 0.0, 1.5, 1, &t, &x);
    x[40] += 1e-12;
    EXPECT_FALSE(fitRinging(t, x, 10.0, kArcsec).resolved);
  }
  // only samples before the end of the motion, or mismatched input
  std::vector<double> t, x;
  trace(30.0, 5.0, 0.15, 1.0, 1.5, 1, &t, &x);
  EXPECT_FALSE(fitRinging(t, x, 100.0, kArcsec).resolved);
  x.pop_back();
  EXPECT_THROW(fitRinging(t, x, 10.0, kArcsec), InvalidInput);
  x.push_back(NAN);
  EXPECT_THROW(fitRinging(t, x, 10.0, kArcsec), InvalidInput);
}

TEST(RigPreflight, StandstillNoisePerSampleAndOfTheWindowMean) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 2.0 * kArcsec);
  std::vector<std::vector<std::pair<double, double>>> white(4), creeping(4);
  for (int s = 0; s < 4; ++s) {
    double ar = 0.0;
    for (int i = 0; i < 300; ++i) {  // 3 s at 100 Hz per hold
      const double t = 100.0 * s + 0.01 * i;
      white[s].push_back({t, 0.1 * s + n(rng)});
      ar = 0.9 * ar + n(rng) * std::sqrt(1.0 - 0.81);  // correlated noise of the same per-sample sigma
      creeping[s].push_back({t, 0.1 * s + ar});
    }
  }
  const StandstillNoise w = measureStandstillNoise(white, 0.1);
  EXPECT_EQ(w.samples, 1200);
  EXPECT_EQ(w.windows, 116);  // 29 whole windows of 0.1 s in 0.00 ... 2.99 s
  EXPECT_NEAR(w.sample_sigma / kArcsec, 2.0, 0.1);
  EXPECT_NEAR(w.window_mean_sigma / kArcsec, 2.0 / std::sqrt(10.0), 0.12);
  EXPECT_NEAR(w.white_window_mean_sigma / kArcsec, 2.0 / std::sqrt(10.0), 0.05);
  // correlated: the window mean keeps much more of the noise than white noise would
  const StandstillNoise c = measureStandstillNoise(creeping, 0.1);
  EXPECT_NEAR(c.sample_sigma / kArcsec, 2.0, 0.3);
  EXPECT_GT(c.window_mean_sigma, 2.0 * c.white_window_mean_sigma);
  EXPECT_THROW(measureStandstillNoise({{{0.0, 0.0}, {0.01, 0.0}}}, 0.1), InvalidInput);
  EXPECT_THROW(measureStandstillNoise(white, 0.0), InvalidInput);
}

TEST(RigPreflight, CornerSpreadOfRepeatedExposures) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 0.01);
  std::vector<Observation> images(8);
  for (int k = 0; k < 8; ++k) {
    for (int i = 0; i < 54; ++i) {
      if (k % 2 == 1 && i < 10) continue;  // partial views: ids decide which corner is which
      images[k].corner_ids.push_back(i);
      images[k].corners.push_back(Eigen::Vector2d(100.0 + 20 * (i % 9), 80.0 + 20 * (i / 9)) +
                                  Eigen::Vector2d(n(rng), n(rng)));
    }
  }
  const CornerSpread s = measureCornerSpread(images);
  EXPECT_EQ(s.images, 8);
  EXPECT_EQ(s.corners, 54);
  EXPECT_NEAR(s.sigma_px, 0.01, 0.001);
  EXPECT_LT(s.max_shift_px, 0.01);
  // one exposure of a scene that moved by 0.2 px
  for (auto& c : images[3].corners) c.x() += 0.2;
  EXPECT_GT(measureCornerSpread(images).max_shift_px, 0.1);
  EXPECT_THROW(measureCornerSpread({images[0]}), InvalidInput);
}
