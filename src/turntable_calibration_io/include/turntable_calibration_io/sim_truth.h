// The sim truth of a simulated bag (`make_sim_bag --truth FILE`): the true cameras with the contract
// keys of calibration.yaml (so that every calibration.yaml reader reads them), plus the true
// turntable imperfections and board poses:
//   turntable: {non_orthogonality_rad, axis_offset_m, outer_scale, inner_scale, encoder_noise_rad}
//   board: {inner_corners, square_size, T_base_board}
//   placements: [{name, inner_corners, square_size, T_base_board}]
//   turntable_frame, cameras: as calibration.yaml (calibration_file.h)
//   camera_timing: {CAM: {clock_offset_s, rolling_shutter_line_delay_us, exposure_s}} per camera
//     (issue 32): the camera's clock minus the turntable's (its image stamps = true exposure start
//     + clock_offset_s; make_sim_bag --camera-clock-offset), its rolling shutter's delay between
//     successive rows' exposure starts (0 = global shutter) and each row's exposure time (0 = an
//     instant), from the sim world's image.rolling_shutter_line_delay_us / image.exposure_s.
//     Absent in truth files written before it: read as all 0.
//   injected: [{kind, description, from_image, ...}]: the faults make_sim_bag injected (issue 29:
//     --move-board, --knock-camera, --encoder-scale; [] for a clean bag). The cameras, board and
//     turntable above are the truth of the bag's FIRST image (with an encoder scale already in
//     the turntable); a fault's pose_after is the truth from its from_image on.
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

/// One injected fault (make_sim_bag; rig_sim/faults.h says what each kind does).
struct SimTruthFault {
  std::string kind;          // move_board, knock_camera, encoder_scale
  std::string description;   // one sentence
  int from_image = 0;        // first image of the bag (0-based, all cameras) rendered with it
  // move_board / knock_camera:
  std::string placement;     // move_board: the placement moved
  std::string camera;        // knock_camera: the camera
  int from_camera_image = -1;  // knock_camera: from_image counted over the camera's images
  std::string frame;         // the axes of the change: board or camera
  Eigen::Vector3d rotation_arcsec = Eigen::Vector3d::Zero();
  Eigen::Vector3d translation_mm = Eigen::Vector3d::Zero();
  Eigen::Isometry3d pose_before = Eigen::Isometry3d::Identity();  // T_base_board / T_platform_camera
  Eigen::Isometry3d pose_after = Eigen::Isometry3d::Identity();
  // encoder_scale:
  std::string axis;          // outer or inner
  double reading_scale = 0.0;     // reading = (1 + reading_scale) · true angle
  double true_per_reading = 1.0;  // true angle / reading (the turntable's 1 + <axis>_scale)
};

/// A camera's timing (issue 32; the sim world's image model and make_sim_bag's clock offsets).
struct SimTruthCameraTiming {
  std::string camera;
  double clock_offset_s = 0.0;                 // camera clock minus turntable clock
  double rolling_shutter_line_delay_us = 0.0;  // row r starts its exposure r x this after row 0
  double exposure_s = 0.0;                     // each row's exposure time
};

struct SimTruth {
  std::string source;  // the sim world file it comes from (a comment)
  CalibrationFile rig;
  TurntableErrorModel turntable;
  double encoder_noise_rad = 0.0;
  SimTruthBoard board;
  std::vector<SimTruthBoard> placements;
  std::vector<SimTruthFault> injected;
  std::vector<SimTruthCameraTiming> camera_timing;  // per camera (none: not written)
};

/// The truth as YAML text (17 significant digits: exact doubles).
std::string simTruthYaml(const SimTruth& truth);
/// Written atomically.
void writeSimTruthFile(const std::string& path, const SimTruth& truth);

}  // namespace turntable_calibration
