// The console progress of the suite's tools (calibrate_bag, make_sim_bag; the Python tools through
// the binding's ProgressThrottle), written once.
//
// On a terminal a bar redrawn in place, at most every 0.2 s. On anything else (a pipe, a log file,
// CI) every update would be a line of its own, so there: a line when a stage starts, then at most
// one line per 5 s and only after the stage has moved on by 10 % since the last line, and the
// final line always. A stage of any length thus writes at most 12 lines to a log.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdio>
#include <string>

namespace turntable_calibration {

/// The rule above, without a clock or a stream (the caller gives the seconds since the stage
/// began): due() says whether this update is printed, and remembers it when it is.
class ProgressThrottle {
 public:
  static constexpr double kTerminalPeriodS = 0.2;  // a redraw in place at most this often
  static constexpr double kLogPeriodS = 5.0;       // elsewhere a line at most this often ...
  static constexpr double kLogStep = 0.1;          // ... and only after this much progress

  explicit ProgressThrottle(bool terminal) : terminal_(terminal) {}
  /// Whether the update `done` of `total` at `seconds` is printed. The first update of the stage
  /// and its last (done >= total) always are; the last only once.
  bool due(size_t done, size_t total, double seconds);
  bool terminal() const { return terminal_; }

 private:
  bool terminal_;
  bool started_ = false, finished_ = false;
  double last_seconds_ = 0.0, last_fraction_ = 0.0;
};

/// A progress bar on a stream (stderr by default): "label [####----] done/total, elapsed, ~left | note",
/// throttled by ProgressThrottle (a terminal: isatty of the stream).
class ProgressBar {
 public:
  ProgressBar(std::string label, size_t total, FILE* out = stderr);
  /// An update; the last one (done >= total) is left to finish().
  void update(size_t done, const std::string& note = "");
  /// The final line (the whole total, with its note), always.
  void finish(const std::string& note = "");

 private:
  void print(size_t done, double elapsed, const std::string& note);
  std::string label_;
  size_t total_;
  FILE* out_;
  std::chrono::steady_clock::time_point start_;
  ProgressThrottle throttle_;
};

}  // namespace turntable_calibration
