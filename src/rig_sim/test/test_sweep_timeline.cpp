// The timeline of a simulated continuous sweep (issue 32, rig_sim/sweep_timeline.h): the sweep
// file's rows, the speed the turntable runs each row at, the streaming cameras' frames and their
// stamps, the rows' times. The bag make_sim_bag writes from it: test/test_sim_sweep_bag.py.
#include "rig_sim/sweep_timeline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include "build_paths.h"

using rig_sim::SimWorld;
using rig_sim::SweepFileError;
using rig_sim::SweepRow;

namespace {

constexpr double kDeg = M_PI / 180.0;

const SimWorld& paperWorld() {
  static const SimWorld w = SimWorld::loadFile(rig_sim::build_paths::sourceConfig("sim_world.yaml"));
  return w;
}

std::vector<SweepRow> parse(const std::string& text) {
  std::istringstream in(text);
  return rig_sim::parseSweepRows(in, "sweep.txt", paperWorld());
}

// Two serpentine rows of cam0 along the outer axis (the second backwards), the second with cam1 too:
// the lines sweep_planner.planning.SweepRow.to_line writes.
const char* kTwoRows =
    "# a comment line\n"
    "board0 cam0 outer -0.078539816340 -0.052359877560 0.078539816340 -0.052359877560 0.034906585040 "
    "0.017453292520 cam0   # trailing comment\n"
    "\n"
    "board0 cam0 outer 0.078539816340 0.000000000000 -0.078539816340 0.000000000000 0.034906585040 "
    "0.017453292520 cam0,cam1\n";

std::string errorOf(const std::string& text) {
  try {
    parse(text);
  } catch (const SweepFileError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(SweepTimeline, ParsesTheSweepFileOfTheSweepPlanner) {
  const auto rows = parse(kTwoRows);
  ASSERT_EQ(rows.size(), 2u);
  const SweepRow& r = rows[1];
  EXPECT_EQ(r.index, 1);
  EXPECT_EQ(r.line, 4);
  EXPECT_EQ(r.segment, "board0");
  EXPECT_EQ(r.camera, "cam0");
  EXPECT_EQ(r.axis, 0);
  EXPECT_DOUBLE_EQ(r.start.outer, 0.078539816340);
  EXPECT_DOUBLE_EQ(r.end.outer, -0.078539816340);
  EXPECT_DOUBLE_EQ(r.speed, 0.034906585040);
  EXPECT_EQ(r.cameras, (std::vector<std::string>{"cam0", "cam1"}));
  // Backwards: the approach before the start, the depart beyond the end, along the motion.
  EXPECT_EQ(r.direction(), -1.0);
  EXPECT_NEAR(r.approach().outer, 0.078539816340 + 1 * kDeg, 1e-12);
  EXPECT_NEAR(r.depart().outer, -0.078539816340 - 1 * kDeg, 1e-12);
  EXPECT_EQ(r.approach().inner, 0.0);
  // SweepRow.key's format (degrees, 4 decimals, signed).
  EXPECT_EQ(rows[0].key(), "board0/cam0/sweep/outer/-4.5000/-3.0000/+4.5000/-3.0000");
}

TEST(SweepTimeline, RefusesMalformedRowsNamingTheLine) {
  EXPECT_NE(errorOf("board0 cam0 outer 0 0 0.1 0 0.03 0.01\n").find("sweep.txt:1: expected `segment camera"),
            std::string::npos);
  EXPECT_NE(errorOf("\nboard0 cam0 sideways 0 0 0.1 0 0.03 0.01 cam0\n").find("sweep.txt:2: expected"),
            std::string::npos);
  EXPECT_NE(errorOf("board0 cam0 outer 0 0 0.1 0 fast 0.01 cam0\n").find("'fast' is not a finite number"),
            std::string::npos);
  EXPECT_NE(errorOf("board0 cam0 outer 0 0 0.1 0.1 0.03 0.01 cam0\n").find("differ on the inner axis"),
            std::string::npos);
  EXPECT_NE(errorOf("board0 cam0 inner 0 0 0 0.1 0 0.01 cam0\n").find("speed must be positive"), std::string::npos);
  EXPECT_NE(errorOf("board0 cam0 inner 0 0 0 0.1 0.03 -0.01 cam0\n").find("run-up must not be negative"),
            std::string::npos);
  EXPECT_NE(errorOf("board0 cam0 outer 0 0 10 0 0.03 0.01 cam0\n").find("radians"), std::string::npos);
  const std::string unknown = errorOf("board0 cam0 outer 0 0 0.1 0 0.03 0.01 cam0,cam7\n");
  EXPECT_NE(unknown.find("sweep.txt:1:"), std::string::npos);
  EXPECT_NE(unknown.find("cam7"), std::string::npos);
  EXPECT_NE(errorOf("board0 cam0 outer 0 0 0.1 0 0.03 0.01 cam0,cam0\n").find("listed twice"), std::string::npos);
  EXPECT_NE(errorOf("# only a comment\n").find("no sweep rows"), std::string::npos);
}

TEST(SweepTimeline, SweepsEachRowAtItsSpeedWithTheCamerasStreamingAtTheFrameRate) {
  const auto rows = parse(kTwoRows);
  rig_sim::SweepOptions o;
  o.frame_rate = 30.0;
  o.clock_offsets = {{"cam1", 0.02}};
  const rig_sim::SweepTimeline tl = rig_sim::planSweep(rows, paperWorld(), o);
  ASSERT_EQ(tl.rows.size(), 2u);
  const double acc = o.acceleration;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const SweepRow& r = rows[i];
    const auto& t = tl.rows[i];
    // The order of events: approach move, settle, the row's move, hold, the next row.
    EXPECT_LT(t.approach_start, t.move_start);
    EXPECT_GE(t.move_start - t.approach_start, o.settle);
    EXPECT_LT(t.move_start, t.move_end);
    if (i + 1 < rows.size()) {
      EXPECT_NEAR(tl.rows[i + 1].approach_start, t.move_end + o.hold, 1e-9);
    }
    EXPECT_FALSE(t.run_up_too_short);
    EXPECT_NEAR(t.cruise_speed, r.speed, 1e-12);
    // At rest at the approach when the row's move is commanded; at the depart when it ends.
    double q[2], dq[2];
    tl.motion.state(t.move_start, q, dq);
    EXPECT_NEAR(q[0], r.approach().outer, 1e-6);  // 1e-6 rad: the approach move's ringing has died out
    EXPECT_NEAR(q[1], r.approach().inner, 1e-6);
    EXPECT_NEAR(dq[0], 0.0, 1e-5);
    // The move: accelerate (speed^2 / 2a rad), cruise at the row's speed, brake; the duration
    // that profile takes.
    const double distance = std::abs(r.depart().outer - r.approach().outer);
    const double accel_s = r.speed / acc;
    EXPECT_NEAR(t.move_end - t.move_start, 2 * accel_s + (distance - r.speed * accel_s) / r.speed, 1e-6);
    // Over the useful span, sampled as the joint states are (100 Hz): the row's speed on the swept
    // axis, in its direction, and the other axis still (but for the approach move's ringing, 15"
    // decayed over the settle to below 0.03", 2e-6 rad/s).
    const double t_in = t.move_start + accel_s + 1e-6, t_out = t.move_end - accel_s - 1e-6;
    int samples = 0;
    for (double s = t_in; s <= t_out; s += 0.01, ++samples) {
      tl.motion.state(s, q, dq);
      ASSERT_NEAR(dq[0], r.direction() * r.speed, 2e-6) << "row " << i << " at " << s - t.move_start << " s";
      ASSERT_NEAR(dq[1], 0.0, 2e-6);
      ASSERT_NEAR(q[1], r.start.inner, 2e-7);
    }
    // Half-way, the ringing gone: exactly the row's speed.
    tl.motion.state(0.5 * (t_in + t_out), q, dq);
    EXPECT_NEAR(dq[0], r.direction() * r.speed, 1e-12);
    EXPECT_EQ(dq[1], 0.0);
    EXPECT_GT(samples, 400);
    // Within the useful span the angles pass through the row's start and end.
    tl.motion.state(t_in, q, dq);
    EXPECT_LE(r.direction() * (q[0] - r.start.outer), 1e-9);
    tl.motion.state(t_out, q, dq);
    EXPECT_GE(r.direction() * (q[0] - r.end.outer), -1e-9);
  }

  // The frames: each row's cameras only, every 1/30 s of the true clock over the row's move, the
  // stamps on the camera's clock.
  std::map<std::pair<int, std::string>, std::vector<rig_sim::SweepFrame>> by;
  for (const auto& f : tl.frames) by[{f.row, f.camera}].push_back(f);
  EXPECT_EQ(by.size(), 3u);  // row 0: cam0; row 1: cam0, cam1
  EXPECT_EQ(by.count({0, "cam1"}), 0u);
  for (const auto& [key, frames] : by) {
    const auto& t = tl.rows[key.first];
    const double offset = key.second == "cam1" ? 0.02 : 0.0;
    const double expected = (t.move_end - t.move_start) * o.frame_rate;
    EXPECT_NEAR(static_cast<double>(frames.size()), expected, 1.0);
    EXPECT_GE(frames.front().exposure_start, t.move_start);
    EXPECT_LT(frames.front().exposure_start, t.move_start + 1 / o.frame_rate);
    EXPECT_LE(frames.back().exposure_start, t.move_end);
    EXPECT_GT(frames.back().exposure_start, t.move_end - 1 / o.frame_rate);
    for (std::size_t k = 0; k < frames.size(); ++k) {
      EXPECT_EQ(frames[k].segment, "board0");
      // The offset moves the stamp (to a double's resolution at 1.7e9 s, 2.4e-7 s); µs-rounded times.
      EXPECT_NEAR(frames[k].stamp - frames[k].exposure_start, offset, 2.5e-7);
      EXPECT_NEAR(std::round(frames[k].exposure_start * 1e6), frames[k].exposure_start * 1e6, 0.25);
      if (k > 0) EXPECT_NEAR(frames[k].exposure_start - frames[k - 1].exposure_start, 1 / o.frame_rate, 1.5e-6);
    }
  }
  // Every frame in order of its true exposure start; cam1 (the world's second camera) half a
  // frame period after cam0: the cameras are not in step.
  EXPECT_TRUE(std::is_sorted(tl.frames.begin(), tl.frames.end(), [](const auto& a, const auto& b) {
    return a.exposure_start < b.exposure_start;
  }));
  const double phase = std::fmod(by[{1, "cam1"}].front().exposure_start - by[{1, "cam0"}].front().exposure_start +
                                     10.0 / o.frame_rate, 1 / o.frame_rate);
  EXPECT_NEAR(phase, 0.5 / o.frame_rate, 2e-6);
  EXPECT_NEAR(tl.end_time, tl.rows.back().move_end + o.hold, 1e-9);

  // The clock offset changes the stamps only: the same frames at the same true times without it.
  rig_sim::SweepOptions no_offset = o;
  no_offset.clock_offsets.clear();
  const auto plain = rig_sim::planSweep(rows, paperWorld(), no_offset);
  ASSERT_EQ(plain.frames.size(), tl.frames.size());
  for (std::size_t k = 0; k < tl.frames.size(); ++k) {
    EXPECT_EQ(plain.frames[k].exposure_start, tl.frames[k].exposure_start);
    EXPECT_EQ(plain.frames[k].camera, tl.frames[k].camera);
    EXPECT_EQ(plain.frames[k].stamp, plain.frames[k].exposure_start);
  }
}

TEST(SweepTimeline, RefusesASpeedAboveTheTurntablesAndFlagsAShortRunUp) {
  auto rows = parse(kTwoRows);
  rig_sim::SweepOptions o;
  o.max_velocity = 1.0 * kDeg;  // below the rows' 2 deg/s
  EXPECT_THROW(rig_sim::planSweep(rows, paperWorld(), o), std::invalid_argument);
  o = rig_sim::SweepOptions();
  o.clock_offsets = {{"cam9", 0.01}};
  EXPECT_THROW(rig_sim::planSweep(rows, paperWorld(), o), rig_sim::UnknownCameraError);
  o = rig_sim::SweepOptions();
  o.frame_rate = 0;
  EXPECT_THROW(rig_sim::planSweep(rows, paperWorld(), o), std::invalid_argument);
  // A run-up shorter than the acceleration distance (2 deg/s at 20 deg/s² needs 0.1 deg).
  rows[0].run_up = 0.05 * kDeg;
  const auto tl = rig_sim::planSweep(rows, paperWorld(), rig_sim::SweepOptions());
  EXPECT_TRUE(tl.rows[0].run_up_too_short);
  EXPECT_FALSE(tl.rows[1].run_up_too_short);
}
