// The joint turntable calibration (calibration.h): the public entry points. The solve is split
// into its parts, one file each, around the parameter layout (parameter_layout.h); see
// calibration_internal.h for the list.
#include "turntable_calibration_core/calibration.h"

#include "calibration_internal.h"
#include "turntable_calibration_core/exceptions.h"
#include "turntable_calibration_core/pose.h"

#include <algorithm>
#include <map>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>

namespace turntable_calibration {

std::vector<Eigen::Vector2d> projectBoardCorners(const CameraIntrinsics& K, const Eigen::Isometry3d& T_P_C,
                                                 const Eigen::Isometry3d& T_B_W, const TurntableErrorModel& tt,
                                                 double outer, double inner, const BoardSpec& board,
                                                 const std::vector<int>& ids) {
  const Eigen::Isometry3d T_C_W = T_P_C.inverse() * platformPose(outer, inner, tt).inverse() * T_B_W;
  std::vector<Eigen::Vector2d> out;
  for (int id : ids) {
    Eigen::Vector2d uv;
    if (!K.project(T_C_W * board.cornerPosition(id), &uv)) uv.setConstant(std::numeric_limits<double>::quiet_NaN());
    out.push_back(uv);
  }
  return out;
}

std::vector<ParameterEstimate> CalibrationResult::allParameters() const {
  std::vector<ParameterEstimate> all;
  for (const auto& c : cameras) {
    all.insert(all.end(), c.intrinsic_parameters.begin(), c.intrinsic_parameters.end());
    all.insert(all.end(), c.pose_parameters.begin(), c.pose_parameters.end());
  }
  for (const auto& p : placements) all.insert(all.end(), p.pose_parameters.begin(), p.pose_parameters.end());
  all.insert(all.end(), turntable_parameters.begin(), turntable_parameters.end());
  return all;
}

const CameraResult* CalibrationResult::camera(const std::string& name) const {
  for (const auto& c : cameras)
    if (c.name == name) return &c;
  return nullptr;
}

namespace {

// One joint solve: validation, initialisation, hand-eye, the solve passes, observability,
// covariance and the result (one file each, calibration_internal.h).
CalibrationResult calibrateOnce(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                                const std::vector<Observation>& observations, const SolveOptions& options) {
  using namespace detail;
  const auto t_start = std::chrono::steady_clock::now();
  validateInput(cameras, placements, observations, options);
  const auto obs_of_cam = usableObservations(cameras, observations, options);

  CalibrationResult R;
  ParameterValues P;
  const BoardUnits units = BoardUnits::assign(observations, options.shared_board_pose);
  P.scale.assign(placements.size(), std::array<double, 1>{{0.0}});
  const std::vector<CameraIntrinsics> K = initialIntrinsics(cameras, placements, observations, obs_of_cam, options, &P);
  initialPoses(cameras, placements, observations, obs_of_cam, units, K, &P);
  R.init_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  SolveOutcome S = solvePasses(P, cameras, placements, observations, units, options);
  BuiltProblem& B = S.problem;
  R.iterations = S.iterations;
  R.num_outliers = S.num_outliers;
  R.solver_report = S.summary.BriefReport();
  R.solve_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  // Residual statistics.
  double sum2 = 0.0;
  int nres = 0;
  for (size_t f = 0; f < S.use.size(); ++f)
    if (S.use[f]) {
      sum2 += S.res[f].squaredNorm();
      nres += 2;
    }
  R.num_residuals = nres;
  R.rms_px = std::sqrt(sum2 / std::max(1, nres / 2));  // RMS of the residual vector length

  // Observability: the scaled normal matrix in the layout's columns.
  const auto t_cov = std::chrono::steady_clock::now();
  const Observability O = analyseObservability(B, cameras, observations, obs_of_cam, options, &R);

  // Covariance (as ceres::Covariance gives it, from the observability's normal matrix), scaled
  // by the given corner noise or the a-posteriori residual variance.
  R.sigma0_px = std::sqrt(2.0 * O.cost / std::max(1, nres - R.rank));
  Eigen::MatrixXd cov_all;  // over the ambient parameters of the free blocks
  bool have_cov = false;
  R.covariance_sigma_px = options.covariance_sigma_px > 0 ? options.covariance_sigma_px : R.sigma0_px;
  if (!(options.covariance_sigma_px > 0) && !O.angles.empty()) {
    Eigen::MatrixXd Ninv;
    const int dof = std::max(1, nres - R.rank);
    if (tangentCovariance(O.N, O.deficiency, &Ninv)) {
      bool floored = false;
      R.covariance_sigma_px = O.angles.cornerSigma(2.0 * O.cost, dof, Ninv, &floored);
      if (floored)
        R.warnings.push_back("the residuals are smaller than the paired angles' uncertainty alone would make them: "
                             "the angle sigmas (pairing.encoder_noise_arcsec, pairing.angle_accuracy_arcsec) are "
                             "too large, so the reported sigmas are too");
    }
  }
  if (options.compute_covariance) {
    const double s = R.covariance_sigma_px;
    have_cov = ambientCovariance(*B.problem, B.free_blocks, O.N, O.deficiency, s, &cov_all,
                                 O.G.size() ? &O.G : nullptr);
    if (!have_cov) R.warnings.push_back("the covariance could not be computed (the problem is too close to singular)");
  }
  R.covariance_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_cov).count();

  assembleResult(P, B, S.use, cov_all, have_cov, cameras, placements, observations, options, &R);
  // What each placement constrains, and what the boards' printed scale costs.
  observabilityReport(R, P, B, O.N, cameras, placements, observations, options, O.deficiency, O.angles);
  assembleResiduals(S, observations, &R);
  return R;
}

}  // namespace

namespace {

// The effect of a held parameter on the result, accounted for as a "consider" parameter: the
// result `held` (k3 held at 0) and `shifted` (the same with k3 held at its 1-sigma, sigma) differ
// by the sensitivity of every estimate to it, Δ = x(σ) − x(0); each variance gains Δ² (each
// covariance ΔΔᵀ), so the sigmas include what the held value's own uncertainty does to them.
// `held_name` (e.g. "cam0.k3") and `held_sigma` name the held parameter and its 1-sigma.
void addHeldParameterEffect(const CalibrationResult& shifted, CalibrationResult* held, const std::string& held_name,
                            double held_sigma) {
  auto widen = [](std::vector<ParameterEstimate>& a, const std::vector<ParameterEstimate>& b) {
    for (size_t j = 0; j < a.size() && j < b.size(); ++j) {
      if (a[j].fixed || !a[j].observable || !std::isfinite(a[j].sigma)) continue;
      const double d = b[j].value - a[j].value;
      a[j].sigma = std::sqrt(a[j].sigma * a[j].sigma + d * d);
    }
  };
  for (size_t c = 0; c < held->cameras.size(); ++c) {
    CameraResult& h = held->cameras[c];
    const CameraResult& s = shifted.cameras[c];
    const std::vector<double> a = toParameters(h.model, h.intrinsics), b = toParameters(h.model, s.intrinsics);
    Eigen::VectorXd d(a.size());
    for (size_t j = 0; j < a.size(); ++j) d[j] = b[j] - a[j];
    // Held entries stay held (their rows are zero in the covariance).
    for (size_t j = 0; j < a.size() && j < h.intrinsic_parameters.size(); ++j)
      if (h.intrinsic_parameters[j].fixed) d[j] = 0.0;
    if (h.intrinsics_covariance.rows() == d.size()) h.intrinsics_covariance += d * d.transpose();
    widen(h.intrinsic_parameters, s.intrinsic_parameters);
    widen(h.pose_parameters, s.pose_parameters);
    Eigen::Matrix<double, 6, 1> dp;
    for (int j = 0; j < 6; ++j)
      dp[j] = j < static_cast<int>(s.pose_parameters.size()) ? s.pose_parameters[j].value - h.pose_parameters[j].value
                                                              : 0.0;
    h.pose_covariance += dp * dp.transpose();
    // The projection grid: each grid point (held in the base at the zero pose, as the grid
    // defines it) projected through the shifted result.
    auto& pu = h.projection_uncertainty;
    if (!pu.empty()) {
      const Eigen::Isometry3d T_B_C = platformPose(0, 0, held->turntable) * h.T_platform_camera;
      const Eigen::Isometry3d T_C_B = (platformPose(0, 0, shifted.turntable) * s.T_platform_camera).inverse();
      for (size_t j = 0; j < pu.v.size(); ++j)
        for (size_t i = 0; i < pu.u.size(); ++i) {
          double& sg = pu.sigma_px[j][i];
          if (!std::isfinite(sg)) continue;
          const Eigen::Vector2d uv(pu.u[i], pu.v[j]);
          const Eigen::Vector3d X_B = T_B_C * (pu.distance_m * h.intrinsics.unproject(uv).normalized());
          Eigen::Vector2d moved;
          if (!s.intrinsics.project(T_C_B * X_B, &moved) || !moved.allFinite()) {
            sg = std::numeric_limits<double>::infinity();
            continue;
          }
          sg = std::sqrt(sg * sg + (moved - uv).squaredNorm());
        }
    }
  }
  for (size_t k = 0; k < held->camera_to_camera.size() && k < shifted.camera_to_camera.size(); ++k) {
    RelativePose& h = held->camera_to_camera[k];
    const RelativePose& s = shifted.camera_to_camera[k];
    if (!h.observable) continue;
    Eigen::Matrix<double, 6, 1> d;
    d.head<3>() = rotationVector(s.T_from_to.linear() * h.T_from_to.linear().transpose());
    d.tail<3>() = s.T_from_to.translation() - h.T_from_to.translation();
    h.covariance += d * d.transpose();
    for (int i = 0; i < 3; ++i) {
      h.rotation_sigma[i] = std::sqrt(h.rotation_sigma[i] * h.rotation_sigma[i] + d[i] * d[i]);
      h.translation_sigma[i] = std::sqrt(h.translation_sigma[i] * h.translation_sigma[i] + d[3 + i] * d[3 + i]);
    }
  }
  // The model's joint covariance (calibration.yaml model_covariance, which the re-verification
  // holds the stored model's uncertainty with) gains the same: the held parameter joins it, with
  // its variance σ² and its covariance Δ σ with every other parameter, and the others gain ΔΔᵀ
  // (v vᵀ for v = [Δ; σ]). Parameters are matched by name.
  if (held->model_covariance.rows() == static_cast<int>(held->model_covariance_parameters.size()) &&
      held->model_covariance.rows() > 0 && !held_name.empty() && std::isfinite(held_sigma)) {
    auto valuesByName = [](const CalibrationResult& r) {
      std::map<std::string, double> v;
      for (const auto& c : r.cameras) {
        for (const auto& e : c.intrinsic_parameters) v[e.name] = e.value;
        for (const auto& e : c.pose_parameters) v[e.name] = e.value;
      }
      for (const auto& e : r.turntable_parameters) v[e.name] = e.value;
      return v;
    };
    const std::map<std::string, double> shifted_value = valuesByName(shifted), held_value = valuesByName(*held);
    auto& names = held->model_covariance_parameters;
    int at = static_cast<int>(std::find(names.begin(), names.end(), held_name) - names.begin());
    if (at == static_cast<int>(names.size())) {
      names.push_back(held_name);
      Eigen::MatrixXd grown = Eigen::MatrixXd::Zero(at + 1, at + 1);
      grown.topLeftCorner(at, at) = held->model_covariance;
      held->model_covariance = grown;
    }
    const int n = held->model_covariance.rows();
    Eigen::VectorXd v = Eigen::VectorXd::Zero(n);
    for (int k = 0; k < n; ++k) {
      if (k == at) continue;
      const auto a = held_value.find(names[k]), b = shifted_value.find(names[k]);
      if (a != held_value.end() && b != shifted_value.end()) v[k] = b->second - a->second;
    }
    v[at] = held_sigma;
    held->model_covariance += v * v.transpose();
  }
  widen(held->turntable_parameters, shifted.turntable_parameters);
  for (size_t p = 0; p < held->placements.size() && p < shifted.placements.size(); ++p)
    widen(held->placements[p].pose_parameters, shifted.placements[p].pose_parameters);
}

CalibrationResult calibrateChosen(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                                  const std::vector<Observation>& observations, const SolveOptions& options);

// Test 4 of the fit check (fit_check.h): each camera that fails, or fits far above its corner
// noise, fitted with the other lens models in the same joint solve; one that halves its residual
// makes it a lens misfit, and the other cameras that fit with it are collateral.
void lensAlternatives(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                      const std::vector<Observation>& all_observations, const SolveOptions& options,
                      const CalibrationResult& R, FitCheck* fc) {
  // The observations the result was solved from (single outliers left out).
  std::vector<Observation> observations;
  for (const auto& o : all_observations)
    if (std::find(fc->left_out.begin(), fc->left_out.end(), o.image_id) == fc->left_out.end()) observations.push_back(o);
  SolveOptions quick = options;
  quick.compute_covariance = false;
  quick.check_fit = false;
  quick.progress = nullptr;
  const FitCheckOptions& fo = options.fit_check;
  for (size_t c = 0; c < cameras.size() && c < fc->cameras.size(); ++c) {
    CameraFit& cf = fc->cameras[c];
    const double per_coordinate = cf.free_rms_px / std::sqrt(2.0);
    const bool noisy = cf.corner_sigma_px > 0 && per_coordinate > fo.alternative_above_corner_sigmas * cf.corner_sigma_px;
    if (cf.passed() && !noisy) continue;
    double best_rms = std::numeric_limits<double>::infinity();
    CalibrationResult best;
    for (CameraModelKind kind : candidateModels()) {
      if (kind == cameras[c].model ||
          (kind == CameraModelKind::kPlumbBob && cameras[c].model == CameraModelKind::kPlumbBobSingleF))
        continue;
      std::vector<CameraSetup> trial = cameras;
      trial[c].model = kind;
      trial[c].choose_model = false;
      trial[c].fixed.clear();
      if (kind == CameraModelKind::kRationalPolynomial) trial[c].fixed = {"k5", "k6"};
      if (distortionModelOf(kind) != trial[c].initial.distortion_model) trial[c].initial.dist.fill(0.0);
      try {
        CalibrationResult r = calibrateChosen(trial, placements, observations, quick);
        if (r.usable() && r.cameras[c].rms_px < best_rms) {
          best_rms = r.cameras[c].rms_px;
          best = r;
        }
      } catch (const CalibrationError&) {
      }
    }
    if (!std::isfinite(best_rms)) continue;
    cf.alternative_model = toString(best.cameras[c].model);
    cf.alternative_rms_px = best_rms;
    if (!(best_rms < fo.alternative_ratio * R.cameras[c].rms_px)) continue;
    cf.lens_misfit = true;
    const double fov = best.cameras[c].intrinsics.diagonalFieldOfViewDeg();
    std::string cause = "its lens is not " + toString(cameras[c].model) + ": " + toString(cameras[c].model) +
                        " leaves " + detail::fmt(R.cameras[c].rms_px, 3) + " px of residual, " + cf.alternative_model +
                        " " + detail::fmt(best_rms, 3) + " px";
    if (cf.corner_sigma_px > 0) cause += " (the corner noise is " + detail::fmt(cf.corner_sigma_px, 3) + " px)";
    if (std::isfinite(fov)) cause += "; its field of view is " + detail::fmt(fov, 0) + "° across the diagonal";
    cause += ": use model: " + cf.alternative_model + " (or model: auto) for " + cf.camera;
    cf.summary = cf.camera + ": residual " + detail::fmt(R.cameras[c].rms_px, 3) + " px over " +
                 std::to_string(cf.num_images) + " images";
    // The others, with this camera's lens fitted: those that then pass failed because of it; and
    // this camera's own pose misfit, if it then fits, was the lens's too.
    FitCheckOptions fo2 = fo;
    fo2.num_threads = std::max(fo.num_threads, options.num_threads);
    const FitCheck again = checkFit(FittedModel::fromResult(best, placements, observations), observations, fo2);
    if (c < again.cameras.size() && again.cameras[c].passed()) cf.causes.clear();
    cf.causes.insert(cf.causes.begin(), cause);
    cf.advice = "use model: " + cf.alternative_model + " (or model: auto) for " + cf.camera;
    for (size_t o = 0; o < fc->cameras.size() && o < again.cameras.size(); ++o) {
      if (o == c || fc->cameras[o].passed() || !again.cameras[o].passed()) continue;
      CameraFit& other = fc->cameras[o];
      other.collateral_of = cf.camera;
      other.causes.assign(1, "its misfit goes with " + cf.camera + "'s lens model: with " + cf.camera + " at " +
                                 cf.alternative_model + " it fits (residual " +
                                 detail::fmt(best.cameras[o].rms_px, 3) + " px); fix " + cf.camera + " first");
      other.advice = cf.advice;
    }
  }
}

// The goodness-of-fit check (fit_check.h) of a usable result: single outlier images are left out
// and the problem solved again without them (their indices mapped back to `observations`); then
// a camera that fails makes the result unusable, or with accept_misfit a warning that comes first.
void checkAndRefit(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                   const std::vector<Observation>& observations, const SolveOptions& options, CalibrationResult* R) {
  FitCheckOptions fo = options.fit_check;
  fo.num_threads = std::max(fo.num_threads, options.num_threads);
  FitCheck fc = checkFit(FittedModel::fromResult(*R, placements, observations), observations, fo);
  std::vector<char> leave(observations.size(), 0);
  std::vector<std::string> left;
  for (const auto& im : fc.images)
    if (im.outlier) {
      leave[im.observation] = 1;
      left.push_back(im.image_id);
    }
  if (!left.empty()) {
    std::vector<Observation> kept;
    std::vector<int> original;
    for (size_t i = 0; i < observations.size(); ++i)
      if (!leave[i]) {
        kept.push_back(observations[i]);
        original.push_back(static_cast<int>(i));
      }
    CalibrationResult again;
    try {
      again = calibrateChosen(cameras, placements, kept, options);
    } catch (const CalibrationError& e) {
      // Without them the data no longer suffice: keep the first solve, its check says why.
      again.errors.push_back(e.what());
    }
    if (again.usable()) {
      FitCheck fc2 = checkFit(FittedModel::fromResult(again, placements, kept), kept, fo);
      for (auto& im : fc2.images) im.observation = original[im.observation];
      for (auto& ir : again.images) ir.observation = original[ir.observation];
      for (auto& cr : again.corners) cr.observation = original[cr.observation];
      fc = fc2;
      fc.left_out = left;
      std::string names;
      for (const auto& n : left) names += (names.empty() ? "" : ", ") + n;
      again.warnings.insert(again.warnings.begin(),
                            std::to_string(left.size()) + " image(s) left out, each fitting far worse than the others "
                            "(a moved board, a bad detection or motion blur in that image alone): " + names);
      *R = again;
    }
  }
  lensAlternatives(cameras, placements, observations, options, *R, &fc);
  R->fit = fc;
  if (fc.passed()) return;
  for (const auto& f : fc.failures()) {
    if (options.accept_misfit)
      R->warnings.insert(R->warnings.begin(), "MISFIT (solver.accept_misfit: written all the same) " + f);
    else
      R->errors.push_back("the fit fails, so the result is not reported: " + f);
  }
}

}  // namespace

CalibrationResult calibrate(const std::vector<CameraSetup>& setups, const std::vector<PlacementSetup>& placements,
                            const std::vector<Observation>& observations, const SolveOptions& options) {
  // model: auto first (model_selection.cpp), then the solve with the chosen models.
  std::vector<ModelChoice> choices;
  std::vector<CameraSetup> chosen = setups;
  if (std::any_of(setups.begin(), setups.end(), [](const CameraSetup& c) { return c.choose_model; }))
    choices = chooseCameraModels(&chosen, placements, observations, options);
  CalibrationResult out = calibrateChosen(chosen, placements, observations, options);
  if (options.check_fit && out.usable()) checkAndRefit(chosen, placements, observations, options, &out);
  out.model_choices = choices;
  for (const auto& c : choices) out.observability_report.push_back(c.summary);
  return out;
}

namespace {

CalibrationResult calibrateChosen(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                                  const std::vector<Observation>& observations, const SolveOptions& options) {
  CalibrationResult r = calibrateOnce(cameras, placements, observations, options);
  if (!options.refit_folded_with_k3_fixed) return r;
  std::vector<CameraSetup> refit = cameras;
  std::vector<std::string> names;
  std::vector<int> held;
  std::vector<double> k3_sigma;
  for (size_t c = 0; c < cameras.size(); ++c) {
    const auto& f = cameras[c].fixed;
    // Only plumb_bob's k3 is held this way; a rational or fisheye fit that folds back stays an
    // error of the result (result_assembly.cpp).
    if (distortionModelOf(cameras[c].model) != DistortionModel::kPlumbBob) continue;
    if (r.cameras[c].distortion_monotonic || std::find(f.begin(), f.end(), "k3") != f.end()) continue;
    refit[c].fixed.push_back("k3");
    refit[c].initial.dist[4] = 0.0;
    // The data's own reach for k3: its free fit and that fit's 1-sigma, whichever is larger.
    double sigma = std::abs(r.cameras[c].intrinsics.dist[4]);
    for (const auto& e : r.cameras[c].intrinsic_parameters)
      if (e.name == cameras[c].name + ".k3" && std::isfinite(e.sigma)) sigma = std::max(sigma, e.sigma);
    held.push_back(static_cast<int>(c));
    k3_sigma.push_back(sigma);
    names.push_back(cameras[c].name + " (fitted k3 " + detail::fmt(r.cameras[c].intrinsics.dist[4], 4) + " folds back " +
                    detail::fmt(r.cameras[c].intrinsics.foldBackRadiusPixels(), 0) + " px from the principal point)");
  }
  if (names.empty()) return r;
  CalibrationResult r2 = calibrateOnce(refit, placements, observations, options);
  // The held k3 is not exact: its uncertainty (k3_sigma) is carried into every sigma, the
  // camera-to-camera ones and the projection grid included (a solve per held k3, at +1 sigma).
  const bool account = options.compute_covariance && r2.usable();
  for (size_t h = 0; h < held.size() && account; ++h) {
    std::vector<CameraSetup> shifted = refit;
    shifted[held[h]].initial.dist[4] = k3_sigma[h];
    SolveOptions quiet = options;
    quiet.progress = nullptr;
    const CalibrationResult r3 = calibrateOnce(shifted, placements, observations, quiet);
    if (!r3.usable()) continue;
    addHeldParameterEffect(r3, &r2, cameras[held[h]].name + ".k3", k3_sigma[h]);
    for (auto& e : r2.cameras[held[h]].intrinsic_parameters)
      if (e.name == cameras[held[h]].name + ".k3") e.sigma = k3_sigma[h];
  }
  if (account) detail::projectionUncertaintyWarnings(options, &r2);
  for (size_t h = 0; h < names.size(); ++h)
    r2.warnings.push_back(names[h] + ": the views do not constrain k3 at the image corners, so it was held at 0 (1-sigma " +
                          detail::fmt(k3_sigma[h], 4) + ", the data's own reach for it) and the camera solved again; "
                          "every sigma, the camera-to-camera ones and the projection uncertainty included, carries "
                          "the effect of that held k3. Views that bring the board into the image corners (the "
                          "coverage plan) let k3 be estimated; if they do and plumb_bob still folds back, the lens "
                          "needs model: rational_polynomial (or equidistant for a fisheye).");
  return r2;
}

}  // namespace

}  // namespace turntable_calibration
