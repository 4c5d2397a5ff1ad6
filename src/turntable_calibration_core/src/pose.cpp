#include "turntable_calibration_core/pose.h"

#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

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

Eigen::Matrix<double, 6, 12> relativePoseJacobian(const Pose6& a, const Pose6& b) {
  auto compose = [](const double* pa, const double* pb) { return fromPose6(pa).inverse() * fromPose6(pb); };
  const Eigen::Isometry3d T0 = compose(a.data(), b.data());
  Eigen::Matrix<double, 6, 12> J;
  const double h = 1e-7;
  for (int j = 0; j < 12; ++j) {
    double x[12], y[12];
    for (int i = 0; i < 6; ++i) {
      x[i] = y[i] = a[i];
      x[6 + i] = y[6 + i] = b[i];
    }
    x[j] += h;
    y[j] -= h;
    const Eigen::Isometry3d Tp = compose(x, x + 6), Tm = compose(y, y + 6);
    J.block<3, 1>(0, j) = (rotationVector(Tp.linear() * T0.linear().transpose()) -
                           rotationVector(Tm.linear() * T0.linear().transpose())) / (2 * h);
    J.block<3, 1>(3, j) = (Tp.translation() - Tm.translation()) / (2 * h);
  }
  return J;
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

Eigen::Vector3d rpyFromRotation(const Eigen::Matrix3d& R) {
  const double pitch = std::asin(std::max(-1.0, std::min(1.0, -R(2, 0))));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  return Eigen::Vector3d(roll, pitch, yaw);
}

}  // namespace turntable_calibration
