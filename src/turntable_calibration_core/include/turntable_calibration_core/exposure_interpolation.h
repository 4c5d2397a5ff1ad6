// The turntable angles of an exposure taken while it moves (issue 32, "pairing at speed"): the one
// definition, used by the pairing of images with angles in its `moving` mode (turntable_calibration's
// JointStateBuffer: the calibration node and calibrate_bag). Its `standstill` mode is standstill.h.
//
// An exposure that starts at stamp t and lasts e seconds is given the angles at its midpoint
//
//     t_m = t + e / 2
//
// (at constant velocity the mean angle over the exposure, which is what a blurred image shows),
// from a LOCAL QUADRATIC LEAST-SQUARES FIT of each axis over the encoder samples within ± window / 2
// of t_m (default 0.2 s: 21 samples at 100 Hz), evaluated at t_m; the fit's slope there is the
// angular velocity, twice its quadratic coefficient the acceleration. Why a fit rather than the
// interpolation between the two samples that bracket t_m: both are unbiased at constant velocity,
// but the fit averages the encoder noise (1-sigma 0.33 sigma_enc over 21 samples, against 0.7 .. 1
// sigma_enc), and it must: the paired angles' noise is most of a calibration's uncertainty (70-85 %
// of the camera-to-camera variance of the paper's sweep in the sim), which is why the standstill
// mode averages a window too (0.32 sigma_enc over its 10 samples). Why quadratic rather than
// linear: a linear fit is biased by a/2 Σ v_j τ_j² under an acceleration a (0.9" for 0.5°/s² over
// ± 50 ms, 3.3" over ± 100 ms), an acceleration the samples cannot detect below about 0.6°/s²
// over ± 50 ms, and a bias of the angles is what a camera's time offset would later be estimated
// from (0.9" at 2°/s is 0.12 ms); the quadratic is unbiased under any constant acceleration (at
// the centre of a symmetric window under a constant jerk too), and over the twice longer window
// its noise is the linear fit's over ± 50 ms (0.33 against 0.30 sigma_enc). Below four samples
// the fit is linear.
//
// The window. The fit window F is every sample within ± window / 2 of t_m, and at least the two
// samples at or before the start of the exposure and the two at or after its end, never across a
// gap between consecutive samples larger than max_gap; a gap larger than max_gap between the
// samples that bracket the exposure refuses the image (the joint-state rate is too low there, or
// samples were lost), and the reason names the gap. The quadratic DESCRIBES a window (of four
// samples or more) when, per axis, its residuals are encoder noise (their variance s² <=
// sigma_enc² times the 99 % chi-square quantile over n - 3 degrees of freedom, as standstill.h's
// spread test) and, from five samples, a cubic's coefficient is not significant (|c3| <= z sigma,
// z = significance, 2.576: 99 % two-sided). When it does not describe F, the acceleration changes
// somewhere in F, which need not be at the exposure (the next move of a stop-and-go sweep may
// start just after it, the acceleration at a sweep's end just before): the two one-sided windows
// are tried, F's samples up to the first at or after the end of the exposure and from the last at
// or before its start, and the one the quadratic describes, with the smaller sigma, is used. When
// neither is, the one with the smaller misfit (the larger test statistic over its limit) is used
// with a widened sigma (below).
//
// Refusal when the camera's time is modelled (require_constant_speed: a clock offset or a rolling
// shutter, given or estimated; parameter_layout.h timeModelled). Its corners' angles are then the
// fitted ones moved by rate x (row x line delay - offset), which holds only while the speed is
// constant over that time: an image whose angles do not come from the full window F described by
// the quadratic (a one-sided or a widened fit: next to a row's acceleration, or at rest in the
// ringing after a move, or at a standstill that a move starts right after) is REFUSED as moving,
// at rest or not (at 20 deg/s^2 a 20 ms offset is 14"; a frame at the start of a row's move, paired
// at rest, cost 7x the noise in the sim).
//
// Refusal: when the acceleration the used window finds is beyond max_acceleration by more than
// its noise (|a| - z sigma_a > max_acceleration, either axis), the exposure spans a velocity change
// and the image is REFUSED; the reason gives a, its sigma, the samples and the limit; it counts as
// "moving", as the standstill mode's refusals do. Below, the image is used: a constant
// acceleration is what the quadratic models (and an image is not refused for its noise: sigma_a is
// 0.04°/s² over 21 samples at 1" noise, 0.15-0.19°/s² over a one-sided window of 11-12).
//
// The 1-sigma per axis (rad), of the fitted angle against the true angle at t_m:
//
//     sigma² = sigma_enc² · Σ_j w_j²                the encoder noise through the fit's weights w_j at t_m
//            + (|a| · |Σ_j v_j τ_j²| / 2)²          only when no window is described by the quadratic:
//            + 2 (s² − sigma_enc²)                   the curvature seen and the residuals beyond noise
//
// with τ_j = t_j − t_m and v_j the LINEAR fit's weights over the window used: a change of
// acceleration that no window avoids leaves the quadratic an error bounded by what the curvature
// seen in the window (its |a|, where significant) would do to a linear interpolation
// (a/2 Σ v_j τ_j²), and a ringing the excess of its residuals (twice the excess variance,
// standstill.h's term; only where the chi-square test says it is not noise). What the encoders'
// reading itself is off by (their accuracy) is the caller's to add, as for a standstill.
//
// The angles of images whose windows share samples have correlated errors (consecutive images of
// a camera at 30 Hz share 85 % of a 0.2 s window): ExposureAngles gives the fit's weights on its
// samples, which the covariance's angle term takes (covariance.h AngleNoise, Observation's
// angle_sample_stamps / angle_sample_weights).
#pragma once

#include "turntable_calibration_core/standstill.h"

#include <string>
#include <vector>

namespace turntable_calibration {

/// The parameters of the moving-exposure interpolation (see above). The defaults seed
/// config/solver.yaml's `pairing` keys (mode: moving).
struct InterpolationCriterion {
  double window = 0.2;                                // s: the samples within ± window / 2 of the midpoint
  double encoder_noise = 1.0 * 3.14159265358979323846 / (180.0 * 3600.0);  // rad: 1-sigma noise of one sample
  double max_gap = 0.1;                               // s: a larger gap between the samples around the exposure refuses it
  double max_acceleration = 0.02;                     // rad/s² (~1.1°/s²): a larger one at the exposure refuses it
  double significance = 2.576;                        // z of the acceleration and cubic tests (99 % two-sided)
  // the camera's time is modelled: only the full window described by the quadratic is used (above)
  bool require_constant_speed = false;
  /// Throws InvalidInput naming the parameter when one is negative, zero where it must not be, or not finite.
  void validate() const;
};

/// Which window the angles come from.
enum class InterpolationWindow { kNone, kFull, kBefore, kAfter };
const char* toString(InterpolationWindow w);

struct ExposureAngles {
  bool ok = false;
  bool moving = false;          // refused because the velocity changes at the exposure (acceleration)
  bool gap = false;             // refused because of a gap in the joint states (or none around it)
  std::string reason;           // in words, when not ok
  double midpoint = 0.0;        // s: t_m, the time the angles and rates are of
  double outer = 0.0, inner = 0.0;            // rad: the fitted angles at t_m
  double outer_rate = 0.0, inner_rate = 0.0;  // rad/s: the fit's slopes (the angular velocities at t_m)
  double outer_rate_sigma = 0.0, inner_rate_sigma = 0.0;  // rad/s: their 1-sigma from the encoder noise
  int outer_degree = 0, inner_degree = 0;     // the fit of each axis: 1 linear, 2 quadratic
  // rad: 1-sigma of outer / inner against the true angles at t_m (see above), without the
  // encoders' accuracy; and its parts: the encoder noise through the weights, the curvature term.
  double outer_sigma = 0.0, inner_sigma = 0.0;
  double outer_noise_sigma = 0.0, inner_noise_sigma = 0.0;
  double outer_curvature_sigma = 0.0, inner_curvature_sigma = 0.0;
  // rad/s²: the accelerations at t_m the window used finds, and their 1-sigma; and the full window F's
  double outer_acceleration = 0.0, inner_acceleration = 0.0, acceleration_sigma = 0.0;
  double full_acceleration_outer = 0.0, full_acceleration_inner = 0.0;
  InterpolationWindow window = InterpolationWindow::kNone;
  bool described = false;                      // the quadratic describes the window used (else the sigma is widened)
  int samples = 0;                             // samples in the window used
  double window_start = 0.0, window_end = 0.0; // s: the first and last of them
  double largest_gap = 0.0;                    // s: the largest gap between the samples around the exposure
  // The fit's weights at t_m over the samples of the window used (their stamps, same length): the
  // angles are Σ_j w_j · angle_j (both axes: one fit). The encoder noise of the angles is
  // encoder_noise · |w|; images whose windows share samples share that noise (Observation's
  // angle_sample_stamps: the covariance counts each sample once).
  std::vector<double> sample_times, sample_weights;
};

/// The angles of the exposure [t, t + exposure] from `samples` (time-ordered, any span: the window
/// is selected here; pass at least the samples within window / 2 + max_gap of the exposure and
/// the two beyond each end).
ExposureAngles interpolateExposure(const InterpolationCriterion& c, const std::vector<EncoderSample>& samples,
                                   double t, double exposure = 0.0);

}  // namespace turntable_calibration
