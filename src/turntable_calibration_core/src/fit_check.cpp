// The goodness-of-fit check (fit_check.h): the turntable model against each image's own pose,
// the pose discrepancies' structure, and the lens model's radial pattern.
#include "turntable_calibration_core/fit_check.h"

#include "calibration_internal.h"
#include "turntable_calibration_core/calibration.h"
#include "turntable_calibration_core/cost_functions.h"
#include "turntable_calibration_core/pose.h"
#include "turntable_calibration_core/problem.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numeric>
#include <sstream>
#include <thread>

namespace turntable_calibration {

namespace {


// One image's corners as the check uses them (the used ones, with their weights).
struct ImageData {
  std::vector<Eigen::Vector2d> uv;
  std::vector<Eigen::Vector3d> X;  // board coordinates, the printed scale applied
  std::vector<double> w;           // sigma_ref / sigma (1 without sigmas)
  std::vector<int> id;             // board corner ids
};

// The free fit of one image: its board pose T_C_W (angle-axis, t) with the intrinsics held.
// Returns the weighted residuals' sum of squares; `residuals` gets them unweighted.
double freeFit(const FittedModel::Camera& cam, const ImageData& d, Pose6* pose,
               std::vector<Eigen::Vector2d>* residuals) {
  std::vector<double> K = toParameters(cam.model, cam.intrinsics);
  double T_P_C[6] = {0, 0, 0, 0, 0, 0};
  std::array<double, TurntableErrorModel::kNumParams> tt{};
  ceres::Problem::Options po;
  ceres::Problem problem(po);
  ceres::CostFunction* cost = withCameraModel(cam.model, [&](auto m) {
    return ImageReprojectionError<decltype(m)>::Create(d.uv, d.X, 0.0, 0.0, d.w);
  });
  problem.AddResidualBlock(cost, nullptr, {K.data(), T_P_C, pose->data(), tt.data()});
  problem.SetParameterBlockConstant(K.data());
  problem.SetParameterBlockConstant(T_P_C);
  problem.SetParameterBlockConstant(tt.data());
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 50;
  so.function_tolerance = 1e-14;
  so.gradient_tolerance = 1e-14;
  so.parameter_tolerance = 1e-14;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  double c = 0.0;
  std::vector<double> r;
  if (!problem.Evaluate(ceres::Problem::EvaluateOptions(), &c, &r, nullptr, nullptr))
    return std::numeric_limits<double>::infinity();
  residuals->resize(d.uv.size());
  for (size_t k = 0; k < d.uv.size(); ++k) (*residuals)[k] = Eigen::Vector2d(r[2 * k], r[2 * k + 1]) / d.w[k];
  return 2.0 * c;
}

// Weighted residuals of the corners of `d` seen at `T_C_W`; NaN entries when behind the camera.
Eigen::VectorXd weightedResiduals(const FittedModel::Camera& cam, const ImageData& d, const Eigen::Isometry3d& T_C_W) {
  Eigen::VectorXd r(2 * d.uv.size());
  for (size_t k = 0; k < d.uv.size(); ++k) {
    Eigen::Vector2d uv;
    if (!cam.intrinsics.project(T_C_W * d.X[k], &uv)) uv.setConstant(std::numeric_limits<double>::quiet_NaN());
    r.segment<2>(2 * k) = d.w[k] * (uv - d.uv[k]);
  }
  return r;
}

std::string fmt(double v, int prec) { return detail::fmt(v, prec); }

}  // namespace

FittedModel FittedModel::fromResult(const CalibrationResult& R, const std::vector<PlacementSetup>& placements,
                                    const std::vector<Observation>& observations) {
  FittedModel M;
  for (const auto& c : R.cameras) {
    Camera m;
    m.name = c.name;
    m.model = c.model;
    m.intrinsics = c.intrinsics;
    m.T_platform_camera = c.T_platform_camera;
    m.time_offset_s = c.time_offset.value;
    m.line_delay_us = c.line_delay.value;
    for (const auto& p : c.intrinsic_parameters)
      if (!p.fixed) ++m.num_intrinsics;
    M.cameras.push_back(m);
  }
  M.turntable = R.turntable;
  for (const auto& o : observations) {
    const PlacementResult* pr = detail::boardPoseOf(R, placements[o.placement], o.camera);
    M.T_base_board.push_back(pr ? pr->T_base_board : Eigen::Isometry3d::Identity());
    BoardSpec b = placements[o.placement].board;
    if (pr && pr->square_size > 0) b.square_size = pr->square_size;
    M.board.push_back(b);
  }
  M.use.assign(R.corners.size(), 1);
  for (size_t f = 0; f < R.corners.size(); ++f) M.use[f] = !R.corners[f].outlier;
  size_t f = 0;
  for (const auto& o : observations) {
    for (size_t k = 0; k < o.corners.size() && f < M.use.size(); ++k, ++f)
      if (o.corners.size() < 4) M.use[f] = 0;
  }
  for (const auto& p : R.placements)
    for (const auto& e : p.pose_parameters)
      if (!e.fixed) ++M.num_shared_parameters;
  for (const auto& e : R.turntable_parameters)
    if (!e.fixed) ++M.num_shared_parameters;
  return M;
}

std::string FitCheck::advice() const {
  for (int pass = 0; pass < 2; ++pass)
    for (const auto& c : cameras)
      if (!c.passed() && c.collateral_of.empty() == (pass == 0) && !c.advice.empty()) return c.advice;
  return "";
}

bool FitCheck::passed() const {
  return std::all_of(cameras.begin(), cameras.end(), [](const CameraFit& c) { return c.passed(); });
}

std::vector<std::string> FitCheck::failures() const {
  std::vector<std::string> out;
  // The cameras whose own fit fails first, then those whose misfit goes with another's.
  std::vector<const CameraFit*> order;
  for (const auto& c : cameras)
    if (c.collateral_of.empty()) order.push_back(&c);
  for (const auto& c : cameras)
    if (!c.collateral_of.empty()) order.push_back(&c);
  for (const CameraFit* cp : order) {
    const CameraFit& c = *cp;
    if (c.passed()) continue;
    std::string s = c.summary;
    for (const auto& cause : c.causes) s += "; " + cause;
    out.push_back(s);
  }
  return out;
}

namespace {

// Test 5 (fit_check.h): the free fit's whitened residuals of the camera's images `mine` against
// those of their neighbours (same placement, fx × angle difference within a radius).
void errorCorrelation(const FittedModel::Camera& cam, const std::vector<int>& mine,
                      const std::vector<Observation>& observations, const std::vector<Eigen::Vector2d>& angles,
                      const std::vector<ImageData>& data, const std::vector<std::vector<Eigen::Vector2d>>& free_res,
                      double s2, const FitCheckOptions& opt, CameraFit* cf) {
  if (opt.correlation_radii_px.empty() || mine.size() < 2 || !(s2 > 0) || !(cam.intrinsics.fx > 0)) return;
  const double r_max = *std::max_element(opt.correlation_radii_px.begin(), opt.correlation_radii_px.end());
  const double fx = cam.intrinsics.fx;
  // Whitened residuals by corner id (weighted units over σ_f), and each image's sum of squares.
  int max_id = -1;
  for (int i : mine)
    for (int id : data[i].id) max_id = std::max(max_id, id);
  if (max_id < 0) return;
  const double inv = 1.0 / std::sqrt(s2);
  double self = 0.0;
  std::vector<std::vector<int>> slot(mine.size());  // per image: id -> index into its corners, -1
  for (size_t a = 0; a < mine.size(); ++a) {
    const int i = mine[a];
    slot[a].assign(max_id + 1, -1);
    for (size_t k = 0; k < data[i].id.size(); ++k) {
      if (data[i].id[k] >= 0) slot[a][data[i].id[k]] = static_cast<int>(k);
      self += (data[i].w[k] * inv * free_res[i][k]).squaredNorm();
    }
  }
  if (!(self > 0)) return;
  // The images in order of their outer angle, so that a pair's candidates are a window.
  std::vector<size_t> order(mine.size());
  for (size_t a = 0; a < order.size(); ++a) order[a] = a;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return angles[mine[a]][0] < angles[mine[b]][0]; });
  const size_t nr = opt.correlation_radii_px.size();
  std::vector<double> cross(nr, 0.0), var(nr, 0.0);
  for (size_t x = 0; x < order.size(); ++x) {
    const size_t a = order[x];
    const int i = mine[a];
    for (size_t y = x + 1; y < order.size(); ++y) {
      const size_t b = order[y];
      const int j = mine[b];
      const double d_outer = angles[j][0] - angles[i][0];
      if (d_outer * fx > r_max) break;
      if (observations[i].placement != observations[j].placement) continue;
      const double d_px = fx * std::hypot(d_outer, angles[j][1] - angles[i][1]);
      if (d_px > r_max) continue;
      double dot = 0.0, sq = 0.0;
      for (size_t k = 0; k < data[i].id.size(); ++k) {
        const int id = data[i].id[k];
        const int l = id >= 0 ? slot[b][id] : -1;
        if (l < 0) continue;
        const Eigen::Vector2d qi = data[i].w[k] * inv * free_res[i][k];
        const Eigen::Vector2d qj = data[j].w[l] * inv * free_res[j][l];
        dot += qi.dot(qj);
        sq += qi.cwiseProduct(qj).squaredNorm();
      }
      for (size_t r = 0; r < nr; ++r)
        if (d_px <= opt.correlation_radii_px[r]) {
          cross[r] += 2.0 * dot;  // (i, j) and (j, i)
          var[r] += 4.0 * sq;
        }
    }
  }
  // The largest significant correlation over the radii (or, none significant, the most nearly so).
  auto zOf = [&](size_t r) { return var[r] > 0 ? cross[r] / std::sqrt(var[r]) : 0.0; };
  int best = -1, best_z = 0;
  for (size_t r = 0; r < nr; ++r) {
    if (zOf(r) >= opt.correlation_min_z && (best < 0 || cross[r] > cross[best])) best = static_cast<int>(r);
    if (zOf(r) > zOf(best_z)) best_z = static_cast<int>(r);
  }
  for (size_t q = 0; q < nr; ++q) {
    cf->correlation_by_radius.push_back(cross[q] / self);
    cf->correlation_z_by_radius.push_back(zOf(q));
  }
  const int r = best >= 0 ? best : best_z;
  cf->error_correlation = cross[r] / self;
  cf->error_correlation_z = zOf(r);
  cf->error_correlation_radius_px = opt.correlation_radii_px[r];
  cf->variance_inflation = best >= 0 ? 1.0 + std::max(0.0, cf->error_correlation) : 1.0;
}

}  // namespace

std::vector<double> FitCheck::varianceInflation() const {
  std::vector<double> f;
  for (const auto& c : cameras) f.push_back(c.variance_inflation);
  return f;
}

bool FitCheck::inflated() const {
  for (const auto& c : cameras)
    if (c.variance_inflation > 1.0) return true;
  return false;
}

FitCheck checkFit(const FittedModel& M, const std::vector<Observation>& observations, const FitCheckOptions& opt) {
  FitCheck F;
  F.checked = true;
  const int nc = static_cast<int>(M.cameras.size());
  const double sigma_ref = referenceCornerSigma(observations);
  // ---- Each image: its corners, the predicted pose, the joint and free fits, the angles' share.
  const size_t n_obs = observations.size();
  std::vector<ImageData> data(n_obs);
  // The angles each image is checked at: its exposure's at row 0 with its camera's clock offset
  // (the paired ones without a time model); a rolling shutter's later rows are brought to row 0's
  // exposure by the model's own prediction of what that delay does to each corner.
  std::vector<Eigen::Vector2d> angles(n_obs);
  {
    size_t f = 0;
    for (size_t i = 0; i < n_obs; ++i) {
      const auto& o = observations[i];
      const bool cam_ok = o.camera >= 0 && o.camera < nc;
      const double delta = cam_ok ? M.cameras[o.camera].time_offset_s : 0.0;
      const double line = cam_ok ? M.cameras[o.camera].line_delay_us : 0.0;
      angles[i] = Eigen::Vector2d(o.outer, o.inner);
      if (delta != 0.0) angles[i] = exposureAngles(o, 0.0, delta, 0.0);
      const bool rolling = cam_ok && line != 0.0 && (o.outer_rate != 0.0 || o.inner_rate != 0.0);
      for (size_t k = 0; k < o.corners.size(); ++k, ++f) {
        if (!M.use.empty() && (f >= M.use.size() || !M.use[f])) continue;
        Eigen::Vector2d uv = o.corners[k];
        if (rolling) {
          const auto& cam = M.cameras[o.camera];
          const Eigen::Vector2d at = exposureAngles(o, o.corners[k].y(), delta, line);
          const auto p = projectBoardCorners(cam.intrinsics, cam.T_platform_camera, M.T_base_board[i], M.turntable,
                                             at[0], at[1], M.board[i], {o.corner_ids[k]});
          const auto p0 = projectBoardCorners(cam.intrinsics, cam.T_platform_camera, M.T_base_board[i], M.turntable,
                                              angles[i][0], angles[i][1], M.board[i], {o.corner_ids[k]});
          if (p[0].allFinite() && p0[0].allFinite()) uv -= p[0] - p0[0];
        }
        data[i].uv.push_back(uv);
        data[i].X.push_back(M.board[i].cornerPosition(o.corner_ids[k]));
        data[i].id.push_back(o.corner_ids[k]);
        data[i].w.push_back(o.corner_sigmas.empty() || !(sigma_ref > 0) ? 1.0 : sigma_ref / o.corner_sigmas[k]);
      }
    }
  }
  // Per image: weighted sums of squares (joint, free, the angles' expected share) and the joint
  // sum of squares unweighted.
  std::vector<double> rss_joint(n_obs, 0.0), rss_free(n_obs, 0.0), angle_rss(n_obs, 0.0), joint_px2(n_obs, 0.0);
  std::vector<std::vector<Eigen::Vector2d>> free_res(n_obs);
  std::vector<char> valid(n_obs, 0);
  auto work = [&](size_t i) {
    const auto& o = observations[i];
    const ImageData& d = data[i];
    if (d.uv.size() < 4 || o.camera < 0 || o.camera >= nc) return;
    const auto& cam = M.cameras[o.camera];
    auto T_C_W_at = [&](double outer, double inner) {
      return Eigen::Isometry3d(cam.T_platform_camera.inverse() * platformPose(outer, inner, M.turntable).inverse() *
                               M.T_base_board[i]);
    };
    const double outer = angles[i][0], inner = angles[i][1];
    const Eigen::Isometry3d T_C_W = T_C_W_at(outer, inner);
    const Eigen::VectorXd rj = weightedResiduals(cam, d, T_C_W);
    if (!rj.allFinite()) return;
    rss_joint[i] = rj.squaredNorm();
    for (size_t k = 0; k < d.uv.size(); ++k) joint_px2[i] += rj.segment<2>(2 * k).squaredNorm() / (d.w[k] * d.w[k]);
    // The paired angles' share: tr(S Aᵀ A), A by central differences.
    const double h = 1e-6;
    const Eigen::VectorXd ro = (weightedResiduals(cam, d, T_C_W_at(outer + h, inner)) -
                                weightedResiduals(cam, d, T_C_W_at(outer - h, inner))) / (2 * h);
    const Eigen::VectorXd ri = (weightedResiduals(cam, d, T_C_W_at(outer, inner + h)) -
                                weightedResiduals(cam, d, T_C_W_at(outer, inner - h))) / (2 * h);
    if (ro.allFinite() && ri.allFinite())
      angle_rss[i] = o.outer_sigma * o.outer_sigma * ro.squaredNorm() + o.inner_sigma * o.inner_sigma * ri.squaredNorm();
    Pose6 own = toPose6(T_C_W);  // the free fit starts at the predicted pose
    const double rf = freeFit(cam, d, &own, &free_res[i]);
    if (!std::isfinite(rf)) return;
    rss_free[i] = std::min(rf, rss_joint[i]);
    valid[i] = 1;
  };
  {
    const int threads = std::max(1, std::min<int>(opt.num_threads, static_cast<int>(n_obs)));
    std::atomic<size_t> next{0};
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t)
      pool.emplace_back([&] {
        for (size_t i = next++; i < n_obs; i = next++) work(i);
      });
    for (auto& t : pool) t.join();
  }
  int total_images = 0;
  for (size_t i = 0; i < n_obs; ++i) total_images += valid[i];

  for (int c = 0; c < nc; ++c) {
    const auto& cam = M.cameras[c];
    CameraFit cf;
    cf.camera = cam.name;
    std::vector<int> mine;
    for (size_t i = 0; i < n_obs; ++i)
      if (valid[i] && observations[i].camera == c) mine.push_back(static_cast<int>(i));
    std::stable_sort(mine.begin(), mine.end(),
                     [&](int a, int b) { return observations[a].stamp < observations[b].stamp; });
    cf.num_images = static_cast<int>(mine.size());
    if (mine.size() < 2) {
      cf.summary = cam.name + ": too few images to check the fit";
      F.cameras.push_back(cf);
      continue;
    }
    double J = 0.0, Fr = 0.0, A = 0.0, s2_unw = 0.0, joint_unw = 0.0;
    int ncorner = 0;
    std::vector<double> sig;
    for (int i : mine) {
      J += rss_joint[i];
      Fr += rss_free[i];
      A += angle_rss[i];
      joint_unw += joint_px2[i];
      ncorner += static_cast<int>(data[i].uv.size());
      for (const auto& r : free_res[i]) s2_unw += r.squaredNorm();
      const auto& o = observations[i];
      sig.insert(sig.end(), o.corner_sigmas.begin(), o.corner_sigmas.end());
    }
    cf.num_corners = ncorner;
    // The joint RMS per corner (vector length), unweighted, from the predicted poses.
    cf.rms_px = std::sqrt(joint_unw / std::max(1, ncorner));
    cf.free_rms_px = std::sqrt(s2_unw / std::max(1, ncorner));
    if (!sig.empty()) {
      std::nth_element(sig.begin(), sig.begin() + sig.size() / 2, sig.end());
      cf.corner_sigma_px = sig[sig.size() / 2];
    }
    const int n_img = static_cast<int>(mine.size());
    const double free_dof = std::max(1.0, 2.0 * ncorner - 6.0 * n_img - cam.num_intrinsics);
    // σ_f², weighted units; never below (1e-4 px)², far below any detector: noise-free data are
    // judged against the solver's precision, not against a residual of 1e-12 px.
    constexpr double kFloorPx = 1e-4;
    const double s2 = std::max(Fr / free_dof, kFloorPx * kFloorPx);
    cf.noise_px = std::sqrt(s2);
    const double share = total_images > 0 ? static_cast<double>(n_img) / total_images : 1.0;
    cf.pose_dof = std::max(1.0, 6.0 * n_img - 6.0 - M.num_shared_parameters * share);
    const double D = std::max(0.0, J - Fr);
    const double expected = s2 * cf.pose_dof + A;
    cf.angle_share = expected > 0 ? A / expected : 0.0;
    cf.pose_ratio = expected > 0 ? D / expected : 0.0;
    cf.pose_ratio_limit = std::max(opt.max_pose_ratio, 1.0 + 5.0 * std::sqrt(2.0 / cf.pose_dof));
    // ---- Per image.
    std::vector<ImageFit> fits;
    for (int i : mine) {
      const auto& o = observations[i];
      ImageFit im;
      im.observation = i;
      im.image_id = o.image_id;
      im.camera = c;
      im.stamp = o.stamp;
      im.outer = o.outer;
      im.inner = o.inner;
      im.num_corners = static_cast<int>(data[i].uv.size());
      double sf = 0.0;
      for (const auto& r : free_res[i]) sf += r.squaredNorm();
      im.joint_rms_px = std::sqrt(joint_px2[i] / std::max(1, im.num_corners));
      im.free_rms_px = std::sqrt(sf / std::max(1, im.num_corners));
      im.pose_ratio = std::max(0.0, rss_joint[i] - rss_free[i]) / (6.0 * s2 + angle_rss[i]);
      im.free_ratio = rss_free[i] / (std::max(1.0, 2.0 * im.num_corners - 6.0) * s2);
      fits.push_back(im);
    }
    // Single outliers: far beyond the others, and few.
    {
      std::vector<int> out;
      for (size_t k = 0; k < fits.size(); ++k)
        if (fits[k].pose_ratio > opt.max_image_ratio || fits[k].free_ratio > 1.5 * opt.max_image_ratio)
          out.push_back(static_cast<int>(k));
      const size_t allowed = std::max<size_t>(1, fits.size() / 10);
      if (!out.empty() && out.size() <= allowed && fits.size() - out.size() >= 3)
        for (int k : out) {
          fits[k].outlier = true;
          cf.outlier_images.push_back(fits[k].image_id);
        }
    }
    cf.pose_misfit = cf.pose_ratio > cf.pose_ratio_limit;
    // ---- Test 3: the lens model's radial pattern over the free fit's residuals.
    {
      std::vector<double> radii;
      for (int i : mine)
        for (const auto& p : data[i].uv) radii.push_back((p - Eigen::Vector2d(cam.intrinsics.cx, cam.intrinsics.cy)).norm());
      std::vector<double> edges;
      if (!radii.empty()) {
        std::vector<double> sorted = radii;
        std::sort(sorted.begin(), sorted.end());
        for (int b = 1; b < opt.lens_rings; ++b) edges.push_back(sorted[sorted.size() * b / opt.lens_rings]);
      }
      const int B = opt.lens_rings;
      std::vector<std::vector<double>> image_means(B);
      std::vector<double> ring_sum_r(B, 0.0), ring_n(B, 0.0);
      for (int i : mine) {
        std::vector<double> s(B, 0.0), n(B, 0.0);
        for (size_t k = 0; k < data[i].uv.size(); ++k) {
          const Eigen::Vector2d d = data[i].uv[k] - Eigen::Vector2d(cam.intrinsics.cx, cam.intrinsics.cy);
          const double r = d.norm();
          if (!(r > 1e-9)) continue;
          const int b = static_cast<int>(std::upper_bound(edges.begin(), edges.end(), r) - edges.begin());
          // residual = projected − observed: positive radial = the model puts the corner too far out
          s[b] += free_res[i][k].dot(d / r);
          n[b] += 1.0;
          ring_sum_r[b] += r;
          ring_n[b] += 1.0;
        }
        for (int b = 0; b < B; ++b)
          if (n[b] >= 2) image_means[b].push_back(s[b] / n[b]);
      }
      double pattern2 = 0.0, weight = 0.0;
      for (int b = 0; b < B; ++b) {
        const auto& v = image_means[b];
        cf.ring_radius_px.push_back(ring_n[b] > 0 ? ring_sum_r[b] / ring_n[b] : 0.0);
        if (v.size() < 3) {
          cf.ring_radial_px.push_back(0.0);
          continue;
        }
        const double mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
        double var = 0.0;
        for (double x : v) var += (x - mean) * (x - mean);
        var /= (v.size() - 1);
        const double se = std::sqrt(var / v.size());
        cf.ring_radial_px.push_back(mean);
        cf.lens_max_z = std::max(cf.lens_max_z, se > 0 ? std::abs(mean) / se : 0.0);
        pattern2 += ring_n[b] * mean * mean;
        weight += ring_n[b];
      }
      cf.lens_pattern_px = weight > 0 ? std::sqrt(pattern2 / weight) : 0.0;
      const double per_coordinate = cf.free_rms_px / std::sqrt(2.0);
      cf.lens_ratio = per_coordinate > 0 ? cf.lens_pattern_px / per_coordinate : 0.0;
      // A pattern alone fails no camera (a few thousandths of a pixel can be 5 standard errors on
      // sharp renders): it makes calibrate() fit the other lens models (test 4), which decide.
    }
    // ---- Test 5: neighbouring images that repeat each other's errors.
    errorCorrelation(cam, mine, observations, angles, data, free_res, s2, opt, &cf);
    // ---- In words: the figures that matter.
    {
      std::ostringstream s;
      s << cam.name << ": residual " << fmt(cf.rms_px, 3) << " px over " << cf.num_images << " images ("
        << fmt(cf.free_rms_px, 3) << " px with each image's own board pose";
      if (cf.corner_sigma_px > 0) s << ", corner noise " << fmt(cf.corner_sigma_px, 3) << " px";
      s << ")";
      if (cf.pose_misfit)
        s << "; the turntable model costs " << fmt(cf.pose_ratio, 1) << "x what the noise explains (limit "
          << fmt(cf.pose_ratio_limit, 1) << ")";
      if (cf.variance_inflation > 1.0)
        s << "; its images repeat each other's errors (within " << fmt(cf.error_correlation_radius_px, 0)
          << " px of motion: correlation " << fmt(cf.error_correlation, 2) << ", " << fmt(cf.error_correlation_z, 0)
          << " standard errors): worth " << static_cast<int>(std::round(cf.num_images / cf.variance_inflation))
          << " independent images";
      cf.summary = s.str();
    }
    if (cf.pose_misfit) {
      cf.causes.push_back("its images do not fit the turntable model: each image fits with its own board pose, not with "
                          "the one the turntable angles predict (a camera or the board moved, an encoder scale, the "
                          "angle pairing)");
      if (cf.advice.empty())
        cf.advice = "check the angle pairing (camera clocks, settle dwell), " + cam.name + "'s mount and the board, "
                    "then capture again";
    }
    for (auto& im : fits) F.images.push_back(im);
    F.cameras.push_back(cf);
  }
  return F;
}

}  // namespace turntable_calibration
