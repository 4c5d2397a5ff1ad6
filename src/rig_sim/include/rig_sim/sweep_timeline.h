// The timeline of a simulated continuous sweep (issue 32: the turntable never stops), what
// make_sim_bag --sweep writes: per row of the plan, as the sequencer runs it,
//   1. the turntable moves at full speed (both axes at most max_velocity) to the row's approach
//      (its start, run_up before it on the swept axis) and waits `settle` s;
//   2. the sequencer publishes the row's SweepRecord "start" and commands the move to the row's
//      depart (its end, run_up beyond it) with the swept axis' speed limited to the row's speed:
//      a trapezoid that accelerates at `acceleration` to that cruise speed and brakes to rest;
//   3. the move ends: the SweepRecord "end"; `hold` s later the next row's approach move starts.
// Every camera of the row's `cams` free-runs at frame_rate Hz on its own fixed grid of exposure
// starts (camera i of the sim world: start_time + i / (n_cameras · frame_rate) + k / frame_rate,
// so that the cameras are not in step): the frames whose exposure starts within the row's move
// [move_start, move_end] are the row's. A frame's stamp is its exposure's start on the camera's
// clock: the true (turntable) time plus the camera's clock offset (µs-rounded true time; the offset
// moves the stamp only, never what is rendered). ROS-free.
//
// Sweep file (sweep_planner.planning.SweepRow.to_line, one row a line, '#' starts a comment):
//   segment camera outer|inner start_outer start_inner end_outer end_inner speed run_up cams
// (rad, rad/s; cams comma-separated; the start and end differ on the swept axis only).
#pragma once

#include "rig_sim/sim_world.h"
#include "rig_sim/turntable_motion.h"

#include <istream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace rig_sim {

/// A malformed sweep file or row; the message names the file and line.
class SweepFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One row of a continuous plan (sweep_planner.planning.SweepRow).
struct SweepRow {
  int index = 0;                // 0-based position in the plan
  int line = 0;                 // line of the sweep file (0: not from a file)
  std::string segment, camera;  // board placement, the camera whose block the row belongs to
  int axis = 0;                 // 0: outer, 1: inner (the axis swept)
  JointAngles start, end;       // the useful constant-speed span (rad)
  double speed = 0.0;           // rad/s along the row
  double run_up = 0.0;          // rad before start / after end on the axis
  std::vector<std::string> cameras;  // cameras whose frames are wanted (streaming)

  const char* axisName() const { return axis == 0 ? "outer" : "inner"; }
  /// +1 when the row runs towards larger angles on its axis, else -1.
  double direction() const;
  JointAngles approach() const;  // start, run_up before it
  JointAngles depart() const;    // end, run_up beyond it
  /// SweepRow.key: "segment/camera/sweep/axis/%+.4f/%+.4f/%+.4f/%+.4f" (start, end in degrees).
  std::string key() const;
};

/// Parses a sweep file's text; `source` names it in errors. Every camera named must be one of
/// `world`'s. Throws SweepFileError (file:line: what is wrong) and refuses a file without rows.
std::vector<SweepRow> parseSweepRows(std::istream& in, const std::string& source, const SimWorld& world);
std::vector<SweepRow> readSweepFile(const std::string& path, const SimWorld& world);

struct SweepOptions {
  double start_time = 1700000000.0;  // s: the run's first instant; the turntable rests 1 s at (0, 0)
  double settle = 0.5;               // s after the approach move
  double hold = 0.1;                 // s after a row's end before the next approach move
  double max_velocity = 10.0 * M_PI / 180.0;  // rad/s per axis (the approach moves)
  double acceleration = 20.0 * M_PI / 180.0;  // rad/s² per axis (every move)
  double frame_rate = 30.0;                   // Hz of every streaming camera
  std::map<std::string, double> clock_offsets;  // s per camera: stamp = true time + offset
  double ring_amplitude = 15.0 * M_PI / (180.0 * 3600.0);  // rad, the ringing after each move
  double ring_frequency = 4.0, ring_tau = 0.08;            // Hz, s
};

/// One frame of a streaming camera.
struct SweepFrame {
  std::string camera, segment;
  int row = 0;                // index into SweepTimeline::rows
  double exposure_start = 0;  // s, true (turntable) time, µs-rounded: what is rendered
  double stamp = 0;           // s, the camera's clock: exposure_start + its clock offset
};

/// When one row ran (true time).
struct SweepRowTimes {
  double approach_start = 0;  // the full-speed move to the approach
  double move_start = 0;      // "start": the constant-speed move commanded
  double move_end = 0;        // "end": the move has ended (at rest at the depart)
  double cruise_speed = 0;    // rad/s the swept axis reaches (the row's speed, or less when the
                              // move is too short to reach it)
  bool run_up_too_short = false;  // the acceleration does not end before the useful span starts
};

struct SweepTimeline {
  explicit SweepTimeline(const SweepOptions& o) : motion(o.ring_amplitude, o.ring_frequency, o.ring_tau) {}
  TurntableMotion motion;
  std::vector<SweepRowTimes> rows;  // per SweepRow, in plan order
  std::vector<SweepFrame> frames;   // every frame, in order of exposure start (then camera)
  double end_time = 0;              // the last row's end + hold
};

/// The timeline of `rows` in `world` (the cameras' order gives their frame phases). Throws
/// std::invalid_argument for bad options (a non-positive rate or limit, a row's speed above
/// max_velocity, an offset for a camera the world does not have).
SweepTimeline planSweep(const std::vector<SweepRow>& rows, const SimWorld& world, const SweepOptions& options);

}  // namespace rig_sim
