// Small helpers: YAML nodes with their key path, so that every error names the key.
#pragma once

#include "multicam_positioning/errors.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>

#include <cmath>
#include <string>
#include <vector>

namespace multicam_positioning {
namespace yaml_keys {

struct Key {
  YAML::Node node;
  std::string path;
};

inline std::string describe(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a map";
  return "nothing";
}

inline bool has(const Key& parent, const std::string& name) {
  return parent.node.IsMap() && parent.node[name].IsDefined() && !parent.node[name].IsNull();
}

inline Key child(const Key& parent, const std::string& name) {
  const std::string path = parent.path + "." + name;
  if (!parent.node.IsMap())
    throw TargetFileError(parent.path + ": expected a map with key '" + name + "', got " + describe(parent.node));
  const YAML::Node n = parent.node[name];
  if (!n.IsDefined() || n.IsNull()) throw TargetFileError(path + ": required key is missing");
  return {n, path};
}

inline Key element(const Key& list, std::size_t i) { return {list.node[i], list.path + "[" + std::to_string(i) + "]"}; }

inline Key sequence(const Key& k, std::size_t expected = 0) {
  if (!k.node.IsSequence()) throw TargetFileError(k.path + ": expected a list, got " + describe(k.node));
  if (expected && k.node.size() != expected)
    throw TargetFileError(k.path + ": expected " + std::to_string(expected) + " values, got " +
                          std::to_string(k.node.size()));
  return k;
}

inline double number(const Key& k) {
  if (!k.node.IsScalar()) throw TargetFileError(k.path + ": expected a number, got " + describe(k.node));
  double v;
  try {
    v = k.node.as<double>();
  } catch (const YAML::Exception&) {
    throw TargetFileError(k.path + ": expected a number, got " + describe(k.node));
  }
  if (!std::isfinite(v)) throw TargetFileError(k.path + ": not a finite number");
  return v;
}

inline int integer(const Key& k) {
  const double v = number(k);
  if (v != std::floor(v) || std::abs(v) > 2e9) throw TargetFileError(k.path + ": expected an integer, got " + k.node.Scalar());
  return static_cast<int>(v);
}

inline std::string text(const Key& k) {
  if (!k.node.IsScalar()) throw TargetFileError(k.path + ": expected a string, got " + describe(k.node));
  return k.node.Scalar();
}

inline std::vector<double> numbers(const Key& k, std::size_t expected) {
  sequence(k, expected);
  std::vector<double> v;
  for (std::size_t i = 0; i < k.node.size(); ++i) v.push_back(number(element(k, i)));
  return v;
}

/// A 4x4 row-major matrix (16 numbers) that must be a rigid transform.
inline Eigen::Isometry3d rigidMatrix(const Key& k) {
  const auto v = numbers(k, 16);
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = v[4 * r + c];
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0.0 ||
      (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    throw TargetFileError(k.path + ": not a rigid transform (rotation not orthonormal or last row not 0 0 0 1)");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

}  // namespace yaml_keys
}  // namespace multicam_positioning
