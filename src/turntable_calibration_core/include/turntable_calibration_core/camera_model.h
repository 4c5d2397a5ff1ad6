// Camera models: pinhole with OpenCV's plumb_bob distortion (k1, k2, p1, p2, k3).
//
// Conventions (OpenCV's): a point X_C = (X, Y, Z) in the optical frame (z forward, x right, y down)
// projects to x = X/Z, y = Y/Z, r² = x² + y²,
//   x_d = x (1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x y + p2 (r² + 2 x²)
//   y_d = y (1 + k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2 y²) + 2 p2 x y
//   u = fx x_d + cx,  v = fy y_d + cy      (pixel centres at integer coordinates)
//
// Two models, each a policy class with its own parameter vector, templated for Ceres autodiff:
//   PlumbBobModel        [fx, fy, cx, cy, k1, k2, p1, p2, k3]   (9)
//   PlumbBobSingleFModel [f, cx, cy, k1, k2, p1, p2, k3]        (8, the paper's single focal length)
// The solver instantiates one cost functor per model (see cost_functions.h).
#pragma once

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <string>
#include <vector>

namespace turntable_calibration {

/// Applies plumb_bob distortion to normalised coordinates (x, y).
template <typename T>
inline void distortPlumbBob(const T& k1, const T& k2, const T& p1, const T& p2, const T& k3,
                            const T& x, const T& y, T* xd, T* yd) {
  const T r2 = x * x + y * y;
  const T radial = T(1.0) + r2 * (k1 + r2 * (k2 + r2 * k3));
  const T xy = x * y;
  *xd = x * radial + T(2.0) * p1 * xy + p2 * (r2 + T(2.0) * x * x);
  *yd = y * radial + p1 * (r2 + T(2.0) * y * y) + T(2.0) * p2 * xy;
}

/// The pinhole projection through plumb_bob distortion (the one written-out projection; both
/// models below call it). `dist` = [k1, k2, p1, p2, k3]. False when the point is not in front.
template <typename T>
inline bool projectPinholePlumbBob(const T& fx, const T& fy, const T& cx, const T& cy, const T* dist,
                                   const T* X_C, T* uv) {
  if (!(X_C[2] > T(0.0))) return false;
  const T x = X_C[0] / X_C[2];
  const T y = X_C[1] / X_C[2];
  T xd, yd;
  distortPlumbBob(dist[0], dist[1], dist[2], dist[3], dist[4], x, y, &xd, &yd);
  uv[0] = fx * xd + cx;
  uv[1] = fy * yd + cy;
  return true;
}

/// Camera intrinsics in plain numbers, independent of the model used to estimate them.
struct CameraIntrinsics {
  int width = 0;
  int height = 0;
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  std::array<double, 5> dist{{0.0, 0.0, 0.0, 0.0, 0.0}};  // k1, k2, p1, p2, k3

  /// Intrinsics from a data sheet: focal length and pixel pitch in the same unit (e.g. mm),
  /// principal point at the image centre, zero distortion.
  static CameraIntrinsics fromDataSheet(int width, int height, double focal_length,
                                        double pixel_size);
  /// Intrinsics from the image size and a horizontal field of view (radians).
  static CameraIntrinsics fromFieldOfView(int width, int height, double horizontal_fov);

  bool isFinite() const;

  /// Projects a point in the optical frame. Returns false if the point is behind the camera.
  bool project(const Eigen::Vector3d& X_C, Eigen::Vector2d* uv) const;
  /// The normalised, undistorted coordinates (x, y, 1) of a pixel: damped Gauss-Newton on the
  /// forward model (a step that does not reduce the error is halved), robust for strong barrel
  /// lenses near the image corners, where a plain fixed-point or Gauss-Newton iteration diverges.
  /// `converged` (optional) is set when the ray reprojects to within 1e-3 px of the pixel; it is
  /// false where the distortion folds back before the pixel (no ray maps there) or on NaN input.
  Eigen::Vector3d unproject(const Eigen::Vector2d& uv, bool* converged = nullptr) const;

  /// Largest undistorted normalised radius up to which the radial mapping r -> r (1 + k1 r² + ...)
  /// is strictly increasing (infinity when it never turns back).
  double monotonicRadius() const;
  /// True when the radial distortion is monotonic out to every corner of the image, i.e. each
  /// pixel of the image is the projection of exactly one ray. A lens cannot fold back.
  bool isDistortionMonotonicInImage() const;
  /// The radius (pixels from the principal point) at which the distortion folds back, or
  /// infinity.
  double foldBackRadiusPixels() const;
  /// How far dropping k3 (e.g. for Kalibr's radtan model, which has none) moves the farthest image
  /// corner, px: the radial term |k3|·r⁷·max(fx, fy) at the image corners' normalised radius.
  double k3CornerShiftPixels() const;
};

/// Pinhole + plumb_bob with separate focal lengths.
struct PlumbBobModel {
  static constexpr int kNumParams = 9;
  static const char* name() { return "plumb_bob"; }
  static const std::array<const char*, kNumParams>& parameterNames() {
    static const std::array<const char*, kNumParams> n{
        {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"}};
    return n;
  }
  template <typename T>
  static bool project(const T* p, const T* X_C, T* uv) {
    return projectPinholePlumbBob(p[0], p[1], p[2], p[3], p + 4, X_C, uv);
  }
  static std::vector<double> toParameters(const CameraIntrinsics& c) {
    return {c.fx, c.fy, c.cx, c.cy, c.dist[0], c.dist[1], c.dist[2], c.dist[3], c.dist[4]};
  }
  static void fromParameters(const double* p, CameraIntrinsics* c) {
    c->fx = p[0]; c->fy = p[1]; c->cx = p[2]; c->cy = p[3];
    for (int i = 0; i < 5; ++i) c->dist[i] = p[4 + i];
  }
};

/// Pinhole + plumb_bob with one focal length (square pixels), the paper's variant.
struct PlumbBobSingleFModel {
  static constexpr int kNumParams = 8;
  static const char* name() { return "plumb_bob_single_f"; }
  static const std::array<const char*, kNumParams>& parameterNames() {
    static const std::array<const char*, kNumParams> n{
        {"f", "cx", "cy", "k1", "k2", "p1", "p2", "k3"}};
    return n;
  }
  template <typename T>
  static bool project(const T* p, const T* X_C, T* uv) {
    return projectPinholePlumbBob(p[0], p[0], p[1], p[2], p + 3, X_C, uv);
  }
  static std::vector<double> toParameters(const CameraIntrinsics& c) {
    return {0.5 * (c.fx + c.fy), c.cx, c.cy, c.dist[0], c.dist[1], c.dist[2], c.dist[3],
            c.dist[4]};
  }
  static void fromParameters(const double* p, CameraIntrinsics* c) {
    c->fx = p[0]; c->fy = p[0]; c->cx = p[1]; c->cy = p[2];
    for (int i = 0; i < 5; ++i) c->dist[i] = p[3 + i];
  }
};

/// Which model a camera is estimated with (a configuration choice; each maps to its own functor).
enum class CameraModelKind { kPlumbBob, kPlumbBobSingleF };

CameraModelKind cameraModelKindFromString(const std::string& s);  // "plumb_bob", "plumb_bob_single_f"
std::string toString(CameraModelKind k);
int numParameters(CameraModelKind k);
std::vector<std::string> parameterNames(CameraModelKind k);
std::vector<double> toParameters(CameraModelKind k, const CameraIntrinsics& c);
void fromParameters(CameraModelKind k, const double* p, CameraIntrinsics* c);

/// Projects X_C with the Jacobians of the pixel (Ceres autodiff of the model policy above):
/// `J_point` = d(u, v)/d(X_C) (2 x 3), `J_params` = d(u, v)/d(parameters of model `k`, in the order
/// of parameterNames(k)) (2 x numParameters(k)). Either Jacobian may be null. Returns false (and
/// leaves the outputs unset) when the point is not in front of the camera.
bool projectWithJacobians(const CameraIntrinsics& c, CameraModelKind k, const Eigen::Vector3d& X_C,
                          Eigen::Vector2d* uv, Eigen::Matrix<double, 2, 3>* J_point,
                          Eigen::MatrixXd* J_params);

}  // namespace turntable_calibration
