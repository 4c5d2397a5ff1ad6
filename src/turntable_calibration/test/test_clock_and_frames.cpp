// The clock-offset monitor (ROS-free); the frame selection: test_frame_selection.cpp.
#include "turntable_calibration/calibration_config.h"
#include "turntable_calibration/clock_offset.h"

#include <turntable_calibration_core/exceptions.h>

#include <gtest/gtest.h>

#include <random>

using namespace turntable_calibration;

namespace {

// A receiver sees joint states (100 Hz, 0.5..2 ms delivery) and images of one camera (30 Hz,
// 8..40 ms delivery, clock `offset` s ahead of the turntable's).
ClockOffsetMonitor simulate(double offset, double seconds = 5.0, ClockOffsetOptions opt = ClockOffsetOptions()) {
  ClockOffsetMonitor m(opt);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> js_lat(0.0005, 0.002), img_lat(0.008, 0.040);
  for (double t = 100.0; t < 100.0 + seconds; t += 0.01) m.addReference(t, t + js_lat(rng));
  for (double t = 100.0; t < 100.0 + seconds; t += 1.0 / 30) m.addCamera(0, t + offset, t + img_lat(rng));
  return m;
}

}  // namespace

TEST(ClockOffset, SameClockReadsNearZeroAndWithinTheCameraLatency) {
  const auto o = simulate(0.0).offset(0);
  ASSERT_TRUE(o.measured);
  EXPECT_LE(o.offset, 0.0);           // a lower bound: never above the truth
  EXPECT_GT(o.offset, -0.009);        // the camera's minimum delivery time (8 ms) plus the joint states'
  const auto v = simulate(0.0).judge(0, "cam0");
  EXPECT_FALSE(v.refused);
  EXPECT_FALSE(v.warn);
}

TEST(ClockOffset, FiftyMillisecondsAheadIsMeasuredAndNamed) {
  const auto m = simulate(0.050);
  const auto o = m.offset(0);
  ASSERT_TRUE(o.measured);
  EXPECT_NEAR(o.offset, 0.050 - 0.008, 0.002);
  const auto v = m.judge(0, "cam1");
  EXPECT_TRUE(v.warn);
  EXPECT_FALSE(v.refused);
  EXPECT_NE(v.message.find("camera 'cam1'"), std::string::npos) << v.message;
  EXPECT_NE(v.message.find("42 ms ahead"), std::string::npos) << v.message;
}

TEST(ClockOffset, TriggeredExposuresBracketTheOffsetFromBothSides) {
  // A camera 30 ms BEHIND (the one-way stream alone cannot tell it from delivery time) and one
  // 50 ms ahead, triggered 8 times: the request takes 0.2..0.8 ms to reach the camera, which
  // stamps at its arrival and answers after 40..60 ms (exposure, readout, publish).
  for (const double truth : {-0.030, 0.050}) {
    ClockOffsetMonitor m = simulate(truth);
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> req(0.0002, 0.0008), work(0.040, 0.060);
    for (int k = 0; k < 8; ++k) {
      const double sent = 200.0 + k, arrive = sent + req(rng);
      m.addTrigger(0, sent, arrive + truth, arrive + work(rng));
    }
    const auto o = m.offset(0);
    ASSERT_TRUE(o.bracketed);
    EXPECT_EQ(o.triggers, 8);
    EXPECT_LE(o.lower, truth);
    EXPECT_GE(o.upper, truth);
    EXPECT_NEAR(o.upper, truth, 0.0008);        // tight: the request's transit
    EXPECT_GE(o.lower, o.offset);                // at least as tight as the one-way bound
  }
  ClockOffsetMonitor m;
  m.addTrigger(0, 10.0, NAN, 10.1);              // nothing from a bad record
  m.addTrigger(0, 10.0, 10.0, 9.0);
  EXPECT_FALSE(m.offset(0).bracketed);
}

TEST(ClockOffset, OneSecondAheadOrBehindIsRefusedPointingAtChronyAndPtp) {
  auto v = simulate(1.0).judge(0, "cam1");
  EXPECT_TRUE(v.refused);
  EXPECT_NE(v.message.find("camera 'cam1'"), std::string::npos);
  EXPECT_NE(v.message.find("992 ms AHEAD"), std::string::npos) << v.message;
  EXPECT_NE(v.message.find("chrony"), std::string::npos);
  EXPECT_NE(v.message.find("PTP"), std::string::npos);
  v = simulate(-1.0).judge(0, "cam1");
  EXPECT_TRUE(v.refused);
  EXPECT_NE(v.message.find("BEHIND"), std::string::npos) << v.message;
  // behind by less than max_offset + max_latency: said, neither warned nor refused (it may be
  // the camera's delivery time: a sim camera renders 1080p frames ~150 ms after their stamps)
  v = simulate(-0.3).judge(0, "cam1");
  EXPECT_FALSE(v.warn);
  EXPECT_FALSE(v.refused);
  EXPECT_NE(v.message.find("arrive 308 ms after their stamps"), std::string::npos) << v.message;
}

TEST(ClockOffset, TooFewSamplesIsNotMeasuredAndHistoryForgetsAStep) {
  ClockOffsetMonitor m;
  m.addReference(1.0, 1.001);
  m.addCamera(0, 1.5, 1.01);
  EXPECT_FALSE(m.offset(0).measured);
  EXPECT_TRUE(m.judge(0, "cam0").message.empty());
  ClockOffsetOptions opt;
  opt.history = 2.0;
  ClockOffsetMonitor h(opt);
  for (double t = 0; t < 3; t += 0.01) h.addReference(t, t + 0.001);
  for (double t = 0; t < 3; t += 0.05) h.addCamera(0, t + 1.0, t + 0.01);   // 1 s ahead ...
  EXPECT_TRUE(h.judge(0, "c").refused);
  for (double t = 3; t < 6; t += 0.01) h.addReference(t, t + 0.001);
  for (double t = 3; t < 6; t += 0.05) h.addCamera(0, t, t + 0.01);         // ... then chrony stepped it
  EXPECT_FALSE(h.judge(0, "c").refused);
}

TEST(SolverConfig, FreeRunningAndClockKeys) {
  const std::string base =
      "board: {inner_corners: [9, 6], square_size: 0.05}\n"
      "cameras:\n  - {name: cam0, image_topic: /cam0/image_raw, free_running: true}\n";
  auto c = parseCalibrationConfig(base + "clock: {max_offset_s: 0.2, warn_offset_s: 0.02, max_latency_s: 1.0}\n", "t");
  EXPECT_TRUE(c.cameras[0].free_running);
  EXPECT_DOUBLE_EQ(c.clock.max_offset, 0.2);
  EXPECT_DOUBLE_EQ(c.clock.warn_offset, 0.02);
  EXPECT_DOUBLE_EQ(c.clock.max_latency, 1.0);
  try {
    parseCalibrationConfig(base + "clock: {max_ofset_s: 0.2}\n", "t.yaml");
    FAIL() << "unknown key accepted";
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("clock.max_ofset_s"), std::string::npos) << e.what();
  }
  try {
    parseCalibrationConfig(base + "clock: {max_offset_s: 0.01, warn_offset_s: 0.02}\n", "t.yaml");
    FAIL() << "warn above max accepted";
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("clock.warn_offset_s"), std::string::npos) << e.what();
  }
}

// Time in the solve (issue 32): the keys, and the clock check when the offset is estimated: an
// offset within max_offset_s is said to be estimated in the solve (not a clock to fix); beyond it
// still refused.
TEST(SolverConfig, TimeOffsetKeysAndTheClockCheckWhenEstimated) {
  const std::string base =
      "board: {inner_corners: [9, 6], square_size: 0.05}\n"
      "cameras:\n  - {name: cam0, image_topic: /cam0/image_raw, time_offset_s: 0.02, "
      "rolling_shutter_line_delay_us: 15}\n";
  auto c = parseCalibrationConfig(base, "t");
  EXPECT_DOUBLE_EQ(c.cameras[0].time_offset_s, 0.02);
  EXPECT_DOUBLE_EQ(c.cameras[0].rolling_shutter_line_delay_us, 15.0);
  EXPECT_FALSE(c.solver.estimate_time_offset);
  EXPECT_FALSE(c.solver.estimate_rolling_shutter);
  EXPECT_FALSE(c.clock.estimated_in_solve);
  c = parseCalibrationConfig(base + "solver: {estimate_time_offset: true, estimate_rolling_shutter: true}\n", "t");
  EXPECT_TRUE(c.solver.estimate_time_offset);
  EXPECT_TRUE(c.solver.estimate_rolling_shutter);
  EXPECT_TRUE(c.clock.estimated_in_solve);
  try {
    parseCalibrationConfig(
        "board: {inner_corners: [9, 6], square_size: 0.05}\n"
        "cameras:\n  - {name: cam0, image_topic: /cam0/image_raw, time_offset_s: .nan}\n", "t.yaml");
    FAIL() << "a NaN offset accepted";
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("cameras[0].time_offset_s"), std::string::npos) << e.what();
  }
  const auto plain = simulate(0.050).judge(0, "cam1");
  EXPECT_NE(plain.message.find("synchronise"), std::string::npos) << plain.message;
  const auto v = simulate(0.050, 5.0, c.clock).judge(0, "cam1");
  EXPECT_TRUE(v.warn);
  EXPECT_FALSE(v.refused);
  EXPECT_NE(v.message.find("estimated in the joint solve"), std::string::npos) << v.message;
  EXPECT_EQ(v.message.find("synchronise"), std::string::npos) << v.message;
  EXPECT_TRUE(simulate(1.0, 5.0, c.clock).judge(0, "cam1").refused);
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
