// Result assembly of calibrate(): every estimate with its 1-sigma from the ambient covariance (a
// held or unobservable parameter carries no sigma, and an unobservable one is an error), the
// camera-to-camera transforms, and the residuals per corner and per image.
#include "calibration_internal.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

namespace turntable_calibration {
namespace detail {

void assembleResult(const ParameterValues& P, const BuiltProblem& B, const std::vector<char>& use,
                    const Eigen::MatrixXd& cov_all, bool have_cov,
                    const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                    const std::vector<Observation>& observations, const SolveOptions& options, CalibrationResult* R) {
  const int nc = static_cast<int>(cameras.size());
  const BoardUnits& units = B.layout->units();
  const int nu = units.size();
  const ParameterLayout& layout = *B.layout;
  auto ambientIndex = [&](BlockKind kind, int index) {
    const LayoutBlock* b = layout.block(kind, index);
    return b ? b->ambient_offset : -1;
  };
  auto isUnobservable = [&](const std::string& name) {
    return std::find(R->unobservable.begin(), R->unobservable.end(), name) != R->unobservable.end();
  };
  auto makeEstimates = [&](BlockKind kind, int index, int n, const std::vector<int>& fixed_idx) {
    std::vector<ParameterEstimate> out;
    const double* blk = P.data(kind, index);
    const auto info = layout.info(kind, index);
    const int off = ambientIndex(kind, index);
    for (int j = 0; j < n; ++j) {
      ParameterEstimate e;
      e.name = info[j].name;
      e.description = info[j].description;
      e.unit = info[j].unit;
      e.value = blk[j];
      e.fixed = off < 0 || std::binary_search(fixed_idx.begin(), fixed_idx.end(), j);
      e.observable = e.fixed || !isUnobservable(e.name);
      if (!e.fixed && e.observable && have_cov) e.sigma = std::sqrt(std::max(0.0, cov_all(off + j, off + j)));
      out.push_back(e);
    }
    return out;
  };

  // ---- Cameras.
  for (int c = 0; c < nc; ++c) {
    CameraResult cr;
    cr.name = cameras[c].name;
    cr.model = cameras[c].model;
    cr.intrinsics = cameras[c].initial;
    fromParameters(cr.model, P.intrinsics[c].data(), &cr.intrinsics);
    cr.T_platform_camera = fromPose6(P.T_P_C[c]);
    const int n = numParameters(cr.model);
    cr.intrinsic_parameters = makeEstimates(BlockKind::kIntrinsics, c, n, intrinsicsFixedIndices(cameras[c]));
    cr.pose_parameters = makeEstimates(BlockKind::kCameraPose, c, 6, {});
    cr.intrinsics_covariance = Eigen::MatrixXd::Zero(n, n);
    const int oi = ambientIndex(BlockKind::kIntrinsics, c), op = ambientIndex(BlockKind::kCameraPose, c);
    if (have_cov && oi >= 0) cr.intrinsics_covariance = cov_all.block(oi, oi, n, n);
    if (have_cov && op >= 0) cr.pose_covariance = cov_all.block<6, 6>(op, op);
    cr.distortion_monotonic = cr.intrinsics.isDistortionMonotonicInImage();
    if (!cr.distortion_monotonic)
      R->errors.push_back(cr.name + ": the fitted distortion folds back " + fmt(cr.intrinsics.foldBackRadiusPixels(), 0) +
                         " px from the principal point, inside its " + std::to_string(cr.intrinsics.width) + "x" +
                         std::to_string(cr.intrinsics.height) + " image, which no real lens does: the image corners "
                         "were not observed well enough. Add views that bring the board into the image corners, "
                         "or hold k3 fixed.");
    for (const auto& e : cr.intrinsic_parameters)
      if (!e.observable) R->errors.push_back(e.name + " (" + e.description + ") is not constrained by the data; no value is reported");
    for (const auto& e : cr.pose_parameters)
      if (!e.observable) R->errors.push_back(e.name + " (" + e.description + ") is not constrained by the data; no value is reported");
    // The camera's time (clock offset, line delay), when it is modelled.
    if (const LayoutBlock* tb = layout.block(BlockKind::kCameraTime, c)) {
      std::vector<int> held;
      for (int j = 0; j < 2; ++j)
        if (!std::binary_search(tb->free.begin(), tb->free.end(), j)) held.push_back(j);
      const auto t = makeEstimates(BlockKind::kCameraTime, c, 2, held);
      cr.time_offset = t[0];
      cr.line_delay = t[1];
      for (const auto& e : t)
        if (!e.observable)
          R->errors.push_back(e.name + " (" + e.description + ") is not constrained by the data: its images' motion "
                              "does not tell it apart from the camera's mount (a row swept one way at one speed "
                              "shifts every image's angle alike); sweep the rows both ways, or give it "
                              "(cameras[].time_offset_s, rolling_shutter_line_delay_us) and do not estimate it");
      const bool wanted = options.estimate_time_offset || options.estimate_rolling_shutter;
      if (wanted && tb->free.empty())
        R->warnings.push_back(cr.name + ": its images were all paired at a standstill (angular rates below " +
                              fmt(kMinObservableRate * 180.0 / M_PI * 3600.0, 1) + " arcsec/s), so its time "
                              "(clock offset, rolling-shutter line delay) changes none of their angles and cannot be "
                              "estimated from them: held at the given " + fmt(cameras[c].time_offset_s * 1e3, 3) +
                              " ms and " + fmt(cameras[c].rolling_shutter_line_delay_us, 3) + " us per row");
    }
    R->cameras.push_back(cr);
  }
  // ---- Board units.
  for (int u = 0; u < nu; ++u) {
    PlacementResult pr;
    pr.name = placements[units.placement[u]].name;
    pr.board = placements[units.placement[u]].board;
    pr.camera = units.camera[u];
    pr.T_base_board = fromPose6(P.T_B_W[u]);
    std::set<int> cams;
    for (size_t i = 0; i < observations.size(); ++i)
      if (units.of_observation[i] == u) { cams.insert(observations[i].camera); ++pr.num_images; }
    pr.cameras.assign(cams.begin(), cams.end());
    pr.pose_parameters = makeEstimates(BlockKind::kBoardPose, u, 6, {});
    const int pl = units.placement[u];
    pr.scale_error = makeEstimates(BlockKind::kBoardScale, pl, 1, {}).front();
    pr.square_size = pr.board.square_size * (1.0 + P.scale[pl][0]);
    {
      size_t f = 0;
      for (size_t i = 0; i < observations.size(); ++i)
        for (size_t k = 0; k < observations[i].corners.size(); ++k, ++f)
          if (units.of_observation[i] == u && use[f]) ++pr.num_corners;
    }
    R->placements.push_back(pr);
  }
  // ---- Turntable.
  R->turntable = TurntableErrorModel::fromArray(P.turntable.data());
  {
    const auto tfree = turntableFreeIndices(options);
    std::vector<int> tfixed;
    for (int j = 0; j < TurntableErrorModel::kNumParams; ++j)
      if (std::find(tfree.begin(), tfree.end(), j) == tfree.end()) tfixed.push_back(j);
    R->turntable_parameters = makeEstimates(BlockKind::kTurntable, 0, TurntableErrorModel::kNumParams, tfixed);
    for (const auto& e : R->turntable_parameters)
      if (!e.fixed && !e.observable)
        R->warnings.push_back(e.name + " (" + e.description + ") is not constrained by the data; no value is reported");
  }
  // ---- The model's joint covariance (cameras and turntable; the board poses marginalised).
  if (have_cov) {
    std::vector<int> at;
    auto addBlock = [&](BlockKind kind, int index) {
      const LayoutBlock* b = layout.block(kind, index);
      if (!b || b->ambient_offset < 0) return;
      const auto info = layout.info(kind, index);
      for (int j : b->free) {
        R->model_covariance_parameters.push_back(info[j].name);
        at.push_back(b->ambient_offset + j);
      }
    };
    for (int c = 0; c < nc; ++c) addBlock(BlockKind::kIntrinsics, c);
    for (int c = 0; c < nc; ++c) addBlock(BlockKind::kCameraPose, c);
    addBlock(BlockKind::kTurntable, 0);
    const int n = static_cast<int>(at.size());
    R->model_covariance.resize(n, n);
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) R->model_covariance(a, b) = cov_all(at[a], at[b]);
  }
  // ---- Camera-to-camera transforms.
  for (int c = 1; c < nc; ++c) {
    Eigen::Matrix<double, 12, 12> cov = Eigen::Matrix<double, 12, 12>::Zero();
    const int o0 = ambientIndex(BlockKind::kCameraPose, 0), o1 = ambientIndex(BlockKind::kCameraPose, c);
    if (have_cov && o0 >= 0 && o1 >= 0) {
      cov.block<6, 6>(0, 0) = cov_all.block<6, 6>(o0, o0);
      cov.block<6, 6>(6, 6) = cov_all.block<6, 6>(o1, o1);
      cov.block<6, 6>(0, 6) = cov_all.block<6, 6>(o0, o1);
      cov.block<6, 6>(6, 0) = cov_all.block<6, 6>(o1, o0);
    }
    bool observable = true;
    for (const auto* cr : {&R->cameras[0], &R->cameras[c]})
      for (const auto& e : cr->pose_parameters) observable = observable && e.observable;
    auto rp = relativePose(cameras[0].name, cameras[c].name, P.T_P_C[0], P.T_P_C[c], cov, observable);
    if (!have_cov || !observable) {
      rp.rotation_sigma.setConstant(std::numeric_limits<double>::quiet_NaN());
      rp.translation_sigma.setConstant(std::numeric_limits<double>::quiet_NaN());
    }
    R->camera_to_camera.push_back(rp);
  }
  // ---- Projection uncertainty over each camera's image (projection_uncertainty.h), from the
  //      joint covariance of its intrinsics, its pose and the turntable model.
  if (!have_cov) return;
  for (int c = 0; c < nc; ++c) {
    CameraResult& cr = R->cameras[c];
    const int nk = numParameters(cr.model);
    const int n = nk + 6 + TurntableErrorModel::kNumParams;
    const int off[3] = {ambientIndex(BlockKind::kIntrinsics, c), ambientIndex(BlockKind::kCameraPose, c),
                        ambientIndex(BlockKind::kTurntable, 0)};
    const int start[3] = {0, nk, nk + 6}, size[3] = {nk, 6, TurntableErrorModel::kNumParams};
    Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(n, n);
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        if (off[a] >= 0 && off[b] >= 0)
          cov.block(start[a], start[b], size[a], size[b]) = cov_all.block(off[a], off[b], size[a], size[b]);
    double distance = options.projection_uncertainty_distance_m;
    if (!(distance > 0.0)) {
      // The boards' mean distance from this camera (range of the board centre).
      double sum = 0.0;
      int k = 0;
      for (size_t i = 0; i < observations.size(); ++i) {
        const auto& o = observations[i];
        if (o.camera != c) continue;
        const BoardSpec& b = placements[o.placement].board;
        const Eigen::Vector3d centre(0.5 * (b.cols - 1) * b.square_size, 0.5 * (b.rows - 1) * b.square_size, 0.0);
        const Eigen::Isometry3d T_C_W = cr.T_platform_camera.inverse() *
                                        platformPose(o.outer, o.inner, R->turntable).inverse() *
                                        fromPose6(P.T_B_W[units.of_observation[i]]);
        sum += (T_C_W * centre).norm();
        ++k;
      }
      distance = k ? sum / k : 1.0;
    }
    cr.projection_uncertainty = projectionUncertainty(cr.intrinsics, cr.model, cr.T_platform_camera, R->turntable, cov,
                                                      distance, options.projection_uncertainty_grid_u,
                                                      options.projection_uncertainty_grid_v);
  }
  projectionUncertaintyWarnings(options, R);
}

void projectionUncertaintyWarnings(const SolveOptions& options, CalibrationResult* R) {
  const double limit = options.projection_uncertainty_limit_px;
  const std::string tag = ": the projection uncertainty (1-sigma of a point ";
  R->warnings.erase(std::remove_if(R->warnings.begin(), R->warnings.end(),
                                   [&](const std::string& w) { return w.find(tag) != std::string::npos; }),
                    R->warnings.end());
  if (!(limit > 0.0)) return;
  for (const CameraResult& cr : R->cameras) {
    const auto& pu = cr.projection_uncertainty;
    if (pu.empty()) continue;
    double frac = 0.0;
    const std::string where = pu.exceedingRegions(limit, &frac);
    if (where.empty()) continue;
    R->warnings.push_back(cr.name + tag + fmt(pu.distance_m, 2) + " m away) exceeds " + fmt(limit, 2) + " px over " +
                          fmt(100.0 * frac, 0) + " % of the image, up to " + fmt(pu.max(), 2) + " px, in the " +
                          where + ": the calibration is not to be trusted there (views that bring the board there "
                          "constrain it)");
  }
}

void assembleResiduals(const SolveOutcome& S, const std::vector<Observation>& observations, CalibrationResult* R) {
  const int nc = static_cast<int>(R->cameras.size());
  {
    size_t f = 0;
    std::vector<double> image_rms;
    for (size_t i = 0; i < observations.size(); ++i) {
      const auto& o = observations[i];
      ImageResidual ir;
      ir.image_id = o.image_id;
      ir.observation = static_cast<int>(i);
      ir.camera = o.camera;
      ir.placement = o.placement;
      ir.stamp = o.stamp;
      ir.outer = o.outer;
      ir.inner = o.inner;
      double s2 = 0.0;
      for (size_t k = 0; k < o.corners.size(); ++k, ++f) {
        CornerResidual cr;
        cr.observation = static_cast<int>(i);
        cr.corner_id = o.corner_ids[k];
        cr.observed = o.corners[k];
        cr.residual = S.res[f];
        cr.outlier = S.outlier[f];
        R->corners.push_back(cr);
        if (!S.use[f]) continue;
        s2 += S.res[f].squaredNorm();
        ++ir.num_corners;
        ir.max_px = std::max(ir.max_px, S.res[f].norm());
      }
      ir.rms_px = ir.num_corners ? std::sqrt(s2 / ir.num_corners) : 0.0;
      image_rms.push_back(ir.rms_px);
      R->images.push_back(ir);
    }
    std::vector<double> sorted = image_rms;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double med = sorted[sorted.size() / 2];
    for (auto& ir : R->images) ir.outlier = ir.rms_px > 3.0 * med && ir.rms_px > 3.0 * R->sigma0_px * std::sqrt(2.0);
    for (int c = 0; c < nc; ++c) {
      double s2 = 0.0;
      int n = 0, images = 0;
      for (const auto& ir : R->images)
        if (ir.camera == c) { s2 += ir.rms_px * ir.rms_px * ir.num_corners; n += ir.num_corners; ++images; }
      R->cameras[c].num_images = images;
      R->cameras[c].num_corners = n;
      R->cameras[c].rms_px = n ? std::sqrt(s2 / n) : 0.0;
    }
  }
}

}  // namespace detail
}  // namespace turntable_calibration
