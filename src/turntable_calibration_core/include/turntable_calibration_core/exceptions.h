// Typed exceptions of the core library. Every message says what is wrong and where.
#pragma once

#include <stdexcept>
#include <string>

namespace turntable_calibration {

/// Base of every error the core throws.
class CalibrationError : public std::runtime_error {
 public:
  explicit CalibrationError(const std::string& what) : std::runtime_error(what) {}
};

/// Input that cannot be used: NaN or infinite numbers, empty sets, wrong sizes.
class InvalidInput : public CalibrationError {
 public:
  using CalibrationError::CalibrationError;
};

/// A board description that does not match the images or cannot be ordered unambiguously.
class BoardSizeError : public InvalidInput {
 public:
  using InvalidInput::InvalidInput;
};

/// Not enough data: no observations, or a camera with too few usable images.
class InsufficientData : public CalibrationError {
 public:
  using CalibrationError::CalibrationError;
};

/// The data does not constrain some parameter; the message names it.
class UnobservableParameter : public CalibrationError {
 public:
  using CalibrationError::CalibrationError;
};

/// The optimiser did not reach a usable solution.
class SolverFailure : public CalibrationError {
 public:
  using CalibrationError::CalibrationError;
};

/// A file could not be read or written, or its content is malformed.
class FileFormatError : public CalibrationError {
 public:
  using CalibrationError::CalibrationError;
};

}  // namespace turntable_calibration
