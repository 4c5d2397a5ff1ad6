// The parameter layout of the joint turntable calibration: its parameter blocks, their storage,
// their free coordinates and the named columns of the tangent space. One layout for the solve
// (calibration.cpp and its parts) and for the uncertainty predictor (turntable_calibration_prediction's
// InformationModel): both put their Jacobians, normal matrices and covariances in its columns.
//
// Blocks (ambient sizes; cost_functions.h takes them in this order):
//   intrinsics  per camera      [numParameters(model)]   camera_model.h order; the names in
//                                                        CameraSetup::fixed are held (SubsetManifold)
//   T_P_C       per camera      [6] (aa_PC, t_PC)        camera → platform; held when pose_fixed
//   T_B_W       per board unit  [6] (aa_BW, t_BW)        board → base; a board unit is one placement
//                                                        (shared board pose, the default) or one
//                                                        (camera, placement) as in the paper
//   scale       per placement   [1] (e)                  relative error of the printed square size;
//                                                        only when square_size_sigma > 0
//   turntable   one             [TurntableErrorModel::kNumParams] in TurntableErrorModel::Index
//                                                        order; free coordinates from
//                                                        SolveOptions::estimate_*
//   time        per camera      [2] (δ s, ℓ µs per row)  clock offset and rolling-shutter line
//                                                        delay (CameraSetup); only for a camera
//                                                        whose time is modelled (timeModelled);
//                                                        δ free with estimate_time_offset, ℓ with
//                                                        estimate_rolling_shutter, each only when
//                                                        the camera's images move (cameraMoves)
// A block is in the layout when an observation that takes part touches it. A block in the layout
// with no free coordinate is held constant.
//
// Columns (the tangent space: the Jacobian's columns, the normal matrix, its covariance): the free
// coordinates of the free blocks, coordinates ascending, blocks in the order every camera's
// intrinsics, every camera's pose, every board unit, every scale, the turntable, every camera's
// time (last, so that a solve without time models has the columns it always had). The ambient
// vector (ceres::Covariance) is the free blocks' full storage in the same block order.
#pragma once

#include "turntable_calibration_core/calibration.h"
#include "turntable_calibration_core/pose.h"

#include <array>
#include <string>
#include <utility>
#include <vector>

namespace turntable_calibration {

enum class BlockKind { kIntrinsics, kCameraPose, kBoardPose, kBoardScale, kTurntable, kCameraTime };

/// A parameter in words: name (e.g. "cam0.fx"), description, unit ("px", "m", "rad", "").
struct ParameterInfo {
  std::string name, description, unit;
};

/// Which board pose each observation is seen against.
struct BoardUnits {
  std::vector<int> of_observation;  // board unit of each observation
  std::vector<int> placement;       // placement of each unit
  std::vector<int> camera;          // camera of each unit; -1 with a shared board pose

  int size() const { return static_cast<int>(placement.size()); }
  /// One unit per placement (shared) or per (camera, placement), in order of first appearance.
  static BoardUnits assign(const std::vector<Observation>& observations, bool shared_board_pose);
};

/// The storage of the parameter blocks (stable addresses while a problem built on it lives).
struct ParameterValues {
  std::vector<std::vector<double>> intrinsics;  // per camera, camera_model.h order
  std::vector<Pose6> T_P_C;                     // per camera
  std::vector<Pose6> T_B_W;                     // per board unit
  std::vector<std::array<double, 1>> scale;     // per placement
  std::array<double, TurntableErrorModel::kNumParams> turntable{};
  std::vector<std::array<double, 2>> time;      // per camera (δ s, ℓ µs per row); empty without time models

  double* data(BlockKind kind, int index = 0);
  const double* data(BlockKind kind, int index = 0) const;
};

/// True when the printed scale of the placement is estimated (square_size_sigma > 0).
inline bool scaleEstimated(const PlacementSetup& p) { return p.square_size_sigma > 0.0; }
/// True when the camera's time is part of the problem: estimated, or given non-zero.
bool timeModelled(const CameraSetup& camera, const SolveOptions& options);
/// True when some observation of `camera` that takes part (observation_used; empty: all) moves
/// (an angular rate of at least kMinObservableRate): its time changes its angles.
bool cameraMoves(const std::vector<Observation>& observations, int camera,
                 const std::vector<char>& observation_used = {});
/// The free coordinates of the turntable block (TurntableErrorModel::Index), ascending.
std::vector<int> turntableFreeIndices(const SolveOptions& options);
/// The model parameters a camera holds, as indices, ascending. Throws InvalidInput naming an
/// unknown parameter.
std::vector<int> intrinsicsFixedIndices(const CameraSetup& camera);

struct LayoutBlock {
  BlockKind kind = BlockKind::kTurntable;
  int index = 0;             // camera, board unit or placement; 0 for the turntable
  int size = 0;              // ambient size
  std::vector<int> free;     // free coordinates, ascending; empty: the block is held constant
  int column = -1;           // column of its first free coordinate (-1: not free)
  int ambient_offset = -1;   // offset in the ambient vector of the free blocks (-1: not free)
};

class ParameterLayout {
 public:
  /// `observation_used[i]`: observation i takes part (has corners in the problem).
  /// `intrinsics_constant`: every camera's intrinsics held (the poses-only first pass).
  ParameterLayout(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                  const std::vector<Observation>& observations, const BoardUnits& units,
                  const std::vector<char>& observation_used,
                  const SolveOptions& options, bool intrinsics_constant = false);

  /// Every block in the layout (free or held), in column order.
  const std::vector<LayoutBlock>& blocks() const { return blocks_; }
  /// The block (kind, index), nullptr when no observation that takes part touches it.
  const LayoutBlock* block(BlockKind kind, int index = 0) const;
  bool isFree(BlockKind kind, int index = 0) const;
  int numColumns() const { return static_cast<int>(column_info_.size()); }
  int ambientSize() const { return ambient_size_; }
  /// Column of one coordinate; -1 when it is held or its block is not in the layout.
  int column(BlockKind kind, int index, int coordinate) const;
  /// Column of every coordinate of a block (-1 where held); `size` entries.
  std::vector<int> columns(BlockKind kind, int index, int size) const;
  /// The parameters of a block in words, every coordinate (held ones too).
  std::vector<ParameterInfo> info(BlockKind kind, int index = 0) const;
  const ParameterInfo& columnInfo(int column) const { return column_info_[column]; }
  /// The block (index into blocks()) and the coordinate of a column.
  const std::pair<int, int>& columnBlock(int column) const { return column_block_[column]; }
  const BoardUnits& units() const { return units_; }

 private:
  std::vector<std::string> camera_names_;
  std::vector<CameraModelKind> camera_models_;
  std::vector<std::string> placement_names_;
  BoardUnits units_;
  std::vector<LayoutBlock> blocks_;
  std::vector<ParameterInfo> column_info_;
  std::vector<std::pair<int, int>> column_block_;
  int ambient_size_ = 0;
};

}  // namespace turntable_calibration
