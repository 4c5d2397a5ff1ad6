// Predicted uncertainty of a planned sweep: exact corners, the core's covariance, the Fisher
// information of candidate poses, greedy selection, and noisy simulation (predictor.h).
#include "turntable_calibration_prediction/predictor.h"

#include "rig_sim/synthetic_observations.h"

#include "turntable_calibration_core/covariance.h"
#include "turntable_calibration_core/exceptions.h"
#include "turntable_calibration_core/exposure_interpolation.h"
#include "turntable_calibration_core/parameter_layout.h"
#include "turntable_calibration_core/pose.h"
#include "turntable_calibration_core/projection_uncertainty.h"
#include "turntable_calibration_core/visibility.h"
#include "turntable_calibration_core/problem.h"
#include "turntable_calibration_core/verification.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <random>

namespace turntable_calibration_prediction {

namespace {

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

tc::SolveOptions solveOptions(const RigDescription& rig) {
  tc::SolveOptions o;
  o.shared_board_pose = rig.shared_board_pose;
  o.estimate_non_orthogonality = rig.estimate_non_orthogonality;
  o.estimate_axis_offset = rig.estimate_axis_offset;
  o.estimate_outer_scale = rig.estimate_outer_scale;
  o.estimate_inner_scale = rig.estimate_inner_scale;
  return o;
}

std::vector<tc::PlacementSetup> placementSetups(const RigDescription& rig) {
  std::vector<tc::PlacementSetup> out;
  for (const auto& p : rig.placements) {
    tc::PlacementSetup s;
    s.name = p.name;
    s.board = p.board;
    out.push_back(s);
  }
  return out;
}

// The rig's cameras as the core's setups, started from the nominal values.
std::vector<tc::CameraSetup> cameraSetups(const RigDescription& rig) {
  std::vector<tc::CameraSetup> setups;
  for (const auto& c : rig.cameras) {
    tc::CameraSetup s;
    s.name = c.name;
    s.model = c.model;
    s.initial = c.intrinsics;
    s.fixed = c.fixed;
    s.has_initial_pose = true;
    s.T_platform_camera = c.T_platform_camera;
    setups.push_back(s);
  }
  return setups;
}

PairSigmas pairFromCovariance(const std::string& from, const std::string& to, const Eigen::Matrix<double, 6, 6>& C) {
  PairSigmas s;
  s.from = from;
  s.to = to;
  for (int i = 0; i < 3; ++i) {
    s.rotation_sigma[i] = std::sqrt(std::max(0.0, C(i, i)));
    s.translation_sigma[i] = std::sqrt(std::max(0.0, C(3 + i, 3 + i)));
  }
  return s;
}

}  // namespace

int RigDescription::cameraIndex(const std::string& name) const {
  for (size_t i = 0; i < cameras.size(); ++i)
    if (cameras[i].name == name) return static_cast<int>(i);
  throw tc::InvalidInput("unknown camera '" + name + "'");
}

int RigDescription::placementIndex(const std::string& name) const {
  for (size_t i = 0; i < placements.size(); ++i)
    if (placements[i].name == name) return static_cast<int>(i);
  throw tc::InvalidInput("unknown board placement '" + name + "'");
}

std::vector<std::pair<long, double>> movingAngleWeights(const RigDescription::MovingPairing& mv, double t) {
  if (!(mv.joint_state_rate_hz > 0) || !std::isfinite(mv.joint_state_rate_hz))
    throw tc::InvalidInput("moving pairing: joint_state_rate_hz must be > 0 for poses with a time");
  if (!std::isfinite(t)) throw tc::InvalidInput("moving pairing: the pose's time is not finite");
  const double dt = 1.0 / mv.joint_state_rate_hz, e = std::max(0.0, mv.exposure), tm = t + 0.5 * e;
  tc::InterpolationCriterion c;  // the core's fit; its tests see only the tiny changes below
  c.window = mv.window;
  c.encoder_noise = 1.0;         // unit noise: a change of 1e-6 is far inside every test's limit
  c.max_gap = 1.5 * dt;          // joint states at a steady rate (the pairing's max_gap is the rig's to meet)
  c.validate();
  const long lo = static_cast<long>(std::floor(std::min(t, tm - 0.5 * c.window) / dt)) - 3;
  const long hi = static_cast<long>(std::ceil(std::max(t + e, tm + 0.5 * c.window) / dt)) + 3;
  std::vector<tc::EncoderSample> s(static_cast<size_t>(hi - lo + 1));
  for (long m = lo; m <= hi; ++m) s[static_cast<size_t>(m - lo)].t = static_cast<double>(m) * dt;
  const tc::ExposureAngles base = tc::interpolateExposure(c, s, t, e);
  if (!base.ok) throw tc::InvalidInput("moving pairing: " + base.reason);
  constexpr double kImpulse = 1e-6;
  std::vector<std::pair<long, double>> w;
  for (long m = lo; m <= hi; ++m) {
    const size_t j = static_cast<size_t>(m - lo);
    if (s[j].t < base.window_start - 1e-9 || s[j].t > base.window_end + 1e-9) continue;
    s[j].outer = kImpulse;
    const tc::ExposureAngles r = tc::interpolateExposure(c, s, t, e);
    s[j].outer = 0.0;
    if (!r.ok || r.window != base.window)
      throw tc::InvalidInput("moving pairing: internal: the fit's window changed under a change of one sample");
    w.emplace_back(m, (r.outer - base.outer) / kImpulse);
  }
  return w;
}

tc::Observation exactObservation(const RigDescription& rig, const PlannedPose& pose, std::string* why) {
  if (pose.camera < 0 || pose.camera >= static_cast<int>(rig.cameras.size()) || pose.placement < 0 ||
      pose.placement >= static_cast<int>(rig.placements.size()))
    throw tc::InvalidInput("pose with a camera or placement index out of range");
  const RigCamera& cam = rig.cameras[pose.camera];
  const RigPlacement& pl = rig.placements[pose.placement];
  tc::Observation o;
  o.camera = pose.camera;
  o.placement = pose.placement;
  o.outer = pose.outer;
  o.inner = pose.inner;
  if (why) why->clear();
  // The one visibility rule (the core's visibility.h), with the nominal kinematics incl. the error
  // model and the camera's full lens model.
  tc::VisibilityOptions vo;
  vo.margin_px = rig.margin_px;
  vo.require_full_board = rig.require_full_board;
  vo.min_corners = rig.min_corners;
  const tc::BoardView v =
      tc::boardView(cam.intrinsics, cam.T_platform_camera, pl.board, pl.T_base_board, pose.outer, pose.inner,
                    rig.turntable, vo);
  if (!v.visible) {
    if (why) *why = v.reason;
    return o;
  }
  o.corners = v.pixels;
  o.corner_ids = v.corner_ids;
  return o;
}

// ------------------------------------------------------------------ predict (the core)

Prediction predict(const RigDescription& rig, const std::vector<PlannedPose>& poses) {
  const auto t0 = std::chrono::steady_clock::now();
  Prediction out;
  out.method = "core";
  for (size_t k = 0; k < poses.size(); ++k)
    if (poses[k].timed())
      throw tc::InvalidInput("poses[" + std::to_string(k) + "].time_s: poses exposed while the turntable moves "
                             "(their angle errors correlated through shared joint states) are predicted by "
                             "the information model (method information), not the core's solve");
  const std::vector<tc::CameraSetup> setups = cameraSetups(rig);
  std::vector<tc::Observation> obs;
  // Exact corners, but for a 1e-6 px jitter: perfectly consistent data can make the core's
  // hand-eye initialisation degenerate (0/0); the jitter changes no sigma (they scale with
  // covariance_sigma_px, not with the residuals).
  std::mt19937 rng(12345);
  std::normal_distribution<double> jitter(0.0, 1e-6);
  for (size_t k = 0; k < poses.size(); ++k) {
    std::string why;
    tc::Observation o = exactObservation(rig, poses[k], &why);
    for (auto& uv : o.corners) uv += Eigen::Vector2d(jitter(rng), jitter(rng));
    o.image_id = rig.cameras[poses[k].camera].name + "#" + std::to_string(k);
    o.stamp = static_cast<double>(k);
    // Each image's angles off by the encoder noise (its own error: the simulate mode draws one
    // per image): the core's covariance takes it in (covariance.h, AngleNoise).
    o.outer_sigma = o.inner_sigma = rig.encoder_sigma_rad;
    out.corners_per_pose.push_back(static_cast<int>(o.corners.size()));
    out.pose_notes.push_back(why);
    if (!o.corners.empty()) {
      obs.push_back(o);
      out.num_corners += static_cast<int>(o.corners.size());
    }
  }
  out.num_images = static_cast<int>(obs.size());
  tc::SolveOptions opt = solveOptions(rig);
  opt.init_with_calibrate_camera = false;
  opt.covariance_sigma_px = rig.corner_sigma_px;
  opt.refit_folded_with_k3_fixed = false;
  try {
    const tc::CalibrationResult r = tc::calibrate(setups, placementSetups(rig), obs, opt);
    out.usable = r.usable();
    out.warnings = r.warnings;
    out.errors = r.errors;
    for (const auto& c : r.cameras) {
      CameraSigmas cs;
      cs.name = c.name;
      cs.num_images = c.num_images;
      cs.num_corners = c.num_corners;
      for (const auto& e : c.intrinsic_parameters) {
        cs.names.push_back(e.name.substr(e.name.rfind('.') + 1));
        cs.sigma.push_back(e.sigma);
      }
      if (!c.projection_uncertainty.empty()) {
        double ss = 0.0, mx = 0.0;
        int n = 0;
        for (const auto& row : c.projection_uncertainty.sigma_px)
          for (double v : row)
            if (std::isfinite(v)) {
              ss += v * v;
              mx = std::max(mx, v);
              ++n;
            }
        if (n) {
          cs.projection_sigma_max_px = mx;
          cs.projection_sigma_rms_px = std::sqrt(ss / n);
        }
      }
      out.cameras.push_back(cs);
    }
    for (const auto& rp : r.camera_to_camera) {
      PairSigmas p;
      p.from = rp.from;
      p.to = rp.to;
      p.rotation_sigma = rp.rotation_sigma;
      p.translation_sigma = rp.translation_sigma;
      out.pairs.push_back(p);
    }
    if (rig.encoder_sigma_rad > 0.0 && out.usable)
      out.warnings.push_back("encoder noise " + std::to_string(rig.encoder_sigma_rad * 180.0 * 3600.0 / M_PI) +
                             " arcsec per angle included in every sigma (the core's angle-noise term)");
  } catch (const std::exception& e) {
    out.usable = false;
    out.errors.push_back(e.what());
  }
  out.seconds = secondsSince(t0);
  return out;
}

// ------------------------------------------------------------- information model

InformationModel::InformationModel(const RigDescription& rig, const std::vector<PlannedPose>& candidates,
                                   bool keep_candidates)
    : rig_(rig), keep_candidates_(keep_candidates) {
  const int nc = static_cast<int>(rig.cameras.size());
  if (nc < 1) throw tc::InvalidInput("the rig has no cameras");
  // The exact corners of every candidate, in the core's problem at the nominal values: the
  // Jacobian of each candidate's residual block in the core's parameter layout.
  std::vector<tc::Observation> obs;
  bool any_angle_sigma = false;
  for (const auto& pose : candidates) {
    std::string why;
    obs.push_back(exactObservation(rig, pose, &why));
    obs.back().outer_sigma = obs.back().inner_sigma = rig.encoder_sigma_rad;  // each image its own error
    weights_.emplace_back();
    if (pose.timed()) {
      // Paired in motion: its error is Σ_m w_m n_m over the joint states of its fit (encoderTerm);
      // the sigma here (σ_s √Σw², the image's own) only marks it for the angle derivatives.
      any_timed_ = true;
      weights_.back() = movingAngleWeights(rig.moving, pose.time);
      double w2 = 0.0;
      for (const auto& mw : weights_.back()) w2 += mw.second * mw.second;
      obs.back().outer_sigma = obs.back().inner_sigma = rig.moving.encoder_noise_rad * std::sqrt(w2);
    }
    any_angle_sigma = any_angle_sigma || obs.back().outer_sigma > 0.0;
    cam_of_.push_back(pose.camera);
    corners_.push_back(static_cast<int>(obs.back().corners.size()));
    notes_.push_back(why);
  }
  const std::vector<tc::CameraSetup> setups = cameraSetups(rig);
  const std::vector<tc::PlacementSetup> placements = placementSetups(rig);
  const tc::BoardUnits units = tc::BoardUnits::assign(obs, rig.shared_board_pose);
  tc::ParameterValues values;
  for (const auto& c : rig.cameras) {
    values.intrinsics.push_back(tc::toParameters(c.model, c.intrinsics));
    values.T_P_C.push_back(tc::toPose6(c.T_platform_camera));
  }
  for (int u = 0; u < units.size(); ++u) values.T_B_W.push_back(tc::toPose6(rig.placements[units.placement[u]].T_base_board));
  values.scale.assign(placements.size(), std::array<double, 1>{{0.0}});
  rig.turntable.toArray(values.turntable.data());
  size_t total = 0;
  for (const auto& o : obs) total += o.corners.size();
  const std::vector<char> use(total, 1);
  tc::ProblemOptions po;
  po.angle_sensitivity = any_angle_sigma;
  tc::BuiltProblem B = tc::buildProblem(values, setups, placements, obs, units, use, solveOptions(rig), po);
  const tc::ParameterLayout& layout = *B.layout;

  // Columns: the layout's; a weak prior per column (rough knowledge of every parameter).
  const int p = layout.numColumns();
  for (int j = 0; j < p; ++j) names_.push_back(layout.columnInfo(j).name);
  intr_cols_.resize(nc);
  pose_col_.resize(nc);
  for (int c = 0; c < nc; ++c) {
    intr_cols_[c] = layout.columns(tc::BlockKind::kIntrinsics, c, tc::numParameters(rig.cameras[c].model));
    pose_col_[c] = layout.column(tc::BlockKind::kCameraPose, c, 0);
  }
  tt_cols_ = layout.columns(tc::BlockKind::kTurntable, 0, tc::TurntableErrorModel::kNumParams);
  for (int c = 0; c < nc; ++c) pose_cols_.push_back(layout.columns(tc::BlockKind::kCameraPose, c, 6));
  // The range of the projection-uncertainty grid (as the core's result: the boards' mean distance).
  distance_.assign(nc, 0.0);
  {
    std::vector<int> n(nc, 0);
    for (const auto& o : obs) {
      if (o.corners.empty()) continue;
      const RigPlacement& pl = rig.placements[o.placement];
      const Eigen::Vector3d centre = tc::boardCentre(pl.board);
      const Eigen::Isometry3d T_C_W = rig.cameras[o.camera].T_platform_camera.inverse() *
                                      tc::platformPose(o.outer, o.inner, rig.turntable).inverse() * pl.T_base_board;
      distance_[o.camera] += (T_C_W * centre).norm();
      ++n[o.camera];
    }
    for (int c = 0; c < nc; ++c) distance_[c] = n[c] ? distance_[c] / n[c] : 1.0;
  }
  prior_.resize(p);
  for (int j = 0; j < p; ++j) {
    const tc::LayoutBlock& blk = layout.blocks()[layout.columnBlock(j).first];
    const int coord = layout.columnBlock(j).second;
    double s = 0.1;  // poses: 0.1 rad, 0.1 m
    if (blk.kind == tc::BlockKind::kIntrinsics) {
      // Focal length and principal point to ~50 px, distortion to ~1 / 0.01.
      const std::string n = tc::parameterNames(rig.cameras[blk.index].model)[coord];
      s = (n[0] == 'f' || n[0] == 'c') ? 50.0 : (n[0] == 'p' ? 0.01 : 1.0);
    } else if (blk.kind == tc::BlockKind::kTurntable) {
      using E = tc::TurntableErrorModel;
      s = (coord == E::kNonOrthogonality || coord == E::kAxisOffset) ? 0.01 : 1e-3;
    }
    prior_[j] = 1.0 / (s * s);
  }

  // Information of each candidate: JᵀJ / σ² of its residual block (the core's normal matrix).
  std::vector<int> block_of(candidates.size(), -1);
  for (size_t b = 0; b < B.block_ids.size(); ++b)
    if (B.block_observation[b] >= 0) block_of[B.block_observation[b]] = static_cast<int>(b);
  const double w = 1.0 / (rig.corner_sigma_px * rig.corner_sigma_px);
  H_all_ = Eigen::MatrixXd::Zero(p, p);
  for (size_t k = 0; k < candidates.size(); ++k) {
    Benc_.push_back(Eigen::Matrix<double, Eigen::Dynamic, 2>::Zero(p, 2));
    if (block_of[k] < 0) {
      if (keep_candidates_) H_.push_back(Eigen::MatrixXd::Zero(p, p));
      continue;
    }
    Eigen::MatrixXd Hk = w * tc::normalMatrix(*B.problem, B.free_blocks, {B.block_ids[block_of[k]]});
    H_all_ += Hk;
    if (keep_candidates_) H_.push_back(std::move(Hk));
  }
  if (any_angle_sigma) {
    // The encoder noise's share (the core's angle-noise term, covariance.h): each candidate with
    // an angle sigma its own group (numbered in candidate order), so its entry is Jₖᵀ Aₖ, in the
    // information's units (times w).
    std::vector<int> cand_of_group;
    for (size_t k = 0; k < obs.size(); ++k)
      if (obs[k].outer_sigma > 0 || obs[k].inner_sigma > 0) cand_of_group.push_back(static_cast<int>(k));
    const tc::AngleNoise an = tc::angleNoise(B, obs);
    for (size_t e = 0; e < an.B.size(); ++e) Benc_.at(cand_of_group.at(an.group[e])) = w * an.B[e];
  }

  // d(relative pose)/d(pose0, posec), numerically, in the core's convention (RelativePose).
  const tc::Pose6 a = tc::toPose6(rig.cameras[0].T_platform_camera);
  for (int c = 1; c < nc; ++c) {
    const tc::Pose6 b = tc::toPose6(rig.cameras[c].T_platform_camera);
    Jrel_.push_back(tc::relativePoseJacobian(a, b));
  }
}

Eigen::MatrixXd InformationModel::encoderTerm(const std::vector<int>& subset) const {
  const int p = numParameters();
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(p, p);
  const double s2 = rig_.encoder_sigma_rad * rig_.encoder_sigma_rad;
  const double m2 = rig_.moving.encoder_noise_rad * rig_.moving.encoder_noise_rad;
  // Timed poses: U_m = Σ_k w_k,m B_k per joint state m (both axes: their noises are independent,
  // the fit's weights the same), G += σ_s² Σ_m U_m U_mᵀ.
  std::map<long, Eigen::Matrix<double, Eigen::Dynamic, 2>> U;
  for (int k : subset) {
    if (!weights_.at(k).empty()) {
      if (m2 <= 0.0) continue;
      for (const auto& mw : weights_[k]) {
        auto it = U.find(mw.first);
        if (it == U.end()) it = U.emplace(mw.first, Eigen::Matrix<double, Eigen::Dynamic, 2>::Zero(p, 2)).first;
        it->second += mw.second * Benc_[k];
      }
    } else if (s2 > 0.0) {
      G += s2 * Benc_.at(k) * Benc_.at(k).transpose();
    }
  }
  for (const auto& u : U) G += m2 * u.second * u.second.transpose();
  return G;
}

Eigen::MatrixXd InformationModel::information(const std::vector<int>& subset) const {
  const int p = numParameters();
  if (!keep_candidates_) {
    if (static_cast<int>(subset.size()) != numCandidates())
      throw tc::InvalidInput("internal: an information model without its candidates' terms sums every candidate only");
    return H_all_;
  }
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(p, p);
  for (int k : subset) N += H_.at(k);
  return N;
}

const Eigen::MatrixXd& InformationModel::candidateInformation(int k) const {
  if (!keep_candidates_) throw tc::InvalidInput("internal: the information model was built without its candidates' terms");
  return H_.at(k);
}

namespace {
// The core's default: a relative eigenvalue of the scaled normal matrix below it is unconstrained.
const double kNullSpaceTolerance = tc::SolveOptions().null_space_tolerance;

// Columns with information; the rest (an unused placement) take no part.
std::vector<int> activeColumns(const Eigen::MatrixXd& N) {
  std::vector<int> a;
  const double scale = N.diagonal().maxCoeff();
  for (int j = 0; j < N.rows(); ++j)
    if (N(j, j) > 1e-300 && N(j, j) > 1e-30 * scale) a.push_back(j);
  return a;
}

}  // namespace

namespace {
// N⁻¹ (+ N⁻¹ G N⁻¹) over the active columns.
bool covarianceOf(const Eigen::MatrixXd& N, const Eigen::MatrixXd* G, const std::vector<int>& cols, Eigen::MatrixXd* C) {
  if (!tc::scaledInverse(N, cols, kNullSpaceTolerance, C)) return false;
  if (G && G->size()) {
    Eigen::MatrixXd Ga(cols.size(), cols.size());
    for (size_t i = 0; i < cols.size(); ++i)
      for (size_t j = 0; j < cols.size(); ++j) Ga(i, j) = (*G)(cols[i], cols[j]);
    *C += (*C) * Ga * (*C);
  }
  return true;
}
}  // namespace

bool InformationModel::pairCovariances(const Eigen::MatrixXd& N, std::vector<Eigen::Matrix<double, 6, 6>>* out,
                                       const Eigen::MatrixXd* G) const {
  const auto cols = activeColumns(N);
  Eigen::MatrixXd C;
  out->clear();
  if (!covarianceOf(N, G, cols, &C)) return false;
  std::vector<int> pos(N.rows(), -1);
  for (size_t i = 0; i < cols.size(); ++i) pos[cols[i]] = static_cast<int>(i);
  for (size_t c = 1; c < rig_.cameras.size(); ++c) {
    if (pose_col_[0] < 0 || pose_col_[c] < 0) return false;  // a camera no candidate shows the board
    Eigen::Matrix<double, 12, 12> S;
    for (int i = 0; i < 12; ++i)
      for (int j = 0; j < 12; ++j) {
        const int gi = (i < 6 ? pose_col_[0] : pose_col_[c]) + i % 6, gj = (j < 6 ? pose_col_[0] : pose_col_[c]) + j % 6;
        if (pos[gi] < 0 || pos[gj] < 0) return false;
        S(i, j) = C(pos[gi], pos[gj]);
      }
    out->push_back(Jrel_[c - 1] * S * Jrel_[c - 1].transpose());
  }
  return true;
}

Prediction InformationModel::sigmasFrom(const Eigen::MatrixXd& N, const Eigen::MatrixXd* G) const {
  Prediction out;
  out.method = "information";
  const auto cols = activeColumns(N);
  Eigen::MatrixXd C;
  const bool ok = covarianceOf(N, G, cols, &C);
  std::vector<int> pos(N.rows(), -1);
  for (size_t i = 0; i < cols.size(); ++i) pos[cols[i]] = static_cast<int>(i);
  out.usable = ok;
  for (size_t c = 0; c < rig_.cameras.size(); ++c) {
    CameraSigmas cs;
    cs.name = rig_.cameras[c].name;
    const auto pn = tc::parameterNames(rig_.cameras[c].model);
    for (size_t j = 0; j < pn.size(); ++j) {
      cs.names.push_back(pn[j]);
      const int g = intr_cols_[c][j];
      cs.sigma.push_back(ok && g >= 0 && pos[g] >= 0 ? std::sqrt(std::max(0.0, C(pos[g], pos[g]))) : NAN);
      if (g >= 0 && pos[g] < 0) out.usable = false;
    }
    if (pose_col_[c] < 0) out.usable = false;  // no candidate shows this camera the board
    // The lens model over the whole frame: the core's projection uncertainty (projection_uncertainty.h)
    // from this covariance of the camera's intrinsics, its pose and the turntable model.
    if (ok && pose_col_[c] >= 0) {
      const int nk = static_cast<int>(pn.size()), n = nk + 6 + tc::TurntableErrorModel::kNumParams;
      std::vector<int> g(n, -1);
      for (int j = 0; j < nk; ++j) g[j] = intr_cols_[c][j];
      for (int j = 0; j < 6; ++j) g[nk + j] = pose_cols_[c][j];
      for (int j = 0; j < tc::TurntableErrorModel::kNumParams && j < static_cast<int>(tt_cols_.size()); ++j)
        g[nk + 6 + j] = tt_cols_[j];
      Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(n, n);
      for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b)
          if (g[a] >= 0 && g[b] >= 0 && pos[g[a]] >= 0 && pos[g[b]] >= 0) cov(a, b) = C(pos[g[a]], pos[g[b]]);
      try {
        const tc::ProjectionUncertainty pu =
            tc::projectionUncertainty(rig_.cameras[c].intrinsics, rig_.cameras[c].model, rig_.cameras[c].T_platform_camera,
                                      rig_.turntable, cov, distance_[c]);
        double ss = 0.0, mx = 0.0;
        int k = 0;
        for (const auto& row : pu.sigma_px)
          for (double v : row)
            if (std::isfinite(v)) { ss += v * v; mx = std::max(mx, v); ++k; }
        if (k) {
          cs.projection_sigma_max_px = mx;
          cs.projection_sigma_rms_px = std::sqrt(ss / k);
        }
      } catch (const std::exception&) {
        // no grid: the sigmas above stand
      }
    }
    out.cameras.push_back(cs);
  }
  std::vector<Eigen::Matrix<double, 6, 6>> pc;
  const bool pok = ok && pairCovariances(N, &pc, G);
  for (size_t c = 1; c < rig_.cameras.size(); ++c) {
    if (pok) {
      out.pairs.push_back(pairFromCovariance(rig_.cameras[0].name, rig_.cameras[c].name, pc[c - 1]));
    } else {
      PairSigmas s;
      s.from = rig_.cameras[0].name;
      s.to = rig_.cameras[c].name;
      out.pairs.push_back(s);
    }
  }
  if (!ok) out.errors.push_back("the grid does not constrain every parameter (the information matrix is singular)");
  return out;
}

// ----------------------------------------------------------------------- selection

namespace {
constexpr double kArcsec = M_PI / (180.0 * 3600.0);

double worstRatio(const Prediction& p, double tr, double tt) {
  if (!p.usable || p.pairs.empty()) return INFINITY;
  double w = 0.0;
  for (const auto& s : p.pairs) {
    if (!s.rotation_sigma.allFinite() || !s.translation_sigma.allFinite()) return INFINITY;
    if (tr > 0) w = std::max(w, s.rotationMax() / tr);
    if (tt > 0) w = std::max(w, s.translationMax() / tt);
  }
  return w;
}

PairSigmas worstPair(const Prediction& p) {
  PairSigmas w;
  w.rotation_sigma.setConstant(0.0);
  w.translation_sigma.setConstant(0.0);
  for (const auto& s : p.pairs) {
    w.rotation_sigma = w.rotation_sigma.cwiseMax(s.rotation_sigma);
    w.translation_sigma = w.translation_sigma.cwiseMax(s.translation_sigma);
    if (!s.rotation_sigma.allFinite()) w.rotation_sigma.setConstant(NAN);
    if (!s.translation_sigma.allFinite()) w.translation_sigma.setConstant(NAN);
  }
  if (p.pairs.empty() || !p.usable) {
    w.rotation_sigma.setConstant(NAN);
    w.translation_sigma.setConstant(NAN);
  }
  return w;
}
}  // namespace

Selection selectGrid(const InformationModel& model, const SelectionRequest& req) {
  const auto t0 = std::chrono::steady_clock::now();
  Selection sel;
  const int K = model.numCandidates();
  if (model.anyTimed())
    throw tc::InvalidInput("select: the candidates include poses exposed while the turntable moves (time_s); the "
                           "greedy takes standstill poses only (predict a continuous plan with mode predict)");
  const bool has_target = req.target_rotation > 0 || req.target_translation > 0;
  if (!has_target && req.max_poses <= 0)
    throw tc::InvalidInput("select: give a target (rotation and/or translation) or a pose budget (max_poses)");
  // Normalisation of the greedy score: the targets, or 10 arcsec ≙ 0.1 mm.
  const double nr = req.target_rotation > 0 ? req.target_rotation
                                            : (req.target_translation > 0 ? req.target_translation / 0.1e-3 * 10 * kArcsec
                                                                          : 10 * kArcsec);
  const double nt = req.target_translation > 0 ? req.target_translation : nr / (10 * kArcsec) * 0.1e-3;
  std::vector<int> valid;
  for (int k = 0; k < K; ++k)
    if (model.corners(k) > 0) valid.push_back(k);
  const Eigen::MatrixXd G_valid = model.encoderTerm(valid);
  sel.best_possible = model.sigmasFrom(model.information(valid), &G_valid);
  const double best_ratio = worstRatio(sel.best_possible, req.target_rotation, req.target_translation);
  sel.reachable = has_target && best_ratio <= 1.0;

  const int p = model.numParameters();
  Eigen::MatrixXd N = model.priorInformation().asDiagonal();
  Eigen::MatrixXd Ndata = Eigen::MatrixXd::Zero(p, p);
  Eigen::MatrixXd Gdata = Eigen::MatrixXd::Zero(p, p);  // the encoder noise's term (zero without it)
  const double enc2 = model.encoderSigma() * model.encoderSigma();
  std::vector<char> used(K, 0);
  for (int k : req.initial) {
    if (k < 0 || k >= K) throw tc::InvalidInput("select: initial pose index out of range");
    if (used[k]) continue;
    used[k] = 1;
    sel.chosen.push_back(k);
    N += model.candidateInformation(k);
    Ndata += model.candidateInformation(k);
    if (enc2 > 0) Gdata += enc2 * model.encoderResponse(k) * model.encoderResponse(k).transpose();
  }
  const int budget = req.max_poses > 0 ? std::min<int>(req.max_poses, static_cast<int>(valid.size()))
                                       : static_cast<int>(valid.size());
  auto met = [&](const Eigen::MatrixXd& Nd, const Eigen::MatrixXd& Gd) {
    return has_target && worstRatio(model.sigmasFrom(Nd, &Gd), req.target_rotation, req.target_translation) <= 1.0;
  };
  // The score needs only the camera-pose block of the covariance: solve N X = E for its columns
  // (Cholesky; the prior keeps N positive definite).
  const int nc = model.numCameras();
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(p, 6 * nc);
  for (int c = 0; c < nc; ++c)
    if (model.poseColumn(c) >= 0)  // else no candidate shows this camera the board
      for (int j = 0; j < 6; ++j) E(model.poseColumn(c) + j, 6 * c + j) = 1.0;
  // With encoder noise: the camera-pose block of N⁻¹ + N⁻¹ G N⁻¹ (X = N⁻¹ E), G = Gdata plus the
  // candidate's own term (k >= 0).
  auto score = [&](const Eigen::MatrixXd& M, int k) {
    Eigen::LLT<Eigen::MatrixXd> llt(M);
    if (llt.info() != Eigen::Success) return static_cast<double>(INFINITY);
    const Eigen::MatrixXd X = llt.solve(E);
    Eigen::MatrixXd S = E.transpose() * X;
    if (enc2 > 0) {
      S += X.transpose() * Gdata * X;
      if (k >= 0) {
        const Eigen::MatrixXd XB = X.transpose() * model.encoderResponse(k);
        S += enc2 * XB * XB.transpose();
      }
    }
    double s = 0.0;
    for (int c = 1; c < nc; ++c) {
      Eigen::Matrix<double, 12, 12> S12;
      S12.block<6, 6>(0, 0) = S.block<6, 6>(0, 0);
      S12.block<6, 6>(0, 6) = S.block<6, 6>(0, 6 * c);
      S12.block<6, 6>(6, 0) = S.block<6, 6>(6 * c, 0);
      S12.block<6, 6>(6, 6) = S.block<6, 6>(6 * c, 6 * c);
      const Eigen::Matrix<double, 6, 6> C = model.pairJacobian(c - 1) * S12 * model.pairJacobian(c - 1).transpose();
      for (int i = 0; i < 3; ++i) s += C(i, i) / (nr * nr) + C(3 + i, 3 + i) / (nt * nt);
    }
    if (nc == 1) s = S.trace();
    return s;
  };
  auto add = [&](int k) {
    used[k] = 1;
    sel.chosen.push_back(k);
    N += model.candidateInformation(k);
    Ndata += model.candidateInformation(k);
    if (enc2 > 0) Gdata += enc2 * model.encoderResponse(k) * model.encoderResponse(k).transpose();
  };
  if (has_target && !sel.reachable && req.max_poses <= 0) {
    // Not reachable at all: the best there is, every valid candidate.
    sel.chosen = valid;
    sel.selected = sel.best_possible;
    sel.seconds = secondsSince(t0);
    return sel;
  }
  const bool stop_at_target = has_target && !req.fill_budget;
  bool done = (stop_at_target && met(Ndata, Gdata)) || static_cast<int>(sel.chosen.size()) >= budget;
  const int batch = std::max(1, req.batch);
  while (!done) {
    std::vector<std::pair<double, int>> scored;
    for (int k : valid) {
      if (used[k]) continue;
      const double s = score(N + model.candidateInformation(k), k);
      if (std::isfinite(s) || batch == 1) scored.emplace_back(s, k);
    }
    if (scored.empty()) break;
    const int take = std::min<int>({batch, static_cast<int>(scored.size()),
                                    budget - static_cast<int>(sel.chosen.size())});
    std::partial_sort(scored.begin(), scored.begin() + take, scored.end());
    for (int i = 0; i < take; ++i) add(scored[i].second);
    const Prediction pr = model.sigmasFrom(Ndata, &Gdata);
    sel.history.emplace_back(static_cast<int>(sel.chosen.size()), worstPair(pr));
    done = (stop_at_target && worstRatio(pr, req.target_rotation, req.target_translation) <= 1.0) ||
           static_cast<int>(sel.chosen.size()) >= budget;
  }
  // Every camera needs a few images of its own for the solve to start.
  for (int c = 0; c < nc; ++c) {
    auto count = [&]() {
      int n = 0;
      for (int k : sel.chosen) n += model.cameraOf(k) == c;
      return n;
    };
    while (count() < req.min_images_per_camera) {
      int best = -1;
      double best_s = INFINITY;
      for (int k : valid)
        if (!used[k] && model.cameraOf(k) == c) {
          const double s = score(N + model.candidateInformation(k), k);
          if (s < best_s) { best_s = s; best = k; }
        }
      if (best < 0) break;
      add(best);
    }
  }
  // Pruning: drop poses the target does not need (the earliest picks lean on the prior).
  if (stop_at_target && met(Ndata, Gdata)) {
    std::vector<int> keep = sel.chosen;
    for (size_t i = 0; i < keep.size();) {
      if (std::find(req.initial.begin(), req.initial.end(), keep[i]) != req.initial.end()) { ++i; continue; }
      int same = 0;
      for (int k : keep) same += model.cameraOf(k) == model.cameraOf(keep[i]);
      const Eigen::MatrixXd Nd = Ndata - model.candidateInformation(keep[i]);
      const Eigen::MatrixXd Gd =
          Gdata - enc2 * model.encoderResponse(keep[i]) * model.encoderResponse(keep[i]).transpose();
      if (same > req.min_images_per_camera && met(Nd, Gd)) {
        Ndata = Nd;
        Gdata = Gd;
        keep.erase(keep.begin() + i);
      } else {
        ++i;
      }
    }
    sel.chosen = keep;
  }
  sel.selected = model.sigmasFrom(Ndata, &Gdata);
  sel.target_met = has_target ? worstRatio(sel.selected, req.target_rotation, req.target_translation) <= 1.0 : false;
  sel.seconds = secondsSince(t0);
  return sel;
}

// ----------------------------------------------------------------------- simulation

std::vector<SimulationRun> simulate(const RigDescription& truth, const std::vector<PlannedPose>& poses,
                                    const SimulationRequest& req) {
  std::vector<SimulationRun> runs;
  const int nc = static_cast<int>(truth.cameras.size());
  std::vector<tc::CameraSetup> setups;
  for (int c = 0; c < nc; ++c) {
    tc::CameraSetup s;
    s.name = truth.cameras[c].name;
    s.model = truth.cameras[c].model;
    s.fixed = truth.cameras[c].fixed;
    if (c < static_cast<int>(req.initial.size())) {
      s.initial = req.initial[c];
    } else {
      s.initial = truth.cameras[c].intrinsics;
      s.initial.dist = {0, 0, 0, 0, 0};
    }
    if (c < static_cast<int>(req.initial_mounts.size())) {
      s.has_initial_pose = true;
      s.T_platform_camera = req.initial_mounts[c];
    }
    setups.push_back(s);
  }
  std::vector<tc::Observation> exact;
  for (size_t k = 0; k < poses.size(); ++k) {
    tc::Observation o = exactObservation(truth, poses[k]);
    o.image_id = truth.cameras[poses[k].camera].name + "#" + std::to_string(k);
    o.stamp = static_cast<double>(k);
    if (!o.corners.empty()) exact.push_back(o);
  }
  rig_sim::ObservationNoise noise;
  noise.corner_px = req.corner_noise_px;
  noise.encoder_rad = req.encoder_noise_rad;
  for (unsigned seed : req.seeds) {
    SimulationRun run;
    run.seed = seed;
    // The suite's generator of noisy observations (rig_sim/synthetic_observations.h).
    const std::vector<tc::Observation> obs = rig_sim::NoisyObservations(noise, seed)(exact);
    try {
      tc::SolveOptions opt = solveOptions(truth);
      const tc::CalibrationResult r = tc::calibrate(setups, placementSetups(truth), obs, opt);
      run.ok = r.usable();
      if (!run.ok && !r.errors.empty()) run.error = r.errors.front();
      run.rms_px = r.rms_px;
      for (int c = 1; c < nc && c - 1 < static_cast<int>(r.camera_to_camera.size()); ++c) {
        const auto& rp = r.camera_to_camera[c - 1];
        const Eigen::Isometry3d T = truth.cameras[0].T_platform_camera.inverse() * truth.cameras[c].T_platform_camera;
        Eigen::Matrix<double, 6, 1> e;
        e.head<3>() = tc::rotationVector(rp.T_from_to.linear() * T.linear().transpose());
        e.tail<3>() = rp.T_from_to.translation() - T.translation();
        run.pair_error.push_back(e);
        PairSigmas s;
        s.from = rp.from;
        s.to = rp.to;
        s.rotation_sigma = rp.rotation_sigma;
        s.translation_sigma = rp.translation_sigma;
        run.pair_sigma.push_back(s);
      }
      for (int c = 0; c < nc; ++c) {
        const auto est = tc::toParameters(truth.cameras[c].model, r.cameras[c].intrinsics);
        const auto tru = tc::toParameters(truth.cameras[c].model, truth.cameras[c].intrinsics);
        std::vector<double> e(est.size()), s(est.size());
        for (size_t j = 0; j < est.size(); ++j) {
          e[j] = est[j] - tru[j];
          s[j] = j < r.cameras[c].intrinsic_parameters.size() ? r.cameras[c].intrinsic_parameters[j].sigma : NAN;
        }
        run.intrinsic_error.push_back(e);
        run.intrinsic_sigma.push_back(s);
      }
    } catch (const std::exception& e) {
      run.ok = false;
      run.error = e.what();
    }
    runs.push_back(run);
  }
  return runs;
}

namespace {

tc::StoredCalibration storedOf(const RigDescription& rig) {
  tc::StoredCalibration s;
  for (const auto& c : rig.cameras) {
    tc::CameraSetup cs;
    cs.name = c.name;
    cs.model = c.model;
    cs.initial = c.intrinsics;
    cs.T_platform_camera = c.T_platform_camera;
    s.cameras.push_back(cs);
  }
  s.turntable = rig.turntable;
  s.sigma0_px = rig.corner_sigma_px;
  return s;
}

std::vector<tc::PlacementSetup> placementSetups(const RigDescription& rig, std::vector<Eigen::Isometry3d>* T_B_W) {
  std::vector<tc::PlacementSetup> out;
  for (const auto& p : rig.placements) {
    tc::PlacementSetup s;
    s.name = p.name;
    s.board = p.board;
    out.push_back(s);
    T_B_W->push_back(p.T_base_board);
  }
  return out;
}

double angularDistance(const PlannedPose& a, const PlannedPose& b) {
  return std::hypot(a.outer - b.outer, a.inner - b.inner);
}

}  // namespace

VerificationPlan planVerification(const RigDescription& rig, const std::vector<PlannedPose>& candidates,
                                  const VerificationPlanRequest& q) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!(q.target_rotation > 0) || !(q.target_translation > 0))
    throw tc::InvalidInput("verification plan: the targets must be positive");
  if (q.min_poses_per_camera < 3 || q.max_poses_per_camera < q.min_poses_per_camera)
    throw tc::InvalidInput("verification plan: need 3 <= min_poses_per_camera <= max_poses_per_camera");
  tc::StoredCalibration stored = storedOf(rig);
  stored.covariance_parameters = q.covariance_parameters;
  stored.covariance = q.covariance;
  std::vector<Eigen::Isometry3d> T_B_W;
  const auto placements = placementSetups(rig, &T_B_W);
  tc::VerificationOptions vo;
  vo.false_alarm_rate = q.false_alarm_rate;
  vo.detection_probability = q.detection_probability;
  VerificationPlan out;
  out.threshold = tc::chiSquareThreshold(6, q.false_alarm_rate);
  if (!stored.hasCovariance())
    out.notes.push_back("the calibration carries no model covariance (written before calibration.yaml had "
                        "`model_covariance`): its model is taken as exact, and the minimum detectable change "
                        "leaves out the calibration's own uncertainty");
  // The exact observation of every candidate (empty: it shows the camera no usable board).
  std::vector<tc::Observation> exact(candidates.size());
  for (size_t k = 0; k < candidates.size(); ++k) {
    std::string why;
    exact[k] = exactObservation(rig, candidates[k], &why);
    exact[k].image_id = "candidate" + std::to_string(k);
    // Each image's angles off by the encoder noise: the verification counts it (its angles' term).
    exact[k].outer_sigma = exact[k].inner_sigma = rig.encoder_sigma_rad;
  }
  auto score = [&](const std::vector<int>& subset, int camera, double* rot, double* trans) {
    std::vector<tc::Observation> obs;
    for (int k : subset) obs.push_back(exact[k]);
    const auto P = tc::predictVerification(stored, placements, T_B_W, obs, rig.corner_sigma_px, vo);
    *rot = P.mdc_rotation[camera];
    *trans = P.mdc_translation[camera];
    if (!std::isfinite(*rot) || !std::isfinite(*trans)) return std::numeric_limits<double>::infinity();
    return std::max(*rot / q.target_rotation, *trans / q.target_translation);
  };
  // Seeds: per camera the three candidates farthest apart.
  const int ncam = static_cast<int>(rig.cameras.size());
  std::vector<std::vector<int>> pool(ncam), chosen(ncam);
  bool all_met = true;
  for (int ci = 0; ci < ncam; ++ci) {
    for (size_t k = 0; k < candidates.size(); ++k)
      if (candidates[k].camera == ci && exact[k].corners.size() >= 4) pool[ci].push_back(static_cast<int>(k));
    if (static_cast<int>(pool[ci].size()) < q.min_poses_per_camera) {
      out.notes.push_back(rig.cameras[ci].name + ": only " + std::to_string(pool[ci].size()) +
                          " candidate poses show it the whole board; it cannot be verified");
      all_met = false;
      pool[ci].clear();
      continue;
    }
    int a = pool[ci][0], b = pool[ci][0];
    double best = -1;
    for (int i : pool[ci])
      for (int j : pool[ci])
        if (angularDistance(candidates[i], candidates[j]) > best) {
          best = angularDistance(candidates[i], candidates[j]);
          a = i;
          b = j;
        }
    int third = -1;
    best = -1;
    for (int k : pool[ci]) {
      if (k == a || k == b) continue;
      const double d = std::min(angularDistance(candidates[k], candidates[a]), angularDistance(candidates[k], candidates[b]));
      if (d > best) {
        best = d;
        third = k;
      }
    }
    chosen[ci] = {a, b, third};
  }
  // Greedy on the whole plan (the other cameras' poses hold the board pose): the camera furthest
  // from its targets gets the candidate that lowers its score most.
  auto all = [&](int camera, int extra) {
    std::vector<int> v;
    for (int k = 0; k < ncam; ++k) v.insert(v.end(), chosen[k].begin(), chosen[k].end());
    if (extra >= 0) v.push_back(extra);
    (void)camera;
    return v;
  };
  for (int step = 0; step < ncam * q.max_poses_per_camera; ++step) {
    int worst = -1;
    double worst_score = 1.0;
    for (int ci = 0; ci < ncam; ++ci) {
      if (pool[ci].empty() || static_cast<int>(chosen[ci].size()) >= q.max_poses_per_camera) continue;
      double r, t;
      const double sc = score(all(ci, -1), ci, &r, &t);
      if (sc > worst_score || static_cast<int>(chosen[ci].size()) < q.min_poses_per_camera) {
        worst_score = std::max(worst_score, sc);
        worst = ci;
      }
    }
    if (worst < 0) break;
    int pick = -1;
    double pick_score = std::numeric_limits<double>::infinity();
    for (int k : pool[worst]) {
      if (std::find(chosen[worst].begin(), chosen[worst].end(), k) != chosen[worst].end()) continue;
      double r, t;
      const double sc = score(all(worst, k), worst, &r, &t);
      if (sc < pick_score) {
        pick_score = sc;
        pick = k;
      }
    }
    if (pick < 0) break;
    chosen[worst].push_back(pick);
  }
  for (int ci = 0; ci < ncam; ++ci) out.chosen.insert(out.chosen.end(), chosen[ci].begin(), chosen[ci].end());
  // The MDC of the whole plan (every camera's poses, one board pose).
  std::vector<tc::Observation> obs;
  for (int k : out.chosen) obs.push_back(exact[k]);
  const auto P = obs.empty() ? tc::VerificationPrediction()
                             : tc::predictVerification(stored, placements, T_B_W, obs, rig.corner_sigma_px, vo);
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    out.cameras.push_back(rig.cameras[c].name);
    int n = 0;
    for (int k : out.chosen) n += candidates[k].camera == static_cast<int>(c);
    out.poses_per_camera.push_back(n);
    const double r = obs.empty() ? NAN : P.mdc_rotation[c], t = obs.empty() ? NAN : P.mdc_translation[c];
    out.mdc_rotation.push_back(r);
    out.mdc_translation.push_back(t);
    const bool met = std::isfinite(r) && std::isfinite(t) && r <= q.target_rotation * (1 + 1e-9) &&
                     t <= q.target_translation * (1 + 1e-9);
    if (!met && n > 0)
      out.notes.push_back(rig.cameras[c].name + ": the targets are not met with " + std::to_string(n) +
                          " poses (the limit is max_poses_per_camera)");
    all_met = all_met && met;
  }
  out.target_met = all_met;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace turntable_calibration_prediction
