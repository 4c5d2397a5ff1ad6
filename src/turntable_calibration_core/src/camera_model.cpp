#include "turntable_calibration_core/camera_model.h"

#include "turntable_calibration_core/exceptions.h"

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

Eigen::Vector3d CameraIntrinsics::unproject(const Eigen::Vector2d& uv) const {
  const double xd = (uv.x() - cx) / fx;
  const double yd = (uv.y() - cy) / fy;
  // Gauss-Newton on the distortion with a numeric 2x2 Jacobian; converges in a few steps for any
  // lens whose distortion is monotonic over the image.
  double x = xd, y = yd;
  for (int it = 0; it < 50; ++it) {
    double ex, ey;
    distortPlumbBob(dist[0], dist[1], dist[2], dist[3], dist[4], x, y, &ex, &ey);
    const double rx = ex - xd, ry = ey - yd;
    if (rx * rx + ry * ry < 1e-28) break;
    const double h = 1e-7;
    double ax, ay, bx, by;
    distortPlumbBob(dist[0], dist[1], dist[2], dist[3], dist[4], x + h, y, &ax, &ay);
    distortPlumbBob(dist[0], dist[1], dist[2], dist[3], dist[4], x, y + h, &bx, &by);
    const double j00 = (ax - ex) / h, j10 = (ay - ey) / h, j01 = (bx - ex) / h, j11 = (by - ey) / h;
    const double det = j00 * j11 - j01 * j10;
    if (std::abs(det) < 1e-12) break;
    x -= (j11 * rx - j01 * ry) / det;
    y -= (-j10 * rx + j00 * ry) / det;
  }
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

}  // namespace turntable_calibration
