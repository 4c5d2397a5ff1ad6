// The joint turntable calibration: every camera's intrinsics and camera-to-platform transform,
// every board placement's pose in the turntable base, and the turntable's error model, in one
// Ceres problem (DESIGN.md §2).
#pragma once

#include "turntable_calibration_core/board.h"
#include "turntable_calibration_core/camera_model.h"
#include "turntable_calibration_core/fit_check.h"
#include "turntable_calibration_core/kinematics.h"
#include "turntable_calibration_core/projection_uncertainty.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace turntable_calibration {

/// One image's detected corners with the settled encoder angles at its exposure.
struct Observation {
  std::string image_id;                  // label: file name or "cam0@1234.567"
  double stamp = 0.0;                    // seconds
  int camera = 0;                        // index into the camera setups
  int placement = 0;                     // index into the board placements
  double outer = 0.0, inner = 0.0;       // encoder angles, rad
  std::vector<Eigen::Vector2d> corners;  // pixels
  std::vector<int> corner_ids;           // board corner ids (board.h), same length
  // 1-sigma of each corner per coordinate (px), same length, from the detector (detection.h's
  // corner_sigmas); empty = all corners alike. The solve weights each corner's residual by
  // sigma_ref / sigma (sigma_ref: the median over the solve), so sharp and blurred views count
  // as they deserve while residuals, sigma0 and every reported sigma stay in pixels.
  std::vector<double> corner_sigmas;
  // 1-sigma of the error of `outer` / `inner` against the true angles at the exposure (rad; 0 =
  // exact): the solve takes the angles as given, and the covariance adds what an error of this
  // size does to every estimate (covariance.h, AngleNoise). Images of one `angle_group` (>= 0:
  // the cameras exposed at one standstill, paired with the same encoder samples) share one error;
  // -1: this image's error is its own.
  double outer_sigma = 0.0, inner_sigma = 0.0;
  int angle_group = -1;
  // Paired during a sweep (exposure_interpolation.h): the joint-state samples the fit took the
  // angles from, their stamps (turntable clock, s; a sample is known by its stamp) and the fit's
  // weights (same length), and the encoder noise of one sample (rad, 1-sigma). The angles' error is
  // then the weighted sum of those samples' noises: images whose fits share samples (consecutive
  // images of a sweep, the cameras exposed at one moment) have correlated errors, and the
  // covariance counts each sample's noise once, through every image that used it (covariance.h
  // AngleNoise); what outer_sigma / inner_sigma hold beyond angle_sample_sigma · |w| (the encoders'
  // accuracy, a curvature) stays this image's own. Empty: as above.
  std::vector<double> angle_sample_stamps, angle_sample_weights;
  double angle_sample_sigma = 0.0;
  // rad/s: the angular velocities of the two axes at the moment `outer` / `inner` are of (the
  // exposure's midpoint, when the pairing interpolated them during a sweep: pairing.mode moving,
  // exposure_interpolation.h); 0 for an image paired at a standstill. What an error dt of the
  // image's time does to its angles: (outer_rate, inner_rate) · dt.
  double outer_rate = 0.0, inner_rate = 0.0;
};

struct CameraSetup {
  std::string name;                       // e.g. "cam0"
  CameraModelKind model = CameraModelKind::kPlumbBob;
  // model: auto — calibrate() first chooses the model among kCandidateModels by held-out
  // reprojection error (chooseCameraModels); `model` is then the chosen one.
  bool choose_model = false;
  CameraIntrinsics initial;               // width/height required; fx = 0: initialise from data
  std::vector<std::string> fixed;         // model parameter names held at their initial value
  // A known camera pose on the platform (e.g. identity for an intrinsic-only calibration with a
  // still camera): used as the initial value, and held fixed when pose_fixed is set.
  bool has_initial_pose = false;
  bool pose_fixed = false;
  Eigen::Isometry3d T_platform_camera = Eigen::Isometry3d::Identity();
  // Time: the camera's clock offset δ (camera clock minus turntable clock, s) and its rolling
  // shutter's line delay ℓ (µs per image row: row v starts its exposure v·ℓ after row 0). A corner
  // observed at row v was exposed at the angles θ_paired + rate·(v·ℓ − δ) (Observation::outer_rate,
  // inner_rate; exposureAngles). Given values, held; with SolveOptions::estimate_time_offset /
  // estimate_rolling_shutter the start of their estimate (0: none; the clock monitor's measured
  // offset when at hand).
  double time_offset_s = 0.0;
  double rolling_shutter_line_delay_us = 0.0;
};

struct PlacementSetup {
  std::string name = "board0";
  BoardSpec board;
  // Relative 1-sigma of the board's printed scale (e.g. 1e-4: 5 µm on a 50 mm square). 0 = the
  // square size is exact. When > 0 the relative scale error e of this board is estimated with
  // this prior (square size = board.square_size · (1 + e)), and the result says how much of the
  // camera-to-camera uncertainty it makes up.
  double square_size_sigma = 0.0;
};

struct SolveOptions {
  // One board pose per placement shared by every camera (default), or one per camera and
  // placement as in the paper.
  bool shared_board_pose = true;
  // Turntable error model parts (kinematics.h); the first two are on by default.
  bool estimate_non_orthogonality = true;
  bool estimate_axis_offset = true;
  bool estimate_outer_scale = false;
  bool estimate_inner_scale = false;
  // Each camera's clock offset δ and rolling-shutter line delay ℓ (CameraSetup) estimated in the
  // joint solve, through the angular rates of its images (images paired during a sweep). A camera
  // whose images were all taken at a standstill (rates ~0) keeps its given value: a warning says
  // that its δ / ℓ cannot be told from its images. Off: the given values are held.
  bool estimate_time_offset = false;
  bool estimate_rolling_shutter = false;
  // Initial intrinsics: cv::calibrateCamera on each camera's views, started from the setup's
  // (data-sheet) intrinsics; if it fails or lands far from them, the setup's values are used.
  // A setup with fx = 0 always goes through cv::calibrateCamera.
  bool init_with_calibrate_camera = true;
  // Robust loss against bad corners: "none", "huber", "cauchy"; scale in pixels.
  std::string robust_loss = "none";
  double robust_scale_px = 1.0;
  // After a robust solve, corners whose residual exceeds this many robust sigmas are listed as
  // outliers, removed, and the problem is solved again without the loss (0 = keep them all).
  double outlier_sigmas = 0.0;
  int max_iterations = 200;
  int num_threads = 1;
  int min_images_per_camera = 3;
  // Relative eigenvalue of the scaled normal matrix below which a direction counts as not
  // constrained by the data.
  double null_space_tolerance = 1e-10;
  bool compute_covariance = true;
  // Corner noise (px, per coordinate) the covariance is scaled with; 0 = the a-posteriori
  // residual spread (sigma0). Set it to predict the uncertainty of a planned grid from exact,
  // noise-free synthetic corners.
  double covariance_sigma_px = 0.0;
  // A fitted distortion that folds back inside the image is never reported. When this is set,
  // the cameras concerned are solved again with k3 held at 0 (a warning says so and why);
  // otherwise the result carries an error and is not usable.
  bool refit_folded_with_k3_fixed = true;
  // Projection uncertainty (projection_uncertainty.h) on a grid of u x v pixels over each image,
  // of points at this range (0 = the boards' mean distance from the camera); a warning names the
  // parts of the image where it exceeds the limit (0 = no warning).
  double projection_uncertainty_distance_m = 0.0;
  double projection_uncertainty_limit_px = 0.1;
  int projection_uncertainty_grid_u = 16;
  int projection_uncertainty_grid_v = 9;
  // The goodness-of-fit check after the solve (fit_check.h): single outlier images are left out
  // and the problem solved again; a camera whose fit fails makes the result unusable (errors), or,
  // with accept_misfit, a result whose warnings name the misfit first.
  bool check_fit = true;
  bool accept_misfit = false;
  FitCheckOptions fit_check;
  // Per camera (setup order; empty or 1: none) the factor its images' share of the covariance is
  // inflated by: images whose errors are correlated (fit_check.h, test 5) carry the information
  // of num_images / it independent ones. calibrate() sets it from the fit check and solves again;
  // the estimate is unchanged, every sigma of the camera (its intrinsics, mount, camera-to-camera)
  // carries it: sigma² N⁻¹ (Σ_c f_c N_c) N⁻¹ with N_c the camera's share of the normal matrix.
  std::vector<double> image_variance_inflation;
  // Called after each Levenberg-Marquardt iteration with (iteration, cost); may be empty.
  std::function<void(int, double)> progress;
};

/// One estimated scalar with its 1-sigma. Unobservable parameters carry no number.
struct ParameterEstimate {
  std::string name;          // e.g. "cam0.fx", "cam1.T_platform_camera.tz"
  std::string description;   // in words
  std::string unit;          // "px", "m", "rad", ""
  double value = 0.0;
  double sigma = std::numeric_limits<double>::quiet_NaN();  // NaN when fixed or unobservable
  bool fixed = false;
  bool observable = true;
};

struct CameraResult {
  std::string name;
  CameraModelKind model = CameraModelKind::kPlumbBob;
  CameraIntrinsics intrinsics;
  Eigen::Isometry3d T_platform_camera = Eigen::Isometry3d::Identity();
  std::vector<ParameterEstimate> intrinsic_parameters;  // model order
  std::vector<ParameterEstimate> pose_parameters;        // rx ry rz (angle-axis) tx ty tz
  Eigen::MatrixXd intrinsics_covariance;                 // model order
  Eigen::Matrix<double, 6, 6> pose_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  // The camera's clock offset δ ("camN.time_offset", s) and rolling-shutter line delay ℓ
  // ("camN.rolling_shutter_line_delay", us per row): estimated (fixed false, with their 1-sigma)
  // or given (fixed, CameraSetup's values).
  ParameterEstimate time_offset, line_delay;
  int num_images = 0;
  int num_corners = 0;
  double rms_px = 0.0;
  bool distortion_monotonic = true;  // over the image it was fitted on
  ProjectionUncertainty projection_uncertainty;  // empty without a covariance
};

struct PlacementResult {
  std::string name;
  BoardSpec board;
  std::vector<int> cameras;               // cameras that saw it (shared mode: all of them)
  int camera = -1;                        // per-camera mode: the camera this pose belongs to
  Eigen::Isometry3d T_base_board = Eigen::Isometry3d::Identity();
  std::vector<ParameterEstimate> pose_parameters;
  int num_images = 0;
  int num_corners = 0;
  // The relative error e of the printed square size (fixed at 0 unless square_size_sigma > 0) and
  // the square size it gives, board.square_size · (1 + e).
  ParameterEstimate scale_error;
  double square_size = 0.0;
  // What this placement constrains (shared board pose, problem of full rank, covariance
  // computed): the camera-to-camera 1-sigma of each camera_to_camera pair (same order), with
  // every placement and with this one left out (root-sum-square of the three components; rad
  // and m; +inf when the others leave the transform undetermined).
  std::vector<double> c2c_rotation_sigma, c2c_translation_sigma;
  std::vector<double> c2c_rotation_sigma_without, c2c_translation_sigma_without;
  std::string summary;  // the same in words (also in CalibrationResult::observability_report)
};

/// Transform between two cameras with its uncertainty. T_from_to maps points from `to`'s frame
/// into `from`'s frame. Rotation sigmas are of a small rotation vector applied on the left
/// (in `from`'s frame), rad; translation sigmas in metres.
struct RelativePose {
  std::string from, to;
  Eigen::Isometry3d T_from_to = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();  // (rot, trans)
  Eigen::Vector3d rotation_sigma = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d translation_sigma = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  bool observable = true;
};

struct ImageResidual {
  std::string image_id;
  int observation = 0;  // index into the input observations
  int camera = 0, placement = 0;
  double stamp = 0.0;
  double outer = 0.0, inner = 0.0;
  int num_corners = 0;
  double rms_px = 0.0, max_px = 0.0;
  bool outlier = false;  // RMS far above the others
};

struct CornerResidual {
  int observation = 0;
  int corner_id = 0;
  Eigen::Vector2d observed = Eigen::Vector2d::Zero();
  Eigen::Vector2d residual = Eigen::Vector2d::Zero();  // projected − observed, px
  bool outlier = false;
};

/// What `model: auto` found for one camera: each candidate's fit and held-out figures.
struct ModelChoice {
  std::string camera;
  std::vector<CameraModelKind> candidates;
  std::vector<double> fit_rms_px;      // the fit on all images
  std::vector<double> heldout_rms_px;  // cross-validated over images (+inf: a fold failed)
  CameraModelKind chosen = CameraModelKind::kPlumbBob;
  std::string summary;                 // in words, with the figures
};

/// The candidates of `model: auto`, in order of preference when their held-out errors tie.
const std::vector<CameraModelKind>& candidateModels();

struct CalibrationResult {
  std::vector<CameraResult> cameras;
  std::vector<ModelChoice> model_choices;  // one per camera set up with choose_model
  FitCheck fit;                            // the goodness-of-fit check (fit.checked: it ran)
  std::vector<PlacementResult> placements;  // one per board pose estimated
  TurntableErrorModel turntable;
  std::vector<ParameterEstimate> turntable_parameters;
  std::vector<RelativePose> camera_to_camera;  // first camera → every other camera
  // The joint covariance of every estimated camera parameter (intrinsics, T_platform_camera) and
  // turntable parameter, the board poses marginalised: what a re-verification that holds this
  // model must count as its uncertainty (verification.h). Names as ParameterEstimate::name
  // ("cam1.fx", "cam1.T_platform_camera.rx", ...), units theirs; empty without covariance. A
  // plumb_bob k3 held at 0 because the fit folded back is in it too ("cam0.k3", value 0), with the
  // 1-sigma it is considered at and its effect on every other parameter.
  std::vector<std::string> model_covariance_parameters;
  Eigen::MatrixXd model_covariance;
  std::vector<ImageResidual> images;
  std::vector<CornerResidual> corners;
  double rms_px = 0.0;
  double sigma0_px = 0.0;  // a-posteriori standard deviation of one residual coordinate
  // The corner noise the covariance is scaled with: SolveOptions::covariance_sigma_px when given,
  // else sigma0 less what the paired angles' uncertainty is expected to add to the residuals
  // (their own term counts it; covariance.h AngleNoise::expectedResidualSquares).
  double covariance_sigma_px = 0.0;
  int num_residuals = 0;
  int num_parameters = 0;  // free, in the tangent space
  int rank = 0;
  std::vector<std::string> unobservable;  // parameter names
  std::vector<std::string> warnings;      // observability and other warnings in plain words
  // In plain words: per board placement, its images and cameras and what it brings to the
  // camera-to-camera uncertainty; with printed-scale priors, the share of the camera-to-camera
  // translation variance due to the boards' scale (a warning too when it dominates).
  std::vector<std::string> observability_report;
  std::vector<std::string> errors;        // reasons the result must not be used
  int num_outliers = 0;
  int iterations = 0;
  double init_seconds = 0.0;        // initial values (calibrateCamera, PnP, hand-eye)
  double solve_seconds = 0.0;       // initialisation + Levenberg-Marquardt
  double covariance_seconds = 0.0;
  std::string solver_report;

  /// True when every camera's intrinsics and pose are observable and the solve converged.
  bool usable() const { return errors.empty(); }
  /// All estimated parameters (cameras, placements, turntable) in one list.
  std::vector<ParameterEstimate> allParameters() const;
  const CameraResult* camera(const std::string& name) const;
};

/// Below this angular rate (rad/s, both axes) an image shows no motion: its time does not change its
/// angles, so a camera whose images all are below it has no observable clock offset.
constexpr double kMinObservableRate = 1e-5;

/// The turntable angles (outer, inner) at which a point of `o` observed at image row `row` was
/// exposed by a camera of clock offset `time_offset_s` and line delay `line_delay_us` (µs per row):
/// (o.outer, o.inner) + (o.outer_rate, o.inner_rate) · (row · line_delay − time_offset).
Eigen::Vector2d exposureAngles(const Observation& o, double row, double time_offset_s, double line_delay_us);

/// Initial board pose of one observation by cv::solvePnP (IPPE, then iterative refinement).
/// Returns T_camera_board. Throws InvalidInput if the observation has fewer than 4 corners.
Eigen::Isometry3d solveBoardPose(const Observation& obs, const BoardSpec& board,
                                 const CameraIntrinsics& intrinsics);

/// The joint solve. Throws InvalidInput (NaN/inf angles or corners, bad indices, wrong board
/// ids), InsufficientData (no observations, a camera with too few usable images) and
/// SolverFailure (no usable solution). An unobservable parameter does not throw: it is named
/// in result.unobservable / result.errors in words, and carries no number.
CalibrationResult calibrate(const std::vector<CameraSetup>& cameras,
                            const std::vector<PlacementSetup>& placements,
                            const std::vector<Observation>& observations,
                            const SolveOptions& options = SolveOptions());

/// `model: auto`: for each camera with choose_model, `folds`-fold cross-validation over its images
/// (interleaved along the sweep): every candidate of candidateModels() is solved without one fold
/// and scored by the reprojection RMS of the held-out images (their corners predicted from the
/// turntable angles and the shared board pose). The first candidate of candidateModels() that
/// predicts them as well as the best is chosen: its held-out mean squared error within `tie`
/// (relative) of the best's, or within 25 % of it and not significantly above it (the mean of its
/// per-image differences to the best candidate, the same held-out images, within 2 standard
/// errors). Cameras still to be chosen take part at plumb_bob at first; the choice then goes round
/// (each camera chosen again with the others at their latest choice) until no choice changes, at
/// most 3 rounds. Sets each such camera's model and clears choose_model.
std::vector<ModelChoice> chooseCameraModels(std::vector<CameraSetup>* cameras,
                                            const std::vector<PlacementSetup>& placements,
                                            const std::vector<Observation>& observations,
                                            const SolveOptions& options, int folds = 4, double tie = 0.03);

/// Reprojects the board corners of an observation with estimated parameters (for residuals,
/// reports and simulation): returns the pixel positions of `ids` (points behind the camera: NaN).
std::vector<Eigen::Vector2d> projectBoardCorners(const CameraIntrinsics& intrinsics,
                                                 const Eigen::Isometry3d& T_platform_camera,
                                                 const Eigen::Isometry3d& T_base_board,
                                                 const TurntableErrorModel& turntable,
                                                 double outer, double inner,
                                                 const BoardSpec& board,
                                                 const std::vector<int>& ids);

}  // namespace turntable_calibration
