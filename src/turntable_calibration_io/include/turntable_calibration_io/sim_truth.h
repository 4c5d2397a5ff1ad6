// The sim truth of a simulated bag (`make_sim_bag --truth FILE`): the true cameras with the contract
// keys of calibration.yaml (so that every calibration.yaml reader reads them), plus the true
// turntable imperfections and board poses:
//   turntable: {non_orthogonality_rad, axis_offset_m, outer_scale, inner_scale, encoder_noise_rad}
//   board: {inner_corners, square_size, T_base_board}
//   placements: [{name, inner_corners, square_size, T_base_board}]
//   turntable_frame, cameras: as calibration.yaml (calibration_file.h)
#pragma once

#include "turntable_calibration_io/calibration_file.h"

#include <turntable_calibration_core/board.h>
#include <turntable_calibration_core/kinematics.h>

#include <string>
#include <vector>

namespace turntable_calibration {

struct SimTruthBoard {
  std::string name;
  BoardSpec board;
  Eigen::Isometry3d T_base_board = Eigen::Isometry3d::Identity();
};

struct SimTruth {
  std::string source;  // the sim world file it comes from (a comment)
  CalibrationFile rig;
  TurntableErrorModel turntable;
  double encoder_noise_rad = 0.0;
  SimTruthBoard board;
  std::vector<SimTruthBoard> placements;
};

/// The truth as YAML text (17 significant digits: exact doubles).
std::string simTruthYaml(const SimTruth& truth);
/// Written atomically.
void writeSimTruthFile(const std::string& path, const SimTruth& truth);

}  // namespace turntable_calibration
