// observations.yaml: the detections paired with the settled turntable angles, so that a solve can
// be redone without the images (calibrate_bag --observations, the node's resume). Read and
// written here only.
//
//   format: 1
//   turntable_frame: turntable_platform
//   cameras: [{name, model, image_width, image_height, initial_camera_matrix [9],
//              initial_distortion [5], fixed [names], initial_source, stats {...},
//              optional: frames {skipped_load, outside_sweep, not_chosen, undecodable}: a
//              free-running camera's frames not given to detection, written when any)}]
//   placements: [{name, inner_corners [cols, rows], square_size}]
//   observations: [{image, camera, placement, stamp, outer, inner (rad), ids [n],
//                   corners [u0, v0, u1, v1, ...], optional: sigmas [n] (px),
//                   angle_sigmas [outer, inner] (rad), angle_group, angle_rates [outer, inner]
//                   (rad/s: the angular velocities at the angles' moment, written when not both
//                   0, i.e. for an image paired at speed; absent: 0), angle_samples {stamps [m],
//                   weights [m], sigma} (paired at speed: the joint-state samples of its fit, the
//                   fit's weights and one sample's noise, rad; absent: none)}]
//   rejected: [{camera, stamp, reason}]
#pragma once

#include <turntable_calibration_core/calibration.h>

#include <string>
#include <vector>

namespace turntable_calibration {

struct CameraStats {
  int images = 0;            // received
  int detected = 0;          // board found
  int no_board = 0;          // board not found (reasons in `failures`)
  int rejected_moving = 0;   // taken while the turntable moved
  int unpaired = 0;          // no joint state near the stamp
  int used = 0;              // in the solve
  // Free-running cameras (turntable_calibration frame_selection.h): frames not given to detection.
  int skipped_load = 0;      // in a sweep row, skipped by the load rule
  int outside_sweep = 0;     // in no row of the sweep log
  int not_chosen = 0;        // named by no capture-log record
  int undecodable = 0;       // the message could not be decoded
};

struct Rejection {
  std::string camera;
  double stamp;
  std::string reason;
};

/// Inputs of one solve, ready for the core (and for observations.yaml).
struct PreparedData {
  std::vector<CameraSetup> cameras;
  std::vector<PlacementSetup> placements;
  std::vector<Observation> observations;
  std::vector<CameraStats> stats;
  std::vector<Rejection> rejections;     // every image not used, with why
  std::vector<std::string> intrinsics_source;  // per camera: where the initial intrinsics came from
};

/// The observations.yaml text. Throws InvalidInput for an observation whose camera or placement
/// index is out of range or whose corners and ids differ in length.
std::string observationsYaml(const PreparedData& data, const std::string& turntable_frame);

/// Reads observations.yaml back (cameras, placements, observations; stats.used counted). Throws
/// FileFormatError naming the file and the key path.
PreparedData readObservationsFile(const std::string& path);
PreparedData parseObservationsYaml(const std::string& text, const std::string& source = "<string>");

}  // namespace turntable_calibration
