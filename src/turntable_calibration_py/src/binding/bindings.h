// The binding's parts: one bind_<concept>(m) per file, called from module.cpp.
#pragma once

#include <pybind11/pybind11.h>

namespace turntable_calibration_py {

void bind_exceptions(pybind11::module_& m);  // module.cpp
void bind_camera(pybind11::module_& m);      // bind_camera.cpp: CameraIntrinsics, Jacobians
void bind_kinematics(pybind11::module_& m);  // bind_kinematics.cpp: TurntableErrorModel, platformPose
void bind_pose(pybind11::module_& m);        // bind_pose.cpp: poses and rotations
void bind_visibility(pybind11::module_& m);  // bind_visibility.cpp: board, visibility rule, centred pose
void bind_prediction(pybind11::module_& m);  // bind_prediction.cpp: the uncertainty predictor (turntable_calibration_prediction)
void bind_standstill(pybind11::module_& m);  // bind_standstill.cpp: the standstill definition (settle, pairing)
void bind_progress(pybind11::module_& m);    // bind_progress.cpp: the console progress rule
void bind_motion(pybind11::module_& m);      // bind_motion.cpp: the turntable's motion model (move time, ringing)

}  // namespace turntable_calibration_py
