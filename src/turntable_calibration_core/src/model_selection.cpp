// `model: auto` (calibration.h chooseCameraModels): the lens model of a camera chosen by
// cross-validated reprojection error over its images.
#include "turntable_calibration_core/calibration.h"

#include "calibration_internal.h"
#include "turntable_calibration_core/exceptions.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

namespace turntable_calibration {

const std::vector<CameraModelKind>& candidateModels() {
  // plumb_bob (ROS's default), equidistant (4 coefficients), rational_polynomial (6 free).
  static const std::vector<CameraModelKind> c{CameraModelKind::kPlumbBob, CameraModelKind::kEquidistant,
                                              CameraModelKind::kRationalPolynomial};
  return c;
}

namespace detail {

void setCandidateModel(CameraSetup* cam, CameraModelKind kind) {
  cam->model = kind;
  // Held parameters are named per model: none, except the rational model's k5, k6 (its six
  // radial terms are not all determined by any views: numerator and denominator trade, a
  // relative eigenvalue of ~1e-11 even over a whole 124° image).
  cam->fixed.clear();
  if (kind == CameraModelKind::kRationalPolynomial) cam->fixed = {"k5", "k6"};
  // The start: the setup's data-sheet values (zero distortion converts).
  if (distortionModelOf(kind) != cam->initial.distortion_model) cam->initial.dist.fill(0.0);
}

const PlacementResult* boardPoseOf(const CalibrationResult& r, const PlacementSetup& placement, int camera) {
  for (const auto& p : r.placements)
    if (p.name == placement.name && (p.camera < 0 || p.camera == camera)) return &p;
  return nullptr;
}

}  // namespace detail

namespace {

// One camera's choice with the other cameras as they stand in `cams` (the ones still to be
// chosen at their current model): every candidate fitted to all images and, fold by fold,
// without one fold of this camera's images, whose corners it then predicts from the turntable
// angles and the board pose.
ModelChoice chooseOne(int c, const std::vector<CameraSetup>& cams, const std::vector<PlacementSetup>& placements,
                      const std::vector<Observation>& observations, const SolveOptions& quick, int folds, double tie) {
  ModelChoice mc;
  mc.camera = cams[c].name;
  std::vector<int> mine;
  for (size_t i = 0; i < observations.size(); ++i)
    if (observations[i].camera == c) mine.push_back(static_cast<int>(i));
  std::vector<std::vector<double>> held_out_images;  // per candidate, per image of `mine`
  for (CameraModelKind kind : candidateModels()) {
    std::vector<CameraSetup> trial = cams;
    for (auto& t : trial) t.choose_model = false;  // the others as they stand
    detail::setCandidateModel(&trial[c], kind);
    mc.candidates.push_back(kind);
    double fit = std::numeric_limits<double>::infinity();
    try {
      const CalibrationResult all = calibrate(trial, placements, observations, quick);
      if (all.usable()) fit = all.cameras[c].rms_px;
    } catch (const CalibrationError&) {
    }
    mc.fit_rms_px.push_back(fit);
    double sum2 = 0.0;
    long n = 0;
    bool failed = false;
    // per held-out image (in the order of `mine`): its mean squared reprojection error
    std::vector<double> per_image(mine.size(), std::numeric_limits<double>::infinity());
    for (int f = 0; f < folds && !failed; ++f) {
      std::vector<Observation> train, test;
      for (size_t i = 0; i < observations.size(); ++i) {
        const auto it = std::find(mine.begin(), mine.end(), static_cast<int>(i));
        const bool held_out = it != mine.end() && (it - mine.begin()) % folds == f;
        (held_out ? test : train).push_back(observations[i]);
      }
      try {
        const CalibrationResult r = calibrate(trial, placements, train, quick);
        if (!r.usable()) {
          failed = true;
          break;
        }
        const CameraResult& cr = r.cameras[c];
        for (size_t t = 0; t < test.size(); ++t) {
          const auto& o = test[t];
          const PlacementResult* pr = detail::boardPoseOf(r, placements[o.placement], c);
          if (!pr) continue;
          std::vector<Eigen::Vector2d> uv;
          if (cr.time_offset.name.empty()) {
            uv = projectBoardCorners(cr.intrinsics, cr.T_platform_camera, pr->T_base_board, r.turntable, o.outer,
                                     o.inner, placements[o.placement].board, o.corner_ids);
          } else {
            // Each corner at the angles of its exposure (the camera's fitted clock offset, line delay).
            for (size_t k = 0; k < o.corners.size(); ++k) {
              const Eigen::Vector2d a =
                  exposureAngles(o, o.corners[k].y(), cr.time_offset.value, cr.line_delay.value);
              uv.push_back(projectBoardCorners(cr.intrinsics, cr.T_platform_camera, pr->T_base_board, r.turntable,
                                               a[0], a[1], placements[o.placement].board, {o.corner_ids[k]})[0]);
            }
          }
          double image2 = 0.0;
          for (size_t k = 0; k < uv.size(); ++k) {
            const double e2 = (uv[k] - o.corners[k]).squaredNorm();
            image2 += std::isfinite(e2) ? e2 : 1e6;
          }
          sum2 += image2;
          n += static_cast<long>(uv.size());
          // test holds this fold's images of camera c in the order of `mine` (f, f + folds, ...)
          const size_t slot = static_cast<size_t>(f) + t * static_cast<size_t>(folds);
          if (slot < per_image.size() && !uv.empty()) per_image[slot] = image2 / uv.size();
        }
      } catch (const CalibrationError&) {
        failed = true;
      }
    }
    mc.heldout_rms_px.push_back(failed || n == 0 ? std::numeric_limits<double>::infinity() : std::sqrt(sum2 / n));
    held_out_images.push_back(failed ? std::vector<double>() : per_image);
  }
  const size_t best = std::min_element(mc.heldout_rms_px.begin(), mc.heldout_rms_px.end()) - mc.heldout_rms_px.begin();
  if (!std::isfinite(mc.heldout_rms_px[best]))
    throw SolverFailure("model: auto for " + mc.camera + ": no candidate model could be fitted to its views");
  // The first candidate (in the order of preference) that predicts the held-out images as well as
  // the best one: its held-out mean squared error within `tie` (relative) of the best's, or not
  // significantly above it (the mean of the per-image differences over the same held-out images
  // within 2 standard errors: a paired comparison) while within kNearlyAsGood of it. A paired
  // test alone is no proof of "as good": one image the candidate fails badly inflates the
  // standard error as much as the mean (plumb_bob on a fisheye: held-out 6.7 px against 0.03).
  constexpr double kNearlyAsGood = 0.25;
  for (size_t k = 0; k < mc.candidates.size(); ++k) {
    if (!std::isfinite(mc.heldout_rms_px[k])) continue;
    const double b2 = mc.heldout_rms_px[best] * mc.heldout_rms_px[best];
    const double k2 = mc.heldout_rms_px[k] * mc.heldout_rms_px[k];
    bool not_worse = false;
    std::vector<double> d;
    for (size_t i = 0; i < mine.size(); ++i) {
      if (held_out_images[k].empty() || held_out_images[best].empty()) break;
      const double a = held_out_images[k][i], b = held_out_images[best][i];
      if (std::isfinite(a) && std::isfinite(b)) d.push_back(a - b);
    }
    if (d.size() >= 2 && k2 <= (1.0 + kNearlyAsGood) * b2) {
      double mean = 0.0, var = 0.0;
      for (double x : d) mean += x;
      mean /= d.size();
      for (double x : d) var += (x - mean) * (x - mean);
      var /= (d.size() - 1);
      not_worse = mean <= 2.0 * std::sqrt(var / d.size());
    }
    if (k == best || not_worse || k2 - b2 <= tie * b2) {
      mc.chosen = mc.candidates[k];
      break;
    }
  }
  std::ostringstream s;
  s << mc.camera << ": model: auto chose " << toString(mc.chosen) << " by held-out reprojection error (" << folds
    << "-fold cross-validation over its " << mine.size() << " images):";
  for (size_t k = 0; k < mc.candidates.size(); ++k) {
    s << (k ? ";" : "") << " " << toString(mc.candidates[k]) << " held-out ";
    if (std::isfinite(mc.heldout_rms_px[k])) s << detail::fmt(mc.heldout_rms_px[k], 4) << " px";
    else s << "failed";
    s << ", fit ";
    if (std::isfinite(mc.fit_rms_px[k])) s << detail::fmt(mc.fit_rms_px[k], 4) << " px";
    else s << "failed";
  }
  mc.summary = s.str();
  return mc;
}

}  // namespace

std::vector<ModelChoice> chooseCameraModels(std::vector<CameraSetup>* cameras,
                                            const std::vector<PlacementSetup>& placements,
                                            const std::vector<Observation>& observations, const SolveOptions& options,
                                            int folds, double tie) {
  if (folds < 2) throw InvalidInput("chooseCameraModels: at least 2 folds");
  SolveOptions quick = options;
  quick.compute_covariance = false;
  quick.progress = nullptr;
  quick.check_fit = false;  // each candidate's fit is judged by its held-out error here
  std::vector<CameraSetup>& cams = *cameras;
  std::vector<int> todo;
  for (size_t c = 0; c < cams.size(); ++c)
    if (cams[c].choose_model) {
      todo.push_back(static_cast<int>(c));
      detail::setCandidateModel(&cams[c], CameraModelKind::kPlumbBob);  // meanwhile
    }
  // Every camera is solved jointly with the others, so a camera still at a wrong model (plumb_bob
  // on a fisheye: residuals of a pixel) pulls the shared board pose and turntable model, and with
  // them the held-out errors of every other camera. So the choice goes round: each camera is
  // chosen again, with the others at their latest choice, until no choice changes (at most as
  // many rounds as cameras to choose, and 3).
  std::map<int, ModelChoice> choice;
  std::map<int, std::vector<CameraModelKind>> seen_with;  // the others' models at the last choice
  const int max_rounds = std::min<int>(3, std::max<size_t>(1, todo.size()));
  for (int round = 0; round < max_rounds; ++round) {
    bool changed = false;
    for (int c : todo) {
      std::vector<CameraModelKind> others;
      for (int o : todo)
        if (o != c) others.push_back(cams[o].model);
      if (choice.count(c) && seen_with[c] == others) continue;
      ModelChoice mc = chooseOne(c, cams, placements, observations, quick, folds, tie);
      seen_with[c] = others;
      if (!choice.count(c) || choice[c].chosen != mc.chosen) changed = true;
      detail::setCandidateModel(&cams[c], mc.chosen);
      choice[c] = mc;
    }
    if (!changed) break;
  }
  std::vector<ModelChoice> out;
  for (int c : todo) {
    cams[c].choose_model = false;
    out.push_back(choice[c]);
  }
  return out;
}

}  // namespace turntable_calibration
