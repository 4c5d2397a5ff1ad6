// The joint turntable calibration (calibration.h): the public entry points. The solve is split
// into its parts, one file each, around the parameter layout (parameter_layout.h); see
// calibration_internal.h for the list.
#include "turntable_calibration_core/calibration.h"

#include "calibration_internal.h"
#include "turntable_calibration_core/exceptions.h"
#include "turntable_calibration_core/pose.h"

#include <algorithm>
#include <map>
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

Eigen::Vector2d exposureAngles(const Observation& o, double row, double time_offset_s, double line_delay_us) {
  const double dt = row * line_delay_us * 1e-6 - time_offset_s;
  return Eigen::Vector2d(o.outer + o.outer_rate * dt, o.inner + o.inner_rate * dt);
}

std::vector<ParameterEstimate> CalibrationResult::allParameters() const {
  std::vector<ParameterEstimate> all;
  for (const auto& c : cameras) {
    all.insert(all.end(), c.intrinsic_parameters.begin(), c.intrinsic_parameters.end());
    all.insert(all.end(), c.pose_parameters.begin(), c.pose_parameters.end());
    // A camera's time, when it is modelled (named).
    for (const ParameterEstimate* e : {&c.time_offset, &c.line_delay})
      if (!e->name.empty()) all.push_back(*e);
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

// The observability report's lines on the cameras' time (clock offset, line delay) where it is
// modelled: the value, its 1-sigma or that it was given, and the motion it was seen through.
void timeReport(const std::vector<Observation>& observations, const SolveOptions& options, CalibrationResult* R) {
  for (size_t c = 0; c < R->cameras.size(); ++c) {
    const CameraResult& cr = R->cameras[c];
    if (cr.time_offset.name.empty()) continue;
    double max_rate = 0.0;
    for (const auto& o : observations)
      if (o.camera == static_cast<int>(c))
        max_rate = std::max({max_rate, std::abs(o.outer_rate), std::abs(o.inner_rate)});
    auto said = [](const ParameterEstimate& e, double scale, const char* unit, int prec) {
      std::string s = detail::fmt(e.value * scale, prec) + " " + unit;
      if (e.fixed) return s + " (given, held)";
      if (!e.observable || !std::isfinite(e.sigma)) return s + " (NOT constrained by the data)";
      return s + " +- " + detail::fmt(e.sigma * scale, prec) + " " + unit + " (estimated)";
    };
    std::string line = cr.name + ": clock offset " + said(cr.time_offset, 1e3, "ms", 3);
    if (options.estimate_rolling_shutter || cr.line_delay.value != 0.0)
      line += ", rolling-shutter line delay " + said(cr.line_delay, 1.0, "us per row", 3);
    line += "; its images' angular rates up to " + detail::fmt(max_rate * 180.0 / M_PI, 3) + " deg/s";
    R->observability_report.push_back(line);
  }
}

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
  for (const auto& c : cameras) P.time.push_back({{c.time_offset_s, c.rolling_shutter_line_delay_us}});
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

  // Covariance (as ceres::Covariance gives it, from the observability's normal matrix), scaled
  // by the given corner noise or the a-posteriori residual variance.
  R.sigma0_px = std::sqrt(2.0 * O.cost / std::max(1, nres - R.rank));
  Eigen::MatrixXd cov_all;  // over the ambient parameters of the free blocks
  bool have_cov = false;
  R.covariance_sigma_px = options.covariance_sigma_px > 0 ? options.covariance_sigma_px : R.sigma0_px;
  if (!(options.covariance_sigma_px > 0) && !O.angles.empty()) {
    Eigen::MatrixXd Ninv;
    const int dof = std::max(1, nres - R.rank);
    if (tangentCovariance(O.N, O.deficiency, &Ninv)) {
      bool floored = false;
      R.covariance_sigma_px = O.angles.cornerSigma(2.0 * O.cost, dof, Ninv, &floored);
      if (floored)
        R.warnings.push_back("the residuals are smaller than the paired angles' uncertainty alone would make them: "
                             "the angle sigmas (pairing.encoder_noise_arcsec, pairing.angle_accuracy_arcsec) are "
                             "too large, so the reported sigmas are too large as well (pessimistic: the angles' "
                             "share of every sigma is counted at the configured noise, and the corner noise left "
                             "after it is floored at a tenth of the residual); set pairing.encoder_noise_arcsec to "
                             "the turntable's measured noise at standstill (the spread of its joint states at rest)");
    }
  }
  // Images whose errors are correlated (fit_check.h test 5, SolveOptions::image_variance_inflation):
  // their camera's share of the information counts that many times less.
  const std::vector<Eigen::MatrixXd> inflation =
      options.compute_covariance
          ? imageInflationTerms(B, observations, options, R.covariance_sigma_px, static_cast<int>(placements.size()))
          : std::vector<Eigen::MatrixXd>();
  if (options.compute_covariance) {
    const double s = R.covariance_sigma_px;
    const Eigen::MatrixXd G = addTerms(O.G, sumTerms(inflation));
    have_cov = ambientCovariance(*B.problem, B.free_blocks, O.N, O.deficiency, s, &cov_all, G.size() ? &G : nullptr);
    if (!have_cov) R.warnings.push_back("the covariance could not be computed (the problem is too close to singular)");
  }
  R.covariance_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_cov).count();

  assembleResult(P, B, S.use, cov_all, have_cov, cameras, placements, observations, options, &R);
  // What each placement constrains, and what the boards' printed scale costs.
  observabilityReport(R, P, B, O.N, cameras, placements, observations, options, O.deficiency, O.angles, inflation);
  timeReport(observations, options, &R);
  assembleResiduals(S, observations, &R);
  return R;
}

}  // namespace

namespace {

// The effect of a held parameter on the result, accounted for as a "consider" parameter: the
// result `held` (k3 held at 0) and `shifted` (the same with k3 held at its 1-sigma, sigma) differ
// by the sensitivity of every estimate to it, Δ = x(σ) − x(0); each variance gains Δ² (each
// covariance ΔΔᵀ), so the sigmas include what the held value's own uncertainty does to them.
// `held_name` (e.g. "cam0.k3") and `held_sigma` name the held parameter and its 1-sigma.
void addHeldParameterEffect(const CalibrationResult& shifted, CalibrationResult* held, const std::string& held_name,
                            double held_sigma) {
  auto widen = [](std::vector<ParameterEstimate>& a, const std::vector<ParameterEstimate>& b) {
    for (size_t j = 0; j < a.size() && j < b.size(); ++j) {
      if (a[j].fixed || !a[j].observable || !std::isfinite(a[j].sigma)) continue;
      const double d = b[j].value - a[j].value;
      a[j].sigma = std::sqrt(a[j].sigma * a[j].sigma + d * d);
    }
  };
  for (size_t c = 0; c < held->cameras.size(); ++c) {
    CameraResult& h = held->cameras[c];
    const CameraResult& s = shifted.cameras[c];
    const std::vector<double> a = toParameters(h.model, h.intrinsics), b = toParameters(h.model, s.intrinsics);
    Eigen::VectorXd d(a.size());
    for (size_t j = 0; j < a.size(); ++j) d[j] = b[j] - a[j];
    // Held entries stay held (their rows are zero in the covariance).
    for (size_t j = 0; j < a.size() && j < h.intrinsic_parameters.size(); ++j)
      if (h.intrinsic_parameters[j].fixed) d[j] = 0.0;
    if (h.intrinsics_covariance.rows() == d.size()) h.intrinsics_covariance += d * d.transpose();
    widen(h.intrinsic_parameters, s.intrinsic_parameters);
    widen(h.pose_parameters, s.pose_parameters);
    Eigen::Matrix<double, 6, 1> dp;
    for (int j = 0; j < 6; ++j)
      dp[j] = j < static_cast<int>(s.pose_parameters.size()) ? s.pose_parameters[j].value - h.pose_parameters[j].value
                                                              : 0.0;
    h.pose_covariance += dp * dp.transpose();
    // The projection grid: each grid point (held in the base at the zero pose, as the grid
    // defines it) projected through the shifted result.
    auto& pu = h.projection_uncertainty;
    if (!pu.empty()) {
      const Eigen::Isometry3d T_B_C = platformPose(0, 0, held->turntable) * h.T_platform_camera;
      const Eigen::Isometry3d T_C_B = (platformPose(0, 0, shifted.turntable) * s.T_platform_camera).inverse();
      for (size_t j = 0; j < pu.v.size(); ++j)
        for (size_t i = 0; i < pu.u.size(); ++i) {
          double& sg = pu.sigma_px[j][i];
          if (!std::isfinite(sg)) continue;
          const Eigen::Vector2d uv(pu.u[i], pu.v[j]);
          const Eigen::Vector3d X_B = T_B_C * (pu.distance_m * h.intrinsics.unproject(uv).normalized());
          Eigen::Vector2d moved;
          if (!s.intrinsics.project(T_C_B * X_B, &moved) || !moved.allFinite()) {
            sg = std::numeric_limits<double>::infinity();
            continue;
          }
          sg = std::sqrt(sg * sg + (moved - uv).squaredNorm());
        }
    }
  }
  for (size_t k = 0; k < held->camera_to_camera.size() && k < shifted.camera_to_camera.size(); ++k) {
    RelativePose& h = held->camera_to_camera[k];
    const RelativePose& s = shifted.camera_to_camera[k];
    if (!h.observable) continue;
    Eigen::Matrix<double, 6, 1> d;
    d.head<3>() = rotationVector(s.T_from_to.linear() * h.T_from_to.linear().transpose());
    d.tail<3>() = s.T_from_to.translation() - h.T_from_to.translation();
    h.covariance += d * d.transpose();
    for (int i = 0; i < 3; ++i) {
      h.rotation_sigma[i] = std::sqrt(h.rotation_sigma[i] * h.rotation_sigma[i] + d[i] * d[i]);
      h.translation_sigma[i] = std::sqrt(h.translation_sigma[i] * h.translation_sigma[i] + d[3 + i] * d[3 + i]);
    }
  }
  // The model's joint covariance (calibration.yaml model_covariance, which the re-verification
  // holds the stored model's uncertainty with) gains the same: the held parameter joins it, with
  // its variance σ² and its covariance Δ σ with every other parameter, and the others gain ΔΔᵀ
  // (v vᵀ for v = [Δ; σ]). Parameters are matched by name.
  if (held->model_covariance.rows() == static_cast<int>(held->model_covariance_parameters.size()) &&
      held->model_covariance.rows() > 0 && !held_name.empty() && std::isfinite(held_sigma)) {
    auto valuesByName = [](const CalibrationResult& r) {
      std::map<std::string, double> v;
      for (const auto& c : r.cameras) {
        for (const auto& e : c.intrinsic_parameters) v[e.name] = e.value;
        for (const auto& e : c.pose_parameters) v[e.name] = e.value;
      }
      for (const auto& e : r.turntable_parameters) v[e.name] = e.value;
      return v;
    };
    const std::map<std::string, double> shifted_value = valuesByName(shifted), held_value = valuesByName(*held);
    auto& names = held->model_covariance_parameters;
    int at = static_cast<int>(std::find(names.begin(), names.end(), held_name) - names.begin());
    if (at == static_cast<int>(names.size())) {
      names.push_back(held_name);
      Eigen::MatrixXd grown = Eigen::MatrixXd::Zero(at + 1, at + 1);
      grown.topLeftCorner(at, at) = held->model_covariance;
      held->model_covariance = grown;
    }
    const int n = held->model_covariance.rows();
    Eigen::VectorXd v = Eigen::VectorXd::Zero(n);
    for (int k = 0; k < n; ++k) {
      if (k == at) continue;
      const auto a = held_value.find(names[k]), b = shifted_value.find(names[k]);
      if (a != held_value.end() && b != shifted_value.end()) v[k] = b->second - a->second;
    }
    v[at] = held_sigma;
    held->model_covariance += v * v.transpose();
  }
  widen(held->turntable_parameters, shifted.turntable_parameters);
  for (size_t p = 0; p < held->placements.size() && p < shifted.placements.size(); ++p)
    widen(held->placements[p].pose_parameters, shifted.placements[p].pose_parameters);
}

CalibrationResult calibrateChosen(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                                  const std::vector<Observation>& observations, const SolveOptions& options);

// Tests 2 and 4 of the fit check (fit_check.h): the single changes of the model that could explain
// a misfit, each solved in the joint problem; the one that explains it is named.
namespace {

// One change of the model to try: its setups, placements and observations as solved.
struct Hypothesis {
  std::string kind;  // lens, camera_moved, board_moved, outer_scale, inner_scale
  int camera = -1;   // the camera it is about (-1: none in particular)
  std::string model;                // lens: the model tried
  std::string before, after;        // moves: the images on either side
  int first_later = -1;             // moves: index (into the solved observations) of the first later image
  std::vector<CameraSetup> cameras;
  std::vector<PlacementSetup> placements;
  std::vector<Observation> observations;
  SolveOptions options;
  // Its outcome.
  bool solved = false;
  CalibrationResult result;
  FitCheck fit;
  double cost = std::numeric_limits<double>::infinity();  // Σ corners · rms² over the cameras
};

double totalCost(const CalibrationResult& r) {
  double s = 0.0;
  for (const auto& c : r.cameras) s += c.num_corners * c.rms_px * c.rms_px;
  return s;
}

// The observations after `split_stamp` (of `camera` only, or of every camera when camera < 0) on
// placements of their own ("<name> (moved)"), the board pose they show estimated apart.
void splitAt(double split_stamp, int camera, Hypothesis* h) {
  const size_t np = h->placements.size();
  std::vector<int> moved(np, -1);
  for (auto& o : h->observations) {
    if (o.stamp <= split_stamp || (camera >= 0 && o.camera != camera)) continue;
    if (moved[o.placement] < 0) {
      PlacementSetup p = h->placements[o.placement];
      p.name += " (moved)";
      moved[o.placement] = static_cast<int>(h->placements.size());
      h->placements.push_back(p);
    }
    o.placement = moved[o.placement];
  }
}

void solve(Hypothesis* h, const FitCheckOptions& fo) {
  try {
    h->result = calibrateChosen(h->cameras, h->placements, h->observations, h->options);
    if (!h->result.usable()) return;
    h->fit = checkFit(FittedModel::fromResult(h->result, h->placements, h->observations), h->observations, fo);
    h->cost = totalCost(h->result);
    h->solved = true;
  } catch (const CalibrationError&) {
  }
}

// The board pose the later images of a move show against the earlier one, in the camera frame at
// the first later image: (rotation angle, translation norm).
std::pair<double, double> moveSize(const Hypothesis& h) {
  if (h.first_later < 0) return {0.0, 0.0};
  const Observation& o = h.observations[h.first_later];
  const CalibrationResult& r = h.result;
  const PlacementResult* later = detail::boardPoseOf(r, h.placements[o.placement], o.camera);
  const std::string base = h.placements[o.placement].name.substr(0, h.placements[o.placement].name.size() - 8);
  const PlacementResult* earlier = nullptr;
  for (const auto& p : h.placements)
    if (p.name == base) earlier = detail::boardPoseOf(r, p, o.camera);
  if (!later || !earlier) return {0.0, 0.0};
  const CameraResult& c = r.cameras[o.camera];
  const Eigen::Isometry3d T_C_B = c.T_platform_camera.inverse() * platformPose(o.outer, o.inner, r.turntable).inverse();
  const Eigen::Isometry3d d = (T_C_B * later->T_base_board) * (T_C_B * earlier->T_base_board).inverse();
  return {Eigen::AngleAxisd(d.linear()).angle(), d.translation().norm()};
}

}  // namespace

void explainMisfits(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                    const std::vector<Observation>& all_observations, const SolveOptions& options,
                    const CalibrationResult& R, FitCheck* fc) {
  // The observations the result was solved from (single outliers left out).
  std::vector<Observation> observations;
  for (const auto& o : all_observations)
    if (std::find(fc->left_out.begin(), fc->left_out.end(), o.image_id) == fc->left_out.end()) observations.push_back(o);
  SolveOptions quick = options;
  quick.compute_covariance = false;
  quick.check_fit = false;
  quick.progress = nullptr;
  FitCheckOptions fo = options.fit_check;
  fo.num_threads = std::max(fo.num_threads, options.num_threads);
  const size_t nc = std::min(cameras.size(), fc->cameras.size());
  Hypothesis base;
  base.cameras = cameras;
  base.placements = placements;
  base.observations = observations;
  base.options = quick;
  const double cost0 = totalCost(R);
  double floor = 0.0;
  for (const auto& c : fc->cameras) floor += c.num_corners * c.free_rms_px * c.free_rms_px;

  std::vector<Hypothesis> tried;
  // Test 4: the other lens models, for a camera that fails or fits far above its corner noise.
  for (size_t c = 0; c < nc; ++c) {
    const CameraFit& cf = fc->cameras[c];
    const double per_coordinate = cf.free_rms_px / std::sqrt(2.0);
    const bool noisy = cf.corner_sigma_px > 0 && per_coordinate > fo.alternative_above_corner_sigmas * cf.corner_sigma_px;
    const bool pattern = cf.lens_ratio > fo.max_lens_ratio && cf.lens_max_z > 5.0;  // test 3
    if (cf.passed() && !noisy && !pattern) continue;
    for (CameraModelKind kind : candidateModels()) {
      if (kind == cameras[c].model ||
          (kind == CameraModelKind::kPlumbBob && cameras[c].model == CameraModelKind::kPlumbBobSingleF))
        continue;
      Hypothesis h = base;
      h.kind = "lens";
      h.camera = static_cast<int>(c);
      h.model = toString(kind);
      h.cameras[c].choose_model = false;
      detail::setCandidateModel(&h.cameras[c], kind);
      solve(&h, fo);
      if (!h.solved) continue;
      CameraFit& mine = fc->cameras[c];
      if (mine.alternative_model.empty() || h.result.cameras[c].rms_px < mine.alternative_rms_px) {
        mine.alternative_model = h.model;
        mine.alternative_rms_px = h.result.cameras[c].rms_px;
      }
      // A lens misfit: another model halves the residual.
      if (h.result.cameras[c].rms_px < fo.alternative_ratio * R.cameras[c].rms_px) tried.push_back(std::move(h));
    }
  }
  // Test 2, for the camera that fails worst: moves between its consecutive images, the scales.
  int worst = -1;
  for (size_t c = 0; c < nc; ++c)
    if (fc->cameras[c].pose_misfit && (worst < 0 || fc->cameras[c].pose_ratio > fc->cameras[worst].pose_ratio))
      worst = static_cast<int>(c);
  const bool lens_found = !tried.empty();
  // A camera clock off the turntable's: images paired during a sweep, their cameras' clock offsets
  // not estimated. Tried first (one solve, with them estimated); when it makes every camera pass,
  // the moves are not searched.
  bool clock_found = false;
  const bool sweep = std::any_of(observations.begin(), observations.end(), [](const Observation& o) {
    return std::abs(o.outer_rate) >= kMinObservableRate || std::abs(o.inner_rate) >= kMinObservableRate;
  });
  if (worst >= 0 && !lens_found && sweep && !options.estimate_time_offset) {
    Hypothesis h = base;
    h.kind = "time_offset";
    h.options.estimate_time_offset = true;
    solve(&h, fo);
    if (h.solved) {
      // The camera it is about: the largest offset found.
      double largest = -1.0;
      for (size_t c = 0; c < h.result.cameras.size() && c < nc; ++c)
        if (std::abs(h.result.cameras[c].time_offset.value) > largest) {
          largest = std::abs(h.result.cameras[c].time_offset.value);
          h.camera = static_cast<int>(c);
        }
      clock_found = h.fit.passed() && h.camera >= 0;
      tried.push_back(std::move(h));
    }
  }
  if (worst >= 0 && !lens_found && !clock_found) {
    std::vector<int> mine;
    for (size_t i = 0; i < observations.size(); ++i)
      if (observations[i].camera == worst) mine.push_back(static_cast<int>(i));
    std::stable_sort(mine.begin(), mine.end(),
                     [&](int a, int b) { return observations[a].stamp < observations[b].stamp; });
    const int n = static_cast<int>(mine.size());
    auto move = [&](int k, bool board) {
      // The first k images of `worst` before the move, the rest after.
      Hypothesis h = base;
      h.kind = board ? "board_moved" : "camera_moved";
      h.camera = worst;
      const Observation& a = observations[mine[k - 1]];
      const Observation& b = observations[mine[k]];
      h.before = a.image_id;
      h.after = b.image_id;
      h.first_later = mine[k];
      splitAt(0.5 * (a.stamp + b.stamp), board ? -1 : worst, &h);
      solve(&h, fo);
      return h;
    };
    if (n >= 6) {
      // Coarse: about 10 moments over the sweep; then every image around the best.
      const int step = std::max(1, (n - 5) / 10);
      for (bool board : {false, true}) {
        int best_k = -1;
        double best_cost = std::numeric_limits<double>::infinity();
        for (int k = 3; k <= n - 3; k += step) {
          Hypothesis h = move(k, board);
          if (h.solved && h.cost < best_cost) {
            best_cost = h.cost;
            best_k = k;
          }
        }
        if (best_k < 0) continue;
        Hypothesis best = move(best_k, board);
        for (int k = std::max(3, best_k - step + 1); k <= std::min(n - 3, best_k + step - 1); ++k) {
          if (k == best_k) continue;
          Hypothesis h = move(k, board);
          if (h.solved && h.cost < best.cost) best = std::move(h);
        }
        if (best.solved) tried.push_back(std::move(best));
      }
    }
    for (bool outer : {true, false}) {
      if (outer ? options.estimate_outer_scale : options.estimate_inner_scale) continue;
      Hypothesis h = base;
      h.kind = outer ? "outer_scale" : "inner_scale";
      h.camera = worst;
      (outer ? h.options.estimate_outer_scale : h.options.estimate_inner_scale) = true;
      solve(&h, fo);
      if (h.solved) tried.push_back(std::move(h));
    }
  }
  // The hypothesis that makes every camera pass with the least cost; else the one that removes
  // most of the excess cost, if at least 60 % of it.
  const Hypothesis* chosen = nullptr;
  for (const auto& h : tried)
    if (h.fit.passed() && (!chosen || h.cost < chosen->cost)) chosen = &h;
  double share = 0.0;
  if (!chosen) {
    for (const auto& h : tried) {
      const double s = (cost0 - h.cost) / std::max(1e-300, cost0 - floor);
      if (s >= 0.6 && s > share) {
        share = s;
        chosen = &h;
      }
    }
  }
  if (!chosen) return;
  // A move of the camera and a move of the board fit alike when no other camera saw the board on
  // both sides of it: then both are named.
  bool either = false;
  if (chosen->kind == "camera_moved" || chosen->kind == "board_moved") {
    const std::string other = chosen->kind == "camera_moved" ? "board_moved" : "camera_moved";
    for (const auto& h : tried)
      if (h.kind == other && h.before == chosen->before && h.fit.passed() == chosen->fit.passed() &&
          h.cost <= chosen->cost + 0.1 * std::max(1e-300, cost0 - floor))
        either = true;
  }
  share = std::min(1.0, std::max(0.0, (cost0 - chosen->cost) / std::max(1e-300, cost0 - floor)));
  const int c = chosen->camera;
  CameraFit& cf = fc->cameras[c];
  cf.explanation = chosen->kind;
  cf.explained_share = share;
  const std::string pct = detail::fmt(100.0 * share, 0) + " % of the misfit";
  std::string cause, advice;
  if (chosen->kind == "lens") {
    cf.lens_misfit = true;
    const double fov = chosen->result.cameras[c].intrinsics.diagonalFieldOfViewDeg();
    cause = "its lens is not " + toString(cameras[c].model) + ": " + toString(cameras[c].model) + " leaves " +
            detail::fmt(R.cameras[c].rms_px, 3) + " px of residual, " + chosen->model + " " +
            detail::fmt(chosen->result.cameras[c].rms_px, 3) + " px";
    if (cf.corner_sigma_px > 0) cause += " (the corner noise is " + detail::fmt(cf.corner_sigma_px, 3) + " px)";
    if (std::isfinite(fov)) cause += "; its field of view is " + detail::fmt(fov, 0) + "° across the diagonal";
    cause += ": use model: " + chosen->model + " (or model: auto) for " + cf.camera;
    advice = "use model: " + chosen->model + " (or model: auto) for " + cf.camera;
  } else if (chosen->kind == "camera_moved" || chosen->kind == "board_moved") {
    const auto size = moveSize(*chosen);
    cf.step_last_before = chosen->before;
    cf.step_first_image = chosen->after;
    cf.step_rotation_rad = size.first;
    cf.step_translation_m = size.second;
    const bool board = chosen->kind == "board_moved";
    if (either) cf.explanation = "camera_or_board_moved";
    cause = std::string(either ? "the camera or the board (the images cannot tell which: no other camera saw the "
                                 "board on both sides)"
                               : board ? "the board" : "the camera") + " moved between " + chosen->before + " and " +
            chosen->after + ": the board pose its images show changed there by " +
            detail::fmt(size.first * 180.0 / M_PI * 3600.0, 0) + " arcsec and " + detail::fmt(size.second * 1e3, 2) +
            " mm, and with that move the images fit (" + pct + ")";
    advice = either  ? "check " + cf.camera + "'s mount and the board's stand, then capture the sweep again"
             : board ? "fix the board's stand and capture the sweep again"
                     : "check " + cf.camera + "'s mount (a knock, a loose screw) and capture the sweep again";
  } else if (chosen->kind == "time_offset") {
    std::string offsets;
    for (const auto& cr : chosen->result.cameras)
      offsets += (offsets.empty() ? "" : ", ") + cr.name + " " + detail::fmt(cr.time_offset.value * 1e3, 1) + " ms";
    cause = cf.camera + "'s clock is off the turntable's by " +
            detail::fmt(chosen->result.cameras[c].time_offset.value * 1e3, 1) + " ms (camera minus turntable): its "
            "images were paired with the angles of another moment of the sweep; with the cameras' clock offsets "
            "estimated (" + offsets + ") the images fit (" + pct + ")";
    advice = "set solver.estimate_time_offset: true (or synchronise " + cf.camera + "'s clock) and calibrate again";
  } else {
    const bool outer = chosen->kind == "outer_scale";
    const std::string axis = outer ? "outer" : "inner";
    for (const auto& e : chosen->result.turntable_parameters)
      if (e.name.find(axis + "_scale") != std::string::npos) cf.scale_error = e.value;
    cause = "the " + axis + " encoder's scale is off by " + detail::fmt(cf.scale_error * 100.0, 3) +
            " % (with it estimated the images fit: " + pct + ")";
    advice = "set solver.estimate_" + axis + "_scale: true (or check the " + axis + " encoder) and calibrate again";
  }
  cf.causes.assign(1, cause);
  cf.advice = advice;
  cf.collateral_of.clear();
  const std::string label = chosen->kind == "lens" ? "lens model"
                            : chosen->kind.find("moved") != std::string::npos
                                ? "move between " + chosen->before + " and " + chosen->after
                            : chosen->kind == "time_offset" ? std::string("clock offset")
                                : std::string(chosen->kind == "outer_scale" ? "outer" : "inner") + " encoder scale";
  // The other cameras that failed and pass under it failed because of it.
  for (size_t o = 0; o < nc; ++o) {
    if (static_cast<int>(o) == c || fc->cameras[o].passed() || o >= chosen->fit.cameras.size() ||
        !chosen->fit.cameras[o].passed())
      continue;
    CameraFit& other = fc->cameras[o];
    other.collateral_of = cf.camera;
    other.causes.assign(1, "its misfit goes with " + cf.camera + "'s (" + label + "): with that accounted for it fits "
                           "(residual " + detail::fmt(chosen->result.cameras[o].rms_px, 3) + " px)");
    other.advice = advice;
  }
}

// The goodness-of-fit check (fit_check.h) of a usable result: single outlier images are left out
// and the problem solved again without them (their indices mapped back to `observations`); then
// a camera that fails makes the result unusable, or with accept_misfit a warning that comes first.
void checkAndRefit(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                   const std::vector<Observation>& observations, const SolveOptions& options, CalibrationResult* R) {
  FitCheckOptions fo = options.fit_check;
  fo.num_threads = std::max(fo.num_threads, options.num_threads);
  FitCheck fc = checkFit(FittedModel::fromResult(*R, placements, observations), observations, fo);
  // Single outlier images, one at a time: the worst image, when it is far beyond what noise
  // explains and far beyond the others of its camera (4x their median: one image unlike the rest,
  // not a camera that fits badly as a whole), is left out and the problem solved again; at most a
  // tenth of a camera's images. The removals stand only if the fit then passes.
  std::vector<Observation> kept = observations;
  std::vector<int> original(observations.size());
  for (size_t i = 0; i < original.size(); ++i) original[i] = static_cast<int>(i);
  std::vector<std::string> left;
  std::vector<int> left_per_camera(cameras.size(), 0), images_per_camera(cameras.size(), 0);
  for (const auto& o : observations)
    if (o.camera >= 0 && o.camera < static_cast<int>(cameras.size())) ++images_per_camera[o.camera];
  CalibrationResult current = *R;
  FitCheck current_fit = fc;
  for (int round = 0; round < 20; ++round) {
    auto badness = [&](const ImageFit& im) { return std::max(im.pose_ratio, im.free_ratio / 1.5); };
    const ImageFit* worst = nullptr;
    for (const auto& im : current_fit.images)
      if (!worst || badness(im) > badness(*worst)) worst = &im;
    if (!worst || badness(*worst) < fo.max_image_ratio) break;
    std::vector<double> others;
    for (const auto& im : current_fit.images)
      if (im.camera == worst->camera && &im != worst) others.push_back(badness(im));
    if (others.size() < 3) break;
    std::nth_element(others.begin(), others.begin() + others.size() / 2, others.end());
    if (badness(*worst) < 4.0 * others[others.size() / 2]) break;
    const int cam = worst->camera;
    if (left_per_camera[cam] + 1 > std::max(1, images_per_camera[cam] / 10)) break;
    const int at = worst->observation;  // index into `kept`
    const std::string name = worst->image_id;
    std::vector<Observation> fewer = kept;
    std::vector<int> fewer_original = original;
    fewer.erase(fewer.begin() + at);
    fewer_original.erase(fewer_original.begin() + at);
    CalibrationResult again;
    try {
      again = calibrateChosen(cameras, placements, fewer, options);
    } catch (const CalibrationError&) {
      break;  // without it the data no longer suffice
    }
    if (!again.usable()) break;
    kept = fewer;
    original = fewer_original;
    left.push_back(name);
    ++left_per_camera[cam];
    current = again;
    current_fit = checkFit(FittedModel::fromResult(current, placements, kept), kept, fo);
  }
  // Test 5 (fit_check.h): cameras whose images repeat each other's errors are solved again with
  // their share of the covariance inflated (the same estimate; sigmas that hold).
  auto inflate = [&](CalibrationResult* res, const FitCheck& fit, const std::vector<Observation>& obs) {
    if (!options.compute_covariance || !fit.inflated() || !options.image_variance_inflation.empty()) return;
    SolveOptions inflated = options;
    inflated.image_variance_inflation = fit.varianceInflation();
    CalibrationResult again;
    try {
      again = calibrateChosen(cameras, placements, obs, inflated);
    } catch (const CalibrationError&) {
      return;
    }
    if (!again.usable()) return;
    for (const auto& cf : fit.cameras) {
      if (!(cf.variance_inflation > 1.0)) continue;
      again.warnings.push_back(
          cf.camera + ": neighbouring images repeat each other's errors (the residuals of images within " +
          detail::fmt(cf.error_correlation_radius_px, 0) + " px of motion of each other correlate: " +
          detail::fmt(cf.error_correlation, 2) + " beyond independent images, " + detail::fmt(cf.error_correlation_z, 0) +
          " standard errors), so its " + std::to_string(cf.num_images) + " images count as " +
          std::to_string(static_cast<int>(std::round(cf.num_images / cf.variance_inflation))) +
          " independent ones: its sigmas (intrinsics, mount, camera-to-camera) carry that, x" +
          detail::fmt(std::sqrt(cf.variance_inflation), 2) + " on its own share; more images of the same poses will "
          "not lower them, other angles or placements will");
    }
    *res = again;
  };
  if (!left.empty() && current_fit.passed()) {
    inflate(&current, current_fit, kept);
    for (auto& im : current_fit.images) im.observation = original[im.observation];
    for (auto& ir : current.images) ir.observation = original[ir.observation];
    for (auto& cr : current.corners) cr.observation = original[cr.observation];
    fc = current_fit;
    fc.left_out = left;
    std::string names;
    for (const auto& n : left) names += (names.empty() ? "" : ", ") + n;
    current.warnings.insert(current.warnings.begin(),
                            std::to_string(left.size()) + " image(s) left out, each fitting far worse than the others "
                            "(a moved board, a bad detection or motion blur in that image alone): " + names);
    *R = current;
  } else {
    inflate(R, fc, observations);
  }
  explainMisfits(cameras, placements, observations, options, *R, &fc);
  R->fit = fc;
  if (fc.passed()) return;
  for (const auto& f : fc.failures()) {
    if (options.accept_misfit)
      R->warnings.insert(R->warnings.begin(), "MISFIT (solver.accept_misfit: written all the same) " + f);
    else
      R->errors.push_back("the fit fails, so the result is not reported: " + f);
  }
}

}  // namespace

CalibrationResult calibrate(const std::vector<CameraSetup>& setups, const std::vector<PlacementSetup>& placements,
                            const std::vector<Observation>& observations, const SolveOptions& options) {
  // model: auto first (model_selection.cpp), then the solve with the chosen models.
  std::vector<ModelChoice> choices;
  std::vector<CameraSetup> chosen = setups;
  if (std::any_of(setups.begin(), setups.end(), [](const CameraSetup& c) { return c.choose_model; }))
    choices = chooseCameraModels(&chosen, placements, observations, options);
  CalibrationResult out = calibrateChosen(chosen, placements, observations, options);
  if (options.check_fit && out.usable()) checkAndRefit(chosen, placements, observations, options, &out);
  out.model_choices = choices;
  for (const auto& c : choices) out.observability_report.push_back(c.summary);
  return out;
}

namespace {

CalibrationResult calibrateChosen(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                                  const std::vector<Observation>& observations, const SolveOptions& options) {
  CalibrationResult r = calibrateOnce(cameras, placements, observations, options);
  if (!options.refit_folded_with_k3_fixed) return r;
  std::vector<CameraSetup> refit = cameras;
  std::vector<std::string> names;
  std::vector<int> held;
  std::vector<double> k3_sigma;
  for (size_t c = 0; c < cameras.size(); ++c) {
    const auto& f = cameras[c].fixed;
    // Only plumb_bob's k3 is held this way; a rational or fisheye fit that folds back stays an
    // error of the result (result_assembly.cpp).
    if (distortionModelOf(cameras[c].model) != DistortionModel::kPlumbBob) continue;
    if (r.cameras[c].distortion_monotonic || std::find(f.begin(), f.end(), "k3") != f.end()) continue;
    refit[c].fixed.push_back("k3");
    refit[c].initial.dist[4] = 0.0;
    // The data's own reach for k3: its free fit and that fit's 1-sigma, whichever is larger.
    double sigma = std::abs(r.cameras[c].intrinsics.dist[4]);
    for (const auto& e : r.cameras[c].intrinsic_parameters)
      if (e.name == cameras[c].name + ".k3" && std::isfinite(e.sigma)) sigma = std::max(sigma, e.sigma);
    held.push_back(static_cast<int>(c));
    k3_sigma.push_back(sigma);
    names.push_back(cameras[c].name + " (fitted k3 " + detail::fmt(r.cameras[c].intrinsics.dist[4], 4) + " folds back " +
                    detail::fmt(r.cameras[c].intrinsics.foldBackRadiusPixels(), 0) + " px from the principal point)");
  }
  if (names.empty()) return r;
  CalibrationResult r2 = calibrateOnce(refit, placements, observations, options);
  // The held k3 is not exact: its uncertainty (k3_sigma) is carried into every sigma, the
  // camera-to-camera ones and the projection grid included (a solve per held k3, at +1 sigma).
  const bool account = options.compute_covariance && r2.usable();
  for (size_t h = 0; h < held.size() && account; ++h) {
    std::vector<CameraSetup> shifted = refit;
    shifted[held[h]].initial.dist[4] = k3_sigma[h];
    SolveOptions quiet = options;
    quiet.progress = nullptr;
    const CalibrationResult r3 = calibrateOnce(shifted, placements, observations, quiet);
    if (!r3.usable()) continue;
    addHeldParameterEffect(r3, &r2, cameras[held[h]].name + ".k3", k3_sigma[h]);
    for (auto& e : r2.cameras[held[h]].intrinsic_parameters)
      if (e.name == cameras[held[h]].name + ".k3") e.sigma = k3_sigma[h];
  }
  if (account) detail::projectionUncertaintyWarnings(options, &r2);
  for (size_t h = 0; h < names.size(); ++h)
    r2.warnings.push_back(names[h] + ": the views do not constrain k3 at the image corners, so it was held at 0 (1-sigma " +
                          detail::fmt(k3_sigma[h], 4) + ", the data's own reach for it) and the camera solved again; "
                          "every sigma, the camera-to-camera ones and the projection uncertainty included, carries "
                          "the effect of that held k3. Views that bring the board into the image corners (the "
                          "coverage plan) let k3 be estimated; if they do and plumb_bob still folds back, the lens "
                          "needs model: rational_polynomial (or equidistant for a fisheye).");
  return r2;
}

}  // namespace

}  // namespace turntable_calibration
