#include "turntable_calibration_core/pose.h"

#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>

namespace turntable_calibration {

Pose6 toPose6(const Eigen::Isometry3d& T) {
  Pose6 p{};
  const Eigen::Matrix3d R = T.linear();
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(R.data()), p.data());
  p[3] = T.translation().x();
  p[4] = T.translation().y();
  p[5] = T.translation().z();
  return p;
}

Eigen::Isometry3d fromPose6(const double* p) {
  Eigen::Matrix3d R;
  ceres::AngleAxisToRotationMatrix(p, ceres::ColumnMajorAdapter3x3(R.data()));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(p[3], p[4], p[5]);
  return T;
}

Eigen::Vector3d rotationVector(const Eigen::Matrix3d& R) {
  Eigen::Vector3d aa;
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(R.data()), aa.data());
  return aa;
}

Eigen::Isometry3d averagePoses(const std::vector<Eigen::Isometry3d>& poses) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  if (poses.empty()) return out;
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (const auto& T : poses) {
    sum += T.linear();
    t += T.translation();
  }
  // Project the mean matrix back onto SO(3).
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) {
    Eigen::Matrix3d U = svd.matrixU();
    U.col(2) *= -1.0;
    R = U * svd.matrixV().transpose();
  }
  out.linear() = R;
  out.translation() = t / static_cast<double>(poses.size());
  return out;
}

Eigen::Isometry3d poseFromRpy(const Eigen::Vector3d& t, double roll, double pitch, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = t;
  return T;
}

}  // namespace turntable_calibration
