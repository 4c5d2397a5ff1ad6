#include "turntable_calibration/clock_offset.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace turntable_calibration {

void ClockOffsetMonitor::add(Stream& s, double stamp, double arrival) {
  // A zero stamp says nothing; a zero arrival is a receiver on sim time before its first /clock.
  if (!std::isfinite(stamp) || !std::isfinite(arrival) || stamp <= 0.0 || arrival <= 0.0) return;
  s.samples.emplace_back(arrival, arrival - stamp);
  while (!s.samples.empty() && s.samples.front().first < arrival - options_.history) s.samples.pop_front();
}

double ClockOffsetMonitor::minimum(const Stream& s) {
  double m = std::numeric_limits<double>::infinity();
  for (const auto& p : s.samples) m = std::min(m, p.second);
  return m;
}

void ClockOffsetMonitor::addReference(double stamp, double arrival) { add(reference_, stamp, arrival); }

void ClockOffsetMonitor::addCamera(int camera, double stamp, double arrival) { add(cameras_[camera], stamp, arrival); }

void ClockOffsetMonitor::addTrigger(int camera, double sent, double stamp, double answered) {
  if (!std::isfinite(sent) || !std::isfinite(stamp) || !std::isfinite(answered) || sent <= 0.0 || stamp <= 0.0 ||
      answered < sent)
    return;
  Bracket& b = triggers_[camera];
  b.upper = std::min(b.upper, stamp - sent);
  b.lower = std::max(b.lower, stamp - answered);
  ++b.n;
}

ClockOffset ClockOffsetMonitor::offset(int camera) const {
  ClockOffset r;
  auto tb = triggers_.find(camera);
  if (tb != triggers_.end() && tb->second.n > 0) {
    r.bracketed = true;
    r.lower = tb->second.lower;
    r.upper = tb->second.upper;
    r.triggers = tb->second.n;
  }
  auto it = cameras_.find(camera);
  if (it == cameras_.end()) return r;
  r.samples = static_cast<int>(it->second.samples.size());
  if (r.samples < options_.min_samples || static_cast<int>(reference_.samples.size()) < options_.min_samples)
    return r;
  r.camera_latency = minimum(it->second);
  r.reference_latency = minimum(reference_);
  r.offset = r.reference_latency - r.camera_latency;
  r.measured = true;
  if (r.bracketed) r.lower = std::max(r.lower, r.offset);
  return r;
}

ClockVerdict ClockOffsetMonitor::judge(int camera, const std::string& name) const {
  ClockVerdict v;
  const ClockOffset o = offset(camera);
  if (!o.measured) return v;
  char buf[1024];
  const double ms = o.offset * 1e3;
  if (o.offset > options_.max_offset) {
    v.refused = true;
    std::snprintf(buf, sizeof(buf),
                  "camera '%s': its clock is %.0f ms AHEAD of the turntable host's (image stamps %.0f ms in the "
                  "future of their arrival, joint states %.1f ms old on arrival), more than the %.0f ms the pairing "
                  "absorbs (clock.max_offset_s): its images would be paired with the wrong turntable angles. "
                  "Synchronise the hosts' clocks (chrony on every host against one server; PTP, e.g. linuxptp's "
                  "ptp4l/phc2sys, for hardware-stamped cameras), then capture again",
                  name.c_str(), ms, -o.camera_latency * 1e3, o.reference_latency * 1e3, options_.max_offset * 1e3);
  } else if (-o.offset > options_.max_offset + options_.max_latency) {
    v.refused = true;
    std::snprintf(buf, sizeof(buf),
                  "camera '%s': its images arrive %.0f ms after their stamps (joint states %.1f ms): either its "
                  "clock is about %.0f ms BEHIND the turntable host's or its driver delivers that late; beyond "
                  "what the pairing absorbs (clock.max_offset_s %.0f ms + clock.max_latency_s %.0f ms). Check the "
                  "hosts' clock synchronisation (chronyc tracking; PTP for hardware-stamped cameras)",
                  name.c_str(), o.camera_latency * 1e3, o.reference_latency * 1e3, -ms, options_.max_offset * 1e3,
                  options_.max_latency * 1e3);
  } else if (o.offset > options_.warn_offset && options_.estimated_in_solve) {
    v.warn = true;
    std::snprintf(buf, sizeof(buf),
                  "camera '%s': its clock reads %.0f ms ahead of the turntable host's (within the %.0f ms "
                  "clock.max_offset_s); its offset is estimated in the joint solve (solver.estimate_time_offset), "
                  "the value in the result (time_offset_s)",
                  name.c_str(), ms, options_.max_offset * 1e3);
  } else if (o.offset > options_.warn_offset) {
    v.warn = true;
    std::snprintf(buf, sizeof(buf),
                  "camera '%s': its clock is %.0f ms ahead of the turntable host's (within the %.0f ms the pairing "
                  "absorbs; synchronise the clocks with chrony or PTP to remove it)",
                  name.c_str(), ms, options_.max_offset * 1e3);
  } else if (o.offset < 0.0) {
    // Images arriving after their stamps: delivery time (exposure, readout, rendering, transport),
    // or a clock behind by up to that much. Not told apart, so said, not warned, below the refusal.
    std::snprintf(buf, sizeof(buf),
                  "camera '%s': its images arrive %.0f ms after their stamps (delivery time, or a clock up to "
                  "that much behind the turntable host's)",
                  name.c_str(), o.camera_latency * 1e3);
  } else {
    std::snprintf(buf, sizeof(buf), "camera '%s': clock offset %+.1f ms against the turntable host", name.c_str(), ms);
  }
  v.message = buf;
  return v;
}

}  // namespace turntable_calibration
