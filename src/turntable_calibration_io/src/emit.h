// Emitter pieces shared by the writers of this library (private header).
#pragma once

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

}  // namespace emit
}  // namespace turntable_calibration
