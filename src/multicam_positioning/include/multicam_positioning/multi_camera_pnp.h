// Generalised multi-camera PnP: the pose of a rigid rig of calibrated cameras from the 2D-3D
// correspondences of all of its cameras at once.
//
// Frames: world W (the targets' frame), rig R (= cam0's optical frame, as in the paper), camera
// Cn (optical). Each camera's extrinsics T_R_Cn (camera → rig) and intrinsics are known. Unknown:
// T_W_R. A world point X_W observed by camera n at pixel u:
//     X_C = T_R_Cn⁻¹ · T_W_R⁻¹ · X_W,   r = π_n(X_C) − u   (pixels)
// Method: cv::solvePnP (SQPnP, then iterative LM) of each camera that sees enough points gives
// one candidate rig pose per camera; the candidate with the smallest median reprojection error
// over all cameras' points starts ONE Ceres Levenberg–Marquardt refinement over every
// observation of every camera with a robust loss (Huber or Cauchy). The covariance is
// σ² · (JᵀJ)⁻¹ at the solution (σ a-priori in pixels, or a-posteriori).
//
// Covariance convention (that of geometry_msgs/PoseWithCovariance): order (x, y, z, rx, ry, rz);
// the translation is the rig origin's position in W, the rotation a small rotation vector about
// W's axes applied on the left: R_W_R = exp([δr]×) · R̂_W_R.
#pragma once

#include "multicam_positioning/errors.h"

#include <turntable_calibration_core/camera_model.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace multicam_positioning {

using turntable_calibration::CameraIntrinsics;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// One camera's correspondences in one synchronised set.
struct CameraObservations {
  std::string name;                                            // e.g. "cam1"
  CameraIntrinsics intrinsics;                                 // plumb_bob
  Eigen::Isometry3d T_rig_camera = Eigen::Isometry3d::Identity();  // camera → rig
  std::vector<Eigen::Vector3d> world_points;                   // m, world frame
  std::vector<Eigen::Vector2d> pixels;                         // same length
};

struct PnpOptions {
  std::string robust_loss = "huber";  // "none", "huber", "cauchy"
  double robust_scale_px = 1.0;       // scale of the robust loss (px)
  // A-priori 1-sigma of one pixel coordinate, for the covariance. <= 0: a-posteriori (from the
  // residuals; needs more than 6 residuals).
  double pixel_sigma = 0.1;
  int min_points_initial = 4;  // a camera needs this many points to start the solve
  int min_points_total = 6;    // observations over all cameras
  int max_iterations = 100;
};

struct CameraFit {
  std::string name;
  int num_points = 0;
  double rms_px = 0.0;  // at the solution
};

struct RigPoseResult {
  Eigen::Isometry3d T_world_rig = Eigen::Isometry3d::Identity();
  Matrix6d covariance = Matrix6d::Zero();  // (x, y, z, rx, ry, rz), see above; m², rad²
  std::vector<CameraFit> cameras;
  int num_points = 0;
  double rms_px = 0.0;
  double sigma0_px = 0.0;          // a-posteriori sigma of one coordinate
  int initial_camera = -1;         // index of the camera whose PnP started the refinement
  int iterations = 0;
  std::vector<std::string> warnings;
};

/// Solves T_world_rig. Throws InvalidInput (mismatched sizes, non-finite numbers, no cameras),
/// InsufficientTargets (no camera with min_points_initial points, or fewer than
/// min_points_total in all), SolverFailure (no usable solution or a singular covariance).
/// `initial` (optional) is used as the starting pose instead of the per-camera PnP.
RigPoseResult solveRigPose(const std::vector<CameraObservations>& cameras, const PnpOptions& options = PnpOptions(),
                           const Eigen::Isometry3d* initial = nullptr);

/// Single-camera pose T_world_camera by the same method (the rig is the camera).
RigPoseResult solveCameraPose(const CameraObservations& camera, const PnpOptions& options = PnpOptions());

}  // namespace multicam_positioning
