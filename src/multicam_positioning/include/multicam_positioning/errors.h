// Typed errors of the positioning library (they derive from the core's, so one catch of
// turntable_calibration::CalibrationError takes them all).
#pragma once

#include <turntable_calibration_core/exceptions.h>

#include <string>

namespace multicam_positioning {

/// Too few targets seen to solve a pose (the message gives the counts per camera and the minimum).
class InsufficientTargets : public turntable_calibration::InsufficientData {
 public:
  using turntable_calibration::InsufficientData::InsufficientData;
};

/// A target description or calibration file that cannot be used; the message names the key.
class TargetFileError : public turntable_calibration::FileFormatError {
 public:
  using turntable_calibration::FileFormatError::FileFormatError;
};

using turntable_calibration::InvalidInput;
using turntable_calibration::SolverFailure;

}  // namespace multicam_positioning
