// Subpixel refinement of checkerboard corners by a fit of a blurred X-junction model
// (detection.h, refineCornersEdgeModel).
//
// Around each corner, in a square window of the grey image, the pixel values are fitted by
//   I(p) = (1 + gx·dx + gy·dy) · (a + b · E(s1) · E(s2)),   E(s) = erf(s / (√2 σ)),
//   s_i = n_i · (p − c) + ½ κ_i (t_i · (p − c))²,  n_i = (−sin θ_i, cos θ_i),
//   t_i = (cos θ_i, sin θ_i),  (dx, dy) = p − c,
// i.e. the two edge lines of the junction through the corner c at angles θ1, θ2 (any angle
// between them: perspective), blurred by a Gaussian of σ (optics and the pixel's own area), with
// the levels a ± b and a linear gain (vignetting, uneven light) across the window. Parameters:
// c (2), θ1, θ2, σ, a, b, gx, gy. The curvatures κ_i are given, not fitted: the lens bends the
// board's straight lines, and the grid line's bend through the neighbouring corners
// (CornerHint::curvature1/2) is that of the edge (perspective keeps lines straight). Straight
// edges put the corners of the paper's lens up to 0.0025 px towards the image centre, the same
// in every frame of a pose; fitting κ as well took that away but made the corners 1.4x noisier.
// Without the curvature the model is point-symmetric about c, as a blurred junction is, so what
// it leaves out (the blur of a non-orthogonal junction is not exactly the product above, the
// pixel's box filter is not Gaussian) does not move c to first order.
//
// The per-corner 1-sigma is the fit's own: the covariance s² (JᵀJ)⁻¹ of c, with s² the residual
// variance of the fit (image noise and what the model misses), per coordinate
// sqrt(trace / 2). Solved per corner by Ceres' TinySolver (Levenberg-Marquardt on the dense 9x9
// normal equations, analytic Jacobian): each corner stops when its own step is small, and the
// transcendental part of the model (two erf and their derivatives per pixel) is computed once per
// trial point, shared by the residual and the Jacobian passes at the same parameters.
#include "turntable_calibration_core/detection.h"

#include "detection_internal.h"

#include <ceres/tiny_solver.h>
#include <opencv2/imgproc.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>

namespace turntable_calibration {

namespace {

constexpr int kNumModelParams = 9;  // cx, cy, θ1, θ2, σ, a, b, gx, gy

// erf(x) and its derivative 2/√π·exp(−x²) together (Abramowitz & Stegun 7.1.26, |error| ≤ 1.5e-7,
// far below the 8-bit quantisation of the data); one exp for both.
inline void erfAndDerivative(double x, double* e, double* de) {
  const double ax = std::abs(x);
  if (ax > 6.0) {  // erf = ±1 to double precision; exp would underflow (slow in libm)
    *e = x < 0 ? -1.0 : 1.0;
    *de = 0.0;
    return;
  }
  const double g = std::exp(-ax * ax);
  const double t = 1.0 / (1.0 + 0.3275911 * ax);
  const double poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
  const double y = 1.0 - poly * g;
  *e = x < 0 ? -y : y;
  *de = 1.1283791670955126 * g;
}

// The junction model's residuals, one per window pixel, with the analytic Jacobian (column-major,
// as ceres::TinySolver takes it). The erf values and derivatives of the last parameters are kept:
// TinySolver evaluates the residuals at a trial point and, when it accepts the step, the
// Jacobian at the same point.
class JunctionModel {
 public:
  using Scalar = double;
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = kNumModelParams };

  JunctionModel(const std::vector<float>* dx, const std::vector<float>* dy, const std::vector<float>* v,
                double kappa1, double kappa2)
      : dx_(dx), dy_(dy), v_(v), kappa1_(kappa1), kappa2_(kappa2), e1_(v->size()), de1_(v->size()),
        e2_(v->size()), de2_(v->size()) {}

  int NumResiduals() const { return static_cast<int>(v_->size()); }

  bool operator()(const double* p, double* residuals, double* J) const {
    const double c1 = std::cos(p[2]), s1n = std::sin(p[2]), c2 = std::cos(p[3]), s2n = std::sin(p[3]);
    const double n1x = -s1n, n1y = c1, n2x = -s2n, n2y = c2;
    const double sigma = p[4], k = 1.0 / (M_SQRT2 * sigma);  // ±σ: the same model
    const size_t n = v_->size();
    // The erf terms depend on the centre, the angles and σ only (p[0..4]).
    const bool cached = valid_ && std::equal(p, p + 5, last_);
    if (!cached) {
      for (size_t i = 0; i < n; ++i) {
        const double ex = (*dx_)[i] - p[0], ey = (*dy_)[i] - p[1];
        const double w1 = c1 * ex + s1n * ey, w2 = c2 * ex + s2n * ey;  // along the edges
        const double u1 = n1x * ex + n1y * ey + 0.5 * kappa1_ * w1 * w1;
        const double u2 = n2x * ex + n2y * ey + 0.5 * kappa2_ * w2 * w2;
        erfAndDerivative(u1 * k, &e1_[i], &de1_[i]);
        erfAndDerivative(u2 * k, &e2_[i], &de2_[i]);
      }
      std::copy(p, p + 5, last_);
      valid_ = true;
    }
    for (size_t i = 0; i < n; ++i) {
      const double x = (*dx_)[i], y = (*dy_)[i];
      const double G = 1.0 + p[7] * x + p[8] * y;
      const double M = p[5] + p[6] * e1_[i] * e2_[i];
      residuals[i] = G * M - (*v_)[i];
      if (!J) continue;
      const double ex = x - p[0], ey = y - p[1];
      const double w1 = c1 * ex + s1n * ey, w2 = c2 * ex + s2n * ey;  // along the edges
      const double l1 = n1x * ex + n1y * ey, l2 = n2x * ex + n2y * ey;  // across them
      const double u1 = l1 + 0.5 * kappa1_ * w1 * w1, u2 = l2 + 0.5 * kappa2_ * w2 * w2;
      const double gb = G * p[6];
      const double A1 = gb * de1_[i] * k * e2_[i], A2 = gb * e1_[i] * de2_[i] * k;  // ∂r/∂u1, ∂r/∂u2
      const double k1w = kappa1_ * w1, k2w = kappa2_ * w2;
      J[i] = -(A1 * (n1x + k1w * c1) + A2 * (n2x + k2w * c2));
      J[n + i] = -(A1 * (n1y + k1w * s1n) + A2 * (n2y + k2w * s2n));
      J[2 * n + i] = A1 * (-w1 + k1w * l1);
      J[3 * n + i] = A2 * (-w2 + k2w * l2);
      J[4 * n + i] = -(A1 * u1 + A2 * u2) / sigma;
      J[5 * n + i] = G;
      J[6 * n + i] = G * e1_[i] * e2_[i];
      J[7 * n + i] = x * M;
      J[8 * n + i] = y * M;
    }
    return true;
  }

 private:
  const std::vector<float>* dx_;
  const std::vector<float>* dy_;
  const std::vector<float>* v_;
  double kappa1_, kappa2_;  // 1/px, the edges' given curvatures
  mutable std::vector<double> e1_, de1_, e2_, de2_;
  mutable double last_[5] = {0, 0, 0, 0, 0};
  mutable bool valid_ = false;
};

// Smallest distance from corner k to its grid neighbours (the local square size in pixels).
double localSpacing(const std::vector<cv::Point2f>& c, int cols, int rows, int k) {
  const int r = k / cols, q = k % cols;
  double s = std::numeric_limits<double>::infinity();
  auto take = [&](int rr, int qq) {
    if (rr < 0 || qq < 0 || rr >= rows || qq >= cols) return;
    s = std::min(s, static_cast<double>(cv::norm(c[rr * cols + qq] - c[k])));
  };
  take(r, q - 1);
  take(r, q + 1);
  take(r - 1, q);
  take(r + 1, q);
  return s;
}

// Direction angle of the grid line through corner k along the columns (dc = 1) or rows (dr = 1),
// from its neighbours.
double lineAngle(const std::vector<cv::Point2f>& c, int cols, int rows, int k, int dr, int dc) {
  const int r = k / cols, q = k % cols;
  const int r0 = std::max(0, r - dr), q0 = std::max(0, q - dc);
  const int r1 = std::min(rows - 1, r + dr), q1 = std::min(cols - 1, q + dc);
  const cv::Point2f d = c[r1 * cols + q1] - c[r0 * cols + q0];
  return std::atan2(d.y, d.x);
}

// Curvature (1/px, the sign of CornerHint::curvature1/2 for the line at lineAngle()) of the grid
// line through corner k along the columns (dc = 1) or rows (dr = 1): the parabola through it and
// its two neighbours (detail::parabolaCurvature). A corner at the grid's end takes its inner
// neighbour's (the lens's bend varies slowly); 0 for a line of fewer than 3 corners.
double lineCurvature(const std::vector<cv::Point2f>& c, int cols, int rows, int k, int dr, int dc) {
  const int n = dr ? rows : cols;
  int i = dr ? k / cols : k % cols;
  if (n < 3) return 0.0;
  const int centre = std::clamp(i, 1, n - 2);
  const int step = dr ? cols : 1;
  const int m = k + (centre - i) * step;
  return detail::parabolaCurvature(c[m - step], c[m], c[m + step]);
}

}  // namespace

double detail::parabolaCurvature(const cv::Point2f& a, const cv::Point2f& p0, const cv::Point2f& b) {
  const double cx = b.x - a.x, cy = b.y - a.y, len = std::hypot(cx, cy);
  if (!(len > 0.0)) return 0.0;
  const double tx = cx / len, ty = cy / len, nx = -ty, ny = tx;
  // In the chord's frame about p0, a is at (wa, u) and b at (wb, u); the parabola
  // u = α w - ½ κ w² through them and p0 has κ = 2 u / (wa wb) (α = ½ κ (wa + wb)).
  const double wa = tx * (a.x - p0.x) + ty * (a.y - p0.y), wb = tx * (b.x - p0.x) + ty * (b.y - p0.y);
  const double u = nx * (a.x - p0.x) + ny * (a.y - p0.y);  // the same for b: the chord is along t
  return wa < 0.0 && wb > 0.0 ? 2.0 * u / (wa * wb) : 0.0;
}

std::vector<RefinedCorner> refineCornersEdgeModel(const cv::Mat& gray, const std::vector<cv::Point2f>& corners,
                                                  int cols, int rows, int half_window) {
  if (gray.empty() || gray.type() != CV_8UC1 || static_cast<int>(corners.size()) != cols * rows)
    return std::vector<RefinedCorner>(corners.size());
  std::vector<CornerHint> hints(corners.size());
  for (size_t k = 0; k < corners.size(); ++k) {
    CornerHint& h = hints[k];
    h.uv = corners[k];
    h.angle1 = lineAngle(corners, cols, rows, static_cast<int>(k), 0, 1);
    h.angle2 = lineAngle(corners, cols, rows, static_cast<int>(k), 1, 0);
    h.curvature1 = lineCurvature(corners, cols, rows, static_cast<int>(k), 0, 1);
    h.curvature2 = lineCurvature(corners, cols, rows, static_cast<int>(k), 1, 0);
    const double spacing = localSpacing(corners, cols, rows, static_cast<int>(k));
    h.half_window = half_window > 0 ? half_window : std::clamp(static_cast<int>(0.3 * spacing), 3, 7);
  }
  return refineCornersEdgeModel(gray, hints);
}

std::vector<RefinedCorner> refineCornersEdgeModel(const cv::Mat& gray, const std::vector<CornerHint>& hints) {
  std::vector<RefinedCorner> out(hints.size());
  if (gray.empty() || gray.type() != CV_8UC1) return out;
  std::vector<cv::Point2f> corners(hints.size());
  for (size_t k = 0; k < hints.size(); ++k) corners[k] = hints[k].uv;
  // Per corner: the window's pixels relative to the start point (grey levels scaled to [0, 1])
  // and the model's parameters, each corner solved on its own.
  struct Window {
    std::vector<float> dx, dy, v;
    double p[kNumModelParams];
    int h = 0;
  };
  std::vector<Window> win(corners.size());
  // TinySolver's termination: a step below 1e-4 of the parameters' norm (a few 1e-4 px of the
  // centre; 1e-5 took 1.1 iterations more a corner on benchmark_core's AprilGrid renders for the
  // same RMS and p99 to 1e-4 px, and 1e-6, 1e-7 one more each); its function tolerance is
  // absolute, on a cost of about 1e-3 (grey levels in [0, 1]).
  ceres::TinySolver<JunctionModel> solver;
  solver.options.max_num_iterations = 30;
  solver.options.parameter_tolerance = 1e-4;
  solver.options.function_tolerance = 1e-14;
  solver.options.gradient_tolerance = 1e-12;
  Eigen::Matrix<double, kNumModelParams, 1> x;
  // The blur's start: that of the last corner fitted (the corners of a view share the optics'
  // blur; 1 px before the first): 3.8 iterations a corner instead of 5.0 on benchmark_core's
  // AprilGrid renders, the same corners.
  double last_blur = 1.0;
  for (size_t k = 0; k < corners.size(); ++k) {
    RefinedCorner& rc = out[k];
    Window& w = win[k];
    rc.uv = Eigen::Vector2d(corners[k].x, corners[k].y);
    const int h = hints[k].half_window;
    w.h = h;
    const int x0 = static_cast<int>(std::lround(corners[k].x)), y0 = static_cast<int>(std::lround(corners[k].y));
    if (x0 - h < 0 || y0 - h < 0 || x0 + h >= gray.cols || y0 + h >= gray.rows) {
      rc.reason = "window outside the image";
      continue;
    }
    const double ox = corners[k].x, oy = corners[k].y;
    for (int y = y0 - h; y <= y0 + h; ++y) {
      const uchar* row = gray.ptr<uchar>(y);
      for (int x = x0 - h; x <= x0 + h; ++x) {
        w.dx.push_back(static_cast<float>(x - ox));
        w.dy.push_back(static_cast<float>(y - oy));
        w.v.push_back(row[x] / 255.0f);
      }
    }
    double* p = w.p;
    // Start: the centre at the start point, the edge lines along the grid's rows and columns,
    // the last corner's blur, flat gain; the levels a, b by linear least squares at that geometry.
    p[0] = p[1] = 0.0;
    p[2] = hints[k].angle1;
    p[3] = hints[k].angle2;
    p[4] = std::clamp(last_blur, 0.3, 0.4 * h);
    p[7] = p[8] = 0.0;
    {
      const double n1x = -std::sin(p[2]), n1y = std::cos(p[2]), n2x = -std::sin(p[3]), n2y = std::cos(p[3]);
      const double k1 = 1.0 / (M_SQRT2 * p[4]);
      Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
      Eigen::Vector2d b = Eigen::Vector2d::Zero();
      for (size_t i = 0; i < w.v.size(); ++i) {
        double e1, e2, unused;
        erfAndDerivative((n1x * w.dx[i] + n1y * w.dy[i]) * k1, &e1, &unused);
        erfAndDerivative((n2x * w.dx[i] + n2y * w.dy[i]) * k1, &e2, &unused);
        const double e = e1 * e2;
        const Eigen::Vector2d f(1.0, e);
        A += f * f.transpose();
        b += f * w.v[i];
      }
      const Eigen::Vector2d ab = A.ldlt().solve(b);
      if (!ab.allFinite() || std::abs(ab[1]) < 1e-3) {
        rc.reason = "no junction contrast in the window";
        continue;
      }
      p[5] = ab[0];
      p[6] = ab[1];
    }
    // No bounds: a centre that leaves the middle of its window, or a blur of another scale than
    // the window, is refused below. The model depends on σ only through |σ|.
    const JunctionModel model(&w.dx, &w.dy, &w.v, hints[k].curvature1, hints[k].curvature2);
    x = Eigen::Map<const Eigen::Matrix<double, kNumModelParams, 1>>(p);
    solver.Solve(model, &x);
    std::copy(x.data(), x.data() + kNumModelParams, p);
    if (solver.summary.status == ceres::TinySolver<JunctionModel>::HIT_MAX_ITERATIONS || !x.allFinite()) {
      rc.reason = "fit did not converge";
      continue;
    }
    const int n = static_cast<int>(w.v.size());
    // Covariance of the centre: s² (JᵀJ)⁻¹ at the solution, s² the fit's residual variance.
    std::vector<double> res(n);
    Eigen::Matrix<double, Eigen::Dynamic, kNumModelParams> J(n, kNumModelParams);
    model(p, res.data(), J.data());  // the erf terms of the solution, kept by the model
    double sse = 0.0;
    for (double r : res) sse += r * r;
    const double s2 = sse / std::max(1, n - kNumModelParams);
    // (a coefficient-wise product: Eigen's blocked GEMM costs more in packing for 9 columns)
    const Eigen::Matrix<double, kNumModelParams, kNumModelParams> N = J.transpose().lazyProduct(J);
    const Eigen::Matrix<double, kNumModelParams, kNumModelParams> C =
        N.ldlt().solve(Eigen::Matrix<double, kNumModelParams, kNumModelParams>::Identity());
    const double var = 0.5 * s2 * (C(0, 0) + C(1, 1));
    const bool left = !(std::abs(p[0]) < 0.5 * w.h && std::abs(p[1]) < 0.5 * w.h);
    const bool bad_blur = !(std::abs(p[4]) > 0.1 && std::abs(p[4]) < 0.8 * w.h);
    if (!(var > 0) || !std::isfinite(var) || left || bad_blur) {
      rc.reason = left ? "fit left the window" : bad_blur ? "fitted blur does not fit the window" : "fit covariance undefined";
      continue;
    }
    rc.uv = Eigen::Vector2d(corners[k].x + p[0], corners[k].y + p[1]);
    rc.sigma = std::sqrt(var);
    rc.blur_sigma = std::abs(p[4]);
    rc.contrast = 2.0 * std::abs(p[6]) * 255.0;
    rc.residual_rms = std::sqrt(sse / n) * 255.0;
    rc.converged = true;
    last_blur = std::abs(p[4]);
  }
  return out;
}

}  // namespace turntable_calibration
