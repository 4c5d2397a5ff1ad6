#include "turntable_calibration_core/camera_model.h"

#include "turntable_calibration_core/exceptions.h"

#include <ceres/jet.h>

#include <algorithm>
#include <limits>

namespace turntable_calibration {

CameraIntrinsics CameraIntrinsics::fromDataSheet(int width, int height, double focal_length,
                                                 double pixel_size) {
  if (width <= 0 || height <= 0) throw InvalidInput("data-sheet intrinsics: image size must be positive");
  if (!(focal_length > 0.0) || !(pixel_size > 0.0) || !std::isfinite(focal_length / pixel_size))
    throw InvalidInput("data-sheet intrinsics: focal length and pixel size must be positive numbers");
  CameraIntrinsics c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = focal_length / pixel_size;
  c.cx = 0.5 * (width - 1);
  c.cy = 0.5 * (height - 1);
  return c;
}

CameraIntrinsics CameraIntrinsics::fromFieldOfView(int width, int height, double horizontal_fov) {
  if (width <= 0 || height <= 0) throw InvalidInput("field-of-view intrinsics: image size must be positive");
  if (!(horizontal_fov > 0.0 && horizontal_fov < M_PI))
    throw InvalidInput("field-of-view intrinsics: the horizontal field of view must lie in (0, pi) rad");
  CameraIntrinsics c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = 0.5 * width / std::tan(0.5 * horizontal_fov);
  c.cx = 0.5 * (width - 1);
  c.cy = 0.5 * (height - 1);
  return c;
}

bool CameraIntrinsics::isFinite() const {
  if (!std::isfinite(fx) || !std::isfinite(fy) || !std::isfinite(cx) || !std::isfinite(cy)) return false;
  return std::all_of(dist.begin(), dist.end(), [](double d) { return std::isfinite(d); });
}

bool CameraIntrinsics::project(const Eigen::Vector3d& X_C, Eigen::Vector2d* uv) const {
  const double p[9] = {fx, fy, cx, cy, dist[0], dist[1], dist[2], dist[3], dist[4]};
  return PlumbBobModel::project(p, X_C.data(), uv->data());
}

Eigen::Vector3d CameraIntrinsics::unproject(const Eigen::Vector2d& uv, bool* converged) const {
  const double xd = (uv.x() - cx) / fx;
  const double yd = (uv.y() - cy) / fy;
  auto residual = [&](double x, double y, double* rx, double* ry) {
    double ex, ey;
    distortPlumbBob(dist[0], dist[1], dist[2], dist[3], dist[4], x, y, &ex, &ey);
    *rx = ex - xd;
    *ry = ey - yd;
    return *rx * *rx + *ry * *ry;
  };
  // Damped Gauss-Newton on the distortion with a numeric 2x2 Jacobian: a full step that does not
  // reduce the error is halved (up to 8 times), so the iteration cannot run away across a fold near
  // the corners of a strong barrel lens.
  double x = xd, y = yd, rx, ry;
  double err = residual(x, y, &rx, &ry);
  for (int it = 0; it < 50 && std::isfinite(err); ++it) {
    if (err < 1e-28) break;
    const double h = 1e-7;
    double ax, ay, bx, by;
    residual(x + h, y, &ax, &ay);
    residual(x, y + h, &bx, &by);
    const double j00 = (ax - rx) / h, j10 = (ay - ry) / h, j01 = (bx - rx) / h, j11 = (by - ry) / h;
    const double det = j00 * j11 - j01 * j10;
    if (std::abs(det) < 1e-12) break;
    const double dx = (j11 * rx - j01 * ry) / det;
    const double dy = (-j10 * rx + j00 * ry) / det;
    double scale = 1.0, tx = x - dx, ty = y - dy, trx, try_;
    double trial = residual(tx, ty, &trx, &try_);
    for (int k = 0; k < 8 && !(trial <= err); ++k) {
      scale *= 0.5;
      tx = x - scale * dx;
      ty = y - scale * dy;
      trial = residual(tx, ty, &trx, &try_);
    }
    if (!(trial <= err)) break;  // no step reduces the error: the best point is reached
    x = tx; y = ty; rx = trx; ry = try_;
    err = trial;
  }
  if (converged) *converged = std::isfinite(err) && std::sqrt(err) * std::max(fx, fy) < 1e-3;
  return Eigen::Vector3d(x, y, 1.0);
}

double CameraIntrinsics::monotonicRadius() const {
  // d/dr [r (1 + k1 r² + k2 r⁴ + k3 r⁶)] = 1 + 3 k1 r² + 5 k2 r⁴ + 7 k3 r⁶; find its first root.
  const double k1 = dist[0], k2 = dist[1], k3 = dist[4];
  auto deriv = [&](double r) {
    const double r2 = r * r;
    return 1.0 + r2 * (3.0 * k1 + r2 * (5.0 * k2 + r2 * 7.0 * k3));
  };
  const double step = 1e-3, r_max = 10.0;  // normalised radius 10 = 84° half-angle
  double r = 0.0;
  while (r < r_max) {
    if (deriv(r + step) <= 0.0) {
      double lo = r, hi = r + step;
      for (int i = 0; i < 60; ++i) {
        const double mid = 0.5 * (lo + hi);
        (deriv(mid) > 0.0 ? lo : hi) = mid;
      }
      return lo;
    }
    r += step;
  }
  return std::numeric_limits<double>::infinity();
}

double CameraIntrinsics::foldBackRadiusPixels() const {
  const double r = monotonicRadius();
  if (!std::isfinite(r)) return r;
  const double r2 = r * r;
  const double rd = r * (1.0 + r2 * (dist[0] + r2 * (dist[1] + r2 * dist[4])));
  return rd * std::min(fx, fy);
}

double CameraIntrinsics::k3CornerShiftPixels() const {
  double worst = 0.0;
  const double us[2] = {0.0, width - 1.0}, vs[2] = {0.0, height - 1.0};
  for (double u : us)
    for (double v : vs) {
      const Eigen::Vector3d ray = unproject(Eigen::Vector2d(u, v));
      const double r2 = ray.x() * ray.x() + ray.y() * ray.y();
      worst = std::max(worst, std::abs(dist[4]) * r2 * r2 * r2 * std::sqrt(r2) * std::max(fx, fy));
    }
  return worst;
}

bool CameraIntrinsics::isDistortionMonotonicInImage() const {
  const double r_fold = monotonicRadius();
  if (!std::isfinite(r_fold)) return true;
  const double r2 = r_fold * r_fold;
  const double rd_fold = r_fold * (1.0 + r2 * (dist[0] + r2 * (dist[1] + r2 * dist[4])));
  // The distorted normalised radius of the farthest image corner must lie below the fold.
  double rd_corner = 0.0;
  const double us[2] = {-0.5, width - 0.5}, vs[2] = {-0.5, height - 0.5};
  for (double u : us)
    for (double v : vs)
      rd_corner = std::max(rd_corner, std::hypot((u - cx) / fx, (v - cy) / fy));
  return rd_corner < rd_fold;
}

CameraModelKind cameraModelKindFromString(const std::string& s) {
  if (s == "plumb_bob") return CameraModelKind::kPlumbBob;
  if (s == "plumb_bob_single_f") return CameraModelKind::kPlumbBobSingleF;
  throw InvalidInput("unknown camera model '" + s + "' (known: plumb_bob, plumb_bob_single_f)");
}

std::string toString(CameraModelKind k) {
  return k == CameraModelKind::kPlumbBob ? PlumbBobModel::name() : PlumbBobSingleFModel::name();
}

int numParameters(CameraModelKind k) {
  return k == CameraModelKind::kPlumbBob ? PlumbBobModel::kNumParams : PlumbBobSingleFModel::kNumParams;
}

std::vector<std::string> parameterNames(CameraModelKind k) {
  std::vector<std::string> out;
  if (k == CameraModelKind::kPlumbBob)
    for (auto* n : PlumbBobModel::parameterNames()) out.emplace_back(n);
  else
    for (auto* n : PlumbBobSingleFModel::parameterNames()) out.emplace_back(n);
  return out;
}

std::vector<double> toParameters(CameraModelKind k, const CameraIntrinsics& c) {
  return k == CameraModelKind::kPlumbBob ? PlumbBobModel::toParameters(c)
                                          : PlumbBobSingleFModel::toParameters(c);
}

void fromParameters(CameraModelKind k, const double* p, CameraIntrinsics* c) {
  if (k == CameraModelKind::kPlumbBob)
    PlumbBobModel::fromParameters(p, c);
  else
    PlumbBobSingleFModel::fromParameters(p, c);
}

namespace {

template <typename Model>
bool projectWithJacobiansT(const CameraIntrinsics& c, const Eigen::Vector3d& X_C, Eigen::Vector2d* uv,
                           Eigen::Matrix<double, 2, 3>* J_point, Eigen::MatrixXd* J_params) {
  constexpr int kP = Model::kNumParams;
  using Jet = ceres::Jet<double, 3 + kP>;
  const std::vector<double> p = Model::toParameters(c);
  Jet X[3], q[kP], out[2];
  for (int i = 0; i < 3; ++i) X[i] = Jet(X_C[i], i);
  for (int i = 0; i < kP; ++i) q[i] = Jet(p[i], 3 + i);
  if (!Model::project(q, X, out)) return false;
  if (uv) *uv = Eigen::Vector2d(out[0].a, out[1].a);
  if (J_point)
    for (int r = 0; r < 2; ++r) J_point->row(r) = out[r].v.template head<3>().transpose();
  if (J_params) {
    J_params->resize(2, kP);
    for (int r = 0; r < 2; ++r) J_params->row(r) = out[r].v.template tail<kP>().transpose();
  }
  return true;
}

}  // namespace

bool projectWithJacobians(const CameraIntrinsics& c, CameraModelKind k, const Eigen::Vector3d& X_C,
                          Eigen::Vector2d* uv, Eigen::Matrix<double, 2, 3>* J_point,
                          Eigen::MatrixXd* J_params) {
  if (k == CameraModelKind::kPlumbBob)
    return projectWithJacobiansT<PlumbBobModel>(c, X_C, uv, J_point, J_params);
  return projectWithJacobiansT<PlumbBobSingleFModel>(c, X_C, uv, J_point, J_params);
}

}  // namespace turntable_calibration
