// The target description: what the positioning knows about the world.
//
// YAML (every key is described in config/control_field.yaml's header; see README.md):
//   frame_id: world                    # the frame the targets are given in
//   control_points:                    # optional: a control field of 3D points with ids
//     sigma_m: 0.0001                  # 1-sigma of each coordinate (information only)
//     points:                          # [id, x, y, z] in metres, ids unique
//       - [1, 0.1, 2.0, 1.5]
//   checkerboards:                     # optional: boards with known world poses
//     - name: board0
//       inner_corners: [9, 6]          # (cols, rows) of inner corners
//       square_size: 0.05              # m
//       T_world_board:                 # board frame (core board.h: corner (r,c) at (c·s, r·s, 0))
//         translation: [x, y, z]       # m
//         rpy_deg: [roll, pitch, yaw]  # deg, R = Rz(yaw)·Ry(pitch)·Rx(roll)
//       # or  matrix: [16 numbers, row-major 4x4, board → world]
// At least one control point or one board is required.
#pragma once

#include "multicam_positioning/errors.h"

#include <turntable_calibration_core/board.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <map>
#include <string>
#include <vector>

namespace multicam_positioning {

struct ControlPoint {
  int id = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // world frame, m
};

struct WorldBoard {
  std::string name;
  turntable_calibration::BoardSpec board;
  Eigen::Isometry3d T_world_board = Eigen::Isometry3d::Identity();
  /// World position of inner corner `id` (row-major id = r·cols + c).
  Eigen::Vector3d corner(int id) const { return T_world_board * board.cornerPosition(id); }
};

struct TargetDescription {
  std::string frame_id = "world";
  double point_sigma = 0.0;  // m, 1-sigma of the control point coordinates (0 = not given)
  std::vector<ControlPoint> points;
  std::vector<WorldBoard> boards;

  /// The point of that id, or nullptr.
  const ControlPoint* point(int id) const;
  /// Builds the id index (called by the loaders; call again after editing `points`).
  void index();

 private:
  std::map<int, std::size_t> by_id_;
};

/// Loads and validates a target description. Throws TargetFileError naming the key.
TargetDescription loadTargets(const std::string& path);
TargetDescription loadTargetsFromString(const std::string& yaml_text, const std::string& source = "<string>");
/// Writes a target description (control points and boards) as YAML text.
std::string targetsToYaml(const TargetDescription& t, const std::string& header_comment = "");

}  // namespace multicam_positioning
