// The one YAML key-path validator of the C++ packages: a YAML node together with its key path
// ("calibration.yaml: cameras.cam0.camera_matrix"), required / optional keys, typed reads and
// unknown-key checks, each error naming the file and the key path:
//   "<source>: cameras.cam0.image_width: expected a number, got 'abc'"
// (a package whose messages have always read "<source>.cameras.cam0..." passes "." as the
// separator after the source to root()/parse()).
//
// Every package reads its YAML through these helpers; a package with its own typed errors passes
// its raise function to root() (the children inherit it), so `catch (const TargetFileError&)`
// and friends keep working. ROS-free and header-only (yaml-cpp, Eigen).
#pragma once

#include "turntable_calibration_core/exceptions.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstddef>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace turntable_calibration {
namespace yaml_keys {

/// What went wrong with a key (a package may map each to its own exception type).
enum class KeyError { kMissing, kWrongType, kInvalidValue, kUnknownKey, kSyntax };

/// Throws the package's exception for `path: what`; never returns.
using RaiseFn = void (*)(KeyError kind, const std::string& path, const std::string& what);

/// The default: FileFormatError("<path>: <what>"); raiseAs<E> throws E("<path>: <what>").
template <class E>
[[noreturn]] void raiseAs(KeyError, const std::string& path, const std::string& what) {
  throw E(path.empty() ? what : path + ": " + what);
}

struct Key {
  YAML::Node node;
  std::string path;  // "<source>: a.b[2].c" (what the messages say)
  RaiseFn raise = &raiseAs<FileFormatError>;
  std::string sep = ": ";  // between the source and the first key
  bool top = false;        // the document itself (its path is the source)

  [[noreturn]] void fail(KeyError kind, const std::string& what) const {
    raise(kind, path, what);
    throw FileFormatError(path + ": " + what);  // a raise function that returned
  }
  [[noreturn]] void fail(const std::string& what) const { fail(KeyError::kInvalidValue, what); }
};

/// The top level of a document; its children's paths are "<source><sep><key>" ("<key>" when the
/// source is empty).
inline Key root(const YAML::Node& node, const std::string& source, RaiseFn raise = &raiseAs<FileFormatError>,
                const std::string& sep = ": ") {
  return Key{node, source, raise, sep, true};
}

/// A node at a known key path below a source ("<source><sep><key_path>"; the source itself when
/// key_path is empty), for code that walks the document itself.
inline Key at(const YAML::Node& node, const std::string& source, const std::string& key_path,
              RaiseFn raise = &raiseAs<FileFormatError>, const std::string& sep = ": ") {
  if (key_path.empty()) return root(node, source, raise, sep);
  return Key{node, source.empty() ? key_path : source + sep + key_path, raise, sep, false};
}

/// Parses YAML text (a syntax error is raised as KeyError::kSyntax: "<source>: not valid YAML: ...").
inline Key parse(const std::string& text, const std::string& source, RaiseFn raise = &raiseAs<FileFormatError>,
                 const std::string& sep = ": ") {
  try {
    return root(YAML::Load(text), source, raise, sep);
  } catch (const YAML::Exception& e) {
    root(YAML::Node(), source, raise, sep).fail(KeyError::kSyntax, std::string("not valid YAML: ") + e.what());
  }
}

/// The text of a file ("<path>: cannot open <what>" when it cannot be read).
inline std::string readText(const std::string& path, const std::string& what = "the file",
                            RaiseFn raise = &raiseAs<FileFormatError>) {
  std::ifstream f(path, std::ios::binary);
  if (!f) root(YAML::Node(), path, raise).fail(KeyError::kMissing, "cannot open " + what);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline std::string describe(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a map";
  return "nothing";
}

inline std::string childPath(const Key& parent, const std::string& name) {
  if (parent.path.empty()) return name;
  return parent.path + (parent.top ? parent.sep : std::string(".")) + name;
}

inline Key childKey(const Key& parent, const YAML::Node& n, const std::string& path) {
  return Key{n, path, parent.raise, parent.sep, false};
}

inline bool has(const Key& parent, const std::string& name) {
  return parent.node.IsMap() && parent.node[name].IsDefined() && !parent.node[name].IsNull();
}

/// A map (raises "expected a map, got ..." otherwise).
inline Key map(const Key& k) {
  if (!k.node.IsMap()) k.fail(KeyError::kWrongType, "expected a map, got " + describe(k.node));
  return k;
}

/// A required key.
inline Key child(const Key& parent, const std::string& name) {
  if (!parent.node.IsMap())
    parent.fail(KeyError::kWrongType, "expected a map with key '" + name + "', got " + describe(parent.node));
  const YAML::Node n = parent.node[name];
  Key k = childKey(parent, n, childPath(parent, name));
  if (!n.IsDefined() || n.IsNull()) k.fail(KeyError::kMissing, "required key is missing");
  return k;
}

inline Key element(const Key& list, std::size_t i) {
  return childKey(list, list.node[i], list.path + "[" + std::to_string(i) + "]");
}

/// A list (of `expected` elements when non-zero).
inline Key sequence(const Key& k, std::size_t expected = 0) {
  if (!k.node.IsSequence()) k.fail(KeyError::kWrongType, "expected a list, got " + describe(k.node));
  if (expected && k.node.size() != expected)
    k.fail(KeyError::kWrongType,
           "expected " + std::to_string(expected) + " values, got " + std::to_string(k.node.size()));
  return k;
}

/// The keys of a map in file order with their paths.
inline std::vector<std::pair<std::string, Key>> entries(const Key& k) {
  map(k);
  std::vector<std::pair<std::string, Key>> out;
  for (auto it = k.node.begin(); it != k.node.end(); ++it)
    out.emplace_back(it->first.Scalar(), childKey(k, it->second, childPath(k, it->first.Scalar())));
  return out;
}

/// Raises kUnknownKey for a key of the map not in `known` (the message lists the known keys).
inline void onlyKeys(const Key& k, const std::set<std::string>& known) {
  map(k);
  for (auto it = k.node.begin(); it != k.node.end(); ++it) {
    const std::string name = it->first.Scalar();
    if (known.count(name)) continue;
    std::string list;
    for (const auto& s : known) list += (list.empty() ? "" : ", ") + s;
    childKey(k, it->second, childPath(k, name)).fail(KeyError::kUnknownKey, "unknown key (known here: " + list + ")");
  }
}

inline double number(const Key& k) {
  if (!k.node.IsScalar()) k.fail(KeyError::kWrongType, "expected a number, got " + describe(k.node));
  double v = 0.0;
  try {
    v = k.node.as<double>();
  } catch (const YAML::Exception&) {
    k.fail(KeyError::kWrongType, "expected a number, got " + describe(k.node));
  }
  if (!std::isfinite(v)) k.fail(KeyError::kInvalidValue, "not a finite number");
  return v;
}

inline int integer(const Key& k) {
  const double v = number(k);
  if (v != std::floor(v) || std::abs(v) > 2e9) k.fail(KeyError::kWrongType, "expected an integer, got " + k.node.Scalar());
  return static_cast<int>(v);
}

inline bool boolean(const Key& k) {
  if (!k.node.IsScalar()) k.fail(KeyError::kWrongType, "expected true or false, got " + describe(k.node));
  try {
    return k.node.as<bool>();
  } catch (const YAML::Exception&) {
    k.fail(KeyError::kWrongType, "expected true or false, got " + describe(k.node));
  }
}

inline std::string text(const Key& k) {
  if (!k.node.IsScalar()) k.fail(KeyError::kWrongType, "expected a string, got " + describe(k.node));
  return k.node.Scalar();
}

inline std::vector<double> numbers(const Key& k, std::size_t expected = 0) {
  sequence(k, expected);
  std::vector<double> v;
  for (std::size_t i = 0; i < k.node.size(); ++i) v.push_back(number(element(k, i)));
  return v;
}

inline std::vector<int> integers(const Key& k, std::size_t expected = 0) {
  sequence(k, expected);
  std::vector<int> v;
  for (std::size_t i = 0; i < k.node.size(); ++i) v.push_back(integer(element(k, i)));
  return v;
}

inline std::vector<std::string> texts(const Key& k) {
  sequence(k);
  std::vector<std::string> v;
  for (std::size_t i = 0; i < k.node.size(); ++i) v.push_back(text(element(k, i)));
  return v;
}

/// Optional keys: the default when absent (or null), else the typed value.
inline double number(const Key& parent, const std::string& name, double dflt) {
  return has(parent, name) ? number(child(parent, name)) : dflt;
}
inline int integer(const Key& parent, const std::string& name, int dflt) {
  return has(parent, name) ? integer(child(parent, name)) : dflt;
}
inline std::string text(const Key& parent, const std::string& name, const std::string& dflt) {
  return has(parent, name) ? text(child(parent, name)) : dflt;
}
inline bool boolean(const Key& parent, const std::string& name, bool dflt) {
  return has(parent, name) ? boolean(child(parent, name)) : dflt;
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
    k.fail(KeyError::kInvalidValue, "not a rigid transform (rotation not orthonormal or last row not 0 0 0 1)");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

}  // namespace yaml_keys
}  // namespace turntable_calibration
