// Re-verification of a stored calibration (verification.h): the stored model held, the board
// pose(s) estimated, per camera a chi-square test of its estimated pose change.
#include "turntable_calibration_core/verification.h"
#include "calibration_internal.h"
#include "turntable_calibration_core/fit_check.h"

#include "turntable_calibration_core/covariance.h"
#include "turntable_calibration_core/exceptions.h"
#include "turntable_calibration_core/parameter_layout.h"
#include "turntable_calibration_core/pose.h"
#include "turntable_calibration_core/problem.h"

#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/non_central_chi_squared.hpp>
#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <sstream>

namespace turntable_calibration {

namespace {

constexpr int kPoseDof = 6;
const std::set<std::string> kIntrinsicsChangeNames{"fx", "fy", "f", "cx", "cy"};

// δ = (log(R_sᵀ R), R_sᵀ (t − t_s)) of a T_platform_camera block p against the stored pose.
Eigen::Matrix<double, 6, 1> poseChange(const Eigen::Isometry3d& stored, const double* p) {
  const Eigen::Isometry3d T = fromPose6(p);
  Eigen::Matrix<double, 6, 1> d;
  d.head<3>() = rotationVector(stored.linear().transpose() * T.linear());
  d.tail<3>() = stored.linear().transpose() * (T.translation() - stored.translation());
  return d;
}

// dδ/dp (6x6) by central differences.
Eigen::Matrix<double, 6, 6> poseChangeJacobian(const Eigen::Isometry3d& stored, const Pose6& p) {
  Eigen::Matrix<double, 6, 6> G;
  for (int j = 0; j < 6; ++j) {
    const double h = 1e-7;
    Pose6 a = p, b = p;
    a[j] += h;
    b[j] -= h;
    G.col(j) = (poseChange(stored, a.data()) - poseChange(stored, b.data())) / (2.0 * h);
  }
  return G;
}

// The norm of a 3-vector block and its 1-sigma (along its direction; at zero, the largest
// axis sigma).
void normWithSigma(const Eigen::Vector3d& x, const Eigen::Matrix3d& cov, double* norm, double* sigma) {
  *norm = x.norm();
  if (*norm > 1e-15) {
    const Eigen::Vector3d u = x / *norm;
    *sigma = std::sqrt(std::max(0.0, u.dot(cov * u)));
  } else {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    *sigma = std::sqrt(std::max(0.0, es.eigenvalues().maxCoeff()));
  }
}

// One hypothesis: the stored model with some camera poses (and at most one camera's focal
// length(s) and principal point) free, the board pose(s) free.
struct Hypothesis {
  std::unique_ptr<ParameterValues> P;
  BuiltProblem B;
  Eigen::MatrixXd N;
  // The paired angles' share of the covariance (covariance.h AngleNoise; empty when the
  // observations carry no angle sigmas): G for marginalCovariance, over N's columns.
  AngleNoise angles;
  Eigen::MatrixXd G;
  double cost = 0.0;
  int num_residuals = 0;
  bool converged = true;
};

SolveOptions heldOptions() {
  SolveOptions so;
  so.shared_board_pose = true;
  so.estimate_non_orthogonality = false;
  so.estimate_axis_offset = false;
  so.estimate_outer_scale = false;
  so.estimate_inner_scale = false;
  so.robust_loss = "none";
  return so;
}

std::vector<CameraSetup> hypothesisCameras(const StoredCalibration& stored, const std::vector<char>& free_pose,
                                           int intrinsics_camera) {
  std::vector<CameraSetup> cams = stored.cameras;
  for (size_t c = 0; c < cams.size(); ++c) {
    cams[c].has_initial_pose = true;
    cams[c].pose_fixed = !free_pose[c];
    cams[c].fixed.clear();
    for (const auto& n : parameterNames(cams[c].model))
      if (static_cast<int>(c) != intrinsics_camera || !kIntrinsicsChangeNames.count(n)) cams[c].fixed.push_back(n);
  }
  return cams;
}

Hypothesis runHypothesis(const StoredCalibration& stored, const std::vector<PlacementSetup>& placements,
                         const std::vector<Observation>& obs, const BoardUnits& units, const ParameterValues& start,
                         const std::vector<char>& free_pose, int intrinsics_camera, bool solve, int max_iterations,
                         const std::vector<double>& inflation = {}, double sigma = 0.0) {
  Hypothesis H;
  H.P = std::make_unique<ParameterValues>(start);
  const auto cams = hypothesisCameras(stored, free_pose, intrinsics_camera);
  size_t ncorners = 0;
  for (const auto& o : obs) ncorners += o.corners.size();
  const std::vector<char> use(ncorners, 1);
  const SolveOptions so = heldOptions();
  ProblemOptions po;
  po.angle_sensitivity = std::any_of(obs.begin(), obs.end(), [](const Observation& o) {
    return o.outer_sigma > 0.0 || o.inner_sigma > 0.0;
  });
  H.B = buildProblem(*H.P, cams, placements, obs, units, use, so, po);
  if (solve) {
    ceres::Solver::Options opt;
    opt.linear_solver_type = ceres::DENSE_QR;
    opt.max_num_iterations = max_iterations;
    opt.function_tolerance = 1e-14;
    opt.gradient_tolerance = 1e-14;
    opt.parameter_tolerance = 1e-14;
    opt.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(opt, H.B.problem.get(), &summary);
    H.converged = summary.IsSolutionUsable();
  }
  H.N = normalMatrix(*H.B.problem, H.B.free_blocks, {}, 1, &H.cost);
  H.num_residuals = H.B.problem->NumResiduals();
  if (po.angle_sensitivity) {
    H.angles = angleNoise(H.B, obs);
    if (!H.angles.empty()) H.G = H.angles.term();
  }
  // Images that repeat each other's errors (fit check test 5): their camera's share of the
  // information counts that many times less, as in the calibration's covariance.
  if (sigma > 0 && !inflation.empty()) {
    SolveOptions io = so;
    io.image_variance_inflation = inflation;
    H.G = detail::addTerms(
        H.G, detail::sumTerms(detail::imageInflationTerms(H.B, obs, io, sigma, static_cast<int>(placements.size()))));
  }
  return H;
}

// The fitted model of a hypothesis for the fit check: the stored lenses and turntable model, the
// hypothesis's camera and board poses.
FittedModel fittedModelOf(const Hypothesis& H, const StoredCalibration& stored,
                          const std::vector<PlacementSetup>& placements, const std::vector<Observation>& obs,
                          const BoardUnits& units) {
  FittedModel M;
  for (size_t c = 0; c < stored.cameras.size(); ++c) {
    FittedModel::Camera m;
    m.name = stored.cameras[c].name;
    m.model = stored.cameras[c].model;
    m.intrinsics = stored.cameras[c].initial;
    m.T_platform_camera = fromPose6(H.P->T_P_C[c]);
    M.cameras.push_back(m);
  }
  M.turntable = stored.turntable;
  for (size_t i = 0; i < obs.size(); ++i) {
    M.T_base_board.push_back(fromPose6(H.P->T_B_W[units.of_observation[i]]));
    M.board.push_back(placements[obs[i].placement].board);
  }
  M.num_shared_parameters = 6 * units.size();
  return M;
}

// The data a hypothesis is built on (for the stored model's consider covariance).
struct VerificationData {
  const StoredCalibration& stored;
  const std::vector<PlacementSetup>& placements;
  const std::vector<Observation>& obs;
  const BoardUnits& units;
};

// The stored model's share of the covariance of the changes of H's columns `want` (verification.h):
// Cov(e_w + [A e_p]_w) with A = N_xx⁻¹ N_xp, N the normal matrix at H's values over H's free
// columns x and every parameter of the stored covariance that H holds (p), e the stored errors
// (e_w those of the free parameters themselves). Zero without a stored covariance; NaN when N_xx
// cannot be inverted.
Eigen::MatrixXd considerCovariance(const Hypothesis& H, const VerificationData& d, const std::vector<int>& want) {
  const int nw = static_cast<int>(want.size());
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(nw, nw);
  const StoredCalibration& stored = d.stored;
  if (!stored.hasCovariance()) return out;
  ParameterValues V = *H.P;
  std::vector<CameraSetup> cams = stored.cameras;
  for (auto& c : cams) {
    c.has_initial_pose = true;
    c.pose_fixed = false;
    c.fixed.clear();
  }
  SolveOptions so = heldOptions();
  so.estimate_non_orthogonality = so.estimate_axis_offset = so.estimate_outer_scale = so.estimate_inner_scale = true;
  size_t ncorners = 0;
  for (const auto& o : d.obs) ncorners += o.corners.size();
  const std::vector<char> use(ncorners, 1);
  BuiltProblem F = buildProblem(V, cams, d.placements, d.obs, d.units, use, so, ProblemOptions());
  const Eigen::MatrixXd N = normalMatrix(*F.problem, F.free_blocks, {}, 1);
  std::map<std::string, int> full_column;
  for (int j = 0; j < F.layout->numColumns(); ++j) full_column[F.layout->columnInfo(j).name] = j;
  const int nx = H.B.layout->numColumns();
  std::vector<int> x(nx);
  std::set<int> in_x;
  for (int j = 0; j < nx; ++j) {
    const auto it = full_column.find(H.B.layout->columnInfo(j).name);
    if (it == full_column.end()) return Eigen::MatrixXd::Constant(nw, nw, std::numeric_limits<double>::quiet_NaN());
    x[j] = it->second;
    in_x.insert(it->second);
  }
  std::map<std::string, int> stored_index;
  for (size_t k = 0; k < stored.covariance_parameters.size(); ++k)
    stored_index[stored.covariance_parameters[k]] = static_cast<int>(k);
  std::vector<int> p, ps;  // held: column in N, index in the stored covariance
  for (size_t k = 0; k < stored.covariance_parameters.size(); ++k) {
    const auto it = full_column.find(stored.covariance_parameters[k]);
    if (it == full_column.end() || in_x.count(it->second)) continue;
    p.push_back(it->second);
    ps.push_back(static_cast<int>(k));
  }
  const int np = static_cast<int>(p.size());
  Eigen::MatrixXd Nxx(nx, nx), Nxp(nx, np);
  for (int a = 0; a < nx; ++a) {
    for (int b = 0; b < nx; ++b) Nxx(a, b) = N(x[a], x[b]);
    for (int b = 0; b < np; ++b) Nxp(a, b) = N(x[a], p[b]);
  }
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(nx, np);
  if (np > 0) {
    Eigen::VectorXd D(nx);
    for (int a = 0; a < nx; ++a) D[a] = Nxx(a, a) > 0 ? 1.0 / std::sqrt(Nxx(a, a)) : 1.0;
    const Eigen::MatrixXd Ns = D.asDiagonal() * Nxx * D.asDiagonal();
    Eigen::LDLT<Eigen::MatrixXd> ldlt(Ns);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-12))
      return Eigen::MatrixXd::Constant(nw, nw, std::numeric_limits<double>::quiet_NaN());
    A = D.asDiagonal() * ldlt.solve(D.asDiagonal() * Nxp);
  }
  // The change of a free stored parameter is its estimate minus its stored value: off by
  // −(e_j + (A e_p)_j), its own stored error e_j included (correlated with the held ones').
  const int ns = static_cast<int>(stored.covariance_parameters.size());
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(nw, ns);
  for (int a = 0; a < nw; ++a) {
    for (int b = 0; b < np; ++b) M(a, ps[b]) += A(want[a], b);
    const auto it = stored_index.find(H.B.layout->columnInfo(want[a]).name);
    if (it != stored_index.end()) M(a, it->second) += 1.0;
  }
  out = M * stored.covariance * M.transpose();
  return 0.5 * (out + out.transpose());
}

void validateObservations(const StoredCalibration& stored, const std::vector<PlacementSetup>& placements,
                          const std::vector<Observation>& obs) {
  if (stored.cameras.empty()) throw InvalidInput("verification: the stored calibration has no camera");
  if (obs.empty()) throw InvalidInput("verification: no observations");
  for (const auto& c : stored.cameras)
    if (!c.initial.isFinite() || !(c.initial.fx > 0) || c.initial.width <= 0)
      throw InvalidInput("verification: stored camera '" + c.name + "' has no usable intrinsics");
  const int ncov = static_cast<int>(stored.covariance_parameters.size());
  if (stored.covariance.rows() != ncov || stored.covariance.cols() != ncov)
    throw InvalidInput("verification: the stored model covariance is " + std::to_string(stored.covariance.rows()) + "x" +
                       std::to_string(stored.covariance.cols()) + " for " + std::to_string(ncov) + " parameters");
  if (!stored.covariance.allFinite())
    throw InvalidInput("verification: the stored model covariance has NaN/inf entries");
  for (size_t i = 0; i < obs.size(); ++i) {
    const auto& o = obs[i];
    const std::string where = "verification: observation " + std::to_string(i) + " (" + o.image_id + ")";
    if (o.camera < 0 || o.camera >= static_cast<int>(stored.cameras.size()))
      throw InvalidInput(where + ": camera index " + std::to_string(o.camera) + " out of range");
    if (o.placement < 0 || o.placement >= static_cast<int>(placements.size()))
      throw InvalidInput(where + ": placement index " + std::to_string(o.placement) + " out of range");
    if (!std::isfinite(o.outer) || !std::isfinite(o.inner)) throw InvalidInput(where + ": NaN/inf encoder angle");
    if (o.corners.size() != o.corner_ids.size()) throw InvalidInput(where + ": corners and ids differ in length");
    const int n = placements[o.placement].board.numCorners();
    for (size_t k = 0; k < o.corners.size(); ++k) {
      if (!o.corners[k].allFinite()) throw InvalidInput(where + ": NaN/inf corner");
      if (o.corner_ids[k] < 0 || o.corner_ids[k] >= n)
        throw InvalidInput(where + ": corner id " + std::to_string(o.corner_ids[k]) + " is not on board '" +
                           placements[o.placement].name + "' (" + std::to_string(n) + " corners)");
    }
  }
}

// The stored values, with initial board poses from PnP through the stored model.
ParameterValues storedValues(const StoredCalibration& stored, const std::vector<PlacementSetup>& placements,
                             const std::vector<Observation>& obs, const BoardUnits& units) {
  ParameterValues P;
  for (const auto& c : stored.cameras) {
    P.intrinsics.push_back(toParameters(c.model, c.initial));
    P.T_P_C.push_back(toPose6(c.T_platform_camera));
  }
  P.scale.assign(placements.size(), {0.0});
  stored.turntable.toArray(P.turntable.data());
  std::vector<std::vector<Eigen::Isometry3d>> guesses(units.size());
  for (size_t i = 0; i < obs.size(); ++i) {
    const auto& o = obs[i];
    if (o.corners.size() < 4) continue;
    const auto& cam = stored.cameras[o.camera];
    const Eigen::Isometry3d T_C_W = solveBoardPose(o, placements[o.placement].board, cam.initial);
    guesses[units.of_observation[i]].push_back(platformPose(o.outer, o.inner, stored.turntable) *
                                               cam.T_platform_camera * T_C_W);
  }
  for (int u = 0; u < units.size(); ++u)
    P.T_B_W.push_back(toPose6(guesses[u].empty() ? Eigen::Isometry3d::Identity() : averagePoses(guesses[u])));
  return P;
}

struct PoseTest {
  bool ok = false;
  Eigen::Matrix<double, 6, 1> delta = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Zero();
  double statistic = std::numeric_limits<double>::quiet_NaN();
};

// δ and Σ_δ of camera c in a hypothesis where its pose is free.
// Σ_δ includes the stored model's share (considerCovariance).
PoseTest poseTest(const Hypothesis& H, const VerificationData& d, int c, double sigma, double tolerance) {
  PoseTest t;
  const StoredCalibration& stored = d.stored;
  const auto cols = H.B.layout->columns(BlockKind::kCameraPose, c, 6);
  for (int j : cols)
    if (j < 0) return t;
  Eigen::MatrixXd cov_p;
  if (!marginalCovariance(H.N, {}, cols, sigma, tolerance, &cov_p, &H.G)) return t;
  const Eigen::MatrixXd cons = considerCovariance(H, d, cols);
  if (!cons.allFinite()) return t;
  cov_p += cons;
  const Pose6& p = H.P->T_P_C[c];
  const Eigen::Isometry3d& Ts = stored.cameras[c].T_platform_camera;
  t.delta = poseChange(Ts, p.data());
  const Eigen::Matrix<double, 6, 6> G = poseChangeJacobian(Ts, p);
  t.cov = G * cov_p * G.transpose();
  t.cov = 0.5 * (t.cov + t.cov.transpose()).eval();
  Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(t.cov);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0)) return t;
  t.statistic = t.delta.dot(ldlt.solve(t.delta));
  t.ok = std::isfinite(t.statistic);
  return t;
}

// Residual RMS per camera of a hypothesis' values (px).
std::vector<double> cameraRms(const ParameterValues& P, const StoredCalibration& stored,
                              const std::vector<PlacementSetup>& placements, const std::vector<Observation>& obs,
                              const BoardUnits& units, std::vector<int>* ncorners) {
  const size_t nc = stored.cameras.size();
  std::vector<double> ss(nc, 0.0);
  ncorners->assign(nc, 0);
  for (size_t i = 0; i < obs.size(); ++i) {
    const auto& o = obs[i];
    if (o.corners.empty()) continue;
    CameraIntrinsics intr = stored.cameras[o.camera].initial;
    fromParameters(stored.cameras[o.camera].model, P.intrinsics[o.camera].data(), &intr);
    const auto uv = projectBoardCorners(intr, fromPose6(P.T_P_C[o.camera]), fromPose6(P.T_B_W[units.of_observation[i]]),
                                        stored.turntable, o.outer, o.inner, placements[o.placement].board, o.corner_ids);
    for (size_t k = 0; k < uv.size(); ++k) {
      if (!uv[k].allFinite()) continue;
      ss[o.camera] += (uv[k] - o.corners[k]).squaredNorm();
      (*ncorners)[o.camera] += 1;
    }
  }
  std::vector<double> rms(nc, 0.0);
  for (size_t c = 0; c < nc; ++c)
    if ((*ncorners)[c] > 0) rms[c] = std::sqrt(ss[c] / (2.0 * (*ncorners)[c]));
  return rms;
}

std::string formatDouble(double v, int digits = 3) {
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

}  // namespace

bool VerificationResult::anyChanged() const {
  for (const auto& c : cameras)
    if (c.verified && c.changed) return true;
  return false;
}

const CameraVerification* VerificationResult::camera(const std::string& name) const {
  for (const auto& c : cameras)
    if (c.name == name) return &c;
  return nullptr;
}

double chiSquareThreshold(int dof, double false_alarm_rate) {
  if (!(false_alarm_rate > 0.0 && false_alarm_rate < 1.0))
    throw InvalidInput("verification: false_alarm_rate must lie in (0, 1), got " + formatDouble(false_alarm_rate));
  if (dof < 1) throw InvalidInput("verification: a chi-square test needs at least one degree of freedom");
  return boost::math::quantile(boost::math::complement(boost::math::chi_squared(dof), false_alarm_rate));
}

void minimumDetectableChange(const Eigen::Matrix<double, 6, 6>& covariance, double false_alarm_rate,
                             double detection_probability, double* rotation, double* translation) {
  *rotation = *translation = std::numeric_limits<double>::quiet_NaN();
  if (!(detection_probability > false_alarm_rate && detection_probability < 1.0))
    throw InvalidInput("verification: detection_probability must lie between the false-alarm rate and 1, got " +
                       formatDouble(detection_probability));
  if (!covariance.allFinite()) return;
  Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(covariance);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0)) return;
  const Eigen::Matrix<double, 6, 6> I = ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity());
  const double c = chiSquareThreshold(kPoseDof, false_alarm_rate);
  // λ* with P(χ²(6, λ*) > c) = detection_probability.
  const double lambda = boost::math::non_central_chi_squared_distribution<double>::find_non_centrality(
      kPoseDof, c, 1.0 - detection_probability);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> er(0.5 * (I.topLeftCorner<3, 3>() + I.topLeftCorner<3, 3>().transpose()));
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> et(0.5 * (I.bottomRightCorner<3, 3>() + I.bottomRightCorner<3, 3>().transpose()));
  if (er.eigenvalues()[0] > 0) *rotation = std::sqrt(lambda / er.eigenvalues()[0]);
  if (et.eigenvalues()[0] > 0) *translation = std::sqrt(lambda / et.eigenvalues()[0]);
}

VerificationResult verifyCalibration(const StoredCalibration& stored, const std::vector<PlacementSetup>& placements,
                                     const std::vector<Observation>& obs, const VerificationOptions& options) {
  validateObservations(stored, placements, obs);
  const double threshold = chiSquareThreshold(kPoseDof, options.false_alarm_rate);
  const int nc = static_cast<int>(stored.cameras.size());
  VerificationResult R;
  R.false_alarm_rate = options.false_alarm_rate;
  R.sigma_reference_px = options.corner_sigma_px > 0 ? options.corner_sigma_px : stored.sigma0_px;

  // Which cameras have enough data.
  std::vector<int> images(nc, 0);
  for (const auto& o : obs)
    if (o.corners.size() >= 4) ++images[o.camera];
  R.cameras.resize(nc);
  std::vector<char> testable(nc, 0);
  int ntestable = 0;
  for (int c = 0; c < nc; ++c) {
    R.cameras[c].name = stored.cameras[c].name;
    R.cameras[c].num_images = images[c];
    if (images[c] < std::max(1, options.min_images_per_camera)) {
      R.cameras[c].note = images[c] == 0 ? "no verification image of this camera: no verdict"
                                         : "only " + std::to_string(images[c]) + " verification image(s), at least " +
                                               std::to_string(options.min_images_per_camera) + " needed: no verdict";
      continue;
    }
    testable[c] = 1;
    ++ntestable;
  }
  if (ntestable == 0)
    throw InsufficientData("verification: no camera has at least " + std::to_string(options.min_images_per_camera) +
                           " images with the board; nothing can be verified");

  const BoardUnits units = BoardUnits::assign(obs, true);
  const ParameterValues start = storedValues(stored, placements, obs, units);
  const VerificationData data{stored, placements, obs, units};
  if (!stored.hasCovariance())
    R.warnings.push_back("the stored calibration carries no model covariance (calibration.yaml without "
                         "`model_covariance`, written before it existed): the stored model is taken as exact, so "
                         "its own errors count as changes; re-verify against a calibration written with it for a "
                         "false-alarm rate that holds");

  // The stored model held (board poses only): the residuals per camera, and the start of the rest.
  const std::vector<char> none(nc, 0);
  Hypothesis H0 = runHypothesis(stored, placements, obs, units, start, none, -1, true, options.max_iterations);
  std::vector<int> ncorners;
  const auto rms = cameraRms(*H0.P, stored, placements, obs, units, &ncorners);
  for (int c = 0; c < nc; ++c) {
    R.cameras[c].rms_px = rms[c];
    R.cameras[c].num_corners = ncorners[c];
  }

  // The verification's own noise: every tested camera's pose free.
  Hypothesis Hall = runHypothesis(stored, placements, obs, units, *H0.P, testable, -1, true, options.max_iterations);
  {
    const ScaledEigen se = scaledEigen(Hall.N);
    int rank = 0;
    for (int e = 0; e < se.eigenvalues.size(); ++e)
      if (!se.isNull(e, options.null_space_tolerance)) ++rank;
    const int dof = Hall.num_residuals - rank;
    if (dof <= 0) throw InsufficientData("verification: fewer residuals than unknowns; take more images");
    R.sigma_posterior_px = std::sqrt(2.0 * Hall.cost / dof);
    // Less what the paired angles' errors add to the residuals: the angles are counted by their
    // own term (G), as in the calibration's covariance_sigma_px.
    Eigen::MatrixXd Ninv;
    if (!Hall.angles.empty() && tangentCovariance(Hall.N, se.eigenvalues.size() - rank, &Ninv))
      R.sigma_posterior_px = Hall.angles.cornerSigma(2.0 * Hall.cost, dof, Ninv);
  }
  R.sigma_used_px = std::max(R.sigma_reference_px, R.sigma_posterior_px);
  if (R.sigma_reference_px > 0 && R.sigma_posterior_px > 1.5 * R.sigma_reference_px)
    R.warnings.push_back("the verification's corner noise (" + formatDouble(R.sigma_posterior_px) +
                         " px) is well above the calibration's (" + formatDouble(R.sigma_reference_px) +
                         " px): the test uses the larger; blurred images, a refocused lens or a changed lens "
                         "model would show like this");
  const double sigma = R.sigma_used_px;
  // Test 5 of the fit check on that hypothesis: cameras whose verification images repeat each
  // other's errors have their share of every test's covariance inflated.
  const std::vector<double> inflation = checkFit(fittedModelOf(Hall, stored, placements, obs, units), obs)
                                            .varianceInflation();

  // Step by step: each camera not yet found changed is tested with the ones found changed kept free;
  // the most significant one above the threshold is taken as changed, and the rest tested again.
  // (One knocked camera biases the shared board pose; freeing it first keeps the others' tests
  // clean.) A camera found changed keeps the test of the step that found it.
  std::vector<char> changed(nc, 0);
  std::vector<PoseTest> tests(nc);
  auto testCamera = [&](int c) {
    std::vector<char> free_pose = changed;
    free_pose[c] = 1;
    for (int k = 0; k < nc; ++k) free_pose[k] = free_pose[k] && testable[k];
    Hypothesis H = runHypothesis(stored, placements, obs, units, *H0.P, free_pose, -1, true, options.max_iterations,
                                 inflation, sigma);
    return poseTest(H, data, c, sigma, options.null_space_tolerance);
  };
  // Forward: the most significant camera above the threshold is taken as changed; backward: a
  // camera taken as changed that is no longer significant once the others found changed are free
  // is given back (it was flagged through the bias of another). Until neither step changes anything.
  for (int round = 1; round <= 4 * nc; ++round) {
    R.num_rounds = round;
    int worst = -1;
    for (int c = 0; c < nc; ++c) {
      if (!testable[c] || changed[c]) continue;
      tests[c] = testCamera(c);
      if (tests[c].ok && tests[c].statistic > threshold &&
          (worst < 0 || tests[c].statistic > tests[worst].statistic))
        worst = c;
    }
    if (worst >= 0) {
      changed[worst] = 1;
      continue;
    }
    int given_back = -1;
    for (int c = 0; c < nc && given_back < 0; ++c) {
      if (!changed[c]) continue;
      changed[c] = 0;
      tests[c] = testCamera(c);
      if (tests[c].ok && tests[c].statistic > threshold)
        changed[c] = 1;
      else
        given_back = c;
    }
    if (given_back < 0) break;
  }

  for (int c = 0; c < nc; ++c) {
    if (!testable[c]) continue;
    CameraVerification& V = R.cameras[c];
    const PoseTest& t = tests[c];
    if (!t.ok) {
      V.note = "the verification images do not constrain this camera's pose (with the board pose(s) estimated): "
               "no verdict; take images over a wider range of both axes";
      continue;
    }
    V.verified = true;
    V.statistic = t.statistic;
    V.threshold = threshold;
    V.dof = kPoseDof;
    V.changed = changed[c] != 0;
    V.p_value = boost::math::cdf(boost::math::complement(boost::math::chi_squared(kPoseDof), t.statistic));
    V.pose_change = t.delta;
    V.pose_change_covariance = t.cov;
    normWithSigma(t.delta.head<3>(), t.cov.topLeftCorner<3, 3>(), &V.rotation_change, &V.rotation_change_sigma);
    normWithSigma(t.delta.tail<3>(), t.cov.bottomRightCorner<3, 3>(), &V.translation_change,
                  &V.translation_change_sigma);
    minimumDetectableChange(t.cov, options.false_alarm_rate, options.detection_probability, &V.mdc_rotation,
                            &V.mdc_translation);
    if (!options.estimate_intrinsics_change) continue;
    // The focal length(s) and principal point with the pose, when the data allow.
    std::vector<char> free_pose = changed;
    free_pose[c] = 1;
    for (int k = 0; k < nc; ++k) free_pose[k] = free_pose[k] && testable[k];
    Hypothesis Hi = runHypothesis(stored, placements, obs, units, *H0.P, free_pose, c, true, options.max_iterations,
                                  inflation, sigma);
    const auto names = parameterNames(stored.cameras[c].model);
    std::vector<int> idx, cols;
    for (size_t j = 0; j < names.size(); ++j)
      if (kIntrinsicsChangeNames.count(names[j])) {
        idx.push_back(static_cast<int>(j));
        cols.push_back(Hi.B.layout->column(BlockKind::kIntrinsics, c, static_cast<int>(j)));
      }
    Eigen::MatrixXd cov;
    if (std::find(cols.begin(), cols.end(), -1) != cols.end() ||
        !marginalCovariance(Hi.N, {}, cols, sigma, options.null_space_tolerance, &cov, &Hi.G) ||
        !(cov += considerCovariance(Hi, data, cols)).allFinite()) {
      V.note = "the verification images do not separate a change of the focal length and principal point from a "
               "change of the pose: only the pose change is estimated";
      continue;
    }
    const auto stored_p = toParameters(stored.cameras[c].model, stored.cameras[c].initial);
    V.intrinsics_estimated = true;
    for (size_t a = 0; a < idx.size(); ++a) {
      ChangeEstimate e;
      e.name = names[idx[a]];
      e.unit = "px";
      e.value = Hi.P->intrinsics[c][idx[a]] - stored_p[idx[a]];
      e.sigma = std::sqrt(std::max(0.0, cov(a, a)));
      V.intrinsics_change.push_back(e);
    }
  }
  // Board poses of the final hypothesis with the changed cameras free (the stored model otherwise).
  {
    std::vector<char> free_pose(nc, 0);
    for (int k = 0; k < nc; ++k) free_pose[k] = changed[k] && testable[k];
    Hypothesis Hf = runHypothesis(stored, placements, obs, units, *H0.P, free_pose, -1, true, options.max_iterations);
    R.T_base_board.assign(placements.size(), Eigen::Isometry3d::Identity());
    for (int u = 0; u < units.size(); ++u) R.T_base_board[units.placement[u]] = fromPose6(Hf.P->T_B_W[u]);
    // The goodness-of-fit check of that hypothesis: the stored lenses and turntable model, the
    // changed cameras' poses, the board pose(s) estimated.
    const FittedModel M = fittedModelOf(Hf, stored, placements, obs, units);
    R.fit = checkFit(M, obs);
    // Test 5 (found on the hypothesis with every tested pose free, above): said in words.
    for (size_t c = 0; c < inflation.size() && c < R.fit.cameras.size(); ++c)
      if (inflation[c] > 1.0)
        R.warnings.push_back(
            R.fit.cameras[c].camera + ": its verification images repeat each other's errors: they are worth about " +
            std::to_string(static_cast<int>(std::round(R.fit.cameras[c].num_images / inflation[c]))) + " of " +
            std::to_string(R.fit.cameras[c].num_images) + " independent images, and its change test counts them "
            "so (its covariance share x" + detail::fmt(inflation[c], 2) + "): the verdict holds its false-alarm "
            "rate, but a small change is harder to see; images of distinct poses (a stop-and-go plan) see more");
    for (const auto& cf : R.fit.cameras) {
      if (cf.passed()) continue;
      const int c = static_cast<int>(&cf - R.fit.cameras.data());
      std::string why = cf.summary;
      for (const auto& s : cf.causes) why += "; " + s;
      CameraVerification& V = R.cameras[c];
      R.warnings.push_back("the verification data do not fit the stored model: " + why);
      if (V.changed) continue;  // changed it is, whatever else is wrong
      V.verified = false;
      V.note = "no verdict: its verification images do not fit the stored calibration even with the board pose(s) "
               "estimated (" + why + ")";
    }
  }
  return R;
}

VerificationPrediction predictVerification(const StoredCalibration& stored,
                                           const std::vector<PlacementSetup>& placements,
                                           const std::vector<Eigen::Isometry3d>& T_base_board,
                                           const std::vector<Observation>& obs, double corner_sigma_px,
                                           const VerificationOptions& options) {
  if (!(corner_sigma_px > 0)) throw InvalidInput("predictVerification: corner_sigma_px must be positive");
  if (T_base_board.size() != placements.size())
    throw InvalidInput("predictVerification: one board pose per placement expected");
  validateObservations(stored, placements, obs);
  const int nc = static_cast<int>(stored.cameras.size());
  const BoardUnits units = BoardUnits::assign(obs, true);
  ParameterValues start;
  for (const auto& c : stored.cameras) {
    start.intrinsics.push_back(toParameters(c.model, c.initial));
    start.T_P_C.push_back(toPose6(c.T_platform_camera));
  }
  start.scale.assign(placements.size(), {0.0});
  stored.turntable.toArray(start.turntable.data());
  for (int u = 0; u < units.size(); ++u) start.T_B_W.push_back(toPose6(T_base_board[units.placement[u]]));
  const VerificationData data{stored, placements, obs, units};
  VerificationPrediction out;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int c = 0; c < nc; ++c) {
    out.cameras.push_back(stored.cameras[c].name);
    int n = 0;
    for (const auto& o : obs)
      if (o.camera == c && o.corners.size() >= 4) ++n;
    out.num_images.push_back(n);
    out.covariance.push_back(Eigen::Matrix<double, 6, 6>::Constant(nan));
    out.mdc_rotation.push_back(nan);
    out.mdc_translation.push_back(nan);
    if (n == 0) continue;
    std::vector<char> free_pose(nc, 0);
    free_pose[c] = 1;
    Hypothesis H = runHypothesis(stored, placements, obs, units, start, free_pose, -1, false, 0);
    const PoseTest t = poseTest(H, data, c, corner_sigma_px, options.null_space_tolerance);
    if (!t.cov.allFinite() || t.cov.isZero()) continue;
    out.covariance[c] = t.cov;
    minimumDetectableChange(t.cov, options.false_alarm_rate, options.detection_probability, &out.mdc_rotation[c],
                            &out.mdc_translation[c]);
  }
  return out;
}

std::vector<int> checkVerificationInput(const StoredCalibration& stored, const std::vector<BoardSpec>& calibrated_boards,
                                        const std::vector<CameraSetup>& data_cameras,
                                        const std::vector<PlacementSetup>& data_placements,
                                        const std::string& source) {
  std::string known;
  for (const auto& c : stored.cameras) known += (known.empty() ? "" : ", ") + c.name;
  std::vector<int> map;
  std::vector<std::string> unknown;
  for (const auto& d : data_cameras) {
    int idx = -1;
    for (size_t c = 0; c < stored.cameras.size(); ++c)
      if (stored.cameras[c].name == d.name) idx = static_cast<int>(c);
    if (idx < 0) unknown.push_back(d.name);
    map.push_back(idx);
  }
  if (!unknown.empty()) {
    std::string u;
    for (const auto& n : unknown) u += (u.empty() ? "" : ", ") + n;
    throw InvalidInput(source + ": this calibration is for the cameras " + known +
                       "; the verification data are of " + u + ", which it does not calibrate (another rig's file?)");
  }
  for (size_t i = 0; i < data_cameras.size(); ++i) {
    const auto& d = data_cameras[i].initial;
    const auto& s = stored.cameras[map[i]].initial;
    if (d.width > 0 && (d.width != s.width || d.height != s.height))
      throw InvalidInput(source + ": " + data_cameras[i].name + " was calibrated on " + std::to_string(s.width) + "x" +
                         std::to_string(s.height) + " images; the verification images are " + std::to_string(d.width) +
                         "x" + std::to_string(d.height) + " (another camera mode or binning?)");
  }
  if (!calibrated_boards.empty()) {
    for (const auto& p : data_placements) {
      bool match = false;
      for (const auto& b : calibrated_boards)
        match = match || (b.cols == p.board.cols && b.rows == p.board.rows &&
                          std::abs(b.square_size - p.board.square_size) <= 1e-9 * b.square_size);
      if (!match) {
        std::string cal;
        for (const auto& b : calibrated_boards)
          cal += (cal.empty() ? "" : ", ") + std::to_string(b.cols) + "x" + std::to_string(b.rows) + " inner corners of " +
                 formatDouble(b.square_size * 1000.0, 6) + " mm";
        throw InvalidInput(source + ": the verification board '" + p.name + "' (" + std::to_string(p.board.cols) + "x" +
                           std::to_string(p.board.rows) + " inner corners of " +
                           formatDouble(p.board.square_size * 1000.0, 6) + " mm) is not a board of the calibration (" +
                           cal + "); verify with the calibration's board");
      }
    }
  }
  return map;
}

}  // namespace turntable_calibration
