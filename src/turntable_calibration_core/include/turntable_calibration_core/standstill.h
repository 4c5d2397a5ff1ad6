// "The turntable stands still at this exposure": the one definition, used by the pairing of images
// with angles (turntable_calibration's JointStateBuffer: the calibration node and calibrate_bag)
// and by the turntable driver's settle criterion (Python, through turntable_calibration_py).
//
// The evidence window of an exposure that starts at stamp t and lasts e seconds is
//
//     W = [t - before, t + e]
//
// — the angles must have stood still for `before` seconds up to the exposure and through it.
// Samples after the end of the exposure are never evidence: they belong to whatever the turntable
// does next (the sequencer may command the next move right after the capture). The driver's
// settle test is the same judgement with t = the newest sample and e = 0: a move is declared
// settled only when an exposure starting at that moment would be judged still, so an image
// exposed after the settle has a window inside a stretch the driver already called still.
//
// The angles are the main evidence. Per axis, the range (max - min) of the encoder samples in W
// must not exceed
//
//     threshold(|W|) = noise_sigmas * encoder_noise + max_velocity * |W|,
//
// the band encoder noise alone spreads the samples over (noise_sigmas of the 1-sigma noise), plus
// the drift of the slowest motion that still counts as standing (max_velocity) over the window;
// a longer exposure widens the window and so the drift allowed, but the mean rate the angles may
// show stays max_velocity. The reported velocity is a second witness only: servo controllers
// report a dithering velocity at standstill, so it refuses an image only when the angles cannot
// tell (fewer than min_samples samples in W); otherwise it is reported beside the verdict.
#pragma once

#include <string>
#include <vector>

namespace turntable_calibration {

/// One encoder sample of the two turntable axes: stamp (s), angles (rad), reported velocities (rad/s).
struct EncoderSample {
  double t = 0.0;
  double outer = 0.0, inner = 0.0;
  double v_outer = 0.0, v_inner = 0.0;
};

/// The parameters of the one standstill definition (see above). Defaults: 100 Hz encoders with
/// 1 arcsec noise; the same defaults seed config/solver.yaml's `pairing` and config/turntable.yaml's
/// `settle` keys.
struct StandstillCriterion {
  double before = 0.1;                               // s: still this long before the exposure starts
  double encoder_noise = 1.0 * 3.14159265358979323846 / (180.0 * 3600.0);  // rad: 1-sigma noise of one sample
  double noise_sigmas = 8.0;                         // the noise band, in sigmas of encoder_noise
  double max_velocity = 1e-3;                        // rad/s (~0.06°/s): slowest motion that counts as moving
  int min_samples = 3;                               // fewer samples in W: the angles cannot tell alone
  /// Largest per-axis angle range (rad) over a window of `duration` s that still means standstill.
  double threshold(double duration) const { return noise_sigmas * encoder_noise + max_velocity * duration; }
  /// Throws InvalidInput naming the parameter when one is negative or not finite.
  void validate() const;
};

/// Which evidence refused an exposure.
enum class StandstillEvidence { kNone, kAngles, kVelocity };
const char* toString(StandstillEvidence e);

struct StandstillVerdict {
  bool still = false;
  StandstillEvidence refused_by = StandstillEvidence::kNone;
  double window_start = 0.0, window_end = 0.0;   // W, s
  int samples = 0;                               // samples in W
  double spread = 0.0;                           // rad: the larger per-axis angle range over W
  double threshold = 0.0;                        // rad: the range allowed over W
  double velocity = 0.0;                         // rad/s: the largest |reported velocity| over W
  double outer = 0.0, inner = 0.0;               // rad: mean angles over W (the exposure's angles)
  // rad: 1-sigma of outer / inner as the angles at the exposure: the encoder noise of the mean
  // (encoder_noise / sqrt(n)) and, in quadrature, the samples' spread beyond that noise (a drift
  // or a ringing inside W, which the mean does not remove): per axis
  //   sigma² = encoder_noise² / n + 2 (s² - encoder_noise²),  s² the samples' variance
  // (twice: a drift inside W leaves the end of W √3 standard deviations from the mean, a ringing
  // about 1.3), the second term only where the spread is beyond noise at 99 % (s² >
  // encoder_noise² times the chi-square quantile over n - 1), so that noise alone does not
  // inflate it. Set for a still
  // verdict; what the encoders' reading itself is off by (their accuracy) is the caller's to add.
  double outer_sigma = 0.0, inner_sigma = 0.0;
  std::string reason;                            // in words, when not still: which evidence and by how much
};

/// The 99 % quantile of a chi-square over k degrees of freedom, divided by k (Wilson-Hilferty): a
/// sample variance over k degrees of freedom above this times the noise variance is not noise.
double chiSquare99PerDof(double k);

/// Judges the exposure [t, t + exposure] from `samples` (time-ordered; any span: the window is
/// selected here). No sample in W: not still, reason says so (the caller may fall back to the
/// nearest sample within its own gap limit by passing it alone as a window of its own).
StandstillVerdict judgeStandstill(const StandstillCriterion& c, const std::vector<EncoderSample>& samples, double t,
                                  double exposure = 0.0);
/// The same on the samples of a window already selected ([window_start, window_end], s).
StandstillVerdict judgeWindow(const StandstillCriterion& c, const std::vector<EncoderSample>& window,
                              double window_start, double window_end);

}  // namespace turntable_calibration
