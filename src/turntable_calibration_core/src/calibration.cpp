// The joint turntable calibration (calibration.h): the public entry points. The solve is split
// into its parts, one file each, around the parameter layout (parameter_layout.h); see
// calibration_internal.h for the list.
#include "turntable_calibration_core/calibration.h"

#include "calibration_internal.h"

#include <algorithm>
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

  // Covariance (ceres::Covariance), scaled by the given corner noise or the a-posteriori
  // residual variance.
  R.sigma0_px = std::sqrt(2.0 * O.cost / std::max(1, nres - R.rank));
  Eigen::MatrixXd cov_all;  // over the ambient parameters of the free blocks
  bool have_cov = false;
  if (options.compute_covariance) {
    const double s = options.covariance_sigma_px > 0 ? options.covariance_sigma_px : R.sigma0_px;
    have_cov = ambientCovariance(*B.problem, B.free_blocks, O.deficiency, s, options.num_threads, &cov_all);
    if (!have_cov) R.warnings.push_back("the covariance could not be computed (the problem is too close to singular)");
  }
  R.covariance_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_cov).count();

  assembleResult(P, B, S.use, cov_all, have_cov, cameras, placements, observations, options, &R);
  // What each placement constrains, and what the boards' printed scale costs.
  observabilityReport(R, P, B, O.N, cameras, placements, observations, options, O.deficiency);
  assembleResiduals(S, observations, &R);
  return R;
}

}  // namespace

CalibrationResult calibrate(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                            const std::vector<Observation>& observations, const SolveOptions& options) {
  CalibrationResult r = calibrateOnce(cameras, placements, observations, options);
  if (!options.refit_folded_with_k3_fixed) return r;
  std::vector<CameraSetup> refit = cameras;
  std::vector<std::string> names;
  for (size_t c = 0; c < cameras.size(); ++c) {
    const auto& f = cameras[c].fixed;
    if (r.cameras[c].distortion_monotonic || std::find(f.begin(), f.end(), "k3") != f.end()) continue;
    refit[c].fixed.push_back("k3");
    refit[c].initial.dist[4] = 0.0;
    names.push_back(cameras[c].name + " (fitted k3 " + detail::fmt(r.cameras[c].intrinsics.dist[4], 4) + " folds back " +
                    detail::fmt(r.cameras[c].intrinsics.foldBackRadiusPixels(), 0) + " px from the principal point)");
  }
  if (names.empty()) return r;
  CalibrationResult r2 = calibrateOnce(refit, placements, observations, options);
  for (const auto& n : names)
    r2.warnings.push_back(n + ": the views do not constrain k3 at the image corners, so it was held at 0 and the "
                          "camera solved again; the sigmas do not include the error this may cause beyond the "
                          "observed region. Views that bring the board into the image corners (the coverage plan) "
                          "let k3 be estimated.");
  return r2;
}

}  // namespace turntable_calibration
