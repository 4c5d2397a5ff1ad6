// The goodness-of-fit check of a solve (issue 29, "never a confident wrong number"): does the
// model that was fitted explain the images, or is a fit that does not fit about to be reported?
//
// The detector's per-corner sigmas are not the yardstick on their own: on real photographs a
// right lens model leaves 0.16-0.47 px of residual (the print, the optics), far above any
// per-corner sigma. A misfit shows in the STRUCTURE of the residuals. Per camera, three tests:
//
// 1. The turntable model against the images' own poses. Each image is fitted again with its own
//    board pose (the camera's intrinsics held at the estimate): the free fit. Its residuals are the
//    images' own noise level, σ_f² = Σ rss_free / (2 n − 6 N − n_intrinsics), whatever the lens,
//    print or detector. What the turntable model costs over it, D = Σ (rss_joint − rss_free),
//    is what a right model costs: σ_f² per pose degree of freedom it takes away (6 N less the
//    camera's own mount and its share of the board pose and turntable) plus the paired angles'
//    error (each image's rss grows by tr(S Aᵀ A), A the residuals' derivative by the two angles,
//    S their covariance). The ratio
//        pose_ratio = D / E[D]
//    is about 1 (± sqrt(2 / dof)) for a right model; a camera knocked, a board moved, an encoder
//    scale error or a wrong pairing make it tens to thousands.
//    Per image the same ratio over its 6 pose degrees of freedom names single images that fit
//    much worse than the others (a moved board for one image, a bad detection); the free fit's
//    own residual against σ_f names an image that fits badly even with its own pose (motion blur,
//    a wrong corner order).
// 2. (calibrate()) Where a camera fails, the single changes of the model that could explain it are
//    solved in the joint problem, each in turn: the camera moved between two consecutive images of
//    its sweep (its later images get their own board pose), the board moved at that moment (every
//    camera's later images get one; for images paired during a sweep, first: the cameras' clock
//    offsets estimated, which when it makes them pass ends the search)
//    camera's later images get one), the outer or the inner encoder's scale, each other lens model
//    of candidateModels(). The one with the least residual that makes the cameras pass (or that
//    explains most of the misfit, at least 60 % of the turntable model's excess cost) is named,
//    with its figures; the cameras that pass under it but failed before failed because of it.
// 3. The lens model against the image: the free fit's residuals projected on the radial direction,
//    averaged per ring of radius (rings of equal corner counts) and per image, then over the
//    images: a pattern common to the images (its mean per ring beyond 5 standard errors of the
//    image-to-image scatter) that is most of the residual (lens_ratio: its RMS over the free RMS)
//    may be a lens model too weak for the lens: it fails no camera by itself (a few thousandths of
//    a pixel are 5 standard errors on sharp renders) but makes calibrate() run test 4, which decides.
//
// 4. (calibrate()) A camera that fails, fits far above its corner noise or shows test 3's pattern is
//    fitted with the other lens
//    models too: one that halves its residual is a lens misfit of the model used (a pose absorbs
//    much of a wrong lens model's error locally, so test 3 alone misses it).
//
// 5. Images that repeat each other's errors: the free fit's residuals of two images of one camera and
//    board placement whose turntable angles differ by little (the board moved by at most R px in the
//    image, fx × the angle difference) are correlated when the detector's error depends on the
//    image (a corner's sub-pixel phase, its neighbourhood) and the same image comes back: a sweep
//    that retraces its path, a pose visited again, a continuous sweep whose frames step by a whole
//    pixel. The noise-based covariance counts such images as independent and its sigmas shrink as
//    1/sqrt(images) while the error does not. Per camera, over the neighbourhoods of radius R
//    (FitCheckOptions::correlation_radii_px), the sum of the whitened residuals' products over
//    every pair of neighbours, over the images' own sum of squares:
//        error_correlation(R) = Σ_{i≠j, |Δθ| fx <= R} <q_i, q_j> / Σ_i |q_i|²
//    (q: the residuals of the corners both images saw, over σ_f): 0 for independent images, m − 1
//    for m identical ones. Where it lies beyond correlation_min_z of its null spread (the products'
//    own), the camera's images carry the information of num_images / (1 + error_correlation)
//    independent ones (the largest over R): variance_inflation = 1 + error_correlation, which
//    calibrate() applies to the camera's share of the covariance (SolveOptions::
//    image_variance_inflation) and names in a warning. It fails no camera: the estimate is right,
//    its sigma was too small. The free fit takes each image's own pose, so errors of the paired
//    angles (a rigid motion of the board; shared joint-state samples of a sweep's frames) do not
//    count here: the covariance has their term already.
//
// A camera fails the check when test 1 or 4 fails beyond the thresholds of FitCheckOptions;
// calibrate() then refuses the result (errors) or, with SolveOptions::accept_misfit, reports it
// with the misfit named first (warnings). Single outlier images (test 1 per image) are left out
// and the problem solved again (calibrate(), at most a tenth of a camera's images).
#pragma once

#include "turntable_calibration_core/board.h"
#include "turntable_calibration_core/camera_model.h"
#include "turntable_calibration_core/kinematics.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace turntable_calibration {

struct Observation;
struct CalibrationResult;
struct PlacementSetup;

/// A fitted model to check: every camera's lens and mount, every observation's board pose (board
/// → base) and board, the turntable. What calibrate() and the re-verification fitted.
struct FittedModel {
  struct Camera {
    std::string name;
    CameraModelKind model = CameraModelKind::kPlumbBob;
    CameraIntrinsics intrinsics;
    Eigen::Isometry3d T_platform_camera = Eigen::Isometry3d::Identity();
    int num_intrinsics = 0;  // intrinsic parameters estimated from these images (0: held)
    // The camera's time (CameraSetup::time_offset_s, rolling_shutter_line_delay_us; as fitted or
    // given): each image is checked at the angles of its exposure (calibration.h exposureAngles at
    // row 0), its corners moved by what the model predicts their rows' later exposure does to them.
    double time_offset_s = 0.0, line_delay_us = 0.0;
  };
  std::vector<Camera> cameras;
  TurntableErrorModel turntable;
  std::vector<Eigen::Isometry3d> T_base_board;  // per observation
  std::vector<BoardSpec> board;                 // per observation (its printed scale applied)
  // Per corner of every observation in order (flattened): takes part (false: an outlier corner, or
  // an observation with fewer than 4 corners). Empty: every corner.
  std::vector<char> use;
  // Shared parameters the images of the cameras determine together besides each camera's mount
  // (board poses, turntable model), spread over the cameras by their images.
  int num_shared_parameters = 0;
  /// From a calibration result (its board poses, printed scales and outlier corners).
  static FittedModel fromResult(const CalibrationResult& R, const std::vector<PlacementSetup>& placements,
                                const std::vector<Observation>& observations);
};

struct FitCheckOptions {
  // Test 1: a camera whose pose_ratio exceeds max_pose_ratio (and its own 5-sigma band) fails.
  double max_pose_ratio = 3.0;
  // Per image: pose ratio (over its 6 degrees of freedom) or free-fit ratio beyond this: an outlier.
  double max_image_ratio = 12.0;
  // Test 3: a common radial pattern beyond this share of the free fit's RMS (and beyond 5 standard
  // errors in some ring) fails.
  double max_lens_ratio = 0.5;
  // Test 4: fitted when the free fit's RMS per coordinate exceeds this many corner sigmas (or the
  // camera fails); a lens misfit when another model's residual RMS is below alternative_ratio
  // times this one's.
  double alternative_above_corner_sigmas = 5.0;
  double alternative_ratio = 0.5;
  int lens_rings = 6;
  // Test 5: the neighbourhood radii (px of image motion) and the significance (standard errors of
  // the null) beyond which the images' errors count as correlated. Empty radii: no test 5.
  std::vector<double> correlation_radii_px = {1.0, 2.0, 4.0, 8.0, 16.0, 32.0};
  double correlation_min_z = 4.0;
  int num_threads = 1;
};

/// One image's figures.
struct ImageFit {
  int observation = 0;
  std::string image_id;
  int camera = 0;
  double stamp = 0.0, outer = 0.0, inner = 0.0;
  int num_corners = 0;
  double joint_rms_px = 0.0;  // with the board pose the turntable model predicts
  double free_rms_px = 0.0;   // with its own board pose
  double pose_ratio = 0.0;    // (rss_joint − rss_free) / (6 σ_f² + angles' share): ~1
  double free_ratio = 0.0;    // rss_free / ((2n − 6) σ_f²): ~1
  bool outlier = false;
};

/// One camera's figures and verdict.
struct CameraFit {
  std::string camera;
  int num_images = 0, num_corners = 0;
  double rms_px = 0.0;             // the solve's residual RMS (per corner, vector length)
  double free_rms_px = 0.0;        // the free fit's (each image with its own board pose)
  double noise_px = 0.0;           // σ_f: the images' own noise per coordinate (weighted units, px)
  double corner_sigma_px = 0.0;    // the detector's median per-corner sigma (0: none given)
  double pose_ratio = 0.0;         // test 1 (1 for a right model)
  double pose_dof = 0.0;           // its degrees of freedom
  double pose_ratio_limit = 0.0;   // what fails
  double angle_share = 0.0;        // share of E[D] due to the paired angles' uncertainty
  double lens_ratio = 0.0;         // test 3: the common radial pattern's RMS / the free RMS
  double lens_pattern_px = 0.0;    // its RMS, px
  double lens_max_z = 0.0;         // the largest ring mean in standard errors
  std::vector<double> ring_radius_px, ring_radial_px;  // the rings' mean radius and radial mean
  // Test 5: the neighbouring images' error correlation at the radius that gave the largest
  // significant value (or the largest z when none was significant), its z, and the inflation of
  // the camera's covariance share it implies (1: independent images; num_images / it: the
  // images' worth in independent ones).
  double error_correlation = 0.0;
  double error_correlation_z = 0.0;
  double error_correlation_radius_px = 0.0;
  double variance_inflation = 1.0;
  std::vector<double> correlation_by_radius, correlation_z_by_radius;  // per FitCheckOptions radius
  // Where test 1 failed: the change of the model that explains it (calibrate(), test 2):
  // "camera_moved", "board_moved", "outer_scale", "inner_scale", "lens", "time_offset" (a camera
  // clock off the turntable's, images paired during a sweep: tried first, with the cameras' clock
  // offsets estimated) or "" (none found), the
  // share of the turntable model's excess cost it removes, and for a move the images on either
  // side and the size of the move (the board pose the later images show against the earlier one,
  // in the camera frame, at the first later image).
  std::string explanation;
  double explained_share = 0.0;
  std::string step_last_before, step_first_image;
  double step_rotation_rad = 0.0, step_translation_m = 0.0;
  double scale_error = 0.0;  // outer_scale / inner_scale: the estimated relative scale error
  // The other lens models fitted in its place (calibrate(): when this camera fails, or fits far
  // above its corner noise): the best one and its RMS; a lens misfit when it halves the residual.
  std::string alternative_model;
  double alternative_rms_px = 0.0;
  std::string collateral_of;       // its misfit goes with another camera's lens model (that camera)
  bool pose_misfit = false, lens_misfit = false;
  std::vector<std::string> outlier_images;  // image ids of single outliers
  std::vector<std::string> causes;          // the likely causes, in words, first the likeliest
  std::string advice;                       // the one thing to do (imperative, lower case), "" if it passed
  bool passed() const { return !pose_misfit && !lens_misfit; }
  std::string summary;                      // one line with the figures
};

struct FitCheck {
  std::vector<CameraFit> cameras;
  std::vector<ImageFit> images;
  bool checked = false;                     // false: no check was run
  std::vector<std::string> left_out;        // image ids calibrate() left out as single outliers
  bool passed() const;
  /// The cameras that failed, in words (one sentence each: the figures, then the causes), those
  /// whose own fit fails first.
  std::vector<std::string> failures() const;
  /// The one thing to do of the first camera that failed ("" when every camera passed).
  std::string advice() const;
  /// Per camera its variance_inflation (test 5; 1 where the images are independent).
  std::vector<double> varianceInflation() const;
  /// True when some camera's variance_inflation exceeds 1.
  bool inflated() const;
};

/// Runs the check on a fitted model. Observations of cameras with fewer than 2 images are skipped.
FitCheck checkFit(const FittedModel& model, const std::vector<Observation>& observations,
                  const FitCheckOptions& options = FitCheckOptions());

}  // namespace turntable_calibration
