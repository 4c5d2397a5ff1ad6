// Ceres cost functors of the joint turntable calibration.
#pragma once

#include "turntable_calibration_core/camera_model.h"
#include "turntable_calibration_core/kinematics.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/dynamic_autodiff_cost_function.h>
#include <ceres/rotation.h>

#include <algorithm>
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

  // With the camera's time [2] = (δ s, ℓ µs per row) (Timed below): the corner was exposed at the
  // angles (outer, inner) + rate · (v·ℓ − δ), v its observed row (calibration.h exposureAngles).
  template <typename T>
  bool evaluateTimed(const T* intrinsics, const T* T_P_C, const T* T_B_W, const T* turntable, const T& board_scale,
                     const T& outer, const T& inner, const T* time, T* residual) const {
    const T dt = T(observed_.y()) * time[1] * T(1e-6) - time[0];
    return evaluateAt(intrinsics, T_P_C, T_B_W, turntable, board_scale, outer + T(outer_rate_) * dt,
                      inner + T(inner_rate_) * dt, residual);
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed, const Eigen::Vector3d& X_W,
                                     double outer, double inner, double weight = 1.0) {
    return new ceres::AutoDiffCostFunction<ReprojectionError, 2, Model::kNumParams, 6, 6,
                                           TurntableErrorModel::kNumParams>(
        new ReprojectionError(observed, X_W, outer, inner, weight));
  }

  /// The image's angular rates (rad/s), for evaluateTimed.
  ReprojectionError& withRates(double outer_rate, double inner_rate) {
    outer_rate_ = outer_rate;
    inner_rate_ = inner_rate;
    return *this;
  }

  Eigen::Vector2d observed_;
  Eigen::Vector3d X_W_;
  double outer_, inner_;
  double weight_ = 1.0;
  double outer_rate_ = 0.0, inner_rate_ = 0.0;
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
    T A[3][3], c[3];
    compose(T_P_C, T_B_W, turntable, outer, inner, A, c);
    for (size_t k = 0; k < X_W_.size(); ++k)
      if (!project(intrinsics, A, c, board_scale, k, residual)) return false;
    return true;
  }

  // With the camera's time [2] = (δ s, ℓ µs per row) (Timed below): a corner observed at row v was
  // exposed at the angles (outer, inner) + rate · (v·ℓ − δ). Without a line delay (withRates'
  // rolling_shutter false) every corner has the angles of the image's first corner row. With one,
  // the chain is composed at the angles of the first and of the last corner row of the image and
  // interpolated linearly per corner by its row: the chain is smooth in the angles, so the error is
  // of the second order in the angle change over the image (rate · rows · ℓ, well under a
  // milliradian: below 1e-5 px, test_time_offset shows it against ReprojectionError's exact angles).
  template <typename T>
  bool evaluateTimed(const T* intrinsics, const T* T_P_C, const T* T_B_W, const T* turntable, const T& board_scale,
                     const T& outer, const T& inner, const T* time, T* residual) const {
    const T line = time[1] * T(1e-6);
    const T dt0 = T(row_min_) * line - time[0];
    T A0[3][3], c0[3];
    compose(T_P_C, T_B_W, turntable, outer + T(outer_rate_) * dt0, inner + T(inner_rate_) * dt0, A0, c0);
    if (!rolling_shutter_ || !(row_max_ > row_min_)) {
      for (size_t k = 0; k < X_W_.size(); ++k)
        if (!project(intrinsics, A0, c0, board_scale, k, residual)) return false;
      return true;
    }
    const T dt1 = T(row_max_) * line - time[0];
    T A1[3][3], c1[3];
    compose(T_P_C, T_B_W, turntable, outer + T(outer_rate_) * dt1, inner + T(inner_rate_) * dt1, A1, c1);
    for (size_t k = 0; k < X_W_.size(); ++k) {
      const double t = (observed_[k].y() - row_min_) / (row_max_ - row_min_);
      T A[3][3], c[3];
      for (int i = 0; i < 3; ++i) {
        c[i] = c0[i] + T(t) * (c1[i] - c0[i]);
        for (int j = 0; j < 3; ++j) A[i][j] = A0[i][j] + T(t) * (A1[i][j] - A0[i][j]);
      }
      if (!project(intrinsics, A, c, board_scale, k, residual)) return false;
    }
    return true;
  }

  /// The image's angular rates (rad/s) and whether its camera has a rolling shutter (a line delay
  /// given or estimated), for evaluateTimed.
  ImageReprojectionError& withRates(double outer_rate, double inner_rate, bool rolling_shutter) {
    outer_rate_ = outer_rate;
    inner_rate_ = inner_rate;
    rolling_shutter_ = rolling_shutter;
    row_min_ = row_max_ = observed_.empty() ? 0.0 : observed_.front().y();
    for (const auto& p : observed_) {
      row_min_ = std::min(row_min_, p.y());
      row_max_ = std::max(row_max_, p.y());
    }
    return *this;
  }

  // The chain is affine in X_W: X_C = A X_W + c, with c the image of the board origin and A's
  // columns the images of the board axes less c (boardToCamera, so kinematics.h's).
  template <typename T>
  static void compose(const T* T_P_C, const T* T_B_W, const T* turntable, const T& outer, const T& inner, T A[3][3],
                      T c[3]) {
    const T X4[12] = {T(0.0), T(0.0), T(0.0), T(1.0), T(0.0), T(0.0),
                      T(0.0), T(1.0), T(0.0), T(0.0), T(0.0), T(1.0)};
    T C4[12];
    boardToCamera<4>(T_P_C, T_B_W, turntable, outer, inner, X4, C4);
    for (int i = 0; i < 3; ++i) c[i] = C4[i];
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) A[i][j] = C4[3 * (j + 1) + i] - c[i];
  }

  // Corner k's weighted residual through X_C = A X_W + c.
  template <typename T>
  bool project(const T* intrinsics, const T A[3][3], const T c[3], const T& board_scale, size_t k, T* residual) const {
    const double x = X_W_[k].x(), y = X_W_[k].y(), z = X_W_[k].z();
    T X_C[3];
    for (int i = 0; i < 3; ++i) X_C[i] = board_scale * (A[i][0] * x + A[i][1] * y + A[i][2] * z) + c[i];
    T uv[2];
    if (!Model::project(intrinsics, X_C, uv)) return false;
    const T w(weights_.empty() ? 1.0 : weights_[k]);
    residual[2 * k] = w * (uv[0] - T(observed_[k].x()));
    residual[2 * k + 1] = w * (uv[1] - T(observed_[k].y()));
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
  double outer_rate_ = 0.0, inner_rate_ = 0.0;
  bool rolling_shutter_ = false;
  double row_min_ = 0.0, row_max_ = 0.0;  // the rows of its first and last corner row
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

// A camera whose time is modelled (clock offset δ, rolling-shutter line delay ℓ; CameraSetup): the
// residuals of the wrapped functor (ReprojectionError or ImageReprojectionError, their rates set
// by withRates) at the angles of each corner's exposure (evaluateTimed), the board's printed scale
// a parameter or not. Parameter blocks: those of the wrapped functor, the scale [1] when `scaled`
// (as BoardScaled), then time [2] = (δ s, ℓ µs per row).
template <typename Functor>
struct Timed {
  explicit Timed(Functor f) : f_(std::move(f)) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* T_P_C, const T* T_B_W, const T* turntable, const T* time,
                  T* residual) const {
    return f_.evaluateTimed(intrinsics, T_P_C, T_B_W, turntable, T(1.0), T(f_.outer_), T(f_.inner_), time, residual);
  }
  template <typename T>
  bool operator()(const T* intrinsics, const T* T_P_C, const T* T_B_W, const T* turntable, const T* scale,
                  const T* time, T* residual) const {
    return f_.evaluateTimed(intrinsics, T_P_C, T_B_W, turntable, T(1.0) + scale[0], T(f_.outer_), T(f_.inner_), time,
                            residual);
  }

  /// One corner (ReprojectionError): 2 residuals.
  template <int kNumIntrinsics>
  static ceres::CostFunction* CreateCorner(Functor f, bool scaled) {
    if (scaled)
      return new ceres::AutoDiffCostFunction<Timed, 2, kNumIntrinsics, 6, 6, TurntableErrorModel::kNumParams, 1, 2>(
          new Timed(std::move(f)));
    return new ceres::AutoDiffCostFunction<Timed, 2, kNumIntrinsics, 6, 6, TurntableErrorModel::kNumParams, 2>(
        new Timed(std::move(f)));
  }
  /// One image (ImageReprojectionError): 2 residuals per corner.
  template <int kNumIntrinsics>
  static ceres::CostFunction* CreateImage(Functor f, int num_corners, bool scaled) {
    if (scaled)
      return new ceres::AutoDiffCostFunction<Timed, ceres::DYNAMIC, kNumIntrinsics, 6, 6,
                                             TurntableErrorModel::kNumParams, 1, 2>(new Timed(std::move(f)),
                                                                                    2 * num_corners);
    return new ceres::AutoDiffCostFunction<Timed, ceres::DYNAMIC, kNumIntrinsics, 6, 6,
                                           TurntableErrorModel::kNumParams, 2>(new Timed(std::move(f)),
                                                                               2 * num_corners);
  }

  Functor f_;
};

// The residuals of a reprojection functor (ReprojectionError or ImageReprojectionError) as a
// function of the encoder angles as well: the derivative of an image's residuals with respect to
// its paired angles, for the covariance's angle-noise term (covariance.h, AngleNoise). Parameter
// blocks: the functor's four (intrinsics, T_P_C, T_B_W, turntable), the board's scale [1] when
// `scaled` (as BoardScaled), the camera's time [2] when `timed` (as Timed), then angles [2] =
// (β, α), the paired ones. Built as a DynamicAutoDiffCostFunction (see Create) so that only the
// angles' Jacobian need be asked for.
template <typename Functor>
struct AngleSensitivity {
  AngleSensitivity(Functor f, bool scaled, bool timed) : f_(std::move(f)), scaled_(scaled), timed_(timed) {}

  template <typename T>
  bool operator()(T const* const* p, T* residual) const {
    int at = 4;
    const T scale = scaled_ ? T(1.0) + p[at++][0] : T(1.0);
    const T* time = timed_ ? p[at++] : nullptr;
    const T* angles = p[at];
    if (time) return f_.evaluateTimed(p[0], p[1], p[2], p[3], scale, angles[0], angles[1], time, residual);
    return f_.evaluateAt(p[0], p[1], p[2], p[3], scale, angles[0], angles[1], residual);
  }

  static ceres::CostFunction* Create(Functor f, bool scaled, bool timed, int num_intrinsics, int num_residuals) {
    auto* cost =
        new ceres::DynamicAutoDiffCostFunction<AngleSensitivity, 8>(new AngleSensitivity(std::move(f), scaled, timed));
    cost->AddParameterBlock(num_intrinsics);
    cost->AddParameterBlock(6);
    cost->AddParameterBlock(6);
    cost->AddParameterBlock(TurntableErrorModel::kNumParams);
    if (scaled) cost->AddParameterBlock(1);
    if (timed) cost->AddParameterBlock(2);
    cost->AddParameterBlock(2);
    cost->SetNumResiduals(num_residuals);
    return cost;
  }

  Functor f_;
  bool scaled_, timed_;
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
