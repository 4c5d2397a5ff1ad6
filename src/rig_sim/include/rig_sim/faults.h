// Deliberate faults of a simulated run (issue 29): what a real lab does to a calibration sweep, for
// the goodness-of-fit check to catch. Used by make_sim_bag (--move-board, --knock-camera,
// --encoder-scale); ROS-free.
//
//   board moved    from the AFTER-th image of the bag on (0-based, all cameras counted), the board
//                  standing in that image is bumped: T_base_board · Exp(rotation, shift), about and
//                  along the BOARD's own axes (SimWorld::moveBoard);
//   camera knocked from CAM's AFTER-th image on (0-based, CAM's images counted), CAM's mount is
//                  T_platform_camera · Exp(rotation, shift), about and along the CAMERA's own axes
//                  (SimWorld::changeCamera, the convention of --change-camera);
//   encoder scale  the whole bag: the axis' reading is (1 + scale) times the true angle
//                  (SimWorld::scaleEncoderReading).
//
// The images are rendered with the world of their moment (FaultSchedule::worlds); everything else
// (joint states, noise seeds per image) is the same as in a bag without the fault.
#pragma once

#include "rig_sim/sim_world.h"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace rig_sim {

/// A change of a pose, as given on the command line: rotation in arcsec about the frame's axes,
/// shift in mm along them.
struct PoseChange {
  Eigen::Vector3d rotation_arcsec = Eigen::Vector3d::Zero();
  Eigen::Vector3d translation_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d rotation() const;  // rad
  Eigen::Vector3d shift() const;     // m
};

struct BoardMove {
  int after_image = 0;  // first image of the bag (0-based over all cameras) with the board moved
  PoseChange change;    // in the board frame
};

struct CameraKnock {
  std::string camera;
  int after_image = 0;  // first image of the camera (0-based over its images) with the mount changed
  PoseChange change;    // in the camera's frame
};

struct EncoderScale {
  int axis = 0;         // 0: outer, 1: inner
  double scale = 0.0;   // reading = (1 + scale) · true angle
};

/// Parsers of the command-line forms; throw std::invalid_argument with the expected form.
BoardMove parseBoardMove(const std::string& spec);        // AFTER:RX,RY,RZ,TX,TY,TZ
CameraKnock parseCameraKnock(const std::string& spec);    // CAM:AFTER:RX,RY,RZ,TX,TY,TZ
EncoderScale parseEncoderScale(const std::string& spec);  // outer:S or inner:S

/// One fault as it took effect (for the truth file).
struct AppliedFault {
  std::string kind;         // move_board, knock_camera, encoder_scale
  std::string description;  // one sentence: what changed, from which image on
  int from_image = 0;       // first image of the bag (0-based, all cameras) rendered with it
  std::string camera;       // knock_camera: the camera
  int from_camera_image = -1;  // knock_camera: the same counted over the camera's images
  std::string placement;    // move_board: the placement moved
  std::string frame;        // move_board: "board"; knock_camera: "camera"
  PoseChange change;
  Eigen::Isometry3d pose_before = Eigen::Isometry3d::Identity();  // T_base_board or T_platform_camera
  Eigen::Isometry3d pose_after = Eigen::Isometry3d::Identity();
  std::string axis;         // encoder_scale: outer or inner
  double reading_scale = 0.0;     // encoder_scale: reading = (1 + this) · true
  double true_per_reading = 1.0;  // encoder_scale: the world's true angle / reported angle afterwards
};

struct FaultSchedule {
  std::vector<SimWorld> worlds;       // worlds[0]: the first image's world; one more per event
  std::vector<int> world_of_image;    // per image of the bag: index into worlds
  std::vector<AppliedFault> applied;  // in the order they take effect (encoder scales first)
};

/// The worlds of a bag whose images are taken by `cameras[i]` (the i-th image of the bag) on the
/// segment `segments[i]` (a placement name of the world, or anything else: the world's up
/// placements stand). Encoder scales apply to every image. Throws std::invalid_argument when a
/// fault would never take effect (AFTER beyond the bag's / the camera's images) and the world's
/// errors for an unknown camera.
FaultSchedule scheduleFaults(const SimWorld& world, const std::vector<std::string>& cameras,
                             const std::vector<std::string>& segments, const std::vector<BoardMove>& moves,
                             const std::vector<CameraKnock>& knocks, const std::vector<EncoderScale>& scales);

}  // namespace rig_sim
