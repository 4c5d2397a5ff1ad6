// The solve passes of calibrate(): Levenberg-Marquardt in Ceres (SPARSE_NORMAL_CHOLESKY) on the
// problem of problem.h,
//   1. the poses with the initial intrinsics held (15 iterations: a start for the intrinsics),
//   2. everything,
//   3. with a robust loss and outlier_sigmas: the corners beyond outlier_sigmas robust sigmas
//      removed, and solved again without the loss,
//   4. with printed-scale priors and no given corner noise: the priors weighted with the residual
//      spread of the solve, solved again until that spread settles (at most 3 times).
// Each pass's solution must be usable (summary.IsSolutionUsable()).
#include "calibration_internal.h"

#include "turntable_calibration_core/exceptions.h"

#include <ceres/iteration_callback.h>
#include <ceres/solver.h>

#include <algorithm>
#include <cmath>
#include <functional>

namespace turntable_calibration {
namespace detail {

namespace {

class ProgressCallback : public ceres::IterationCallback {
 public:
  explicit ProgressCallback(std::function<void(int, double)> f) : f_(std::move(f)) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (f_) f_(s.iteration, s.cost);
    return ceres::SOLVER_CONTINUE;
  }

 private:
  std::function<void(int, double)> f_;
};

ceres::Solver::Summary runSolver(ceres::Problem& problem, const SolveOptions& options, int max_iterations,
                                 bool report_progress) {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  if (!ceres::IsSparseLinearAlgebraLibraryTypeAvailable(so.sparse_linear_algebra_library_type))
    so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = max_iterations;
  so.num_threads = std::max(1, options.num_threads);
  so.function_tolerance = 1e-14;
  so.gradient_tolerance = 1e-14;
  so.parameter_tolerance = 1e-14;
  so.minimizer_progress_to_stdout = false;
  so.logging_type = ceres::SILENT;
  ProgressCallback cb(options.progress);
  if (report_progress && options.progress) so.callbacks.push_back(&cb);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  return summary;
}

}  // namespace

SolveOutcome solvePasses(ParameterValues& P, const std::vector<CameraSetup>& cameras,
                         const std::vector<PlacementSetup>& placements,
                         const std::vector<Observation>& observations, const BoardUnits& units,
                         const SolveOptions& options) {
  SolveOutcome S;
  size_t total_corners = 0;
  for (const auto& o : observations) total_corners += o.corners.size();
  std::vector<char>& use = S.use;
  use.assign(total_corners, 1);
  {
    // Observations with fewer than 4 corners take no part.
    size_t f = 0;
    for (const auto& o : observations) {
      for (size_t k = 0; k < o.corners.size(); ++k, ++f) use[f] = o.corners.size() >= 4;
    }
  }
  const bool robust = options.robust_loss != "none";
  ProblemOptions po;
  po.robust = robust;
  if (options.covariance_sigma_px > 0) po.scale_sigma_ref_px = options.covariance_sigma_px;
  // The covariance's angle-noise term (covariance.h, AngleNoise) needs the angle derivatives.
  po.angle_sensitivity = std::any_of(observations.begin(), observations.end(),
                                     [](const Observation& o) { return o.outer_sigma > 0 || o.inner_sigma > 0; });
  {
    ProblemOptions first = po;
    first.intrinsics_constant = true;
    first.angle_sensitivity = false;
    auto B0 = buildProblem(P, cameras, placements, observations, units, use, options, first);
    runSolver(*B0.problem, options, 15, false);
  }
  S.problem = buildProblem(P, cameras, placements, observations, units, use, options, po);
  auto& B = S.problem;
  ceres::Solver::Summary& summary = S.summary;
  summary = runSolver(*B.problem, options, options.max_iterations, true);
  if (!summary.IsSolutionUsable())
    throw SolverFailure("the joint solve did not reach a usable solution: " + summary.message);
  S.iterations = static_cast<int>(summary.iterations.size());

  // ---- Outliers: corners far beyond the robust spread are dropped and the problem solved again.
  auto cornerResiduals = [&](std::vector<Eigen::Vector2d>* res) {
    res->assign(total_corners, Eigen::Vector2d::Zero());
    size_t f = 0;
    for (size_t i = 0; i < observations.size(); ++i) {
      const auto& o = observations[i];
      CameraIntrinsics Ki = cameras[o.camera].initial;
      fromParameters(cameras[o.camera].model, P.intrinsics[o.camera].data(), &Ki);
      const Eigen::Isometry3d T_P_C = fromPose6(P.T_P_C[o.camera]), T_B_W = fromPose6(P.T_B_W[units.of_observation[i]]);
      const TurntableErrorModel tt = TurntableErrorModel::fromArray(P.turntable.data());
      const BoardSpec& board = placements[o.placement].board;
      if (!timeModelled(cameras[o.camera], options)) {
        const auto proj = projectBoardCorners(Ki, T_P_C, T_B_W, tt, o.outer, o.inner, board, o.corner_ids);
        for (size_t k = 0; k < o.corners.size(); ++k, ++f) (*res)[f] = proj[k] - o.corners[k];
        continue;
      }
      // Each corner at the angles of its exposure (the camera's clock offset, its row's delay).
      const auto& time = P.time.at(o.camera);
      for (size_t k = 0; k < o.corners.size(); ++k, ++f) {
        const Eigen::Vector2d a = exposureAngles(o, o.corners[k].y(), time[0], time[1]);
        (*res)[f] = projectBoardCorners(Ki, T_P_C, T_B_W, tt, a[0], a[1], board, {o.corner_ids[k]})[0] - o.corners[k];
      }
    }
  };
  std::vector<Eigen::Vector2d>& res = S.res;
  cornerResiduals(&res);
  std::vector<char>& outlier = S.outlier;
  outlier.assign(total_corners, 0);
  if (robust && options.outlier_sigmas > 0) {
    std::vector<double> absr;
    for (size_t f = 0; f < total_corners; ++f)
      if (use[f]) { absr.push_back(std::abs(res[f].x())); absr.push_back(std::abs(res[f].y())); }
    std::nth_element(absr.begin(), absr.begin() + absr.size() / 2, absr.end());
    const double sigma_robust = 1.4826 * absr[absr.size() / 2];
    const double thr = options.outlier_sigmas * std::max(sigma_robust, 1e-6) * std::sqrt(2.0);
    for (size_t f = 0; f < total_corners; ++f)
      if (use[f] && res[f].norm() > thr) { outlier[f] = 1; use[f] = 0; ++S.num_outliers; }
    if (S.num_outliers > 0) {
      po.robust = false;
      B = buildProblem(P, cameras, placements, observations, units, use, options, po);
      summary = runSolver(*B.problem, options, options.max_iterations, true);
      if (!summary.IsSolutionUsable())
        throw SolverFailure("the solve without the outliers did not reach a usable solution: " + summary.message);
      S.iterations += static_cast<int>(summary.iterations.size());
      cornerResiduals(&res);
    }
  }
  // ---- Printed-scale priors are weighted with the corner noise (ScalePrior). When it is not
  // given, the residual spread of the solve is used, and the problem solved again with it.
  const bool any_scale = std::any_of(placements.begin(), placements.end(), scaleEstimated);
  if (any_scale && !(options.covariance_sigma_px > 0)) {
    for (int pass = 0; pass < 3; ++pass) {
      double s2 = 0.0;
      int n = 0;
      for (size_t f = 0; f < total_corners; ++f)
        if (use[f]) { s2 += res[f].squaredNorm(); n += 2; }
      const double sigma = std::max(1e-6, std::sqrt(s2 / std::max(1, n)));
      if (std::abs(sigma / po.scale_sigma_ref_px - 1.0) < 0.05) break;
      po.scale_sigma_ref_px = sigma;
      B = buildProblem(P, cameras, placements, observations, units, use, options, po);
      summary = runSolver(*B.problem, options, options.max_iterations, true);
      if (!summary.IsSolutionUsable())
        throw SolverFailure("the solve with the board scale priors did not reach a usable solution: " + summary.message);
      S.iterations += static_cast<int>(summary.iterations.size());
      cornerResiduals(&res);
    }
  }
  return S;
}

}  // namespace detail
}  // namespace turntable_calibration
