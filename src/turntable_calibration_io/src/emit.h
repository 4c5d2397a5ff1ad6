// Emitter pieces shared by the writers of this library (private header).
#pragma once

#include <turntable_calibration_core/calibration.h>
#include <turntable_calibration_core/fit_check.h>

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>

namespace turntable_calibration {
namespace emit {

inline void matrix4(YAML::Emitter& e, const Eigen::Isometry3d& T) {
  e << YAML::Flow << YAML::BeginSeq;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) e << T.matrix()(r, c);
  e << YAML::EndSeq;
}

template <typename V>
void seq(YAML::Emitter& e, const V& v) {
  e << YAML::Flow << YAML::BeginSeq;
  for (const auto& x : v) e << x;
  e << YAML::EndSeq;
}

/// The goodness-of-fit check as the `fit_check` mapping's value (calibration_file.cpp).
void fitCheck(YAML::Emitter& e, const FitCheck& f);
/// model: auto's choices as the `model_choices` mapping's value (calibration_file.cpp).
void modelChoices(YAML::Emitter& e, const std::vector<ModelChoice>& choices);
/// The `model_choices` and `fit_check` keys of a result, when they ran.
void choicesAndFit(YAML::Emitter& e, const CalibrationResult& R);

}  // namespace emit
}  // namespace turntable_calibration
