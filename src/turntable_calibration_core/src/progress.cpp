#include "turntable_calibration_core/progress.h"

#include <unistd.h>

#include <algorithm>

namespace turntable_calibration {

bool ProgressThrottle::due(size_t done, size_t total, double seconds) {
  const double fraction = total ? std::min(1.0, static_cast<double>(done) / static_cast<double>(total)) : 1.0;
  const bool last = done >= total;
  bool print = false;
  if (last) {
    print = !finished_;
    finished_ = true;
  } else if (!started_) {
    print = true;
  } else if (terminal_) {
    print = seconds - last_seconds_ >= kTerminalPeriodS;
  } else {
    print = seconds - last_seconds_ >= kLogPeriodS && fraction - last_fraction_ >= kLogStep - 1e-12;
  }
  if (print) {
    started_ = true;
    last_seconds_ = seconds;
    last_fraction_ = fraction;
  }
  return print;
}

namespace {

std::string duration(double s) {
  char buf[32];
  if (s < 60) std::snprintf(buf, sizeof(buf), "%.1f s", s);
  else std::snprintf(buf, sizeof(buf), "%d min %02d s", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  return buf;
}

}  // namespace

ProgressBar::ProgressBar(std::string label, size_t total, FILE* out)
    : label_(std::move(label)), total_(total), out_(out), start_(std::chrono::steady_clock::now()),
      throttle_(isatty(fileno(out)) != 0) {}

void ProgressBar::update(size_t done, const std::string& note) {
  if (done >= total_) return;  // finish() writes the final line
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (throttle_.due(done, total_, elapsed)) print(done, elapsed, note);
}

void ProgressBar::finish(const std::string& note) {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  throttle_.due(total_, total_, elapsed);  // the final line: printed whatever the rule says
  print(total_, elapsed, note);
  if (throttle_.terminal()) std::fprintf(out_, "\n");
  std::fflush(out_);
}

void ProgressBar::print(size_t done, double elapsed, const std::string& note) {
  const double frac = total_ ? static_cast<double>(done) / total_ : 1.0;
  const int width = 30;
  const int filled = std::clamp(static_cast<int>(frac * width + 0.5), 0, width);
  std::string bar(filled, '#');
  bar += std::string(width - filled, '-');
  const std::string left = done > 0 && done < total_ ? ", ~" + duration(elapsed / frac - elapsed) + " left" : "";
  const bool tty = throttle_.terminal();
  std::fprintf(out_, "%s%s [%s] %zu/%zu, %s elapsed%s%s%s", tty ? "\r" : "", label_.c_str(), bar.c_str(), done,
               total_, duration(elapsed).c_str(), left.c_str(), note.empty() ? "" : " | ", note.c_str());
  std::fprintf(out_, tty ? "\033[K" : "\n");
  std::fflush(out_);
}

}  // namespace turntable_calibration
