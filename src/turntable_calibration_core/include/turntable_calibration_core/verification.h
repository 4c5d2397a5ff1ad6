// Re-verification of a stored calibration (issue 17): has any camera moved since the calibration,
// by how much, and is the change larger than the noise explains?
//
// The stored model (every camera's intrinsics and pose on the platform, the turntable's error
// model) is HELD; only the board pose(s) of the verification data are estimated (the board may
// have been moved since the calibration). Per camera n the alternative "camera n moved" frees a
// small change of its pose,
//
//     T_platform_camera_now = T_platform_camera_stored · Exp(δ),   δ = (ω, v)
//     R_now = R_stored · Exp(ω)  (ω: rotation vector in the camera's own frame, rad),
//     t_now = t_stored + R_stored · v   (v: shift along the camera's own axes, m),
//
// estimated with the board pose(s) by Gauss-Newton (Ceres) on the reprojection residuals
// (the core's problem, problem.h, with the stored values held). The test statistic is the
// chi-square of the estimated change against its covariance,
//
//     T_n = δᵀ Σ_δ⁻¹ δ,  Σ_δ = σ² [N⁻¹]_δδ  (N = JᵀJ, the board pose(s) marginalised),
//
// which under "unchanged" follows χ²(6) for Gaussian corner noise σ; "changed" when T_n exceeds
// the (1 − false_alarm_rate) quantile of χ²(6). σ is the larger of the reference corner noise
// (the calibration's sigma0, or a configured value) and the verification's own a-posteriori
// noise (residuals with every camera's pose free), so noisier verification data do not raise
// false alarms. When the observations carry their paired angles' sigmas (Observation::outer_sigma,
// angle_group), Σ_δ also holds the angles' share, σ² N⁻¹ + N⁻¹ G N⁻¹ (covariance.h AngleNoise,
// as in the calibration's covariance), and the a-posteriori noise is the corners' alone (the
// angles' expected share of the residuals taken out). A camera found changed would bias the shared board pose and with it the other
// cameras' tests: step by step, the most significant camera above the threshold is taken as
// changed and keeps its pose free while the others are tested again.
//
// When the data allow (the extended problem is of full rank), the change of the focal length(s)
// and principal point is estimated too, with the pose change, and reported with its sigma; the
// verdict stays the pose-change test (6 degrees of freedom: the most sensitive to a knock).
//
// The stored model is not exact: its errors e (covariance Σ, the calibration's) show like a
// change. Linearised, the estimate x̂ = (board pose(s), camera pose) of a hypothesis with the
// held parameters p off by e_p is off by −A e_p, A = N_xx⁻¹ N_xp (N the normal matrix of the
// verification data over x and p), and δ is measured from the stored pose, itself off by e_c:
//
//     Σ_δ = σ² [N_xx⁻¹]_δδ + Cov(e_c + [A e_p]_δ)   (from Σ, with every correlation)
//
// (a "consider" covariance: the calibration's uncertainty of this camera's pose and intrinsics,
// of the other cameras' through the shared board pose, and of the turntable model; errors the
// board pose absorbs, common to all cameras, cancel through their correlations). The change of the intrinsics is given the same term. The MDC below and the
// plan's predicted MDC are of this Σ_δ: a loosely calibrated model cannot be verified finely.
//
// The minimum detectable change (MDC) of a covariance Σ_δ: the smallest pure rotation (any
// axis) and the smallest pure shift (any direction) that the test flags with probability
// `detection_probability`: λ* the non-centrality at which a non-central χ²(6, λ*) exceeds the
// threshold with that probability, MDC_rot = sqrt(λ* / λ_min(I_ωω)), MDC_trans =
// sqrt(λ* / λ_min(I_vv)) with I = Σ_δ⁻¹. The same covariance, from a planned grid's exact
// corners (with the angle sigmas they will be paired with: their term as in the test), predicts
// the MDC of a verification plan (predictVerification).
#pragma once

#include "turntable_calibration_core/calibration.h"
#include "turntable_calibration_core/fit_check.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <limits>
#include <string>
#include <vector>

namespace turntable_calibration {

/// The stored calibration that is verified: cameras (name, model, intrinsics in `initial`,
/// T_platform_camera) and the turntable's error model. CameraSetup::fixed and pose flags are
/// ignored: everything stored is held.
struct StoredCalibration {
  std::vector<CameraSetup> cameras;
  TurntableErrorModel turntable;
  // The calibration's a-posteriori corner noise (px per coordinate), 0 = unknown: the one its
  // covariance counts (CalibrationResult::covariance_sigma_px: sigma0 less the paired angles'
  // share, which the angles' own term counts; calibration.yaml's key of that name, else sigma0_px).
  double sigma0_px = 0.0;
  // The calibration's own uncertainty: the joint covariance of its camera and turntable
  // parameters (CalibrationResult::model_covariance, calibration.yaml's `model_covariance`), by
  // name. A held parameter without an entry counts as exact; both empty: the whole stored model
  // is taken as exact (a warning says so).
  std::vector<std::string> covariance_parameters;
  Eigen::MatrixXd covariance;

  bool hasCovariance() const { return !covariance_parameters.empty(); }
};

struct VerificationOptions {
  double false_alarm_rate = 0.01;      // probability of "changed" for an unchanged camera
  double detection_probability = 0.95; // of the minimum detectable change
  // Reference corner noise (px); 0 = StoredCalibration::sigma0_px; both 0 = the verification's
  // own a-posteriori noise.
  double corner_sigma_px = 0.0;
  bool estimate_intrinsics_change = true;  // focal length(s) and principal point, when the data allow
  int min_images_per_camera = 2;
  int max_iterations = 100;
  double null_space_tolerance = 1e-10;
};

/// One change estimate with its 1-sigma.
struct ChangeEstimate {
  std::string name;  // e.g. "fx"
  std::string unit;  // "px"
  double value = 0.0;
  double sigma = std::numeric_limits<double>::quiet_NaN();
};

struct CameraVerification {
  std::string name;
  bool verified = false;      // false: no verdict (too few images; `note` says why)
  bool changed = false;
  double statistic = std::numeric_limits<double>::quiet_NaN();  // T_n
  double threshold = std::numeric_limits<double>::quiet_NaN();  // χ²(6) quantile
  int dof = 6;
  double p_value = std::numeric_limits<double>::quiet_NaN();
  // δ = (ω [rad], v [m]) as above, and its covariance (6x6).
  Eigen::Matrix<double, 6, 1> pose_change = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 6> pose_change_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  double rotation_change = 0.0, rotation_change_sigma = std::numeric_limits<double>::quiet_NaN();        // rad
  double translation_change = 0.0, translation_change_sigma = std::numeric_limits<double>::quiet_NaN();  // m
  // Minimum detectable change with these data (pure rotation, rad; pure shift, m).
  double mdc_rotation = std::numeric_limits<double>::quiet_NaN();
  double mdc_translation = std::numeric_limits<double>::quiet_NaN();
  bool intrinsics_estimated = false;
  std::vector<ChangeEstimate> intrinsics_change;  // fx, fy (or f), cx, cy
  int num_images = 0, num_corners = 0;
  double rms_px = 0.0;  // residual RMS with the stored model held (board pose(s) estimated)
  std::string note;     // why no verdict, or what the intrinsics estimate could not do
};

struct VerificationResult {
  std::vector<CameraVerification> cameras;  // the stored calibration's order
  std::vector<Eigen::Isometry3d> T_base_board;  // per placement of the data (identity if unseen)
  double false_alarm_rate = 0.01;
  double sigma_reference_px = 0.0;  // the reference noise (0: none)
  double sigma_posterior_px = 0.0;  // the verification's own a-posteriori noise
  double sigma_used_px = 0.0;       // the σ of the test
  int num_rounds = 0;               // steps of the test (one camera found changed per step)
  // The goodness-of-fit check (fit_check.h) of the final hypothesis (the stored model, the changed
  // cameras' poses free): a camera whose data do not fit even so gets no verdict (note says why)
  // unless it was found changed.
  FitCheck fit;
  std::vector<std::string> warnings;

  bool anyChanged() const;
  const CameraVerification* camera(const std::string& name) const;
};

/// The (1 − false_alarm_rate) quantile of χ²(dof). Throws InvalidInput outside (0, 1).
double chiSquareThreshold(int dof, double false_alarm_rate);

/// The minimum detectable pure rotation (rad) and pure shift (m) of a pose-change covariance
/// (see above). NaN when the covariance is not positive definite.
void minimumDetectableChange(const Eigen::Matrix<double, 6, 6>& covariance, double false_alarm_rate,
                             double detection_probability, double* rotation, double* translation);

/// Verifies the stored calibration with new observations (camera index into stored.cameras,
/// placement index into `placements`). Throws InvalidInput (NaN angles or corners, corner ids
/// off the board, indices out of range, no observations) and InsufficientData (no camera with
/// enough images). A camera with too few images gets no verdict (verified = false, note says so).
VerificationResult verifyCalibration(const StoredCalibration& stored, const std::vector<PlacementSetup>& placements,
                                     const std::vector<Observation>& observations,
                                     const VerificationOptions& options = VerificationOptions());

/// The pose-change covariance and MDC a verification with these (exact, planned) observations
/// would have at corner noise `corner_sigma_px`, per camera of `stored` (the board pose(s) as
/// given, marginalised). Cameras without observations get NaN.
struct VerificationPrediction {
  std::vector<std::string> cameras;
  std::vector<Eigen::Matrix<double, 6, 6>> covariance;
  std::vector<double> mdc_rotation, mdc_translation;  // rad, m
  std::vector<int> num_images;
};
VerificationPrediction predictVerification(const StoredCalibration& stored,
                                           const std::vector<PlacementSetup>& placements,
                                           const std::vector<Eigen::Isometry3d>& T_base_board,
                                           const std::vector<Observation>& exact_observations,
                                           double corner_sigma_px,
                                           const VerificationOptions& options = VerificationOptions());

/// Checks that verification data belong to the stored calibration: the same camera names in any
/// order (`data_cameras` may be a subset only when `allow_subset`), the same image sizes, the same
/// board(s). Throws InvalidInput naming what differs and where; `calibration_source` names the file.
/// `calibrated_boards` empty: the boards are not checked. Returns, per data camera, its index in
/// stored.cameras (to renumber Observation::camera).
std::vector<int> checkVerificationInput(const StoredCalibration& stored, const std::vector<BoardSpec>& calibrated_boards,
                            const std::vector<CameraSetup>& data_cameras,
                            const std::vector<PlacementSetup>& data_placements,
                            const std::string& calibration_source);

}  // namespace turntable_calibration
