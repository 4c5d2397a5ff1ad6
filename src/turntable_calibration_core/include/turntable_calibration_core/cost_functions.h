// Ceres cost functors of the joint turntable calibration.
#pragma once

#include "turntable_calibration_core/camera_model.h"
#include "turntable_calibration_core/kinematics.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>

namespace turntable_calibration {

// Reprojection of one board corner seen by one camera at one turntable pose.
//
// Parameter blocks (angle-axis rotations, metres):
//   intrinsics  [Model::kNumParams]          camera model parameters (see camera_model.h)
//   T_P_C       [6] = (aa_PC, t_PC)          camera → platform:  X_P = R_PC X_C + t_PC
//   T_B_W       [6] = (aa_BW, t_BW)          board → base:       X_B = R_BW X_W + t_BW
//   turntable   [4] = (γ, d, s_outer, s_inner)  error model (kinematics.h)
// Fixed data: the corner X_W on the board, the encoder angles (β, α) at the exposure, the observed
// pixel (u, v).
// Chain: X_B = T_B_W X_W;  X_P = T_B_P(β, α)⁻¹ X_B;  X_C = T_P_C⁻¹ X_P = R_PCᵀ (X_P − t_PC);
// residual = π(X_C) − (u, v) in pixels.
template <typename Model>
struct ReprojectionError {
  ReprojectionError(const Eigen::Vector2d& observed, const Eigen::Vector3d& X_W, double outer,
                    double inner)
      : observed_(observed), X_W_(X_W), outer_(outer), inner_(inner) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* T_P_C, const T* T_B_W, const T* turntable,
                  T* residual) const {
    const T X_W[3] = {T(X_W_.x()), T(X_W_.y()), T(X_W_.z())};
    T X_B[3];
    ceres::AngleAxisRotatePoint(T_B_W, X_W, X_B);
    X_B[0] += T_B_W[3];
    X_B[1] += T_B_W[4];
    X_B[2] += T_B_W[5];
    T X_P[3];
    baseToPlatform(turntable, T(outer_), T(inner_), X_B, X_P);
    const T d[3] = {X_P[0] - T_P_C[3], X_P[1] - T_P_C[4], X_P[2] - T_P_C[5]};
    const T aa_inv[3] = {-T_P_C[0], -T_P_C[1], -T_P_C[2]};
    T X_C[3];
    ceres::AngleAxisRotatePoint(aa_inv, d, X_C);
    T uv[2];
    if (!Model::project(intrinsics, X_C, uv)) return false;
    residual[0] = uv[0] - T(observed_.x());
    residual[1] = uv[1] - T(observed_.y());
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed, const Eigen::Vector3d& X_W,
                                     double outer, double inner) {
    return new ceres::AutoDiffCostFunction<ReprojectionError, 2, Model::kNumParams, 6, 6,
                                           TurntableErrorModel::kNumParams>(
        new ReprojectionError(observed, X_W, outer, inner));
  }

  Eigen::Vector2d observed_;
  Eigen::Vector3d X_W_;
  double outer_, inner_;
};

}  // namespace turntable_calibration
