// The parts of calibrate() (calibration.cpp), one file each; private to the core library.
//
//   validation.cpp        input validation (typed exceptions naming what and where)
//   initialisation.cpp    initial intrinsics (cv::calibrateCamera) and board poses (cv::solvePnP)
//   hand_eye.cpp          initial camera mounts and board poses (robot-world hand-eye)
//   parameter_layout.cpp  blocks, named columns, free sets (public: parameter_layout.h)
//   problem.cpp           the Ceres problem (public: problem.h)
//   solve_passes.cpp      poses first, everything, without outliers, with the scale priors
//   observability.cpp     rank of the scaled normal matrix, what each placement brings
//   covariance.cpp        JᵀJ, scaled-eigen inverses, the ambient covariance (public: covariance.h)
//   result_assembly.cpp   the CalibrationResult: estimates, sigmas, residuals
#pragma once

#include "turntable_calibration_core/calibration.h"
#include "turntable_calibration_core/covariance.h"
#include "turntable_calibration_core/parameter_layout.h"
#include "turntable_calibration_core/problem.h"

#include <ceres/solver.h>

#include <Eigen/Core>

#include <string>
#include <vector>

namespace turntable_calibration {
namespace detail {

/// The warnings (replacing earlier ones) that name where a camera's projection uncertainty
/// exceeds options.projection_uncertainty_limit_px (result_assembly.cpp).
void projectionUncertaintyWarnings(const SolveOptions& options, CalibrationResult* R);

/// The board pose an observation of `camera` on `placement` is seen with in a result: its
/// placement's shared pose (or, per camera, its own); null when the result has none.
const PlacementResult* boardPoseOf(const CalibrationResult& r, const PlacementSetup& placement, int camera);

/// Sets a camera to the candidate lens model `kind` as model: auto tries it: nothing held but the
/// rational model's k5, k6, and a start in another model's coefficients reset to zero distortion
/// (model_selection.cpp; also the fit check's other-lens hypothesis).
void setCandidateModel(CameraSetup* camera, CameraModelKind kind);

/// v in fixed notation with `prec` decimals.
std::string fmt(double v, int prec = 3);

// ---------------------------------------------------------------- validation.cpp
/// Throws InvalidInput / BoardSizeError / InsufficientData on input calibrate() cannot use.
void validateInput(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                   const std::vector<Observation>& observations, const SolveOptions& options);
/// The usable observations (at least 4 corners) of each camera; throws InsufficientData when a
/// camera has fewer than options.min_images_per_camera.
std::vector<std::vector<int>> usableObservations(const std::vector<CameraSetup>& cameras,
                                                 const std::vector<Observation>& observations,
                                                 const SolveOptions& options);

// ------------------------------------------------------------ initialisation.cpp
/// Initial intrinsics of every camera (the setup's, or cv::calibrateCamera on its views) into
/// P.intrinsics; returns them. Parameters held fixed keep exactly the setup's values.
std::vector<CameraIntrinsics> initialIntrinsics(const std::vector<CameraSetup>& cameras,
                                                const std::vector<PlacementSetup>& placements,
                                                const std::vector<Observation>& observations,
                                                const std::vector<std::vector<int>>& obs_of_cam,
                                                const SolveOptions& options, ParameterValues* P);

// ------------------------------------------------------------------ hand_eye.cpp
/// Initial T_P_C of every camera and T_B_W of every board unit into P: PnP board poses, then
/// robot-world hand-eye on the best-seen (camera, unit) pair, propagated through the
/// camera / unit graph.
void initialPoses(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                  const std::vector<Observation>& observations, const std::vector<std::vector<int>>& obs_of_cam,
                  const BoardUnits& units, const std::vector<CameraIntrinsics>& K, ParameterValues* P);

// -------------------------------------------------------------- solve_passes.cpp
struct SolveOutcome {
  BuiltProblem problem;                 // the last problem solved (free blocks at the solution)
  std::vector<char> use;                // per corner: takes part in the final solve
  std::vector<char> outlier;            // per corner: removed as an outlier
  std::vector<Eigen::Vector2d> res;     // per corner: projected − observed at the solution, px
  ceres::Solver::Summary summary;       // of the last pass
  int iterations = 0;                   // over every pass after the first
  int num_outliers = 0;
};
/// The solve passes: poses with the initial intrinsics held, then everything; without the
/// outliers (robust loss and outlier_sigmas); again with the printed-scale priors weighted by the
/// residual spread. Throws SolverFailure when a pass has no usable solution.
SolveOutcome solvePasses(ParameterValues& P, const std::vector<CameraSetup>& cameras,
                         const std::vector<PlacementSetup>& placements,
                         const std::vector<Observation>& observations, const BoardUnits& units,
                         const SolveOptions& options);

// ------------------------------------------------------------- observability.cpp
struct Observability {
  Eigen::MatrixXd N;  // normal matrix in the layout's columns
  double cost = 0.0;  // of the final problem
  int deficiency = 0;
  AngleNoise angles;  // the paired angles' uncertainty (covariance.h); empty when none is given
  Eigen::MatrixXd G;  // angles.term(): the covariance is sigma² N⁻¹ + N⁻¹ G N⁻¹ (empty: none)
};
/// The scaled normal matrix's null space: R.num_parameters, R.rank, R.unobservable and the
/// warnings in words (also in terms of the grid).
Observability analyseObservability(BuiltProblem& B, const std::vector<CameraSetup>& cameras,
                                   const std::vector<Observation>& observations,
                                   const std::vector<std::vector<int>>& obs_of_cam, const SolveOptions& options,
                                   CalibrationResult* R);
/// a + b of covariance terms (G of marginalCovariance / ambientCovariance), an empty matrix being
/// none; and the sum of a list of them.
Eigen::MatrixXd addTerms(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);
Eigen::MatrixXd sumTerms(const std::vector<Eigen::MatrixXd>& terms);
/// The images' correlated errors (SolveOptions::image_variance_inflation, fit_check.h test 5) as a
/// term of the covariance: per placement σ² Σ_c (f_c − 1) N_cp, N_cp the normal matrix of camera
/// c's residual blocks of placement p, so that σ² N⁻¹ + N⁻¹ (G + Σ_p H_p) N⁻¹ counts each camera's
/// images f_c times. Empty when no camera is inflated.
std::vector<Eigen::MatrixXd> imageInflationTerms(BuiltProblem& B, const std::vector<Observation>& observations,
                                                 const SolveOptions& options, double sigma, int num_placements);
/// PlacementResult's c2c sigmas and summary, R.observability_report, and the warning when the
/// boards' printed scale dominates. `inflation`: imageInflationTerms (empty: none).
void observabilityReport(CalibrationResult& R, const ParameterValues& P, BuiltProblem& B, const Eigen::MatrixXd& N,
                         const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                         const std::vector<Observation>& observations, const SolveOptions& options, int deficiency,
                         const AngleNoise& angles = AngleNoise(),
                         const std::vector<Eigen::MatrixXd>& inflation = {});

// ----------------------------------------------------------- result_assembly.cpp
/// Cameras, placements, turntable and camera-to-camera transforms with their sigmas from the
/// ambient covariance `cov_all` (when `have_cov`), then the residuals per corner and image.
void assembleResult(const ParameterValues& P, const BuiltProblem& B, const std::vector<char>& use,
                    const Eigen::MatrixXd& cov_all, bool have_cov,
                    const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                    const std::vector<Observation>& observations, const SolveOptions& options, CalibrationResult* R);
void assembleResiduals(const SolveOutcome& S, const std::vector<Observation>& observations, CalibrationResult* R);

}  // namespace detail
}  // namespace turntable_calibration
