// Ceres cost functors of the joint turntable calibration.
#pragma once

#include "turntable_calibration_core/camera_model.h"
#include "turntable_calibration_core/kinematics.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/dynamic_autodiff_cost_function.h>
#include <ceres/rotation.h>

#include <vector>

namespace turntable_calibration {

// The chain board → camera of both functors below, for N points (x, y, z one after the other;
// the kinematics are kinematics.h's):
//   X_B = T_B_W X_W;  X_P = T_B_P(β, α)⁻¹ X_B (baseToPlatform);  X_C = T_P_C⁻¹ X_P = R_PCᵀ (X_P − t_PC).
template <int N, typename T>
inline void boardToCamera(const T* T_P_C, const T* T_B_W, const T* turntable, const T& outer, const T& inner,
                          const T* X_W, T* X_C) {
  const T aa_inv[3] = {-T_P_C[0], -T_P_C[1], -T_P_C[2]};
  T X_B[3 * N], X_P[3 * N];
  if constexpr (N == 1) {
    ceres::AngleAxisRotatePoint(T_B_W, X_W, X_B);
  } else {
    T R_BW[9];
    ceres::AngleAxisToRotationMatrix(T_B_W, ceres::RowMajorAdapter3x3(R_BW));
    for (int k = 0; k < N; ++k)
      for (int i = 0; i < 3; ++i)
        X_B[3 * k + i] = R_BW[3 * i] * X_W[3 * k] + R_BW[3 * i + 1] * X_W[3 * k + 1] + R_BW[3 * i + 2] * X_W[3 * k + 2];
  }
  for (int k = 0; k < N; ++k)
    for (int i = 0; i < 3; ++i) X_B[3 * k + i] += T_B_W[3 + i];
  baseToPlatform<N>(turntable, outer, inner, X_B, X_P);
  for (int k = 0; k < N; ++k)
    for (int i = 0; i < 3; ++i) X_P[3 * k + i] -= T_P_C[3 + i];
  if constexpr (N == 1) {
    ceres::AngleAxisRotatePoint(aa_inv, X_P, X_C);
  } else {
    T R_CP[9];
    ceres::AngleAxisToRotationMatrix(aa_inv, ceres::RowMajorAdapter3x3(R_CP));
    for (int k = 0; k < N; ++k)
      for (int i = 0; i < 3; ++i)
        X_C[3 * k + i] = R_CP[3 * i] * X_P[3 * k] + R_CP[3 * i + 1] * X_P[3 * k + 1] + R_CP[3 * i + 2] * X_P[3 * k + 2];
  }
}

// Reprojection of one board corner seen by one camera at one turntable pose.
//
// Parameter blocks (angle-axis rotations, metres):
//   intrinsics  [Model::kNumParams]          camera model parameters (see camera_model.h)
//   T_P_C       [6] = (aa_PC, t_PC)          camera → platform:  X_P = R_PC X_C + t_PC
//   T_B_W       [6] = (aa_BW, t_BW)          board → base:       X_B = R_BW X_W + t_BW
//   turntable   [TurntableErrorModel::kNumParams] = (γ, d, s_outer, s_inner) in
//               TurntableErrorModel::Index order   error model (kinematics.h)
// Fixed data: the corner X_W on the board, the encoder angles (β, α) at the exposure, the observed
// pixel (u, v).
// Chain: boardToCamera above; residual = w · (π(X_C) − (u, v)) in pixels, w the corner's
// weight (1 by default; sigma_ref / sigma of the corner, see Observation::corner_sigmas).
template <typename Model>
struct ReprojectionError {
  ReprojectionError(const Eigen::Vector2d& observed, const Eigen::Vector3d& X_W, double outer,
                    double inner, double weight = 1.0)
      : observed_(observed), X_W_(X_W), outer_(outer), inner_(inner), weight_(weight) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* T_P_C, const T* T_B_W, const T* turntable,
                  T* residual) const {
    return evaluate(intrinsics, T_P_C, T_B_W, turntable, T(1.0), residual);
  }

  // `board_scale` multiplies the board coordinates (1 + the printed scale error, see
  // BoardScaled below).
  template <typename T>
  bool evaluate(const T* intrinsics, const T* T_P_C, const T* T_B_W, const T* turntable, const T& board_scale,
                T* residual) const {
    return evaluateAt(intrinsics, T_P_C, T_B_W, turntable, board_scale, T(outer_), T(inner_), residual);
  }

  // The same at the encoder angles (outer, inner) instead of the stored ones (AngleSensitivity).
  template <typename T>
  bool evaluateAt(const T* intrinsics, const T* T_P_C, const T* T_B_W, const T* turntable, const T& board_scale,
                  const T& outer, const T& inner, T* residual) const {
    const T X_W[3] = {board_scale * X_W_.x(), board_scale * X_W_.y(), board_scale * X_W_.z()};
    T X_C[3];
    boardToCamera<1>(T_P_C, T_B_W, turntable, outer, inner, X_W, X_C);
    T uv[2];
    if (!Model::project(intrinsics, X_C, uv)) return false;
    residual[0] = T(weight_) * (uv[0] - T(observed_.x()));
    residual[1] = T(weight_) * (uv[1] - T(observed_.y()));
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed, const Eigen::Vector3d& X_W,
                                     double outer, double inner, double weight = 1.0) {
    return new ceres::AutoDiffCostFunction<ReprojectionError, 2, Model::kNumParams, 6, 6,
                                           TurntableErrorModel::kNumParams>(
        new ReprojectionError(observed, X_W, outer, inner, weight));
  }

  Eigen::Vector2d observed_;
  Eigen::Vector3d X_W_;
  double outer_, inner_;
  double weight_ = 1.0;
};

// All corners of one image in one residual block (same parameters and chain as
// ReprojectionError): the board-to-camera transform is composed once per image as
// X_C = A X_W + c (from boardToCamera), then applied to every corner. Much cheaper than one block per corner; used
// when no robust loss is wanted (a loss function acts on a whole block, so robust solves use
// ReprojectionError, one block per corner). `weights`: one per corner as in ReprojectionError
// (empty: all 1).
template <typename Model>
struct ImageReprojectionError {
  ImageReprojectionError(std::vector<Eigen::Vector2d> observed, std::vector<Eigen::Vector3d> X_W, double outer,
                         double inner, std::vector<double> weights = {})
      : observed_(std::move(observed)), X_W_(std::move(X_W)), outer_(outer), inner_(inner),
        weights_(std::move(weights)) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* T_P_C, const T* T_B_W, const T* turntable, T* residual) const {
    return evaluate(intrinsics, T_P_C, T_B_W, turntable, T(1.0), residual);
  }

  // `board_scale` multiplies the board coordinates (see BoardScaled below).
  template <typename T>
  bool evaluate(const T* intrinsics, const T* T_P_C, const T* T_B_W, const T* turntable, const T& board_scale,
                T* residual) const {
    return evaluateAt(intrinsics, T_P_C, T_B_W, turntable, board_scale, T(outer_), T(inner_), residual);
  }

  // The same at the encoder angles (outer, inner) instead of the stored ones (AngleSensitivity).
  template <typename T>
  bool evaluateAt(const T* intrinsics, const T* T_P_C, const T* T_B_W, const T* turntable, const T& board_scale,
                  const T& outer, const T& inner, T* residual) const {
    // The chain is affine in X_W: X_C = A X_W + c, with c the image of the board origin and
    // A's columns the images of the board axes less c (boardToCamera, so kinematics.h's).
    const T X4[12] = {T(0.0), T(0.0), T(0.0), T(1.0), T(0.0), T(0.0),
                      T(0.0), T(1.0), T(0.0), T(0.0), T(0.0), T(1.0)};
    T C4[12];
    boardToCamera<4>(T_P_C, T_B_W, turntable, outer, inner, X4, C4);
    const T* c = C4;
    T A[3][3];
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) A[i][j] = C4[3 * (j + 1) + i] - c[i];
    for (size_t k = 0; k < X_W_.size(); ++k) {
      const double x = X_W_[k].x(), y = X_W_[k].y(), z = X_W_[k].z();
      T X_C[3];
      for (int i = 0; i < 3; ++i) X_C[i] = board_scale * (A[i][0] * x + A[i][1] * y + A[i][2] * z) + c[i];
      T uv[2];
      if (!Model::project(intrinsics, X_C, uv)) return false;
      const T w(weights_.empty() ? 1.0 : weights_[k]);
      residual[2 * k] = w * (uv[0] - T(observed_[k].x()));
      residual[2 * k + 1] = w * (uv[1] - T(observed_[k].y()));
    }
    return true;
  }

  static ceres::CostFunction* Create(std::vector<Eigen::Vector2d> observed, std::vector<Eigen::Vector3d> X_W,
                                     double outer, double inner, std::vector<double> weights = {}) {
    const int n = static_cast<int>(observed.size());
    return new ceres::AutoDiffCostFunction<ImageReprojectionError, ceres::DYNAMIC, Model::kNumParams, 6, 6,
                                           TurntableErrorModel::kNumParams>(
        new ImageReprojectionError(std::move(observed), std::move(X_W), outer, inner, std::move(weights)), 2 * n);
  }

  std::vector<Eigen::Vector2d> observed_;
  std::vector<Eigen::Vector3d> X_W_;
  double outer_, inner_;
  std::vector<double> weights_;  // per corner; empty = 1
};

// A board whose printed scale is a parameter: the same residuals as the wrapped functor
// (ReprojectionError or ImageReprojectionError) with the board coordinates multiplied by
// (1 + e), e the relative scale error of the board's square size.
// Parameter blocks: those of the wrapped functor, then scale [1] = (e).
template <typename Functor>
struct BoardScaled {
  explicit BoardScaled(Functor f) : f_(std::move(f)) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* T_P_C, const T* T_B_W, const T* turntable, const T* scale,
                  T* residual) const {
    return f_.evaluate(intrinsics, T_P_C, T_B_W, turntable, T(1.0) + scale[0], residual);
  }

  /// One corner (ReprojectionError): 2 residuals.
  template <int kNumIntrinsics>
  static ceres::CostFunction* CreateCorner(Functor f) {
    return new ceres::AutoDiffCostFunction<BoardScaled, 2, kNumIntrinsics, 6, 6, TurntableErrorModel::kNumParams, 1>(
        new BoardScaled(std::move(f)));
  }
  /// One image (ImageReprojectionError): 2 residuals per corner.
  template <int kNumIntrinsics>
  static ceres::CostFunction* CreateImage(Functor f, int num_corners) {
    return new ceres::AutoDiffCostFunction<BoardScaled, ceres::DYNAMIC, kNumIntrinsics, 6, 6,
                                           TurntableErrorModel::kNumParams, 1>(new BoardScaled(std::move(f)),
                                                                               2 * num_corners);
  }

  Functor f_;
};

// The residuals of a reprojection functor (ReprojectionError or ImageReprojectionError) as a
// function of the encoder angles as well: the derivative of an image's residuals with respect to
// its paired angles, for the covariance's angle-noise term (covariance.h, AngleNoise). Parameter
// blocks: the functor's four (intrinsics, T_P_C, T_B_W, turntable), the board's scale [1] when
// `scaled` (as BoardScaled), then angles [2] = (β, α). Built as a DynamicAutoDiffCostFunction
// (see Create) so that only the angles' Jacobian need be asked for.
template <typename Functor>
struct AngleSensitivity {
  AngleSensitivity(Functor f, bool scaled) : f_(std::move(f)), scaled_(scaled) {}

  template <typename T>
  bool operator()(T const* const* p, T* residual) const {
    const T scale = scaled_ ? T(1.0) + p[4][0] : T(1.0);
    const T* angles = p[scaled_ ? 5 : 4];
    return f_.evaluateAt(p[0], p[1], p[2], p[3], scale, angles[0], angles[1], residual);
  }

  static ceres::CostFunction* Create(Functor f, bool scaled, int num_intrinsics, int num_residuals) {
    auto* cost = new ceres::DynamicAutoDiffCostFunction<AngleSensitivity, 8>(new AngleSensitivity(std::move(f), scaled));
    cost->AddParameterBlock(num_intrinsics);
    cost->AddParameterBlock(6);
    cost->AddParameterBlock(6);
    cost->AddParameterBlock(TurntableErrorModel::kNumParams);
    if (scaled) cost->AddParameterBlock(1);
    cost->AddParameterBlock(2);
    cost->SetNumResiduals(num_residuals);
    return cost;
  }

  Functor f_;
  bool scaled_;
};

// Prior on a board's relative scale error e (the printed square size's tolerance):
// residual = w · e, with w = sigma_ref_px / sigma_e so that, scaled like the reprojection
// residuals (by sigma_ref_px), the prior has the standard deviation sigma_e.
struct ScalePrior {
  explicit ScalePrior(double weight) : weight_(weight) {}
  template <typename T>
  bool operator()(const T* scale, T* residual) const {
    residual[0] = T(weight_) * scale[0];
    return true;
  }
  static ceres::CostFunction* Create(double weight) {
    return new ceres::AutoDiffCostFunction<ScalePrior, 1, 1>(new ScalePrior(weight));
  }
  double weight_;
};

}  // namespace turntable_calibration
