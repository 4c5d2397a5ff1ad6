// Console output shared by the tools: a progress bar with the time left, and the summary table.
#pragma once

#include "turntable_calibration/calibration_session.h"
#include "turntable_calibration/results_io.h"

#include <turntable_calibration_core/calibration.h>

#include <chrono>
#include <cstdio>
#include <string>

namespace turntable_calibration {

class ProgressBar {
 public:
  ProgressBar(std::string label, size_t total, FILE* out = stderr);
  void update(size_t done, const std::string& note = "");
  void finish(const std::string& note = "");

 private:
  std::string label_;
  size_t total_;
  FILE* out_;
  std::chrono::steady_clock::time_point start_, last_;
  bool tty_;
};

/// One table a person reads at a glance: per camera images used and rejected, RMS, intrinsics,
/// the camera-to-camera transforms with 1-sigma, the turntable error model, warnings.
std::string summaryTable(const PreparedData& data, const CalibrationResult& result);
/// The rejected images, grouped by reason (with their stamps).
std::string rejectionReport(const PreparedData& data, size_t max_per_reason = 8);

}  // namespace turntable_calibration
