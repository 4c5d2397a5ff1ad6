// The control-field calibration (the paper's comparison method, its §4): the rig stands in a
// field of 3D points known to ~0.1 mm; at each of several rig poses every camera's pose in the
// field comes from PnP alone (solveCameraPose); the camera-to-camera extrinsics of each pose,
// T_C0_Cn = T_W_C0⁻¹ · T_W_Cn, are averaged over the poses (chordal mean of the rotations, mean
// of the translations). The intrinsics are inputs (not estimated here). It builds on the
// positioning library (multicam_positioning: multi-camera PnP), writes the one calibration file
// (turntable_calibration_io) and is the
// comparison method of the paper's validation (tools/paper_validation.cpp).
#pragma once

#include "multicam_positioning/multi_camera_pnp.h"

#include <turntable_calibration_io/calibration_file.h>

#include <vector>

namespace calibration_validation {

/// One rig pose: each camera's correspondences (T_rig_camera is ignored). cameras[0] is the
/// reference (the rig frame); every view must list the cameras in the same order.
struct ControlFieldView {
  std::vector<multicam_positioning::CameraObservations> cameras;
};

/// Per camera: T_platform_camera with platform = cameras[0] (so cam0 is identity), the number of
/// views used and the spread (standard deviation over the views) of the rotation vector of
/// T_C0_Cn relative to the mean (rad) and of its translation (m). A camera pair needs at least
/// `min_views` views where both cameras were solved; throws multicam_positioning::InsufficientTargets
/// otherwise.
turntable_calibration::CalibrationFile calibrateFromControlField(
    const std::vector<ControlFieldView>& views,
    const multicam_positioning::PnpOptions& options = multicam_positioning::PnpOptions(), int min_views = 1);

}  // namespace calibration_validation
