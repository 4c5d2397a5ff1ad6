// Pairing at speed (issue 32): pairing.mode moving, the angles of every image interpolated at its
// exposure's midpoint (core exposure_interpolation.h through JointStateBuffer). The oracle is the
// synthetic trajectory itself: the true angles at each midpoint, known in closed form, against which
// the interpolated angles' bias and their reported sigma are measured on noisy joint states.
#include "turntable_calibration/calibration_config.h"
#include "turntable_calibration/calibration_session.h"
#include "turntable_calibration/joint_state_buffer.h"

#include <turntable_calibration_core/exceptions.h>
#include <turntable_calibration_io/observations_file.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <vector>

using namespace turntable_calibration;

namespace {

constexpr double kArcsec = M_PI / (180.0 * 3600.0);
constexpr double kDeg = M_PI / 180.0;

// A trajectory of both axes: angle and velocity at t.
struct Trajectory {
  std::function<double(double)> outer, inner, outer_rate, inner_rate;
};

// Joint states at `rate` Hz from t0 to t1 with Gaussian encoder noise (`noise` rad per sample and
// axis) and a stamp jitter of ±jitter s; samples in [gap_from, gap_to) are lost.
JointStateBuffer joints(const PairingOptions& o, const Trajectory& tr, double t0, double t1, double rate, double noise,
                        std::mt19937& rng, double jitter = 0.0, double gap_from = 0.0, double gap_to = 0.0) {
  JointStateBuffer b(o);
  std::normal_distribution<double> n(0.0, noise);
  std::uniform_real_distribution<double> j(-jitter, jitter);
  for (int k = 0; t0 + k / rate <= t1; ++k) {
    const double t = t0 + k / rate + (jitter > 0 ? j(rng) : 0.0);
    if (t >= gap_from && t < gap_to) continue;
    b.add(t, tr.outer(t) + n(rng), tr.inner(t) + n(rng), tr.outer_rate(t), tr.inner_rate(t));
  }
  return b;
}

PairingOptions moving(double encoder_noise = kArcsec) {
  PairingOptions o;
  o.mode = PairingMode::kMoving;
  o.standstill.encoder_noise = encoder_noise;
  return o;  // 0.1 s window, 0.02 rad/s² (defaults)
}

// Exposure stamps over [t0, t1], one every `spacing` s (the windows of 0.1 s do not overlap:
// independent errors), each at a random phase against the joint states.
std::vector<double> stamps(double t0, double t1, double spacing, std::mt19937& rng) {
  std::uniform_real_distribution<double> phase(0.0, 0.01);
  std::vector<double> out;
  for (double t = t0; t < t1; t += spacing) out.push_back(t + phase(rng));
  return out;
}

// Error statistics of interpolated angles against the truth.
struct Spread {
  int n = 0;
  double sum = 0.0, sum2 = 0.0, sigma2 = 0.0, z2 = 0.0, zmax = 0.0;
  void add(double err, double sigma) {
    ++n;
    sum += err;
    sum2 += err * err;
    sigma2 += sigma * sigma;
    z2 += (err / sigma) * (err / sigma);
    zmax = std::max(zmax, std::abs(err / sigma));
  }
  double bias() const { return sum / n; }
  double empirical() const { return std::sqrt(sum2 / n - bias() * bias()); }
  double reported() const { return std::sqrt(sigma2 / n); }
  double ratio() const { return reported() / empirical(); }  // reported / empirical
  double biasInSigmas() const { return bias() / (empirical() / std::sqrt(n)); }
};

}  // namespace

TEST(PairingAtSpeed, ConstantVelocitySweepIsUnbiasedAndItsSigmaIsTheSpread) {
  // The outer axis sweeps at 2°/s, the inner at -0.5°/s; 100 Hz joint states with 1" noise and
  // ±0.5 ms stamp jitter; images with a 2 ms exposure at random phases, 0.12 s apart (no two
  // share a joint state); 70 sweeps of 4 s.
  const double w_o = 2.0 * kDeg, w_i = -0.5 * kDeg, noise = 1.0 * kArcsec, exposure = 0.002;
  Trajectory tr{[&](double t) { return 0.1 + w_o * t; }, [&](double t) { return -0.05 + w_i * t; },
                [&](double) { return w_o; }, [&](double) { return w_i; }};
  std::mt19937 rng(32);
  Spread so, si, ro;
  int refused = 0;
  for (int sweep = 0; sweep < 70; ++sweep) {
    const JointStateBuffer b = joints(moving(), tr, 0.0, 4.0, 100.0, noise, rng, 0.0005);
    for (const double t : stamps(0.2, 3.8, 0.12, rng)) {
      const double tm = t + 0.5 * exposure;
      const PairingResult r = b.pair(t, exposure);
      if (!r.ok) {
        ++refused;
        ADD_FAILURE() << r.reason;
        continue;
      }
      so.add(r.outer - tr.outer(tm), r.outer_sigma);
      si.add(r.inner - tr.inner(tm), r.inner_sigma);
      ro.add(r.outer_rate - w_o, r.interpolated.outer_rate_sigma);
      EXPECT_NEAR(r.interpolated.midpoint, tm, 1e-12);
    }
  }
  std::printf("[figures] constant velocity, %d images: outer bias %.4f\" (%.2f sigma of the mean), empirical %.3f\", "
              "reported %.3f\", ratio %.3f; inner bias %.4f\" (%.2f), empirical %.3f\", reported %.3f\", ratio %.3f; "
              "rate error rms %.2e deg/s (bias %.2f sigma of the mean, sigma ratio %.3f, normalized rms %.3f); normalized "
              "error rms %.3f / %.3f, max %.2f\n",
              so.n, so.bias() / kArcsec, so.biasInSigmas(), so.empirical() / kArcsec, so.reported() / kArcsec,
              so.ratio(), si.bias() / kArcsec, si.biasInSigmas(), si.empirical() / kArcsec, si.reported() / kArcsec,
              si.ratio(), std::sqrt(ro.sum2 / ro.n) / kDeg, ro.biasInSigmas(), ro.ratio(), std::sqrt(ro.z2 / ro.n),
              std::sqrt(so.z2 / so.n), std::sqrt(si.z2 / si.n),
              std::max(so.zmax, si.zmax));
  EXPECT_EQ(refused, 0);
  // Unbiased: the mean error within 3 standard errors, and below 0.05".
  EXPECT_LT(std::abs(so.biasInSigmas()), 3.0);
  EXPECT_LT(std::abs(si.biasInSigmas()), 3.0);
  EXPECT_LT(std::abs(so.bias()), 0.05 * kArcsec);
  EXPECT_LT(std::abs(si.bias()), 0.05 * kArcsec);
  // The reported sigma is the spread, within 20 %.
  EXPECT_GT(so.ratio(), 0.8);
  EXPECT_LT(so.ratio(), 1.2);
  EXPECT_GT(si.ratio(), 0.8);
  EXPECT_LT(si.ratio(), 1.2);
  // The fit averages the noise: well below one sample's noise (11 samples in the window).
  EXPECT_LT(so.reported(), 0.55 * noise);
  // The velocity: unbiased, its sigma the spread (1" noise over 0.1 s: ~1e-4 rad/s; 2°/s is 0.035 rad/s).
  // (Per image: its normalized error; the one-sided windows' slopes are far noisier than the rest.)
  EXPECT_LT(std::abs(ro.biasInSigmas()), 3.0);
  EXPECT_GT(std::sqrt(ro.z2 / ro.n), 0.8);
  EXPECT_LT(std::sqrt(ro.z2 / ro.n), 1.2);
  EXPECT_GT(std::sqrt(so.z2 / so.n), 0.8);
  EXPECT_LT(std::sqrt(so.z2 / so.n), 1.2);
  EXPECT_LT(std::sqrt(ro.sum2 / ro.n), 0.005 * w_o);
}

TEST(PairingAtSpeed, LongExposureAndSlowJointStates) {
  // 30 Hz joint states and a 20 ms exposure: the window reaches two samples beyond each end of
  // the exposure; the sigma still matches the spread.
  const double w = 3.0 * kDeg, noise = 2.0 * kArcsec, exposure = 0.02;
  Trajectory tr{[&](double t) { return w * t; }, [&](double) { return 0.2; }, [&](double) { return w; },
                [&](double) { return 0.0; }};
  std::mt19937 rng(7);
  Spread so, si;
  for (int sweep = 0; sweep < 60; ++sweep) {
    const JointStateBuffer b = joints(moving(noise), tr, 0.0, 4.0, 30.0, noise, rng);
    for (const double t : stamps(0.2, 3.8, 0.2, rng)) {
      const double tm = t + 0.5 * exposure;
      const PairingResult r = b.pair(t, exposure);
      ASSERT_TRUE(r.ok) << r.reason;
      EXPECT_GE(r.samples, 4);
      so.add(r.outer - tr.outer(tm), r.outer_sigma);
      si.add(r.inner - tr.inner(tm), r.inner_sigma);
    }
  }
  std::printf("[figures] 30 Hz joint states, 20 ms exposure, %d images: outer bias %.3f\" (%.2f), ratio %.3f; inner "
              "bias %.3f\" (%.2f), ratio %.3f\n",
              so.n, so.bias() / kArcsec, so.biasInSigmas(), so.ratio(), si.bias() / kArcsec, si.biasInSigmas(),
              si.ratio());
  EXPECT_LT(std::abs(so.biasInSigmas()), 3.0);
  EXPECT_LT(std::abs(si.biasInSigmas()), 3.0);
  EXPECT_GT(so.ratio(), 0.8);
  EXPECT_LT(so.ratio(), 1.2);
  EXPECT_GT(si.ratio(), 0.8);
  EXPECT_LT(si.ratio(), 1.2);
}

TEST(PairingAtSpeed, AnExposureInsideAVelocityChangeIsRefusedAndOnesNextToItAreNot) {
  // 2°/s, then from t = 2 s an acceleration of 10°/s² for 0.2 s to 4°/s, then 4°/s. An exposure
  // inside the ramp is refused ("moving"), with the acceleration in the reason; one just outside
  // it is paired from the samples on its own side of the kink, unbiased within its sigma.
  const double a = 10.0 * kDeg, w1 = 2.0 * kDeg, t1 = 2.0, t2 = 2.2, noise = 1.0 * kArcsec, exposure = 0.002;
  auto angle = [&](double t) {
    if (t < t1) return w1 * t;
    const double u = std::min(t, t2) - t1;
    return w1 * t + 0.5 * a * u * u + a * (t2 - t1) * std::max(0.0, t - t2);
  };
  auto rate = [&](double t) { return w1 + a * std::clamp(t - t1, 0.0, t2 - t1); };
  Trajectory tr{angle, [&](double) { return 0.0; }, rate, [&](double) { return 0.0; }};
  std::mt19937 rng(3);
  int inside = 0, inside_refused = 0, near = 0;
  Spread near_err;
  for (int sweep = 0; sweep < 30; ++sweep) {
    const JointStateBuffer b = joints(moving(), tr, 0.0, 4.0, 100.0, noise, rng);
    for (double t = 1.85; t < 2.35; t += 0.0071) {
      const double tm = t + 0.5 * exposure;
      const PairingResult r = b.pair(t, exposure);
      // Inside the ramp by more than one joint-state period: refused.
      if (tm > t1 + 0.02 && tm < t2 - 0.02) {
        ++inside;
        if (!r.ok) {
          ++inside_refused;
          EXPECT_TRUE(r.moving);
          EXPECT_NE(r.reason.find("velocity changes during the exposure"), std::string::npos) << r.reason;
          EXPECT_NE(r.reason.find("pairing.max_acceleration"), std::string::npos) << r.reason;
        }
        continue;
      }
      if (!r.ok) continue;  // next to the kink: either side may be refused as well
      // Whatever is used is consistent with its sigma.
      ++near;
      near_err.add(r.outer - tr.outer(tm), r.outer_sigma);
      EXPECT_LT(std::abs(r.outer - tr.outer(tm)), 5.0 * r.outer_sigma)
          << "t " << t << " window " << toString(r.interpolated.window) << " samples " << r.samples;
    }
  }
  std::printf("[figures] acceleration 10 deg/s^2: %d of %d exposures inside the ramp refused; %d next to it used, "
              "normalized error rms %.3f, max %.2f\n",
              inside_refused, inside, near, std::sqrt(near_err.z2 / near_err.n), near_err.zmax);
  EXPECT_EQ(inside_refused, inside);
  EXPECT_GT(near, 30 * 20);  // most exposures outside the ramp, up to the kink, are used
  EXPECT_LT(std::sqrt(near_err.z2 / near_err.n), 1.3);
}

TEST(PairingAtSpeed, WithTheCameraTimeModelledOnlyAFullWindowAtOneAccelerationPairs) {
  // A row's start: at rest until t = 2 s, then 10°/s² for 1 s to 10°/s. Without the camera's time
  // modelled an image just before or after the start is paired from a one-sided window; with it
  // (a clock offset, a rolling shutter: the angles are then moved by rate x time) such an image is
  // refused as moving, at rest too, and the reason says why. Far from the start both pair alike.
  const double a = 10.0 * kDeg, t1 = 2.0, t2 = 3.0, noise = 1.0 * kArcsec, exposure = 0.002;
  auto angle = [&](double t) {
    const double u = std::clamp(t - t1, 0.0, t2 - t1);
    return 0.5 * a * u * u + a * (t2 - t1) * std::max(0.0, t - t2);
  };
  auto rate = [&](double t) { return a * std::clamp(t - t1, 0.0, t2 - t1); };
  Trajectory tr{angle, [&](double) { return 0.0; }, rate, [&](double) { return 0.0; }};
  std::mt19937 rng(5);
  int one_sided = 0, refused_timed = 0, far = 0, far_paired = 0;
  for (int sweep = 0; sweep < 10; ++sweep) {
    const JointStateBuffer b = joints(moving(), tr, 0.0, 5.0, 100.0, noise, rng);
    for (double t = 1.5; t < 4.5; t += 0.0093) {
      const PairingResult plain = b.pair(t, exposure);
      const PairingResult timed = b.pair(t, exposure, true);
      const bool full = plain.ok && plain.interpolated.window == InterpolationWindow::kFull &&
                        plain.interpolated.described;
      if (plain.ok && !full) {
        ++one_sided;
        EXPECT_FALSE(timed.ok) << "t " << t;
        EXPECT_TRUE(timed.moving);
        EXPECT_NE(timed.reason.find("next to a change of the turntable's speed"), std::string::npos) << timed.reason;
        if (!timed.ok) ++refused_timed;
      } else {
        EXPECT_EQ(timed.ok, plain.ok) << "t " << t << ": " << timed.reason;
        if (timed.ok && plain.ok) EXPECT_EQ(timed.outer, plain.outer);
      }
      // At rest well before the start, at constant speed well after the ramp: (nearly) all pair;
      // the few refused are the quadratic's tests' false alarms (1 % each per axis).
      if (t < t1 - 0.2 || t > t2 + 0.2) {
        ++far;
        far_paired += timed.ok;
      }
    }
  }
  std::printf("[figures] a row's start with the camera time modelled: %d images paired one-sided or widened "
              "without it, %d of them refused with it; %d of %d far from the changes of speed paired\n",
              one_sided, refused_timed, far_paired, far);
  EXPECT_GT(one_sided, 10 * 10);  // the start and the end of the ramp both give one-sided fits
  EXPECT_GT(far, 10 * 150);
  EXPECT_GT(far_paired, 0.95 * far);
}

TEST(PairingAtSpeed, AConstantAccelerationBelowTheLimitIsUsedAndAboveItRefused) {
  // Slow velocity changes (0.3, 0.7, 1.0°/s², below max_acceleration ~1.15°/s²) through the whole
  // sweep: the images are used, unbiased (a linear fit over ± 50 ms would be off by 0.5 .. 1.8"),
  // their sigma the spread; a faster one (1.5°/s², 3°/s²) is refused.
  const double noise = 1.0 * kArcsec, exposure = 0.002;
  for (const double adeg : {0.3, 0.7, 1.0, 1.5, 3.0}) {
    const double a = adeg * kDeg;
    Trajectory tr{[&](double t) { return 0.5 * a * t * t; }, [&](double t) { return 0.01 - 0.25 * a * t * t; },
                  [&](double t) { return a * t; }, [&](double t) { return -0.5 * a * t; }};
    std::mt19937 rng(11);
    Spread so, si;
    int lost = 0;
    for (int sweep = 0; sweep < 40; ++sweep) {
      const JointStateBuffer b = joints(moving(), tr, 0.0, 4.0, 100.0, noise, rng);
      for (const double t : stamps(0.2, 3.8, 0.12, rng)) {
        const double tm = t + 0.5 * exposure;
        const PairingResult r = b.pair(t, exposure);
        if (!r.ok) {
          ++lost;
          EXPECT_TRUE(r.moving);
          EXPECT_NE(r.reason.find("pairing.max_acceleration"), std::string::npos) << r.reason;
          continue;
        }
        EXPECT_NEAR(r.interpolated.outer_acceleration, a, 5.0 * r.interpolated.acceleration_sigma);
        EXPECT_NEAR(r.outer_rate, tr.outer_rate(tm), 5.0 * r.interpolated.outer_rate_sigma);
        so.add(r.outer - tr.outer(tm), r.outer_sigma);
        si.add(r.inner - tr.inner(tm), r.inner_sigma);
      }
    }
    const int tried = lost + so.n;
    if (adeg >= 1.5) {
      std::printf("[figures] acceleration %.1f deg/s^2: %d of %d refused\n", adeg, lost, tried);
      EXPECT_GT(lost, 0.95 * tried);
      continue;
    }
    std::printf("[figures] acceleration %.1f deg/s^2: %d of %d used; outer bias %.3f\" (%.2f sigma of the mean), "
                "sigma ratio %.3f, normalized error rms %.3f (inner %.3f), max %.2f\n",
                adeg, so.n, tried, so.bias() / kArcsec, so.biasInSigmas(), so.ratio(), std::sqrt(so.z2 / so.n),
                std::sqrt(si.z2 / si.n), std::max(so.zmax, si.zmax));
    EXPECT_EQ(lost, 0);
    EXPECT_LT(std::abs(so.biasInSigmas()), 3.0);
    EXPECT_LT(std::abs(si.biasInSigmas()), 3.0);
    EXPECT_GT(so.ratio(), 0.8);
    EXPECT_LT(so.ratio(), 1.2);
    EXPECT_GT(si.ratio(), 0.8);
    EXPECT_LT(si.ratio(), 1.2);
  }
}

TEST(PairingAtSpeed, AGapInTheJointStatesRefusesTheImageNamingIt) {
  const double w = 2.0 * kDeg;
  Trajectory tr{[&](double t) { return w * t; }, [&](double) { return 0.0; }, [&](double) { return w; },
                [&](double) { return 0.0; }};
  std::mt19937 rng(5);
  // The joint states stop from 2.0 to 2.3 s (a lost link).
  const JointStateBuffer b = joints(moving(), tr, 0.0, 4.0, 100.0, 1.0 * kArcsec, rng, 0.0, 2.0, 2.3);
  const PairingResult r = b.pair(2.1, 0.002);
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.moving);  // unpaired, not moving
  EXPECT_TRUE(r.interpolated.gap);
  EXPECT_NE(r.reason.find("a gap of 0.310 s"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("1.990 .. 2.300"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("pairing.max_gap 0.100"), std::string::npos) << r.reason;
  // Just before the gap: paired from the samples before it (the window does not cross the gap).
  const PairingResult before = b.pair(1.95, 0.002);
  ASSERT_TRUE(before.ok) << before.reason;
  EXPECT_LT(before.interpolated.window_end, 2.0);
  EXPECT_NEAR(before.outer, w * 1.951, 4.0 * before.outer_sigma);
  // A sample rate below 1 / max_gap refuses every image.
  const JointStateBuffer slow = joints(moving(), tr, 0.0, 4.0, 8.0, 1.0 * kArcsec, rng);
  const PairingResult s = slow.pair(1.5, 0.002);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.reason.find("a gap of 0.125"), std::string::npos) << s.reason;
  // After the last joint state (live: not yet arrived).
  const PairingResult late = b.pair(3.999, 0.002);
  EXPECT_FALSE(late.ok);
  EXPECT_NE(late.reason.find("at or after the end of the exposure"), std::string::npos) << late.reason;
}

TEST(PairingAtSpeed, AStandstillImageGetsItsStandstillAnglesAndNoVelocity) {
  // Stop-and-go: still at (0.1, -0.2) from 1 s to 2.015 s, the next move starts 5 ms after the
  // exposure (1.99 .. 2.00 s) at 20°/s². The moving mode fits the samples before the move: the
  // standstill window's mean within the sigmas, a velocity of ~0; over many noise draws.
  const double acc = 20.0 * kDeg, noise = 1.0 * kArcsec;
  auto m = [&](double t) { return t > 2.015 ? t - 2.015 : 0.0; };
  Trajectory tr{[&](double t) { return 0.1 + 0.5 * acc * m(t) * m(t); }, [&](double) { return -0.2; },
                [&](double t) { return acc * m(t); }, [&](double) { return 0.0; }};
  std::mt19937 rng(17);
  PairingOptions still;
  Spread diff, err, rate;
  double rate2 = 0.0;
  int n = 0, lost = 0, widened = 0;
  std::vector<double> median_sigma;
  for (int k = 0; k < 300; ++k) {
    const JointStateBuffer b = joints(moving(), tr, 1.0, 3.0, 100.0, noise, rng);
    const PairingResult r = b.pair(1.99, 0.01);
    if (!r.ok) {
      ++lost;
      continue;
    }
    EXPECT_NE(r.interpolated.window, InterpolationWindow::kAfter);
    widened += !r.interpolated.described;
    median_sigma.push_back(r.outer_sigma);
    err.add(r.outer - 0.1, r.outer_sigma);
    rate.add(r.outer_rate, r.interpolated.outer_rate_sigma);
    rate2 += r.outer_rate * r.outer_rate;
    ++n;
  }
  // And the two modes on one buffer.
  for (int k = 0; k < 300; ++k) {
    std::mt19937 a(1000 + k), c(1000 + k);
    const JointStateBuffer bm = joints(moving(), tr, 1.0, 3.0, 100.0, noise, a);
    const JointStateBuffer bs = joints(still, tr, 1.0, 3.0, 100.0, noise, c);
    const PairingResult rm = bm.pair(1.99, 0.01), rs = bs.pair(1.99, 0.01);
    ASSERT_TRUE(rs.ok) << rs.reason;
    if (!rm.ok) continue;
    EXPECT_EQ(rs.outer_rate, 0.0);
    diff.add(rm.outer - rs.outer, std::hypot(rm.outer_sigma, rs.outer_sigma));
  }
  std::sort(median_sigma.begin(), median_sigma.end());
  std::printf("[figures] standstill image in moving mode, the next move 5 ms after its exposure: %d of %d refused, "
              "%d with a window the quadratic does not describe (noise: 99 %% tests); median sigma %.3f\"\n",
              lost, lost + n, widened, median_sigma[median_sigma.size() / 2] / kArcsec);
  EXPECT_LE(widened, 0.1 * n);
  EXPECT_LE(lost, 0.02 * (lost + n));
  std::printf("[figures] standstill image in moving mode: error rms %.3f\" (sigma %.3f\", normalized %.3f), rate rms "
              "%.2e deg/s (its normalized rms %.3f); against the standstill mode's angles: difference rms %.3f\" (normalized %.3f)\n",
              err.empirical() / kArcsec, err.reported() / kArcsec, std::sqrt(err.z2 / err.n),
              std::sqrt(rate2 / n) / kDeg, std::sqrt(rate.z2 / rate.n), std::sqrt(diff.sum2 / diff.n) / kArcsec, std::sqrt(diff.z2 / diff.n));
  EXPECT_LT(std::abs(err.biasInSigmas()), 3.0);
  EXPECT_GT(err.ratio(), 0.8);
  EXPECT_LT(err.ratio(), 1.2);
  EXPECT_GT(std::sqrt(err.z2 / err.n), 0.8);
  EXPECT_LT(std::sqrt(err.z2 / err.n), 1.2);
  // The velocity: 0 within its sigma, which is small against the move's (0.35 rad/s after 1 s).
  EXPECT_GT(std::sqrt(rate.z2 / rate.n), 0.8);
  EXPECT_LT(std::sqrt(rate.z2 / rate.n), 1.2);
  EXPECT_LT(std::sqrt(rate2 / n), 1e-3);
  EXPECT_LT(std::sqrt(diff.z2 / diff.n), 1.0);
}

TEST(PairingAtSpeed, SessionKeepsTheRatesAndTheObservationsFileToo) {
  CalibrationConfig cfg = parseCalibrationConfig(R"(
board: {inner_corners: [9, 6], square_size: 0.05}
cameras:
  - {name: cam0, image_topic: /cam0/image_raw, exposure_s: 0.004}
pairing: {mode: moving}
)", "test");
  ASSERT_EQ(cfg.pairing.mode, PairingMode::kMoving);
  CalibrationSession session(cfg);
  const double w = 2.0 * kDeg;
  for (int i = 0; i <= 300; ++i) session.joints().add(0.01 * i, w * 0.01 * i, 0.3);
  DetectionRecord d;
  d.camera = 0;
  d.stamp = 1.5;
  d.width = 640;
  d.height = 480;
  d.found = true;
  d.corners = {Eigen::Vector2d(1, 2)};
  d.ids = {0};
  session.addDetection(d);
  const PreparedData data = session.prepare();
  ASSERT_EQ(data.observations.size(), 1u);
  const Observation& o = data.observations[0];
  EXPECT_NEAR(o.outer, w * 1.502, 1e-12);  // the midpoint of the 4 ms exposure
  EXPECT_NEAR(o.outer_rate, w, 1e-9);
  EXPECT_NEAR(o.inner_rate, 0.0, 1e-9);
  EXPECT_GT(o.outer_sigma, 0.0);
  const std::string text = observationsYaml(data, "turntable_platform");
  EXPECT_NE(text.find("angle_rates"), std::string::npos);
  const PreparedData back = parseObservationsYaml(text, "obs.yaml");
  ASSERT_EQ(back.observations.size(), 1u);
  EXPECT_NEAR(back.observations[0].outer_rate, o.outer_rate, 1e-12);
  EXPECT_EQ(back.observations[0].inner_rate, o.inner_rate);
  // An older file (no angle_rates) reads with rates 0; a bad one names the key.
  std::string old = text;
  const size_t at = old.find("    angle_rates:");
  ASSERT_NE(at, std::string::npos);
  old.erase(at, old.find('\n', at) + 1 - at);
  EXPECT_EQ(parseObservationsYaml(old, "old.yaml").observations[0].outer_rate, 0.0);
  std::string bad = text;
  bad.replace(bad.find("angle_rates: ["), 14, "angle_rates: [1, ");
  try {
    parseObservationsYaml(bad, "bad.yaml");
    ADD_FAILURE() << "accepted three rates";
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("observations[0].angle_rates"), std::string::npos) << e.what();
  }
  // The standstill mode (default) writes no rates: its files are as before.
  CalibrationConfig still = cfg;
  still.pairing.mode = PairingMode::kStandstill;
  CalibrationSession s2(still);
  for (int i = 0; i <= 300; ++i) s2.joints().add(0.01 * i, 0.1, 0.3);
  s2.addDetection(d);
  const PreparedData d2 = s2.prepare();
  ASSERT_EQ(d2.observations.size(), 1u);
  EXPECT_EQ(d2.observations[0].outer_rate, 0.0);
  EXPECT_EQ(observationsYaml(d2, "turntable_platform").find("angle_rates"), std::string::npos);
}

TEST(PairingAtSpeed, ConfigKeysAndErrorsNameTheKey) {
  const std::string head = "board: {inner_corners: [9, 6], square_size: 0.05}\ncameras:\n  - {name: cam0, image_topic: /c}\n";
  const auto dflt = parseCalibrationConfig(head, "cfg.yaml");
  EXPECT_EQ(dflt.pairing.mode, PairingMode::kStandstill);
  const auto c = parseCalibrationConfig(head + "pairing: {mode: moving, moving_window: 0.2, max_acceleration: 0.05, "
                                               "encoder_noise_arcsec: 0.5, max_gap: 0.05}\n",
                                        "cfg.yaml");
  EXPECT_EQ(c.pairing.mode, PairingMode::kMoving);
  const InterpolationCriterion ic = c.pairing.interpolation();
  EXPECT_DOUBLE_EQ(ic.window, 0.2);
  EXPECT_DOUBLE_EQ(ic.max_acceleration, 0.05);
  EXPECT_DOUBLE_EQ(ic.max_gap, 0.05);
  EXPECT_NEAR(ic.encoder_noise, 0.5 * kArcsec, 1e-15);
  auto expectError = [&](const std::string& pairing, const std::string& key) {
    try {
      parseCalibrationConfig(head + pairing, "cfg.yaml");
      FAIL() << "accepted: " << pairing;
    } catch (const FileFormatError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  expectError("pairing: {mode: sweeping}\n", "pairing.mode");
  expectError("pairing: {mode: [moving]}\n", "pairing.mode");
  expectError("pairing: {mode: moving, max_acceleration: -1}\n", "pairing.max_acceleration");
  expectError("pairing: {moving_window: .nan}\n", "pairing.moving_window");
  expectError("pairing: {moving_windw: 0.1}\n", "pairing.moving_windw");
}



int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
