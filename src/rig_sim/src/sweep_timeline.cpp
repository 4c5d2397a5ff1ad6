#include "rig_sim/sweep_timeline.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace rig_sim {

namespace {

double roundMicroseconds(double t) { return std::round(t * 1e6) / 1e6; }

double& coordinate(JointAngles& a, int axis) { return axis == 0 ? a.outer : a.inner; }
double coordinate(const JointAngles& a, int axis) { return axis == 0 ? a.outer : a.inner; }

}  // namespace

double SweepRow::direction() const { return coordinate(end, axis) >= coordinate(start, axis) ? 1.0 : -1.0; }

JointAngles SweepRow::approach() const {
  JointAngles p = start;
  coordinate(p, axis) -= direction() * run_up;
  return p;
}

JointAngles SweepRow::depart() const {
  JointAngles p = end;
  coordinate(p, axis) += direction() * run_up;
  return p;
}

std::string SweepRow::key() const {
  char buf[256];
  const double deg = 180.0 / M_PI;
  std::snprintf(buf, sizeof buf, "%s/%s/sweep/%s/%+.4f/%+.4f/%+.4f/%+.4f", segment.c_str(), camera.c_str(), axisName(),
                start.outer * deg, start.inner * deg, end.outer * deg, end.inner * deg);
  return buf;
}

std::vector<SweepRow> parseSweepRows(std::istream& in, const std::string& source, const SimWorld& world) {
  std::vector<SweepRow> rows;
  std::string text;
  int n = 0;
  while (std::getline(in, text)) {
    ++n;
    const auto hash = text.find('#');
    if (hash != std::string::npos) text.resize(hash);
    std::istringstream ss(text);
    std::vector<std::string> w;
    for (std::string word; ss >> word;) w.push_back(word);
    if (w.empty()) continue;
    const std::string where = source + ":" + std::to_string(n) + ": ";
    if (w.size() != 10 || (w[2] != "outer" && w[2] != "inner"))
      throw SweepFileError(where + "expected `segment camera outer|inner start_outer start_inner end_outer end_inner "
                                   "speed run_up cams` (rad, rad/s), got '" + text + "'");
    double v[6];
    for (int k = 0; k < 6; ++k) {
      const std::string& item = w[3 + k];
      char* stop = nullptr;
      v[k] = std::strtod(item.c_str(), &stop);
      if (*stop != '\0' || !std::isfinite(v[k]))
        throw SweepFileError(where + "'" + item + "' is not a finite number");
    }
    SweepRow r;
    r.index = static_cast<int>(rows.size());
    r.line = n;
    r.segment = w[0];
    r.camera = w[1];
    r.axis = w[2] == "outer" ? 0 : 1;
    r.start = {v[0], v[1]};
    r.end = {v[2], v[3]};
    r.speed = v[4];
    r.run_up = v[5];
    for (const double a : {v[0], v[1], v[2], v[3]})
      if (std::abs(a) > 2 * M_PI) throw SweepFileError(where + "angle beyond ±2π: the file is in radians");
    const int other = 1 - r.axis;
    if (std::abs(coordinate(r.start, other) - coordinate(r.end, other)) > 1e-9)
      throw SweepFileError(where + "the start and the end differ on the " + (other == 0 ? "outer" : "inner") +
                           " axis, which a row along the " + r.axisName() + " axis does not move");
    if (!(r.speed > 0)) throw SweepFileError(where + "the speed must be positive (rad/s)");
    if (r.run_up < 0) throw SweepFileError(where + "the run-up must not be negative (rad)");
    std::stringstream cams(w[9]);
    for (std::string c; std::getline(cams, c, ',');) {
      if (c.empty()) throw SweepFileError(where + "an empty camera name in '" + w[9] + "'");
      if (std::find(r.cameras.begin(), r.cameras.end(), c) != r.cameras.end())
        throw SweepFileError(where + "camera " + c + " is listed twice in '" + w[9] + "'");
      r.cameras.push_back(c);
    }
    try {
      world.camera(r.camera);
      for (const auto& c : r.cameras) world.camera(c);
    } catch (const UnknownCameraError& e) {
      throw SweepFileError(where + e.what());
    }
    rows.push_back(r);
  }
  if (rows.empty()) throw SweepFileError(source + ": no sweep rows");
  return rows;
}

std::vector<SweepRow> readSweepFile(const std::string& path, const SimWorld& world) {
  std::ifstream f(path);
  if (!f) throw SweepFileError(path + ": cannot be read");
  return parseSweepRows(f, path, world);
}

SweepTimeline planSweep(const std::vector<SweepRow>& rows, const SimWorld& world, const SweepOptions& o) {
  if (!(o.frame_rate > 0) || !std::isfinite(o.frame_rate))
    throw std::invalid_argument("the frame rate must be a positive number of Hz");
  if (!(o.max_velocity > 0) || !(o.acceleration > 0) || !(o.settle >= 0) || !(o.hold >= 0))
    throw std::invalid_argument("the velocity and acceleration limits must be positive, settle and hold not negative");
  for (const auto& [camera, offset] : o.clock_offsets) {
    world.camera(camera);  // UnknownCameraError lists the names
    if (!std::isfinite(offset)) throw std::invalid_argument("the clock offset of " + camera + " is not finite");
  }
  const int n_cameras = static_cast<int>(world.cameras().size());
  SweepTimeline tl(o);
  double t = o.start_time + 1.0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const SweepRow& r = rows[i];
    if (r.speed > o.max_velocity * (1 + 1e-9))  // the file's 12 decimals may round the maximum up
      throw std::invalid_argument("sweep row " + std::to_string(r.index + 1) + " (" + r.key() + "): its speed " +
                                  std::to_string(r.speed * 180 / M_PI) + " deg/s is above the turntable's maximum " +
                                  std::to_string(o.max_velocity * 180 / M_PI) + " deg/s");
    SweepRowTimes times;
    times.approach_start = t;
    const JointAngles a = r.approach(), d = r.depart();
    t = tl.motion.moveTo(t, a.outer, a.inner, o.max_velocity, o.acceleration) + o.settle;
    times.move_start = roundMicroseconds(t);
    const double v_outer = r.axis == 0 ? r.speed : o.max_velocity, v_inner = r.axis == 1 ? r.speed : o.max_velocity;
    times.move_end = tl.motion.moveTo(times.move_start, d.outer, d.inner, v_outer, v_inner, o.acceleration);
    const turntable_calibration::TrapezoidMove swept(times.move_start, coordinate(a, r.axis), coordinate(d, r.axis),
                                                     r.speed, o.acceleration);
    times.cruise_speed = std::abs(swept.peak_velocity);
    times.run_up_too_short = r.speed * r.speed / (2 * o.acceleration) > r.run_up * (1 + 1e-9);
    // The frames of the row's streaming cameras.
    for (const std::string& name : r.cameras) {
      const int ci = world.cameraIndex(name);
      const auto off = o.clock_offsets.find(name);
      const double offset = off == o.clock_offsets.end() ? 0.0 : off->second;
      const double phase = o.start_time + static_cast<double>(ci) / (n_cameras * o.frame_rate);
      const long first = static_cast<long>(std::ceil((times.move_start - phase) * o.frame_rate - 1e-9));
      const long last = static_cast<long>(std::floor((times.move_end - phase) * o.frame_rate + 1e-9));
      for (long k = first; k <= last; ++k) {
        SweepFrame f;
        f.camera = name;
        f.segment = r.segment;
        f.row = static_cast<int>(i);
        f.exposure_start = roundMicroseconds(phase + static_cast<double>(k) / o.frame_rate);
        f.stamp = f.exposure_start + offset;
        tl.frames.push_back(f);
      }
    }
    tl.rows.push_back(times);
    t = times.move_end + o.hold;
  }
  tl.end_time = t;
  std::stable_sort(tl.frames.begin(), tl.frames.end(), [&world](const SweepFrame& x, const SweepFrame& y) {
    if (x.exposure_start != y.exposure_start) return x.exposure_start < y.exposure_start;
    return world.cameraIndex(x.camera) < world.cameraIndex(y.camera);
  });
  return tl;
}

}  // namespace rig_sim
