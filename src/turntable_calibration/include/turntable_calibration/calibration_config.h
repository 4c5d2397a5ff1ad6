// The solver configuration shared by the calibration node and calibrate_bag
// (config/solver.yaml documents every key). Unknown keys and wrong types are errors that name the key; a
// calibration result (calibration.yaml as the solver writes it) is refused as a configuration.
#pragma once

#include "turntable_calibration/clock_offset.h"
#include "turntable_calibration/frame_selection.h"
#include "turntable_calibration/joint_state_buffer.h"

#include <turntable_calibration_core/board.h>
#include <turntable_calibration_core/calibration.h>
#include <turntable_calibration_core/detection.h>

#include <string>
#include <vector>

namespace turntable_calibration {

struct CameraConfig {
  std::string name;
  std::string image_topic;
  std::string camera_info_topic;       // default: <image_topic's namespace>/camera_info
  CameraModelKind model = CameraModelKind::kPlumbBob;
  bool auto_model = false;             // `model: auto`: chosen by held-out error (core chooseCameraModels)
  std::vector<std::string> fixed;      // model parameters held fixed
  bool model_given = false;            // the file sets `model` (calibrate_bag --observations then
                                       // solves with it, not with the saved observations' model)
  double focal_length_mm = 0.0;        // data sheet (optional)
  double pixel_size_um = 0.0;          // data sheet (optional)
  double default_fov_deg = 60.0;       // horizontal field of view when nothing better is known
  bool free_running = false;           // its driver streams (no capture service): only the frames the
                                       // sequencer's capture log names are used (frame_selection.h)
  double exposure = -1.0;              // s: exposure time of its images (< 0: pairing.exposure)
  double time_offset_s = 0.0;          // s: its clock minus the turntable's (core CameraSetup), held
                                       // unless solver.estimate_time_offset (then the start)
  double rolling_shutter_line_delay_us = 0.0;  // us per image row (0: a global shutter), held unless
                                               // solver.estimate_rolling_shutter (then the start)
};

struct CalibrationConfig {
  std::vector<PlacementSetup> placements;  // at least one; the first is `board`
  std::string joint_states_topic = "/turntable/joint_states";
  std::string outer_joint = "turntable_outer";
  std::string inner_joint = "turntable_inner";
  std::string turntable_frame = "turntable_platform";
  std::string capture_log_topic = "/sequencer/capture_log";  // placement of each image, if recorded
  std::vector<CameraConfig> cameras;
  PairingOptions pairing;
  ClockOffsetOptions clock;            // the cameras' clocks against the turntable's (clock_offset.h)
  SolveOptions solver;
  DetectionOptions detection;
  int detection_threads = 0;  // 0 = all cores
  // Continuous sweeps (`sweep:`): the sequencer's sweep log, and which free-running frames are
  // detected (frame_selection.h: the load rule's cap, the wait for a record).
  std::string sweep_log_topic = "/sequencer/sweep_log";
  FrameSelectionOptions frames;
  // sweep.max_images: the row frames kept for the solve, all free-running cameras together (each
  // its equal share: frames.max_images_per_camera; frame_selection.h DetectionBudget); 0: no budget
  size_t sweep_max_images = 20000;

  int cameraIndex(const std::string& name) const;
  int placementIndex(const std::string& name) const;
};

/// Parses a YAML file; throws turntable_calibration::FileFormatError naming the file and key.
CalibrationConfig loadCalibrationConfig(const std::string& path);
/// Parses YAML text (`where` names its origin in messages).
CalibrationConfig parseCalibrationConfig(const std::string& yaml_text, const std::string& where);

}  // namespace turntable_calibration
