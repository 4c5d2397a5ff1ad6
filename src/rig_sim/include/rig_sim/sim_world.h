// The simulated world (DESIGN.md §2, §3): the truth shared by the sim turntable and the sim cameras.
//
// Loaded from config/sim_world.yaml (see the comments there for every key). ROS-free.
//
// Frames (all optical / REP-103, metres, radians):
//   B  turntable_base      fixed; T_B_P(outer, inner) from the core's platformPose() with the TRUE
//                          error model (non-orthogonality, axis offset, encoder scales)
//   P  turntable_platform  the inner frame, where the cameras are mounted
//   Cn camN                optical frame (z forward, x right, y down), T_P_Cn rigid
//   W  board              corner (row r, col c) at (c·s, r·s, 0); the squares span
//                          x ∈ [-s, cols·s], y ∈ [-s, rows·s], then a white margin
//
// Rotations in the file are roll-pitch-yaw in degrees, R = Rz(yaw) · Ry(pitch) · Rx(roll) (the
// tf / URDF convention: roll about X first, then pitch about the fixed Y, then yaw about fixed Z).
#pragma once

#include "rig_sim/errors.h"
#include "turntable_calibration_core/board.h"
#include "turntable_calibration_core/camera_model.h"
#include "turntable_calibration_core/kinematics.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <vector>

namespace rig_sim {

/// A board of the sim world: the core's board description (any type: checkerboard, ChArUco,
/// AprilGrid; corner layout and ids, board.h) with its white margin and true pose.
struct BoardSpec : turntable_calibration::BoardSpec {
  double margin = 0.03;       // m of white around the printed pattern
  Eigen::Isometry3d T_base_board = Eigen::Isometry3d::Identity();  // T_B_W

  /// Corner (row r, col c) in the board frame (checkerboard: (c·s, r·s, 0)). Index i = r·cols + c.
  Eigen::Vector3d corner(int row, int col) const { return cornerPosition(row * cols + col); }
  /// All corners, row-major (for a checkerboard the order of cv::findChessboardCorners with
  /// pattern size (cols, rows) when the board is seen upright).
  std::vector<Eigen::Vector3d> corners() const;
  /// Outer limits of the printed pattern (without margin), board frame.
  double squaresMinX() const { return patternMinX(); }
  double squaresMaxX() const { return patternMaxX(); }
  double squaresMinY() const { return patternMinY(); }
  double squaresMaxY() const { return patternMaxY(); }
  /// The same board as the calibration core describes it (corner layout and ids; no pose or margin).
  turntable_calibration::BoardSpec core() const { return *this; }
};

/// One board placement of the sim world: a named board (its own size) at its own true pose.
/// Several placements describe a board moved between the segments of a sweep (one up at a time)
/// or several boards standing at once (several up, rendered in the same frame).
struct BoardPlacement {
  std::string name;  // as the sequencer's segments / the calibration config's placements
  BoardSpec board;
};

/// How the sensor turns light into numbers (all levels in 8-bit digital numbers, DN).
struct ImageModel {
  double noise_sigma = 1.5;        // DN, additive Gaussian read noise (before quantisation)
  double blur_sigma = 0.6;         // px, Gaussian optical blur (0 = none)
  double vignetting = 0.2;         // relative signal fall-off at the farthest image corner:
                                   // gain = 1 - vignetting · (r / r_corner)², r from (cx, cy)
  double black_level = 20.0;       // DN of a black square
  double white_level = 220.0;      // DN of a white square / the margin at the image centre
  double background_level = 0.45;  // reflectance of the background, 0 = black, 1 = white
  int supersampling = 8;           // samples per pixel side on pixels across a board's outline
  // The exposure over the turntable's motion (issue 32; Renderer::exposure(), optional keys):
  double exposure_s = 0.0;                     // s each row integrates the light; 0 = an instant
  double rolling_shutter_line_delay_us = 0.0;  // µs between successive rows' starts; 0 = global shutter
};

/// One simulated camera: true intrinsics, true mount, image model.
struct CameraSpec {
  std::string name;
  turntable_calibration::CameraIntrinsics intrinsics;
  Eigen::Isometry3d T_platform_camera = Eigen::Isometry3d::Identity();  // T_P_C
  ImageModel image;
};

/// The true turntable (what the sim driver moves and the cameras are carried by).
struct TurntableTruth {
  turntable_calibration::TurntableErrorModel error_model;
  double encoder_noise = 0.0;  // rad, 1-sigma of each reported encoder angle
};

/// A board corner as the true camera sees it.
struct CornerProjection {
  int row = 0, col = 0;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  // pixels, centres at integer coordinates
  bool in_front = false;  // in front of the camera
  bool in_image = false;  // in front and inside the image (with no margin)
};

class SimWorld {
 public:
  /// Loads and validates a sim world file. Throws a SimWorldError subclass naming the key.
  static SimWorld loadFile(const std::string& path);
  /// Parses and validates YAML text; `source` prefixes the keys in error messages.
  static SimWorld loadString(const std::string& yaml_text, const std::string& source = "<string>");
  /// The sim world file `world_path` with its board replaced by `board_yaml` (a board map without
  /// pose; margin 0.03 m), the board's origin at (-width/2, -height/2, distance) m in the base,
  /// turned by rpy (1.0, -1.5, 0.5) deg: a board of width x height m centred `distance` m in front
  /// of the turntable (board frame x right, y down; an AprilGrid's y is negative, so its height is
  /// given negative). For the tests and benchmarks of one board at one distance.
  static SimWorld withBoard(const std::string& world_path, const std::string& board_yaml, double distance,
                            double width, double height, const std::string& source = "<board world>");

  std::uint64_t seed() const { return seed_; }
  const TurntableTruth& turntable() const { return turntable_; }
  /// The first placement that is up (the only board of a single-board world).
  const BoardSpec& board() const { return placements_[up_.front()].board; }
  /// Every board placement of the world, in file order (`board:` first, then `placements:`).
  const std::vector<BoardPlacement>& placements() const { return placements_; }
  /// Index of the placement of that name, -1 if none.
  int placementIndex(const std::string& name) const;
  /// Indices of the placements standing now (rendered together), never empty.
  const std::vector<int>& upPlacements() const { return up_; }
  /// Names of the placements standing now, comma-separated.
  std::string upPlacementNames() const;
  /// Puts exactly these placements up (the board moved, or boards added/removed). Throws
  /// UnknownPlacementError naming the known placements; an empty list is refused.
  void setUpPlacements(const std::vector<std::string>& names);
  const std::vector<CameraSpec>& cameras() const { return cameras_; }
  /// The camera of that name; throws UnknownCameraError listing the known names.
  const CameraSpec& camera(const std::string& name) const;
  int cameraIndex(const std::string& name) const;
  /// The camera knocked or refocused (e.g. between a calibration and its re-verification):
  /// T_platform_camera becomes T_platform_camera · Exp(rotation, shift) — a rotation vector
  /// about the camera's own axes (rad) then a shift along them (m), the convention of the core's
  /// verification.h — and both focal lengths grow by `focal_change_px`. Throws
  /// UnknownCameraError listing the known names.
  void changeCamera(const std::string& name, const Eigen::Vector3d& rotation, const Eigen::Vector3d& shift,
                    double focal_change_px = 0.0);

  /// A board placement bumped (e.g. part-way through a sweep, make_sim_bag --move-board):
  /// T_base_board becomes T_base_board · Exp(rotation, shift) — a rotation vector about the
  /// board's own axes (rad) then a shift along them (m), the convention of changeCamera. Throws
  /// UnknownPlacementError listing the known placements.
  void moveBoard(const std::string& placement, const Eigen::Vector3d& rotation, const Eigen::Vector3d& shift);
  /// An encoder whose reading is (1 + reading_scale) times the true angle (make_sim_bag
  /// --encoder-scale; axis 0 = outer, 1 = inner). The sim turntable servos on its reading, so the
  /// planned (reported) angle q is reached at the true angle q / (1 + reading_scale): the error
  /// model's scale (kinematics.h: true = reported · (1 + s)) becomes (1 + s) / (1 + reading_scale) - 1.
  /// A world file's `outer_scale: s` alone is the same fault seen the other way: its reading is
  /// 1 / (1 + s) times the true angle (s = 0.01: the reading ~0.99 % small).
  void scaleEncoderReading(int axis, double reading_scale);

  /// True T_B_P at the TRUE mechanical joint angles (rad), with the true imperfections.
  Eigen::Isometry3d T_base_platform(double outer, double inner) const;
  /// True T_B_C of a camera at the true joint angles.
  Eigen::Isometry3d T_base_camera(const CameraSpec& camera, double outer, double inner) const;
  /// True T_C_W (board into camera) at the true joint angles.
  Eigen::Isometry3d T_camera_board(const CameraSpec& camera, double outer, double inner) const;
  /// True T_C_W of one placement (index into placements()).
  Eigen::Isometry3d T_camera_board(const CameraSpec& camera, double outer, double inner,
                                   int placement) const;
  /// True projections of all inner corners, row-major.
  std::vector<CornerProjection> projectCorners(const CameraSpec& camera, double outer,
                                               double inner) const;
  /// The same for one placement (index into placements()), whether it is up or not.
  std::vector<CornerProjection> projectCorners(const CameraSpec& camera, double outer,
                                               double inner, int placement) const;

 private:
  std::uint64_t seed_ = 1;
  TurntableTruth turntable_;
  std::vector<BoardPlacement> placements_;
  std::vector<int> up_;
  std::vector<CameraSpec> cameras_;
};

}  // namespace rig_sim
