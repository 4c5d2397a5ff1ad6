// Each camera's clock against the turntable host's clock, from one-way message timing (one
// implementation for the calibration node and calibrate_bag; ROS-free).
//
// Every message carries its sender's stamp s and reaches one receiver (the calibration node, or
// the sequencer's bag recorder) at arrival time a on the receiver's clock. For a stream whose
// sender's clock is ahead of the receiver's by d and whose delivery takes L >= 0:
//     a - s = L - d,   so   min(a - s) = Lmin - d.
// With the turntable's joint states as the reference stream (small messages: Lmin_ref ~ 0):
//     offset = min_ref(a - s) - min_cam(a - s) = (d_cam - d_ref) - Lmin_cam + Lmin_ref.
// `offset` is the camera clock minus the turntable clock, up to the camera's own minimum
// delivery time Lmin_cam (exposure to publish, transport), which only makes it read LOWER than
// the truth. So a camera clock that runs ahead (stamps from the future) is measured tightly; a
// camera clock that runs behind cannot be told from a camera that delivers late, and is only
// refused when the images arrive later than any camera plausibly delivers (max_latency).
#pragma once

#include <deque>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace turntable_calibration {

struct ClockOffsetOptions {
  double max_offset = 0.1;    // s: a camera clock measured ahead of the turntable's by more is refused
                              //    (the pairing takes the turntable's angles at the image stamp; an image
                              //    stamped this much off its exposure may show the turntable moving)
  double warn_offset = 0.01;  // s: a camera clock measured ahead by more is reported with a warning (one
                              //    that reads behind is only refused, beyond max_offset + max_latency: below
                              //    that it cannot be told from the camera's delivery time)
  double max_latency = 0.5;   // s: images arriving this much later than their stamps (beyond max_offset)
                              //    are refused: the camera clock runs behind, or its driver is that late
  int min_samples = 5;        // messages of each stream before a camera's offset counts as measured
  bool estimated_in_solve = false;  // the joint solve estimates each camera's clock offset
                                    // (solver.estimate_time_offset): an offset within max_offset is
                                    // reported as estimated there, not as a clock to fix
  double history = 60.0;      // s of arrivals the minima are taken over (clocks are stepped or drift)
};

struct ClockOffset {
  bool measured = false;
  double offset = 0.0;          // s: camera clock minus turntable clock (see above: a lower bound)
  double camera_latency = 0.0;  // s: min(a - s) of the camera's images
  double reference_latency = 0.0;  // s: min(a - s) of the joint states
  int samples = 0;              // camera messages used
  // Triggered exposures (addTrigger) bracket the offset from both sides: the exposure lies between
  // the trigger's sending and its answer, both on the triggering host's clock (the turntable host:
  // the sequencer and the preflight run beside the driver), so
  //     max(stamp - answered) <= offset <= min(stamp - sent).
  // The upper bound is tight when the camera stamps as the trigger arrives (the request's transit,
  // well under a millisecond on one host or a LAN); `lower` also takes the one-way bound above.
  bool bracketed = false;
  double lower = 0.0, upper = 0.0;  // s, when bracketed
  int triggers = 0;
};

struct ClockVerdict {
  bool refused = false;
  bool warn = false;
  std::string message;  // empty when nothing to say
};

class ClockOffsetMonitor {
 public:
  explicit ClockOffsetMonitor(ClockOffsetOptions options = ClockOffsetOptions()) : options_(options) {}

  /// A joint state of the turntable: header stamp and arrival time at the receiver (s).
  void addReference(double stamp, double arrival);
  /// An image of camera `camera`.
  void addCamera(int camera, double stamp, double arrival);
  /// A triggered exposure of camera `camera`: trigger sent and answered (the triggering host's
  /// clock, s), the image's stamp (the camera's clock).
  void addTrigger(int camera, double sent, double stamp, double answered);

  ClockOffset offset(int camera) const;
  /// The judgement in words, naming the camera and the offset, and what to do about it.
  ClockVerdict judge(int camera, const std::string& camera_name) const;
  const ClockOffsetOptions& options() const { return options_; }
  /// Seconds of arrivals the minima are taken over (a bag: infinity, the whole recording).
  void setHistory(double seconds) { options_.history = seconds; }

 private:
  struct Stream {
    std::deque<std::pair<double, double>> samples;  // (arrival, arrival - stamp)
  };
  void add(Stream& s, double stamp, double arrival);
  static double minimum(const Stream& s);
  ClockOffsetOptions options_;
  Stream reference_;
  std::map<int, Stream> cameras_;
  struct Bracket {
    double lower = -std::numeric_limits<double>::infinity(), upper = std::numeric_limits<double>::infinity();
    int n = 0;
  };
  std::map<int, Bracket> triggers_;
};

}  // namespace turntable_calibration
