// Predicted uncertainty of a planned turntable sweep (issue 9).
//
// From the rig's NOMINAL description (intrinsics incl. distortion if known, T_platform_camera,
// board placements, turntable error-model flags, assumed corner noise) and a candidate grid of
// poses (camera, outer, inner, placement), the predictor makes the exact corners each pose would
// produce (corners in front of the camera, on the board's printed side, inside the image by a
// margin; by default a pose counts only when the whole board is inside, as the detector needs)
// and returns the 1-sigma of every camera's intrinsics and of every camera-to-camera transform:
//
//   predict()        the calibration core's own solve and covariance (calibrate() with
//                    SolveOptions::covariance_sigma_px on the exact corners): the reference.
//   InformationModel the same Jacobians (the core's problem, problem.h, at the nominal values) in
//                    the core's parameter layout (parameter_layout.h), summed per pose into the
//                    Fisher information with the core's normal matrix and scaled-eigen inverse
//                    (covariance.h), so that thousands of candidate grids can be scored in
//                    seconds; selectGrid() uses it (greedy, then pruning).
//   simulate()       noisy corners from a TRUE rig (rig_sim's generator, synthetic_observations.h),
//                    solved by the core from data-sheet values:
//                    obtained errors against the truth, to compare with the prediction.
#pragma once

#include "turntable_calibration_core/calibration.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <utility>

#include <string>
#include <vector>

namespace turntable_calibration_prediction {

namespace tc = turntable_calibration;

struct RigCamera {
  std::string name;
  tc::CameraModelKind model = tc::CameraModelKind::kPlumbBob;
  tc::CameraIntrinsics intrinsics;             // nominal (or true, for simulate())
  std::vector<std::string> fixed;              // model parameters held in the solve
  Eigen::Isometry3d T_platform_camera = Eigen::Isometry3d::Identity();
};

struct RigPlacement {
  std::string name = "board0";
  tc::BoardSpec board;
  Eigen::Isometry3d T_base_board = Eigen::Isometry3d::Identity();
};

struct RigDescription {
  std::vector<RigCamera> cameras;
  std::vector<RigPlacement> placements;
  tc::TurntableErrorModel turntable;           // nominal / true error model values
  bool shared_board_pose = true;
  bool estimate_non_orthogonality = true;
  bool estimate_axis_offset = true;
  bool estimate_outer_scale = false;
  bool estimate_inner_scale = false;
  double corner_sigma_px = 0.05;               // assumed corner noise (1-sigma per coordinate)
  double margin_px = 0.0;                      // corners must lie this far inside the image
  bool require_full_board = true;              // a pose counts only if every corner is inside
  int min_corners = 4;                         // a partial view (boards with ids) needs this many corners
  // Encoder noise (1-sigma per reported angle, rad): the solve takes the angles as exact, so this
  // noise reaches the estimates through every corner of an image at once (correlated). 0: ignored.
  // The prediction adds its effect, H⁻¹ (Σ_k B_k S B_kᵀ) H⁻¹ with B_k = J_kᵀ A_k / σ², A_k the
  // image's corner pixels' derivative with respect to its two angles (the sandwich covariance of
  // the least-squares estimate): the core's angle-noise term (covariance.h, AngleNoise), each
  // image with its own error.
  double encoder_sigma_rad = 0.0;
  // The pairing of images exposed while the turntable moves (issue 32; config/solver.yaml pairing.mode
  // moving, the core's exposure_interpolation.h): a pose with a time (PlannedPose::time) is given the
  // angles of a local quadratic fit over the joint states within ± window / 2 of its exposure's
  // midpoint, joint states every 1 / joint_state_rate_hz s on the plan's clock, each with its own
  // encoder noise (1-sigma encoder_noise_rad per axis). Its angle error is then Σ_m w_m n_m, with
  // w the fit's weights at the midpoint (movingAngleWeights) and n_m the noise of joint state m:
  // the images whose windows share joint states have correlated errors, and the encoder term
  // counts them so (InformationModel::encoderTerm). Poses without a time are paired at a standstill
  // (encoder_sigma_rad, each image its own error).
  struct MovingPairing {
    double joint_state_rate_hz = 0.0;  // > 0 when any pose has a time
    double window = 0.2;               // s: pairing.moving_window
    double exposure = 0.0;             // s: the exposure time (the angles are of its midpoint)
    double encoder_noise_rad = 0.0;    // 1-sigma noise of one joint state's angle (0: exact)
  } moving;

  int cameraIndex(const std::string& name) const;     // throws tc::InvalidInput
  int placementIndex(const std::string& name) const;  // throws tc::InvalidInput
};

struct PlannedPose {
  int camera = 0;
  int placement = 0;
  double outer = 0.0, inner = 0.0;  // rad
  // s: the start of the exposure on the plan's clock (joint state m at m / joint_state_rate_hz) when
  // the image is exposed while the turntable moves (RigDescription::moving); NaN: at a standstill.
  double time = NAN;
  bool timed() const { return std::isfinite(time); }
};

/// The weights w_m of the moving pairing's fit (the core's interpolateExposure over joint states
/// every 1 / rate s, m = joint-state index) at the midpoint of the exposure [t, t + exposure]: the
/// fitted angle is Σ_m w_m θ_m. Read from the core's fit itself (its value is linear in the samples:
/// w_m is its response to a small change of sample m alone). Throws InvalidInput for a rate <= 0.
std::vector<std::pair<long, double>> movingAngleWeights(const RigDescription::MovingPairing& moving, double t);

/// The exact corners a pose would give (empty corners: the pose contributes nothing; `why`
/// then says why: behind, back side of the board, outside the image).
tc::Observation exactObservation(const RigDescription& rig, const PlannedPose& pose, std::string* why = nullptr);

/// The sigmas that matter to a user, per camera and per camera pair.
struct CameraSigmas {
  std::string name;
  std::vector<std::string> names;   // model parameter names
  std::vector<double> sigma;        // NaN: fixed or unobservable
  int num_images = 0, num_corners = 0;
  // The lens model over the whole frame (core method only; NaN otherwise): the core's projection
  // uncertainty grid (projection_uncertainty.h, 16 x 9 points, corners included), its largest and
  // RMS value, px.
  double projection_sigma_max_px = NAN, projection_sigma_rms_px = NAN;
};
struct PairSigmas {
  std::string from, to;
  Eigen::Vector3d rotation_sigma = Eigen::Vector3d::Constant(NAN);     // rad, per axis (in `from`)
  Eigen::Vector3d translation_sigma = Eigen::Vector3d::Constant(NAN);  // m, per axis
  double rotationMax() const { return rotation_sigma.maxCoeff(); }
  double translationMax() const { return translation_sigma.maxCoeff(); }
};
struct Prediction {
  std::string method;               // "core" or "information"
  bool usable = false;              // every parameter constrained
  std::vector<CameraSigmas> cameras;
  std::vector<PairSigmas> pairs;    // first camera -> every other camera
  std::vector<int> corners_per_pose;  // 0 = pose contributes nothing
  std::vector<std::string> pose_notes;  // why a pose contributes nothing ("" otherwise)
  int num_images = 0, num_corners = 0;
  std::vector<std::string> warnings, errors;
  double seconds = 0.0;
};

/// The calibration core's own covariance on the exact corners of `poses`.
Prediction predict(const RigDescription& rig, const std::vector<PlannedPose>& poses);

/// Fisher information of candidate poses with the core's cost functor; scores any subset.
class InformationModel {
 public:
  /// keep_candidates = false keeps only the sum of the candidates' information (a prediction of
  /// every candidate together: thousands of frames of a continuous plan in bounded memory);
  /// information() then takes every candidate only and candidateInformation() is not available.
  InformationModel(const RigDescription& rig, const std::vector<PlannedPose>& candidates, bool keep_candidates = true);
  int numParameters() const { return static_cast<int>(names_.size()); }
  int numCandidates() const { return static_cast<int>(corners_.size()); }
  int corners(int k) const { return corners_[k]; }
  const std::string& note(int k) const { return notes_[k]; }
  /// Information (JᵀJ / σ²) of a subset (indices into the candidates).
  Eigen::MatrixXd information(const std::vector<int>& subset) const;
  const Eigen::MatrixXd& candidateInformation(int k) const;
  /// A weak prior (rough knowledge of every parameter) that keeps early greedy steps defined.
  const Eigen::VectorXd& priorInformation() const { return prior_; }
  /// Sigmas from an information matrix (pairs and intrinsics); usable=false when singular. With G
  /// (encoderTerm of the same subset) the covariance is N⁻¹ + N⁻¹ G N⁻¹ (encoder noise included).
  Prediction sigmasFrom(const Eigen::MatrixXd& N, const Eigen::MatrixXd* G = nullptr) const;
  /// Covariance of the (rotation, translation) of every pair from N (6x6 each); false if singular.
  bool pairCovariances(const Eigen::MatrixXd& N, std::vector<Eigen::Matrix<double, 6, 6>>* out,
                       const Eigen::MatrixXd* G = nullptr) const;
  /// The encoder noise's term of a subset: Σ_k σ_enc² B_k B_kᵀ over the poses paired at a
  /// standstill (zero without encoder noise), plus for the timed poses (moving pairing) their
  /// correlated errors: σ_s² Σ_m U_m U_mᵀ, U_m = Σ_k w_k,m B_k over the subset's timed poses whose
  /// fit uses joint state m (= Σ_k Σ_l B_k C_kl B_lᵀ with C_kl = σ_s² Σ_m w_k,m w_l,m I₂).
  Eigen::MatrixXd encoderTerm(const std::vector<int>& subset) const;
  /// Timed pose k's fit weights (movingAngleWeights; empty for a pose paired at a standstill).
  const std::vector<std::pair<long, double>>& movingWeights(int k) const { return weights_[k]; }
  bool anyTimed() const { return any_timed_; }
  /// B_k (numParameters x 2): J_kᵀ A_k / σ², the corners' response to the candidate's two angles.
  const Eigen::Matrix<double, Eigen::Dynamic, 2>& encoderResponse(int k) const { return Benc_[k]; }
  double encoderSigma() const { return rig_.encoder_sigma_rad; }
  /// Names of the columns: the core's parameter layout (parameter_layout.h).
  const std::vector<std::string>& parameterNames() const { return names_; }
  int numCameras() const { return static_cast<int>(rig_.cameras.size()); }
  /// First of the camera's 6 pose columns; -1 when no candidate shows it the board.
  int poseColumn(int camera) const { return pose_col_[camera]; }
  int cameraOf(int k) const { return cam_of_[k]; }
  /// d(rotation vector, translation of camera 0 -> camera pair+1)/d(pose6 of camera 0, of it).
  const Eigen::Matrix<double, 6, 12>& pairJacobian(int pair) const { return Jrel_[pair]; }

 private:
  RigDescription rig_;
  std::vector<std::string> names_;
  std::vector<std::vector<int>> intr_cols_;  // per camera: column per model parameter (-1 held)
  std::vector<int> pose_col_;                // per camera: first of 6 columns
  std::vector<std::vector<int>> pose_cols_;  // per camera: its 6 pose columns (-1 held)
  std::vector<int> tt_cols_;                 // the turntable model's columns (-1 held)
  std::vector<double> distance_;             // per camera: mean range of the board centres seen, m
  std::vector<Eigen::MatrixXd> H_;  // per candidate (keep_candidates), else empty
  Eigen::MatrixXd H_all_;           // their sum
  bool keep_candidates_ = true;
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, 2>> Benc_;
  std::vector<std::vector<std::pair<long, double>>> weights_;  // per candidate (timed ones only)
  bool any_timed_ = false;
  std::vector<int> corners_;
  std::vector<std::string> notes_;
  std::vector<int> cam_of_;
  Eigen::VectorXd prior_;
  std::vector<Eigen::Matrix<double, 6, 12>> Jrel_;  // per pair, d(rel rot, rel trans)/d(pose0, posec)
};

struct SelectionRequest {
  double target_rotation = 0.0;      // rad, per axis, every pair (0 = none)
  double target_translation = 0.0;   // m, per axis, every pair (0 = none)
  int max_poses = 0;                 // 0 = no budget
  int min_images_per_camera = 3;
  std::vector<int> initial;          // candidates always kept
  // Spend the whole budget (max_poses): the targets only normalise the score, the greedy does not
  // stop when they are met and nothing is pruned (the best grid of a time budget, issue 19).
  bool fill_budget = false;
  // Candidates added per greedy step (the best-scoring ones); >1 trades a little of the greedy's
  // optimality for speed on budgets of hundreds of poses.
  int batch = 1;
};
struct Selection {
  std::vector<int> chosen;           // candidate indices in selection order
  bool target_met = false;
  bool reachable = false;            // the target is met with every candidate
  Prediction best_possible;          // every valid candidate (information)
  Prediction selected;               // the chosen grid (information)
  std::vector<std::pair<int, PairSigmas>> history;  // (size, worst pair) after each step
  double seconds = 0.0;
};

/// Greedy: adds the candidate that most reduces Σ (σ/target)² over every pair's rotation and
/// translation axes, until the target is met or the budget used; then removes poses that are not
/// needed for the target. With no target, the budget alone (normalisation 10 arcsec ≙ 0.1 mm).
Selection selectGrid(const InformationModel& model, const SelectionRequest& request);

/// One noisy sweep against a truth: errors of each pair and of each camera's intrinsics, with the
/// solver's reported sigmas.
struct SimulationRun {
  unsigned seed = 0;
  bool ok = false;
  std::string error;
  std::vector<Eigen::Matrix<double, 6, 1>> pair_error;  // (rotation vector, translation) per pair
  std::vector<PairSigmas> pair_sigma;                   // as reported by the core
  std::vector<std::vector<double>> intrinsic_error;      // per camera, model order
  std::vector<std::vector<double>> intrinsic_sigma;
  double rms_px = 0.0;
};
struct SimulationRequest {
  double corner_noise_px = 0.05;
  double encoder_noise_rad = 0.0;
  std::vector<unsigned> seeds;
  // Initial intrinsics of the solve (data sheet); empty = truth without distortion.
  std::vector<tc::CameraIntrinsics> initial;
  // Initial camera mounts (nominal); empty = none given (the core's hand-eye).
  std::vector<Eigen::Isometry3d> initial_mounts;
};
std::vector<SimulationRun> simulate(const RigDescription& truth, const std::vector<PlannedPose>& poses,
                                    const SimulationRequest& request);

/// A re-verification plan (issue 17): per camera the few candidate poses that make the test of its
/// pose change most sensitive. The rig's cameras are the CALIBRATED ones (the stored model the
/// verification holds), its placements the nominal board pose. Seeds: per camera the three
/// candidates farthest apart. Then greedy on the whole plan (the other cameras' poses hold the
/// shared board pose): the camera furthest from its targets, score max(MDC_rot / target_rot,
/// MDC_trans / target_trans) with the minimum detectable change of the core's predictVerification
/// (verification.h) on the exact corners at rig.corner_sigma_px, gets the candidate that lowers
/// its score most, until every camera meets the targets (with at least min_poses_per_camera) or
/// has max_poses_per_camera. The MDC of the chosen poses of every camera together is reported.
struct VerificationPlanRequest {
  double false_alarm_rate = 0.01;
  double detection_probability = 0.95;
  double target_rotation = 20.0 * M_PI / (180.0 * 3600.0);  // rad
  double target_translation = 1e-4;                          // m
  int min_poses_per_camera = 3;
  int max_poses_per_camera = 8;
  // The stored calibration's model covariance (StoredCalibration::covariance_parameters /
  // covariance); empty: the stored model is taken as exact (a note says so).
  std::vector<std::string> covariance_parameters;
  Eigen::MatrixXd covariance;
};
struct VerificationPlan {
  std::vector<int> chosen;  // candidate indices, camera after camera
  std::vector<std::string> cameras;
  std::vector<int> poses_per_camera;
  std::vector<double> mdc_rotation, mdc_translation;  // rad, m (NaN: not constrained)
  double threshold = 0.0;                             // the test's chi-square threshold
  bool target_met = false;
  std::vector<std::string> notes;
  double seconds = 0.0;
};
VerificationPlan planVerification(const RigDescription& rig, const std::vector<PlannedPose>& candidates,
                                  const VerificationPlanRequest& request);

}  // namespace turntable_calibration_prediction
