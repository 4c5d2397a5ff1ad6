// Rigid transforms as 6-vectors (angle-axis, translation) and back, using Ceres' rotation helpers.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>

namespace turntable_calibration {

using Pose6 = std::array<double, 6>;  // (aa_x, aa_y, aa_z, t_x, t_y, t_z)

Pose6 toPose6(const Eigen::Isometry3d& T);
Eigen::Isometry3d fromPose6(const double* p);
inline Eigen::Isometry3d fromPose6(const Pose6& p) { return fromPose6(p.data()); }

/// Rotation vector (axis·angle, rad) of a rotation matrix.
Eigen::Vector3d rotationVector(const Eigen::Matrix3d& R);

/// Jacobian of the relative pose T_a⁻¹·T_b (a left rotation vector in a's frame, then the
/// translation) with respect to the 12 parameters (a, b), by central differences. It propagates a
/// joint covariance of two camera poses to their camera-to-camera transform.
Eigen::Matrix<double, 6, 12> relativePoseJacobian(const Pose6& a, const Pose6& b);

/// Averages rigid transforms (chordal L2 mean of rotations, mean of translations).
Eigen::Isometry3d averagePoses(const std::vector<Eigen::Isometry3d>& poses);

/// T = Trans(t) · RotZ(yaw) · RotY(pitch) · RotX(roll), angles in radians.
Eigen::Isometry3d poseFromRpy(const Eigen::Vector3d& t, double roll, double pitch, double yaw);

/// The inverse of poseFromRpy's rotation: (roll, pitch, yaw) in radians with
/// R = RotZ(yaw) · RotY(pitch) · RotX(roll), pitch in [-pi/2, pi/2], roll and yaw in (-pi, pi].
Eigen::Vector3d rpyFromRotation(const Eigen::Matrix3d& R);

}  // namespace turntable_calibration
