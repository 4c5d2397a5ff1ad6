// Typed errors of the sim world loader. Every message names the offending key, e.g.
// "config/sim_world.yaml: cameras[1].distortion[4]: not a finite number".
#pragma once

#include "turntable_calibration_core/exceptions.h"

#include <string>

namespace rig_sim {

/// Base of every error of the sim world configuration (a malformed or unusable file).
class SimWorldError : public turntable_calibration::FileFormatError {
 public:
  SimWorldError(const std::string& key, const std::string& detail)
      : turntable_calibration::FileFormatError(key.empty() ? detail : key + ": " + detail),
        key_(key),
        detail_(detail) {}
  /// The full key path, e.g. "cameras[0].fx" (prefixed by the file name when loaded from a file).
  const std::string& key() const { return key_; }
  /// What is wrong with it.
  const std::string& detail() const { return detail_; }

 private:
  std::string key_;
  std::string detail_;
};

/// The file cannot be read or is not valid YAML.
class SimWorldFileError : public SimWorldError {
 public:
  using SimWorldError::SimWorldError;
};

/// A required key is absent.
class MissingKeyError : public SimWorldError {
 public:
  using SimWorldError::SimWorldError;
};

/// A key holds the wrong kind of value (a string where a number is expected, a map for a list,
/// a list of the wrong length).
class WrongTypeError : public SimWorldError {
 public:
  using SimWorldError::SimWorldError;
};

/// A value of the right type but unusable: NaN or infinite, out of range, duplicate name.
class InvalidValueError : public SimWorldError {
 public:
  using SimWorldError::SimWorldError;
};

/// A camera whose radial distortion folds back inside its image (no real lens does that).
class NonMonotonicDistortionError : public InvalidValueError {
 public:
  using InvalidValueError::InvalidValueError;
};

/// A camera name that the sim world does not have.
class UnknownCameraError : public SimWorldError {
 public:
  using SimWorldError::SimWorldError;
};

/// A board placement name that the sim world does not have.
class UnknownPlacementError : public SimWorldError {
 public:
  using SimWorldError::SimWorldError;
};

}  // namespace rig_sim
