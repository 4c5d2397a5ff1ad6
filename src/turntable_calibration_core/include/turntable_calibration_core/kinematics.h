// Two-axis turntable kinematics (DESIGN.md §2).
//
// Frames: turntable_base B (fixed; Y = outer axis, X = inner axis at zero outer angle, origin at
// the axes' common perpendicular foot on the outer axis), turntable_platform P (the inner frame,
// P = B at zero angles with an ideal table). Joint angles: outer β about Y, inner α about X.
//
//   ideal:        T_B_P(β, α) = RotY(β) · RotX(α)
//   error model:  T_B_P(β, α) = RotY(β') · E · RotX(α'),   E = [RotZ(γ) | (0, 0, d)]
//                 β' = β (1 + s_outer),  α' = α (1 + s_inner)
//
// γ is the axes' non-orthogonality (rad), d the offset between the axes along Z (m), s_* the
// encoder scale errors (dimensionless). Of the six degrees of freedom of E only γ and d are
// identifiable; the rest is absorbed by T_P_C (rotation about / shift along X) and T_B_W (about /
// along Y). Restricting E to (γ, d) is what fixes the gauge of frames B and P.
//
// The parameter block of the error model is [γ, d, s_outer, s_inner].
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace turntable_calibration {

struct TurntableErrorModel {
  static constexpr int kNumParams = 4;
  enum Index { kNonOrthogonality = 0, kAxisOffset = 1, kOuterScale = 2, kInnerScale = 3 };

  double non_orthogonality = 0.0;  // rad, rotation of the inner axis about Z
  double axis_offset = 0.0;        // m, offset between the axes along Z
  double outer_scale = 0.0;        // relative encoder scale error of the outer axis
  double inner_scale = 0.0;        // relative encoder scale error of the inner axis

  void toArray(double* p) const {
    p[kNonOrthogonality] = non_orthogonality;
    p[kAxisOffset] = axis_offset;
    p[kOuterScale] = outer_scale;
    p[kInnerScale] = inner_scale;
  }
  static TurntableErrorModel fromArray(const double* p) {
    TurntableErrorModel m;
    m.non_orthogonality = p[kNonOrthogonality];
    m.axis_offset = p[kAxisOffset];
    m.outer_scale = p[kOuterScale];
    m.inner_scale = p[kInnerScale];
    return m;
  }
};

/// Maps N points (x, y, z one after the other) from the base frame into the platform frame:
/// X_P = T_B_P(β, α)⁻¹ · X_B, with the error model parameters `e` in TurntableErrorModel::Index
/// order [γ, d, s_outer, s_inner]; the trigonometry once for all of them. Templated for autodiff.
template <int N, typename T>
inline void baseToPlatform(const T* e, const T& outer, const T& inner, const T* X_B, T* X_P) {
  using std::cos;
  using std::sin;
  using E = TurntableErrorModel;
  const T b = outer * (T(1.0) + e[E::kOuterScale]);
  const T a = inner * (T(1.0) + e[E::kInnerScale]);
  const T cb = cos(b), sb = sin(b);
  const T cg = cos(e[E::kNonOrthogonality]), sg = sin(e[E::kNonOrthogonality]);
  const T ca = cos(a), sa = sin(a);
  for (int k = 0; k < N; ++k) {
    const T* X = X_B + 3 * k;
    // RotY(-b) X_B
    const T x1 = cb * X[0] - sb * X[2];
    const T y1 = X[1];
    const T z1 = sb * X[0] + cb * X[2];
    // E⁻¹: subtract (0, 0, d), then RotZ(-γ)
    const T z2 = z1 - e[E::kAxisOffset];
    const T x2 = cg * x1 + sg * y1;
    const T y2 = -sg * x1 + cg * y1;
    // RotX(-a)
    X_P[3 * k] = x2;
    X_P[3 * k + 1] = ca * y2 + sa * z2;
    X_P[3 * k + 2] = -sa * y2 + ca * z2;
  }
}

/// One point: X_P = T_B_P(β, α)⁻¹ · X_B (see above).
template <typename T>
inline void baseToPlatform(const T* e, const T& outer, const T& inner, const T* X_B, T* X_P) {
  baseToPlatform<1>(e, outer, inner, X_B, X_P);
}

/// T_B_P(β, α) for the given error model (identity error model = ideal kinematics).
inline Eigen::Isometry3d platformPose(double outer, double inner,
                                      const TurntableErrorModel& m = TurntableErrorModel()) {
  const double b = outer * (1.0 + m.outer_scale);
  const double a = inner * (1.0 + m.inner_scale);
  Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
  E.linear() = Eigen::AngleAxisd(m.non_orthogonality, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  E.translation() = Eigen::Vector3d(0.0, 0.0, m.axis_offset);
  Eigen::Isometry3d Ry = Eigen::Isometry3d::Identity();
  Ry.linear() = Eigen::AngleAxisd(b, Eigen::Vector3d::UnitY()).toRotationMatrix();
  Eigen::Isometry3d Rx = Eigen::Isometry3d::Identity();
  Rx.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return Ry * E * Rx;
}

}  // namespace turntable_calibration
