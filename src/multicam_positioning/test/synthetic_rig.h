// The synthetic rig of the positioning tests (shared with calibration_validation's control-field
// test): the paper's two-camera rig in a field of 3D points, observed with known truth.
#pragma once

#include "multicam_positioning/multi_camera_pnp.h"

#include <turntable_calibration_core/pose.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace multicam_positioning {
namespace test {

using turntable_calibration::poseFromRpy;
using turntable_calibration::rotationVector;

inline constexpr double kDeg = M_PI / 180.0;

inline CameraIntrinsics intrinsics(double fx, double cx) {
  CameraIntrinsics K;
  K.width = 1920;
  K.height = 1080;
  K.fx = fx;
  K.fy = fx + 0.8;
  K.cx = cx;
  K.cy = 540.3;
  K.dist = {-0.41, 0.24, 6e-4, -4e-4, -0.05};
  return K;
}

// A two-camera rig like the paper's (camera 1 turned 31° about y, ~88 mm to the side) in a field
// of points 1.5-5 m in front of it.
struct Scene {
  std::vector<CameraIntrinsics> K{intrinsics(1254.3, 963.2), intrinsics(1256.8, 957.4)};
  std::vector<Eigen::Isometry3d> T_R_C{Eigen::Isometry3d::Identity(),
                                       poseFromRpy(Eigen::Vector3d(-0.088, -0.0005, -0.019), 0.2 * kDeg, 31 * kDeg,
                                                   -0.1 * kDeg)};
  std::vector<Eigen::Vector3d> points;
  explicit Scene(unsigned seed = 3, int n = 400) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> x(-3, 3), y(-1.5, 1.5), z(1.5, 5.0);
    for (int i = 0; i < n; ++i) points.emplace_back(x(rng), y(rng), z(rng));
  }
  // Observations of the rig at T_W_R (points given in the rig frame at identity pose are moved).
  std::vector<CameraObservations> observe(const Eigen::Isometry3d& T_W_R, double noise_px, std::mt19937* rng,
                                          bool world_points = true) const {
    std::normal_distribution<double> g(0.0, 1.0);
    std::vector<CameraObservations> out;
    for (std::size_t c = 0; c < K.size(); ++c) {
      CameraObservations o;
      o.name = "cam" + std::to_string(c);
      o.intrinsics = K[c];
      o.T_rig_camera = T_R_C[c];
      const Eigen::Isometry3d T_C_W = (T_W_R * T_R_C[c]).inverse();
      for (const auto& p : points) {
        const Eigen::Vector3d X_W = world_points ? T_W_R * p : p;
        const Eigen::Vector3d X_C = T_C_W * X_W;
        if (X_C.z() < 0.5 || std::hypot(X_C.x() / X_C.z(), X_C.y() / X_C.z()) > 0.8) continue;
        Eigen::Vector2d uv;
        if (!K[c].project(X_C, &uv) || uv.x() < 0 || uv.y() < 0 || uv.x() > 1919 || uv.y() > 1079) continue;
        o.world_points.push_back(X_W);
        o.pixels.push_back(uv + noise_px * Eigen::Vector2d(g(*rng), g(*rng)));
      }
      out.push_back(o);
    }
    return out;
  }
};

inline Eigen::Matrix<double, 6, 1> poseError(const Eigen::Isometry3d& est, const Eigen::Isometry3d& truth) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = est.translation() - truth.translation();
  e.tail<3>() = rotationVector(est.linear() * truth.linear().transpose());
  return e;
}

inline const Eigen::Isometry3d kTruth = poseFromRpy(Eigen::Vector3d(0.4, -0.2, 0.3), 2 * kDeg, -5 * kDeg, 8 * kDeg);

}  // namespace test
}  // namespace multicam_positioning
