// Console output of the tools: the summary table and the rejections (the progress bar is the
// core's, turntable_calibration_core/progress.h).
#pragma once

#include "turntable_calibration/calibration_session.h"
#include "turntable_calibration/results_io.h"

#include <turntable_calibration_core/calibration.h>
#include <turntable_calibration_core/progress.h>

#include <string>

namespace turntable_calibration {

/// One table a person reads at a glance: per camera images used and rejected, RMS, intrinsics,
/// the camera-to-camera transforms with 1-sigma, the turntable error model, warnings.
std::string summaryTable(const PreparedData& data, const CalibrationResult& result);
/// The rejected images, grouped by reason (with their stamps).
std::string rejectionReport(const PreparedData& data, size_t max_per_reason = 8);

}  // namespace turntable_calibration
