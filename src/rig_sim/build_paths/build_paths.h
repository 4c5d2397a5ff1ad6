// Where this package's tools and tests find the sim world files, fixed when the package is built.
// The paths are compiled into one generated source file (build_paths.cpp.in), not into every
// program's compile line: an absolute path in a -D definition makes ccache miss for every
// translation unit in a new checkout (CI's clean checkout of the same code).
#pragma once

#include <string>

namespace rig_sim {
namespace build_paths {

/// `<install>/share/rig_sim/config/<name>`: the installed copy, the tools' default.
std::string installedConfig(const std::string& name);
/// `<checkout>/config/<name>`: the source copy, read by this package's tests.
std::string sourceConfig(const std::string& name);

}  // namespace build_paths
}  // namespace rig_sim
