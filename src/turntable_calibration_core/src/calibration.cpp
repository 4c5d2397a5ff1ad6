#include "turntable_calibration_core/calibration.h"

#include "turntable_calibration_core/cost_functions.h"
#include "turntable_calibration_core/exceptions.h"
#include "turntable_calibration_core/pose.h"

#include <ceres/ceres.h>
#include <ceres/covariance.h>
#include <ceres/manifold.h>
#include <opencv2/calib3d.hpp>

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCore>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <numeric>
#include <set>
#include <sstream>

namespace turntable_calibration {

namespace {

constexpr double kArcsecPerRad = 180.0 * 3600.0 / M_PI;

std::string fmt(double v, int prec = 3) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(prec);
  s << v;
  return s.str();
}

// ---------------------------------------------------------------- validation
void validateInput(const std::vector<CameraSetup>& cameras,
                   const std::vector<PlacementSetup>& placements,
                   const std::vector<Observation>& observations) {
  if (cameras.empty()) throw InvalidInput("calibrate: no cameras given");
  if (placements.empty()) throw InvalidInput("calibrate: no board placements given");
  if (observations.empty())
    throw InsufficientData("calibrate: no observations (no image with a detected board)");
  std::set<std::string> names;
  for (const auto& c : cameras) {
    if (c.name.empty()) throw InvalidInput("calibrate: a camera has no name");
    if (!names.insert(c.name).second) throw InvalidInput("calibrate: camera name '" + c.name + "' appears twice");
    if (c.initial.width <= 0 || c.initial.height <= 0)
      throw InvalidInput("calibrate: camera '" + c.name + "' has no image size");
    if (!c.initial.isFinite())
      throw InvalidInput("calibrate: camera '" + c.name + "' has NaN or infinite initial intrinsics");
    const auto known = parameterNames(c.model);
    for (const auto& f : c.fixed)
      if (std::find(known.begin(), known.end(), f) == known.end())
        throw InvalidInput("calibrate: camera '" + c.name + "': cannot fix unknown parameter '" + f +
                           "' of model " + toString(c.model));
  }
  for (size_t p = 0; p < placements.size(); ++p)
    placements[p].board.validate("board placement '" + placements[p].name + "'");
  for (size_t i = 0; i < observations.size(); ++i) {
    const auto& o = observations[i];
    const std::string where = "observation " + std::to_string(i) + " ('" + o.image_id + "')";
    if (o.camera < 0 || o.camera >= static_cast<int>(cameras.size()))
      throw InvalidInput(where + ": camera index " + std::to_string(o.camera) + " out of range");
    if (o.placement < 0 || o.placement >= static_cast<int>(placements.size()))
      throw InvalidInput(where + ": placement index " + std::to_string(o.placement) + " out of range");
    if (!std::isfinite(o.outer) || !std::isfinite(o.inner))
      throw InvalidInput(where + ": turntable angle is NaN or infinite (outer " + fmt(o.outer, 6) +
                         ", inner " + fmt(o.inner, 6) + ")");
    if (std::abs(o.outer) > 2 * M_PI || std::abs(o.inner) > 2 * M_PI)
      throw InvalidInput(where + ": turntable angle beyond ±2π rad; angles must be in radians");
    if (o.corners.size() != o.corner_ids.size())
      throw InvalidInput(where + ": " + std::to_string(o.corners.size()) + " corners but " +
                         std::to_string(o.corner_ids.size()) + " corner ids");
    const BoardSpec& b = placements[o.placement].board;
    std::set<int> seen;
    for (size_t k = 0; k < o.corners.size(); ++k) {
      if (!o.corners[k].allFinite()) throw InvalidInput(where + ": corner " + std::to_string(k) + " is NaN or infinite");
      const int id = o.corner_ids[k];
      if (id < 0 || id >= b.numCorners())
        throw BoardSizeError(where + ": corner id " + std::to_string(id) + " does not exist on the " +
                             std::to_string(b.cols) + "x" + std::to_string(b.rows) + " board '" +
                             placements[o.placement].name + "' (wrong board size?)");
      if (!seen.insert(id).second) throw InvalidInput(where + ": corner id " + std::to_string(id) + " appears twice");
      const auto& ci = cameras[o.camera].initial;
      if (o.corners[k].x() < -1.0 || o.corners[k].y() < -1.0 || o.corners[k].x() > ci.width ||
          o.corners[k].y() > ci.height)
        throw InvalidInput(where + ": corner " + std::to_string(k) + " at (" + fmt(o.corners[k].x(), 1) + ", " +
                           fmt(o.corners[k].y(), 1) + ") lies outside the " + std::to_string(ci.width) + "x" +
                           std::to_string(ci.height) + " image of camera '" + cameras[o.camera].name + "'");
    }
  }
}

// ------------------------------------------------------------ initialisation
CameraIntrinsics calibrateCameraInit(const CameraSetup& cam, const std::vector<PlacementSetup>& placements,
                                     const std::vector<const Observation*>& obs) {
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  // An initial value only: a dozen views spread over the sweep are plenty, and keep
  // calibrateCamera's dense solve cheap however many images there are.
  const size_t max_views = 8;
  std::vector<const Observation*> subset;
  for (size_t k = 0; k < std::min(max_views, obs.size()); ++k)
    subset.push_back(obs[k * obs.size() / std::min(max_views, obs.size())]);
  for (const auto* o : subset) {
    std::vector<cv::Point3f> op;
    std::vector<cv::Point2f> ip;
    for (size_t k = 0; k < o->corners.size(); ++k) {
      const auto X = placements[o->placement].board.cornerPosition(o->corner_ids[k]);
      op.emplace_back(X.x(), X.y(), X.z());
      ip.emplace_back(o->corners[k].x(), o->corners[k].y());
    }
    object.push_back(op);
    image.push_back(ip);
  }
  const cv::Size size(cam.initial.width, cam.initial.height);
  CameraIntrinsics start = cam.initial;
  if (!(start.fx > 0)) start = CameraIntrinsics::fromFieldOfView(size.width, size.height, 60.0 * M_PI / 180.0);
  cv::Mat K = (cv::Mat_<double>(3, 3) << start.fx, 0, start.cx, 0, start.fy, start.cy, 0, 0, 1);
  cv::Mat D = cv::Mat::zeros(5, 1, CV_64F);
  for (int i = 0; i < 5; ++i) D.at<double>(i) = start.dist[i];
  // k3 is held in the initialisation: views near the image centre leave it free to fold the
  // distortion back; the joint solve estimates it.
  int flags = cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3;
  if (cam.model == CameraModelKind::kPlumbBobSingleF) flags |= cv::CALIB_FIX_ASPECT_RATIO;
  auto isFixed = [&](const char* n) { return std::find(cam.fixed.begin(), cam.fixed.end(), n) != cam.fixed.end(); };
  if (isFixed("cx") && isFixed("cy")) flags |= cv::CALIB_FIX_PRINCIPAL_POINT;
  if (isFixed("p1") && isFixed("p2")) flags |= cv::CALIB_FIX_TANGENT_DIST;
  if (isFixed("k1")) flags |= cv::CALIB_FIX_K1;
  if (isFixed("k2")) flags |= cv::CALIB_FIX_K2;
  if ((isFixed("fx") && isFixed("fy")) || isFixed("f")) flags |= cv::CALIB_FIX_FOCAL_LENGTH;
  std::vector<cv::Mat> rvecs, tvecs;
  double rms = 0.0;
  try {
    rms = cv::calibrateCamera(object, image, size, K, D, rvecs, tvecs, flags,
                              cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 1e-8));
  } catch (const cv::Exception&) {
    return start;
  }
  CameraIntrinsics out = cam.initial;
  out.fx = K.at<double>(0, 0);
  out.fy = K.at<double>(1, 1);
  out.cx = K.at<double>(0, 2);
  out.cy = K.at<double>(1, 2);
  for (int i = 0; i < 5; ++i) out.dist[i] = D.at<double>(i);
  // Sanity: views of small diversity can leave calibrateCamera far off; keep the guess then.
  const bool plausible = out.isFinite() && rms < 5.0 && out.fx > 0.5 * start.fx && out.fx < 2.0 * start.fx &&
                         out.fy > 0.5 * start.fy && out.fy < 2.0 * start.fy && out.cx > 0 && out.cx < size.width &&
                         out.cy > 0 && out.cy < size.height;
  if (std::getenv("TC_DEBUG_INIT")) fprintf(stderr, "calibrateCamera %s: rms %.3f fx %.1f fy %.1f cx %.1f cy %.1f k %.3f %.3f %.3f plausible %d\n", cam.name.c_str(), rms, out.fx, out.fy, out.cx, out.cy, out.dist[0], out.dist[1], out.dist[4], int(plausible));
  return plausible ? out : start;
}

// -------------------------------------------------------------- the problem
struct Problem {
  // Parameter storage (stable addresses).
  std::vector<std::vector<double>> intrinsics;  // per camera
  std::vector<Pose6> T_P_C;                      // per camera
  std::vector<Pose6> T_B_W;                      // per board unit
  std::array<double, 4> turntable{{0, 0, 0, 0}};
  std::vector<int> unit_of_obs;                  // board unit of each observation
  std::vector<int> unit_placement;               // placement of each unit
  std::vector<int> unit_camera;                  // per-camera mode: camera of each unit, else -1
  std::vector<std::array<double, 1>> scale;       // per placement: relative error of the square size
  double scale_sigma_ref_px = 0.1;               // the corner noise the scale priors are weighted with
};

bool scaleEstimated(const PlacementSetup& p) { return p.square_size_sigma > 0.0; }

struct Residual {
  int obs, k;  // observation, index of the corner within it
};

ceres::CostFunction* makeCost(CameraModelKind kind, const Eigen::Vector2d& uv, const Eigen::Vector3d& X,
                              double outer, double inner) {
  if (kind == CameraModelKind::kPlumbBob) return ReprojectionError<PlumbBobModel>::Create(uv, X, outer, inner);
  return ReprojectionError<PlumbBobSingleFModel>::Create(uv, X, outer, inner);
}

ceres::LossFunction* makeLoss(const std::string& name, double scale) {
  if (name == "none" || name.empty()) return nullptr;
  if (name == "huber") return new ceres::HuberLoss(scale);
  if (name == "cauchy") return new ceres::CauchyLoss(scale);
  throw InvalidInput("unknown robust_loss '" + name + "' (known: none, huber, cauchy)");
}

std::vector<int> turntableFreeIndices(const SolveOptions& o) {
  std::vector<int> free;
  if (o.estimate_non_orthogonality) free.push_back(0);
  if (o.estimate_axis_offset) free.push_back(1);
  if (o.estimate_outer_scale) free.push_back(2);
  if (o.estimate_inner_scale) free.push_back(3);
  return free;
}

std::vector<int> intrinsicsFixedIndices(const CameraSetup& c) {
  const auto names = parameterNames(c.model);
  std::vector<int> fixed;
  for (const auto& f : c.fixed)
    fixed.push_back(static_cast<int>(std::find(names.begin(), names.end(), f) - names.begin()));
  std::sort(fixed.begin(), fixed.end());
  fixed.erase(std::unique(fixed.begin(), fixed.end()), fixed.end());
  return fixed;
}

struct BuiltProblem {
  std::unique_ptr<ceres::Problem> problem;
  std::vector<Residual> residuals;
  std::vector<double*> free_blocks;               // non-constant blocks, in a fixed order
  std::vector<std::vector<int>> free_indices;     // per free block: its free coordinates
  std::vector<std::string> block_names;           // per free block
  std::vector<ceres::ResidualBlockId> block_ids;  // every residual block ...
  std::vector<int> block_placement;               // ... and its placement (-1: a scale prior)
};

BuiltProblem buildProblem(Problem& P, const std::vector<CameraSetup>& cameras,
                          const std::vector<PlacementSetup>& placements,
                          const std::vector<Observation>& observations, const std::vector<char>& use,
                          const SolveOptions& options, bool robust, bool intrinsics_constant) {
  BuiltProblem B;
  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  B.problem = std::make_unique<ceres::Problem>(po);
  int flat = 0;
  for (size_t i = 0; i < observations.size(); ++i) {
    const auto& o = observations[i];
    const BoardSpec& board = placements[o.placement].board;
    const bool scaled = scaleEstimated(placements[o.placement]);
    double* blocks[5] = {P.intrinsics[o.camera].data(), P.T_P_C[o.camera].data(), P.T_B_W[P.unit_of_obs[i]].data(),
                         P.turntable.data(), P.scale[o.placement].data()};
    const int nblocks = scaled ? 5 : 4;
    const bool plumb_bob = cameras[o.camera].model == CameraModelKind::kPlumbBob;
    if (!robust) {
      // One block per image.
      std::vector<Eigen::Vector2d> uv;
      std::vector<Eigen::Vector3d> X;
      for (size_t k = 0; k < o.corners.size(); ++k, ++flat) {
        if (!use[flat]) continue;
        uv.push_back(o.corners[k]);
        X.push_back(board.cornerPosition(o.corner_ids[k]));
        B.residuals.push_back({static_cast<int>(i), static_cast<int>(k)});
      }
      if (uv.empty()) continue;
      const int n = static_cast<int>(uv.size());
      ceres::CostFunction* cost;
      if (!scaled)
        cost = plumb_bob
                   ? ImageReprojectionError<PlumbBobModel>::Create(std::move(uv), std::move(X), o.outer, o.inner)
                   : ImageReprojectionError<PlumbBobSingleFModel>::Create(std::move(uv), std::move(X), o.outer, o.inner);
      else if (plumb_bob)
        cost = BoardScaled<ImageReprojectionError<PlumbBobModel>>::CreateImage<PlumbBobModel::kNumParams>(
            ImageReprojectionError<PlumbBobModel>(std::move(uv), std::move(X), o.outer, o.inner), n);
      else
        cost = BoardScaled<ImageReprojectionError<PlumbBobSingleFModel>>::CreateImage<PlumbBobSingleFModel::kNumParams>(
            ImageReprojectionError<PlumbBobSingleFModel>(std::move(uv), std::move(X), o.outer, o.inner), n);
      B.block_ids.push_back(B.problem->AddResidualBlock(cost, nullptr, blocks, nblocks));
      B.block_placement.push_back(o.placement);
      continue;
    }
    // Robust: one block per corner, so the loss acts on each corner.
    for (size_t k = 0; k < o.corners.size(); ++k, ++flat) {
      if (!use[flat]) continue;
      const Eigen::Vector3d Xk = board.cornerPosition(o.corner_ids[k]);
      ceres::CostFunction* cost;
      if (!scaled)
        cost = makeCost(cameras[o.camera].model, o.corners[k], Xk, o.outer, o.inner);
      else if (plumb_bob)
        cost = BoardScaled<ReprojectionError<PlumbBobModel>>::CreateCorner<PlumbBobModel::kNumParams>(
            ReprojectionError<PlumbBobModel>(o.corners[k], Xk, o.outer, o.inner));
      else
        cost = BoardScaled<ReprojectionError<PlumbBobSingleFModel>>::CreateCorner<PlumbBobSingleFModel::kNumParams>(
            ReprojectionError<PlumbBobSingleFModel>(o.corners[k], Xk, o.outer, o.inner));
      B.block_ids.push_back(B.problem->AddResidualBlock(cost, makeLoss(options.robust_loss, options.robust_scale_px),
                                                        blocks, nblocks));
      B.block_placement.push_back(o.placement);
      B.residuals.push_back({static_cast<int>(i), static_cast<int>(k)});
    }
  }
  // Intrinsics: fixed parameters through a SubsetManifold.
  for (size_t c = 0; c < cameras.size(); ++c) {
    double* blk = P.intrinsics[c].data();
    if (!B.problem->HasParameterBlock(blk)) continue;
    const auto fixed = intrinsicsFixedIndices(cameras[c]);
    const int n = numParameters(cameras[c].model);
    if (intrinsics_constant || static_cast<int>(fixed.size()) == n) {
      B.problem->SetParameterBlockConstant(blk);
    } else {
      if (!fixed.empty()) B.problem->SetManifold(blk, new ceres::SubsetManifold(n, fixed));
      std::vector<int> free;
      for (int j = 0; j < n; ++j)
        if (!std::binary_search(fixed.begin(), fixed.end(), j)) free.push_back(j);
      B.free_blocks.push_back(blk);
      B.free_indices.push_back(free);
      B.block_names.push_back(cameras[c].name + ".intrinsics");
    }
  }
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (!B.problem->HasParameterBlock(P.T_P_C[c].data())) continue;
    if (cameras[c].pose_fixed) {
      B.problem->SetParameterBlockConstant(P.T_P_C[c].data());
      continue;
    }
    B.free_blocks.push_back(P.T_P_C[c].data());
    B.free_indices.push_back({0, 1, 2, 3, 4, 5});
    B.block_names.push_back(cameras[c].name + ".T_platform_camera");
  }
  for (size_t u = 0; u < P.T_B_W.size(); ++u) {
    if (!B.problem->HasParameterBlock(P.T_B_W[u].data())) continue;
    B.free_blocks.push_back(P.T_B_W[u].data());
    B.free_indices.push_back({0, 1, 2, 3, 4, 5});
    B.block_names.push_back("unit" + std::to_string(u));
  }
  // Printed scale of the boards: a prior of square_size_sigma, weighted like a reprojection
  // residual of P.scale_sigma_ref_px (see ScalePrior).
  for (size_t p = 0; p < placements.size(); ++p) {
    if (!scaleEstimated(placements[p]) || !B.problem->HasParameterBlock(P.scale[p].data())) continue;
    B.block_ids.push_back(B.problem->AddResidualBlock(
        ScalePrior::Create(P.scale_sigma_ref_px / placements[p].square_size_sigma), nullptr, P.scale[p].data()));
    B.block_placement.push_back(-1);
    B.free_blocks.push_back(P.scale[p].data());
    B.free_indices.push_back({0});
    B.block_names.push_back("scale" + std::to_string(p));
  }
  const auto tfree = turntableFreeIndices(options);
  if (tfree.empty()) {
    B.problem->SetParameterBlockConstant(P.turntable.data());
  } else {
    std::vector<int> tfixed;
    for (int j = 0; j < 4; ++j)
      if (std::find(tfree.begin(), tfree.end(), j) == tfree.end()) tfixed.push_back(j);
    if (!tfixed.empty()) B.problem->SetManifold(P.turntable.data(), new ceres::SubsetManifold(4, tfixed));
    B.free_blocks.push_back(P.turntable.data());
    B.free_indices.push_back(tfree);
    B.block_names.push_back("turntable");
  }
  return B;
}

class ProgressCallback : public ceres::IterationCallback {
 public:
  explicit ProgressCallback(std::function<void(int, double)> f) : f_(std::move(f)) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (f_) f_(s.iteration, s.cost);
    return ceres::SOLVER_CONTINUE;
  }

 private:
  std::function<void(int, double)> f_;
};

ceres::Solver::Summary runSolver(ceres::Problem& problem, const SolveOptions& options, int max_iterations,
                                 bool report_progress) {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  if (!ceres::IsSparseLinearAlgebraLibraryTypeAvailable(so.sparse_linear_algebra_library_type))
    so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = max_iterations;
  so.num_threads = std::max(1, options.num_threads);
  so.function_tolerance = 1e-14;
  so.gradient_tolerance = 1e-14;
  so.parameter_tolerance = 1e-14;
  so.minimizer_progress_to_stdout = false;
  so.logging_type = ceres::SILENT;
  ProgressCallback cb(options.progress);
  if (report_progress && options.progress) so.callbacks.push_back(&cb);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  return summary;
}

// ------------------------------------------------------- parameter naming
struct ParamInfo {
  std::string name, description, unit;
};

std::vector<ParamInfo> blockParamInfo(const std::string& block, const std::vector<CameraSetup>& cameras,
                                      const Problem& P, const std::vector<PlacementSetup>& placements) {
  std::vector<ParamInfo> out;
  static const char* axes[3] = {"X", "Y", "Z"};
  auto dot = block.find('.');
  if (block == "turntable") {
    out = {{"turntable.non_orthogonality", "non-orthogonality of the two turntable axes", "rad"},
           {"turntable.axis_offset", "offset between the two turntable axes", "m"},
           {"turntable.outer_scale", "scale error of the outer-axis encoder", ""},
           {"turntable.inner_scale", "scale error of the inner-axis encoder", ""}};
    return out;
  }
  if (block.rfind("scale", 0) == 0) {
    const std::string nm = placements[std::stoi(block.substr(5))].name;
    out.push_back({nm + ".scale_error", "relative error of the printed square size of board " + nm, ""});
    return out;
  }
  if (block.rfind("unit", 0) == 0) {
    const int u = std::stoi(block.substr(4));
    std::string nm = placements[P.unit_placement[u]].name;
    if (P.unit_camera[u] >= 0) nm += "@" + cameras[P.unit_camera[u]].name;
    const char* axis_role[3] = {" (across the outer axis)", " (along the outer axis)", " (across the outer axis)"};
    for (int j = 0; j < 3; ++j)
      out.push_back({nm + ".T_base_board.r" + std::string(1, "xyz"[j]),
                     "rotation of board " + nm + " about the base " + axes[j] + " axis" + (j == 1 ? " (the outer axis)" : ""), "rad"});
    for (int j = 0; j < 3; ++j)
      out.push_back({nm + ".T_base_board.t" + std::string(1, "xyz"[j]),
                     "position of board " + nm + " along the base " + axes[j] + " axis" + axis_role[j], "m"});
    return out;
  }
  const std::string cam = block.substr(0, dot);
  const std::string what = block.substr(dot + 1);
  if (what == "intrinsics") {
    int c = 0;
    while (cameras[c].name != cam) ++c;
    const auto names = parameterNames(cameras[c].model);
    for (const auto& n : names) {
      std::string d;
      if (n == "fx" || n == "fy" || n == "f") d = "focal length" + std::string(n == "fx" ? " along x" : n == "fy" ? " along y" : "");
      else if (n == "cx" || n == "cy") d = std::string("principal point ") + n.substr(1);
      else if (n[0] == 'k') d = "radial distortion " + n;
      else d = "tangential distortion " + n;
      out.push_back({cam + "." + n, cam + " " + d, (n[0] == 'f' || n[0] == 'c') ? "px" : ""});
    }
    return out;
  }
  // Camera pose on the platform.
  const char* role[3] = {" (the inner rotation axis)", " (the outer rotation axis at zero inner angle)", ""};
  for (int j = 0; j < 3; ++j)
    out.push_back({cam + ".T_platform_camera.r" + std::string(1, "xyz"[j]),
                   cam + " rotation about the platform " + axes[j] + " axis" + role[j], "rad"});
  for (int j = 0; j < 3; ++j)
    out.push_back({cam + ".T_platform_camera.t" + std::string(1, "xyz"[j]),
                   cam + " position along the platform " + axes[j] + " axis" + role[j], "m"});
  return out;
}

// ----------------------------------------------------------- relative pose
RelativePose relativePose(const std::string& from, const std::string& to, const Pose6& a, const Pose6& b,
                          const Eigen::Matrix<double, 12, 12>& cov, bool observable) {
  RelativePose rp;
  rp.from = from;
  rp.to = to;
  rp.observable = observable;
  rp.T_from_to = fromPose6(a).inverse() * fromPose6(b);
  const Eigen::Matrix<double, 6, 12> J = relativePoseJacobian(a, b);
  rp.covariance = J * cov * J.transpose();
  for (int i = 0; i < 3; ++i) {
    rp.rotation_sigma[i] = std::sqrt(std::max(0.0, rp.covariance(i, i)));
    rp.translation_sigma[i] = std::sqrt(std::max(0.0, rp.covariance(3 + i, 3 + i)));
  }
  return rp;
}

}  // namespace

// ====================================================================== API

Eigen::Isometry3d solveBoardPose(const Observation& obs, const BoardSpec& board, const CameraIntrinsics& K) {
  if (obs.corners.size() < 4) throw InvalidInput("solveBoardPose: '" + obs.image_id + "' has fewer than 4 corners");
  std::vector<cv::Point3d> op;
  std::vector<cv::Point2d> ip;
  for (size_t k = 0; k < obs.corners.size(); ++k) {
    const auto X = board.cornerPosition(obs.corner_ids[k]);
    op.emplace_back(X.x(), X.y(), X.z());
    ip.emplace_back(obs.corners[k].x(), obs.corners[k].y());
  }
  cv::Mat Km = (cv::Mat_<double>(3, 3) << K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
  cv::Mat D(5, 1, CV_64F);
  for (int i = 0; i < 5; ++i) D.at<double>(i) = K.dist[i];
  cv::Mat rvec, tvec;
  // IPPE is exact for a planar target once the points are undistorted; the joint solve refines.
  bool ok = cv::solvePnP(op, ip, Km, D, rvec, tvec, false, cv::SOLVEPNP_IPPE);
  if (!ok) throw SolverFailure("solvePnP failed for '" + obs.image_id + "'");
  const double p[6] = {rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2),
                       tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)};
  return fromPose6(p);
}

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

std::vector<ParameterEstimate> CalibrationResult::allParameters() const {
  std::vector<ParameterEstimate> all;
  for (const auto& c : cameras) {
    all.insert(all.end(), c.intrinsic_parameters.begin(), c.intrinsic_parameters.end());
    all.insert(all.end(), c.pose_parameters.begin(), c.pose_parameters.end());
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
CalibrationResult calibrateOnce(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                                const std::vector<Observation>& observations, const SolveOptions& options);
}  // namespace

CalibrationResult calibrate(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                            const std::vector<Observation>& observations, const SolveOptions& options) {
  CalibrationResult r = calibrateOnce(cameras, placements, observations, options);
  if (!options.refit_folded_with_k3_fixed) return r;
  std::vector<CameraSetup> refit = cameras;
  std::vector<std::string> names;
  for (size_t c = 0; c < cameras.size(); ++c) {
    const auto& f = cameras[c].fixed;
    if (r.cameras[c].distortion_monotonic || std::find(f.begin(), f.end(), "k3") != f.end()) continue;
    refit[c].fixed.push_back("k3");
    refit[c].initial.dist[4] = 0.0;
    names.push_back(cameras[c].name + " (fitted k3 " + fmt(r.cameras[c].intrinsics.dist[4], 4) + " folds back " +
                    fmt(r.cameras[c].intrinsics.foldBackRadiusPixels(), 0) + " px from the principal point)");
  }
  if (names.empty()) return r;
  CalibrationResult r2 = calibrateOnce(refit, placements, observations, options);
  for (const auto& n : names)
    r2.warnings.push_back(n + ": the views do not constrain k3 at the image corners, so it was held at 0 and the "
                          "camera solved again; the sigmas do not include the error this may cause beyond the "
                          "observed region. Views that bring the board into the image corners (the coverage plan) "
                          "let k3 be estimated.");
  return r2;
}

namespace {
// Covariance of a few tangent-space columns from a normal matrix N = JᵀJ scaled by sigma² (the
// corner noise), with the columns `drop` removed first (their parameters taken as known, or
// gone with the data that constrained them). Returns false when the rest is not of full rank.
bool marginalCovariance(const Eigen::MatrixXd& N, const std::vector<int>& drop, const std::vector<int>& want,
                        double sigma, double tolerance, Eigen::MatrixXd* cov) {
  const int np = static_cast<int>(N.rows());
  std::vector<int> keep, pos(np, -1);
  for (int j = 0; j < np; ++j)
    if (std::find(drop.begin(), drop.end(), j) == drop.end()) { pos[j] = static_cast<int>(keep.size()); keep.push_back(j); }
  const int nk = static_cast<int>(keep.size());
  Eigen::MatrixXd M(nk, nk);
  for (int a = 0; a < nk; ++a)
    for (int b = 0; b < nk; ++b) M(a, b) = N(keep[a], keep[b]);
  Eigen::VectorXd D(nk);
  for (int j = 0; j < nk; ++j) D[j] = M(j, j) > 0 ? 1.0 / std::sqrt(M(j, j)) : 0.0;
  for (int j = 0; j < nk; ++j)
    if (D[j] == 0.0) return false;  // a parameter no remaining residual touches
  const Eigen::MatrixXd Ms = D.asDiagonal() * M * D.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Ms);
  const double lmax = std::max(es.eigenvalues().maxCoeff(), 1e-300);
  if (es.eigenvalues().minCoeff() <= tolerance * lmax) return false;
  const Eigen::MatrixXd inv = es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() *
                              es.eigenvectors().transpose();
  cov->setZero(want.size(), want.size());
  for (size_t a = 0; a < want.size(); ++a)
    for (size_t b = 0; b < want.size(); ++b) {
      if (want[a] < 0 || want[b] < 0 || pos[want[a]] < 0 || pos[want[b]] < 0) continue;
      (*cov)(a, b) = sigma * sigma * D[pos[want[a]]] * inv(pos[want[a]], pos[want[b]]) * D[pos[want[b]]];
    }
  return true;
}

std::string arcsecMm(double rot_rad, double trans_m) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(rot_rad * 206264.806 < 10 ? 2 : 1);
  s << rot_rad * 206264.806 << " arcsec / ";
  s.precision(trans_m * 1e3 < 0.1 ? 4 : 3);
  s << trans_m * 1e3 << " mm";
  return s.str();
}

// Fills PlacementResult's c2c sigmas and summary, CalibrationResult::observability_report, and
// the warning when the printed scale dominates. Works on the normal matrix of the solution: the
// contribution of one placement is the information of its residual blocks.
void observabilityReport(CalibrationResult& R, Problem& P, BuiltProblem& B, const Eigen::MatrixXd& N,
                         const std::vector<std::pair<int, int>>& col_of, const std::vector<CameraSetup>& cameras,
                         const std::vector<PlacementSetup>& placements, const std::vector<Observation>& observations,
                         const SolveOptions& options, int deficiency) {
  const int np = static_cast<int>(N.rows());
  const int nc = static_cast<int>(cameras.size());
  const double sigma = options.covariance_sigma_px > 0 ? options.covariance_sigma_px : R.sigma0_px;
  auto colsOf = [&](const double* blk, int n) {
    std::vector<int> cols(n, -1);
    for (int j = 0; j < np; ++j)
      if (B.free_blocks[col_of[j].first] == blk) cols[col_of[j].second] = j;
    return cols;
  };
  // Root-sum-square camera-to-camera sigmas (first camera → c) from a tangent-space covariance.
  auto c2cSigmas = [&](const Eigen::MatrixXd& M, const std::vector<int>& drop, std::vector<double>* rot,
                       std::vector<double>* trans) {
    rot->clear();
    trans->clear();
    for (int c = 1; c < nc; ++c) {
      std::vector<int> want = colsOf(P.T_P_C[0].data(), 6), wc = colsOf(P.T_P_C[c].data(), 6);
      want.insert(want.end(), wc.begin(), wc.end());
      Eigen::MatrixXd cov;
      if (!(sigma > 0) || !marginalCovariance(M, drop, want, sigma, options.null_space_tolerance, &cov)) {
        rot->push_back(std::numeric_limits<double>::infinity());
        trans->push_back(std::numeric_limits<double>::infinity());
        continue;
      }
      const auto rp = relativePose(cameras[0].name, cameras[c].name, P.T_P_C[0], P.T_P_C[c],
                                   Eigen::Matrix<double, 12, 12>(cov), true);
      rot->push_back(rp.rotation_sigma.norm());
      trans->push_back(rp.translation_sigma.norm());
    }
  };
  auto fmtPair = [&](int c) { return cameras[0].name + "→" + cameras[c].name; };
  const bool reportable = options.shared_board_pose && deficiency == 0 && nc > 1 && sigma > 0;

  std::vector<double> rot_all, trans_all;
  if (reportable) c2cSigmas(N, {}, &rot_all, &trans_all);

  // Per placement.
  for (auto& pr : R.placements) {
    int pl = 0;
    while (placements[pl].name != pr.name) ++pl;
    std::map<int, int> images_of_cam;
    for (size_t i = 0; i < observations.size(); ++i)
      if (observations[i].placement == pl && observations[i].corners.size() >= 4) ++images_of_cam[observations[i].camera];
    std::ostringstream s;
    s << "placement " << pr.name << " (" << pr.board.cols << "x" << pr.board.rows << " corners of "
      << pr.board.square_size * 1e3 << " mm): " << pr.num_images << " images, " << pr.num_corners << " corners";
    if (!images_of_cam.empty()) {
      s << ", from ";
      bool first = true;
      for (const auto& [c, n] : images_of_cam) {
        s << (first ? "" : ", ") << cameras[c].name << " (" << n << ")";
        first = false;
      }
    }
    if (reportable) {
      // Without it: its residual blocks leave N, and its board pose (and scale) go with them.
      Eigen::MatrixXd Np = Eigen::MatrixXd::Zero(np, np);
      std::vector<ceres::ResidualBlockId> ids;
      for (size_t b = 0; b < B.block_ids.size(); ++b)
        if (B.block_placement[b] == pl) ids.push_back(B.block_ids[b]);
      ceres::Problem::EvaluateOptions eo;
      eo.parameter_blocks = B.free_blocks;
      eo.residual_blocks = ids;
      eo.apply_loss_function = true;
      ceres::CRSMatrix crs;
      double cost = 0.0;
      B.problem->Evaluate(eo, &cost, nullptr, nullptr, &crs);
      for (int r = 0; r < crs.num_rows; ++r)
        for (int a = crs.rows[r]; a < crs.rows[r + 1]; ++a)
          for (int b2 = crs.rows[r]; b2 < crs.rows[r + 1]; ++b2)
            Np(crs.cols[a], crs.cols[b2]) += crs.values[a] * crs.values[b2];
      std::vector<int> drop;
      for (int j = 0; j < np; ++j) {
        const std::string& bn = B.block_names[col_of[j].first];
        if ((bn.rfind("unit", 0) == 0 && P.unit_placement[std::stoi(bn.substr(4))] == pl) ||
            bn == "scale" + std::to_string(pl))
          drop.push_back(j);
      }
      std::vector<double> rot_wo, trans_wo;
      c2cSigmas(N - Np, drop, &rot_wo, &trans_wo);
      pr.c2c_rotation_sigma = rot_all;
      pr.c2c_translation_sigma = trans_all;
      pr.c2c_rotation_sigma_without = rot_wo;
      pr.c2c_translation_sigma_without = trans_wo;
      for (int c = 1; c < nc; ++c) {
        s << "; " << fmtPair(c) << " 1-sigma " << arcsecMm(rot_all[c - 1], trans_all[c - 1]);
        if (R.placements.size() == 1) {
          s << " (the only placement: with one board at one place each camera's offset along its optical axis "
               "trades against its focal length; a second placement at another distance removes that trade)";
        } else if (!std::isfinite(trans_wo[c - 1])) {
          s << ", without it undetermined (the other placements do not constrain it)";
        } else {
          std::ostringstream f;
          f.setf(std::ios::fixed);
          f.precision(1);
          f << trans_wo[c - 1] / std::max(trans_all[c - 1], 1e-300);
          s << ", without it " << arcsecMm(rot_wo[c - 1], trans_wo[c - 1]) << " (translation sigma x" << f.str()
            << ")";
        }
      }
    }
    if (scaleEstimated(placements[pl]) && std::isfinite(pr.scale_error.sigma))
      s << "; printed scale error " << pr.scale_error.value << " +- " << pr.scale_error.sigma << " (prior "
        << placements[pl].square_size_sigma << ")";
    pr.summary = s.str();
    R.observability_report.push_back(pr.summary);
  }

  // The printed scale: the camera-to-camera sigma if every board's scale were exact.
  if (reportable && std::any_of(placements.begin(), placements.end(), scaleEstimated)) {
    std::vector<int> drop;
    for (int j = 0; j < np; ++j)
      if (B.block_names[col_of[j].first].rfind("scale", 0) == 0) drop.push_back(j);
    std::vector<double> rot_exact, trans_exact;
    c2cSigmas(N, drop, &rot_exact, &trans_exact);
    for (int c = 1; c < nc; ++c) {
      const double share = 1.0 - std::pow(trans_exact[c - 1] / trans_all[c - 1], 2);
      std::ostringstream s;
      s << "printed board scale: " << static_cast<int>(std::round(100.0 * std::max(0.0, share)))
        << "% of the " << fmtPair(c) << " translation variance comes from the boards' scale uncertainty (1-sigma "
        << arcsecMm(rot_all[c - 1], trans_all[c - 1]) << "; " << arcsecMm(rot_exact[c - 1], trans_exact[c - 1])
        << " if the square sizes were exact)";
      R.observability_report.push_back(s.str());
      if (share > 0.5)
        R.warnings.push_back("the printed scale of the boards dominates the " + fmtPair(c) +
                             " translation uncertainty (" + std::to_string(static_cast<int>(std::round(100 * share))) +
                             "% of its variance): more images will not help; measure the boards' square size "
                             "more precisely (square_size_sigma) to do better");
    }
  }
}

CalibrationResult calibrateOnce(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                                const std::vector<Observation>& observations, const SolveOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
  validateInput(cameras, placements, observations);
  delete makeLoss(options.robust_loss, 1.0);  // throws on an unknown name
  if (options.robust_loss != "none" && !(options.robust_scale_px > 0))
    throw InvalidInput("robust_scale_px must be positive");
  const int nc = static_cast<int>(cameras.size());

  // Usable observations per camera.
  std::vector<std::vector<int>> obs_of_cam(nc);
  for (size_t i = 0; i < observations.size(); ++i)
    if (observations[i].corners.size() >= 4) obs_of_cam[observations[i].camera].push_back(static_cast<int>(i));
  for (int c = 0; c < nc; ++c)
    if (static_cast<int>(obs_of_cam[c].size()) < options.min_images_per_camera)
      throw InsufficientData("camera '" + cameras[c].name + "' has " + std::to_string(obs_of_cam[c].size()) +
                             " usable image(s) with the board; at least " +
                             std::to_string(options.min_images_per_camera) + " are needed");

  CalibrationResult R;
  Problem P;
  // Board units: one per placement (shared) or per (camera, placement).
  std::map<std::pair<int, int>, int> unit_index;
  P.unit_of_obs.resize(observations.size());
  for (size_t i = 0; i < observations.size(); ++i) {
    const auto& o = observations[i];
    const auto key = std::make_pair(options.shared_board_pose ? -1 : o.camera, o.placement);
    auto it = unit_index.find(key);
    if (it == unit_index.end()) {
      it = unit_index.emplace(key, static_cast<int>(P.unit_placement.size())).first;
      P.unit_placement.push_back(o.placement);
      P.unit_camera.push_back(key.first);
    }
    P.unit_of_obs[i] = it->second;
  }
  const int nu = static_cast<int>(P.unit_placement.size());
  P.T_B_W.assign(nu, Pose6{});
  P.scale.assign(placements.size(), std::array<double, 1>{{0.0}});
  if (options.covariance_sigma_px > 0) P.scale_sigma_ref_px = options.covariance_sigma_px;
  P.T_P_C.assign(nc, Pose6{});

  // Initial intrinsics.
  std::vector<CameraIntrinsics> K(nc);
  for (int c = 0; c < nc; ++c) {
    K[c] = cameras[c].initial;
    if (!(K[c].fx > 0) || options.init_with_calibrate_camera) {
      std::vector<const Observation*> obs;
      for (int i : obs_of_cam[c]) obs.push_back(&observations[i]);
      K[c] = calibrateCameraInit(cameras[c], placements, obs);
    }
    P.intrinsics.push_back(toParameters(cameras[c].model, K[c]));
    {
      // Parameters held fixed keep exactly the setup's values.
      const auto given = toParameters(cameras[c].model, cameras[c].initial);
      for (int j : intrinsicsFixedIndices(cameras[c])) P.intrinsics[c][j] = given[j];
    }
    fromParameters(cameras[c].model, P.intrinsics[c].data(), &K[c]);
  }

  // Board poses in the cameras (PnP) and the turntable poses.
  std::vector<Eigen::Isometry3d> T_C_W(observations.size()), T_B_P(observations.size());
  for (size_t i = 0; i < observations.size(); ++i) {
    const auto& o = observations[i];
    T_B_P[i] = platformPose(o.outer, o.inner);
    if (o.corners.size() >= 4) T_C_W[i] = solveBoardPose(o, placements[o.placement].board, K[o.camera]);
  }

  // T_P_C and T_B_W: robot-world hand-eye (platform = gripper, board = world) on the best-seen
  // (camera, unit) pair, then propagated through the camera/unit graph by composition.
  std::vector<char> cam_known(nc, 0), unit_known(nu, 0);
  std::vector<Eigen::Isometry3d> Tpc(nc, Eigen::Isometry3d::Identity()), Tbw(nu, Eigen::Isometry3d::Identity());
  auto pairObs = [&](int c, int u) {
    std::vector<int> v;
    for (int i : obs_of_cam[c])
      if (P.unit_of_obs[i] == u) v.push_back(i);
    return v;
  };
  // Translations given the rotation R_CP: t_CW(k) = R_CP (R_PB(k) t_BW + t_PB(k)) + t_CP is linear
  // in (t_BW, t_CP). Small grids make it ill-conditioned, so a weak prior keeps the camera near
  // the axes' crossing; the joint solve removes that bias.
  auto translationsGiven = [&](const std::vector<int>& ids, const Eigen::Matrix3d& R_CP, Eigen::Vector3d* t_BW,
                               Eigen::Vector3d* t_CP) {
    Eigen::Matrix<double, 6, 6> AtA = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> Atb = Eigen::Matrix<double, 6, 1>::Zero();
    for (int i : ids) {
      const Eigen::Isometry3d Tpb = T_B_P[i].inverse();
      Eigen::Matrix<double, 3, 6> A;
      A.leftCols<3>() = R_CP * Tpb.linear();
      A.rightCols<3>() = Eigen::Matrix3d::Identity();
      const Eigen::Vector3d b = T_C_W[i].translation() - R_CP * Tpb.translation();
      AtA += A.transpose() * A;
      Atb += A.transpose() * b;
    }
    AtA.bottomRightCorner<3, 3>() += 1e-4 * static_cast<double>(ids.size()) * Eigen::Matrix3d::Identity();
    const Eigen::Matrix<double, 6, 1> x = AtA.ldlt().solve(Atb);
    *t_BW = x.head<3>();
    *t_CP = x.tail<3>();
  };
  // Mean reprojection error of a candidate (T_P_C, T_B_W) over the pair's images.
  auto candidateRms = [&](int c, const std::vector<int>& ids, const Eigen::Isometry3d& tpc, const Eigen::Isometry3d& tbw) {
    double s2 = 0.0;
    int n = 0;
    for (int i : ids) {
      const auto& o = observations[i];
      const auto uv = projectBoardCorners(K[c], tpc, tbw, TurntableErrorModel(), o.outer, o.inner,
                                          placements[o.placement].board, o.corner_ids);
      for (size_t k = 0; k < uv.size(); ++k) {
        const double e = (uv[k] - o.corners[k]).squaredNorm();
        s2 += std::isfinite(e) ? e : 1e12;
        ++n;
      }
    }
    return std::sqrt(s2 / std::max(1, n));
  };
  auto handEye = [&](int c, int u) {
    const auto ids = pairObs(c, u);
    std::vector<Eigen::Matrix3d> rotations;  // candidate R_CP
    // (a) OpenCV's robot-world hand-eye (platform = gripper, board = world).
    if (ids.size() >= 3) {
      std::vector<cv::Mat> Rw2c, tw2c, Rb2g, tb2g;
      for (int i : ids) {
        cv::Mat R(3, 3, CV_64F), t(3, 1, CV_64F), R2(3, 3, CV_64F), t2(3, 1, CV_64F);
        const Eigen::Isometry3d Tpb = T_B_P[i].inverse();
        for (int r = 0; r < 3; ++r) {
          for (int q = 0; q < 3; ++q) {
            R.at<double>(r, q) = T_C_W[i].linear()(r, q);
            R2.at<double>(r, q) = Tpb.linear()(r, q);
          }
          t.at<double>(r) = T_C_W[i].translation()(r);
          t2.at<double>(r) = Tpb.translation()(r);
        }
        Rw2c.push_back(R); tw2c.push_back(t); Rb2g.push_back(R2); tb2g.push_back(t2);
      }
      try {
        cv::Mat Rbw, tbw, Rgc, tgc;  // base→world (T_W_B), gripper→camera (T_C_P)
        cv::calibrateRobotWorldHandEye(Rw2c, tw2c, Rb2g, tb2g, Rbw, tbw, Rgc, tgc, cv::CALIB_ROBOT_WORLD_HAND_EYE_SHAH);
        Eigen::Matrix3d R;
        for (int r = 0; r < 3; ++r)
          for (int q = 0; q < 3; ++q) R(r, q) = Rgc.at<double>(r, q);
        if (R.allFinite()) rotations.push_back(R);
      } catch (const cv::Exception&) {
      }
    }
    // (b) The rotation axes of the relative motions: rotvec(R_CW(k) R_CW(l)ᵀ) = R_CP rotvec(R_PB(k) R_PB(l)ᵀ),
    // aligned by an SVD (Kabsch). Robust for the small motions of a 3° grid.
    {
      Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
      std::vector<int> sub;  // at most 40 views: all pairs of them
      for (size_t k = 0; k < std::min<size_t>(40, ids.size()); ++k) sub.push_back(ids[k * ids.size() / std::min<size_t>(40, ids.size())]);
      for (size_t a = 0; a < sub.size(); ++a)
        for (size_t b = a + 1; b < sub.size(); ++b) {
          const Eigen::Vector3d vc = rotationVector(T_C_W[sub[a]].linear() * T_C_W[sub[b]].linear().transpose());
          const Eigen::Vector3d vp = rotationVector(T_B_P[sub[a]].linear().transpose() * T_B_P[sub[b]].linear());
          H += vp * vc.transpose();
        }
      Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Matrix3d Dg = Eigen::Matrix3d::Identity();
      Dg(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
      const Eigen::Matrix3d R = svd.matrixV() * Dg * svd.matrixU().transpose();
      if (R.allFinite()) rotations.push_back(R);
    }
    if (rotations.empty()) rotations.push_back(Eigen::Matrix3d::Identity());
    double best = std::numeric_limits<double>::infinity();
    for (size_t cand_i = 0; cand_i < 2 * rotations.size(); ++cand_i) {
      // Each rotation twice: with the least-squares camera offset, and with the camera at the
      // axes' crossing (robust when poor starting intrinsics bias the board poses).
      const Eigen::Matrix3d& R_CP = rotations[cand_i / 2];
      Eigen::Vector3d t_BW, t_CP;
      translationsGiven(ids, R_CP, &t_BW, &t_CP);
      if (cand_i % 2 == 1) t_CP.setZero();
      Eigen::Isometry3d Tcp = Eigen::Isometry3d::Identity();
      Tcp.linear() = R_CP;
      Tcp.translation() = t_CP;
      Eigen::Isometry3d tpc = Tcp.inverse();
      if (!tpc.matrix().allFinite() || tpc.translation().norm() > 2.0) tpc.translation().setZero();
      std::vector<Eigen::Isometry3d> cand;
      for (int i : ids) cand.push_back(T_B_P[i] * tpc * T_C_W[i]);
      const Eigen::Isometry3d tbw = averagePoses(cand);
      const double rms = candidateRms(c, ids, tpc, tbw);
      if (std::getenv("TC_DEBUG_INIT")) fprintf(stderr, "hand-eye candidate for %s: rms %.2f px, t_PC %.3f %.3f %.3f\n", cameras[c].name.c_str(), rms, tpc.translation().x(), tpc.translation().y(), tpc.translation().z());
      if (rms < best) {
        best = rms;
        Tpc[c] = tpc;
        Tbw[u] = tbw;
      }
    }
    cam_known[c] = unit_known[u] = 1;
  };
  for (int c = 0; c < nc; ++c)
    if (cameras[c].has_initial_pose || cameras[c].pose_fixed) {
      Tpc[c] = cameras[c].T_platform_camera;
      cam_known[c] = 1;
    }
  while (true) {
    bool progress = true;
    while (progress) {
      progress = false;
      for (int u = 0; u < nu; ++u) {
        if (unit_known[u]) continue;
        std::vector<Eigen::Isometry3d> cand;
        for (int c = 0; c < nc; ++c)
          if (cam_known[c])
            for (int i : pairObs(c, u)) cand.push_back(T_B_P[i] * Tpc[c] * T_C_W[i]);
        if (!cand.empty()) { Tbw[u] = averagePoses(cand); unit_known[u] = 1; progress = true; }
      }
      for (int c = 0; c < nc; ++c) {
        if (cam_known[c]) continue;
        std::vector<Eigen::Isometry3d> cand;
        for (int i : obs_of_cam[c])
          if (unit_known[P.unit_of_obs[i]]) cand.push_back(T_B_P[i].inverse() * Tbw[P.unit_of_obs[i]] * T_C_W[i].inverse());
        if (!cand.empty()) { Tpc[c] = averagePoses(cand); cam_known[c] = 1; progress = true; }
      }
    }
    // Seed the next connected component with the best-observed unknown pair.
    int best_c = -1, best_u = -1;
    size_t best_n = 0;
    for (int c = 0; c < nc; ++c) {
      if (cam_known[c]) continue;
      for (int u = 0; u < nu; ++u) {
        const size_t n = pairObs(c, u).size();
        if (n > best_n) { best_n = n; best_c = c; best_u = u; }
      }
    }
    if (best_c < 0) break;
    handEye(best_c, best_u);
  }
  for (int c = 0; c < nc; ++c) P.T_P_C[c] = toPose6(Tpc[c]);
  for (int u = 0; u < nu; ++u) P.T_B_W[u] = toPose6(Tbw[u]);

  R.init_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  // ---- Solve: poses first with the initial intrinsics held, then everything.
  size_t total_corners = 0;
  for (const auto& o : observations) total_corners += o.corners.size();
  std::vector<char> use(total_corners, 1);
  {
    // Observations with fewer than 4 corners take no part.
    size_t f = 0;
    for (const auto& o : observations) {
      for (size_t k = 0; k < o.corners.size(); ++k, ++f) use[f] = o.corners.size() >= 4;
    }
  }
  const bool robust = options.robust_loss != "none";
  {
    auto B0 = buildProblem(P, cameras, placements, observations, use, options, robust, true);
    runSolver(*B0.problem, options, 15, false);
  }
  auto B = buildProblem(P, cameras, placements, observations, use, options, robust, false);
  ceres::Solver::Summary summary = runSolver(*B.problem, options, options.max_iterations, true);
  if (!summary.IsSolutionUsable())
    throw SolverFailure("the joint solve did not reach a usable solution: " + summary.message);
  R.iterations = static_cast<int>(summary.iterations.size());

  // ---- Outliers: corners far beyond the robust spread are dropped and the problem solved again.
  auto cornerResiduals = [&](std::vector<Eigen::Vector2d>* res) {
    res->assign(total_corners, Eigen::Vector2d::Zero());
    size_t f = 0;
    for (size_t i = 0; i < observations.size(); ++i) {
      const auto& o = observations[i];
      CameraIntrinsics Ki = cameras[o.camera].initial;
      fromParameters(cameras[o.camera].model, P.intrinsics[o.camera].data(), &Ki);
      const auto proj = projectBoardCorners(Ki, fromPose6(P.T_P_C[o.camera]), fromPose6(P.T_B_W[P.unit_of_obs[i]]),
                                            TurntableErrorModel::fromArray(P.turntable.data()), o.outer, o.inner,
                                            placements[o.placement].board, o.corner_ids);
      for (size_t k = 0; k < o.corners.size(); ++k, ++f) (*res)[f] = proj[k] - o.corners[k];
    }
  };
  std::vector<Eigen::Vector2d> res;
  cornerResiduals(&res);
  std::vector<char> outlier(total_corners, 0);
  if (robust && options.outlier_sigmas > 0) {
    std::vector<double> absr;
    for (size_t f = 0; f < total_corners; ++f)
      if (use[f]) { absr.push_back(std::abs(res[f].x())); absr.push_back(std::abs(res[f].y())); }
    std::nth_element(absr.begin(), absr.begin() + absr.size() / 2, absr.end());
    const double sigma_robust = 1.4826 * absr[absr.size() / 2];
    const double thr = options.outlier_sigmas * std::max(sigma_robust, 1e-6) * std::sqrt(2.0);
    for (size_t f = 0; f < total_corners; ++f)
      if (use[f] && res[f].norm() > thr) { outlier[f] = 1; use[f] = 0; ++R.num_outliers; }
    if (R.num_outliers > 0) {
      B = buildProblem(P, cameras, placements, observations, use, options, false, false);
      summary = runSolver(*B.problem, options, options.max_iterations, true);
      if (!summary.IsSolutionUsable())
        throw SolverFailure("the solve without the outliers did not reach a usable solution: " + summary.message);
      R.iterations += static_cast<int>(summary.iterations.size());
      cornerResiduals(&res);
    }
  }
  // ---- Printed-scale priors are weighted with the corner noise (ScalePrior). When it is not
  // given, the residual spread of the solve is used, and the problem solved again with it.
  const bool any_scale = std::any_of(placements.begin(), placements.end(), scaleEstimated);
  if (any_scale && !(options.covariance_sigma_px > 0)) {
    for (int pass = 0; pass < 3; ++pass) {
      double s2 = 0.0;
      int n = 0;
      for (size_t f = 0; f < total_corners; ++f)
        if (use[f]) { s2 += res[f].squaredNorm(); n += 2; }
      const double sigma = std::max(1e-6, std::sqrt(s2 / std::max(1, n)));
      if (std::abs(sigma / P.scale_sigma_ref_px - 1.0) < 0.05) break;
      P.scale_sigma_ref_px = sigma;
      B = buildProblem(P, cameras, placements, observations, use, options, robust && R.num_outliers == 0, false);
      summary = runSolver(*B.problem, options, options.max_iterations, true);
      if (!summary.IsSolutionUsable())
        throw SolverFailure("the solve with the board scale priors did not reach a usable solution: " + summary.message);
      R.iterations += static_cast<int>(summary.iterations.size());
      cornerResiduals(&res);
    }
  }
  R.solver_report = summary.BriefReport();
  R.solve_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  // ---- Residual statistics.
  double sum2 = 0.0;
  int nres = 0;
  for (size_t f = 0; f < total_corners; ++f)
    if (use[f]) { sum2 += res[f].squaredNorm(); nres += 2; }
  R.num_residuals = nres;
  R.rms_px = std::sqrt(sum2 / std::max(1, nres / 2));  // RMS of the residual vector length

  // ---- Observability: the scaled normal matrix in the tangent space.
  const auto t_cov = std::chrono::steady_clock::now();
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = B.free_blocks;
  eo.apply_loss_function = true;
  eo.num_threads = std::max(1, options.num_threads);
  ceres::CRSMatrix crs;
  double cost = 0.0;
  B.problem->Evaluate(eo, &cost, nullptr, nullptr, &crs);
  std::vector<ParamInfo> col_info;
  std::vector<std::pair<int, int>> col_of;  // (free block, coordinate) per column
  for (size_t b = 0; b < B.free_blocks.size(); ++b) {
    const auto info = blockParamInfo(B.block_names[b], cameras, P, placements);
    for (int j : B.free_indices[b]) {
      col_info.push_back(info[j]);
      col_of.emplace_back(static_cast<int>(b), j);
    }
  }
  const int np = static_cast<int>(col_info.size());
  if (crs.num_cols != np) throw SolverFailure("internal: Jacobian has " + std::to_string(crs.num_cols) + " columns, expected " + std::to_string(np));
  R.num_parameters = np;
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(np, np);
  {
    // N = JᵀJ, row by row (each row has few non-zeros).
    for (int r = 0; r < crs.num_rows; ++r) {
      for (int a = crs.rows[r]; a < crs.rows[r + 1]; ++a)
        for (int b2 = crs.rows[r]; b2 < crs.rows[r + 1]; ++b2)
          N(crs.cols[a], crs.cols[b2]) += crs.values[a] * crs.values[b2];
    }
  }
  Eigen::VectorXd D(np);
  for (int j = 0; j < np; ++j) D[j] = N(j, j) > 0 ? 1.0 / std::sqrt(N(j, j)) : 1.0;
  const Eigen::MatrixXd Ns = D.asDiagonal() * N * D.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Ns);
  const double lmax = std::max(es.eigenvalues().maxCoeff(), 1e-300);
  std::vector<char> unobservable_col(np, 0);
  int deficiency = 0;
  for (int e = 0; e < np; ++e) {
    if (es.eigenvalues()[e] > options.null_space_tolerance * lmax) continue;
    ++deficiency;
    const Eigen::VectorXd v = es.eigenvectors().col(e);
    std::vector<std::string> parts;
    for (int j = 0; j < np; ++j)
      if (std::abs(v[j]) > 0.1) { unobservable_col[j] = 1; parts.push_back(col_info[j].description); }
    std::string w = "the data do not constrain ";
    for (size_t q = 0; q < parts.size(); ++q) w += (q ? (q + 1 == parts.size() ? " and " : ", ") : "") + parts[q];
    w += parts.size() > 1 ? ": they can change together without changing any reprojection" : ": it can change without changing any reprojection";
    R.warnings.push_back(w);
  }
  R.rank = np - deficiency;
  for (int j = 0; j < np; ++j)
    if (unobservable_col[j]) R.unobservable.push_back(col_info[j].name);
  if (deficiency > 0) {
    // Say why, in terms of the grid.
    for (int c = 0; c < nc; ++c) {
      double omin = 1e9, omax = -1e9, imin = 1e9, imax = -1e9;
      for (int i : obs_of_cam[c]) {
        omin = std::min(omin, observations[i].outer); omax = std::max(omax, observations[i].outer);
        imin = std::min(imin, observations[i].inner); imax = std::max(imax, observations[i].inner);
      }
      if (imax - imin < 1e-9)
        R.warnings.push_back(cameras[c].name + ": the inner axis never moved while it looked at the board; rotation "
                             "about one axis leaves the camera's offset along that axis free. Add poses that turn both axes.");
      if (omax - omin < 1e-9)
        R.warnings.push_back(cameras[c].name + ": the outer axis never moved while it looked at the board; rotation "
                             "about one axis leaves the camera's offset along that axis free. Add poses that turn both axes.");
    }
  }

  // ---- Covariance (ceres::Covariance), scaled by the a-posteriori residual variance.
  R.sigma0_px = std::sqrt(2.0 * cost / std::max(1, nres - R.rank));
  Eigen::MatrixXd cov_all;  // over the ambient parameters of the free blocks
  std::vector<int> block_offset;
  int ambient = 0;
  for (double* blk : B.free_blocks) { block_offset.push_back(ambient); ambient += B.problem->ParameterBlockSize(blk); }
  bool have_cov = false;
  if (options.compute_covariance) {
    ceres::Covariance::Options co;
    co.num_threads = std::max(1, options.num_threads);
    co.apply_loss_function = true;
    if (deficiency > 0) {
      co.algorithm_type = ceres::DENSE_SVD;
      co.null_space_rank = deficiency;
    } else {
      co.algorithm_type = ceres::SPARSE_QR;
    }
    ceres::Covariance covariance(co);
    std::vector<std::pair<const double*, const double*>> pairs;
    for (size_t a = 0; a < B.free_blocks.size(); ++a)
      for (size_t b2 = a; b2 < B.free_blocks.size(); ++b2) pairs.emplace_back(B.free_blocks[a], B.free_blocks[b2]);
    if (covariance.Compute(pairs, B.problem.get())) {
      std::vector<const double*> blocks(B.free_blocks.begin(), B.free_blocks.end());
      cov_all.resize(ambient, ambient);
      if (covariance.GetCovarianceMatrix(blocks, cov_all.data())) {
        cov_all = cov_all.transpose().eval();  // row-major into column-major storage
        const double s = options.covariance_sigma_px > 0 ? options.covariance_sigma_px : R.sigma0_px;
        cov_all *= s * s;
        have_cov = true;
      }
    }
    if (!have_cov) R.warnings.push_back("the covariance could not be computed (the problem is too close to singular)");
  }
  R.covariance_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_cov).count();

  auto ambientIndex = [&](const double* blk) {
    for (size_t b = 0; b < B.free_blocks.size(); ++b)
      if (B.free_blocks[b] == blk) return block_offset[b];
    return -1;
  };
  auto isUnobservable = [&](const std::string& name) {
    return std::find(R.unobservable.begin(), R.unobservable.end(), name) != R.unobservable.end();
  };
  auto makeEstimates = [&](const std::string& block_name, const double* blk, int n, const std::vector<int>& fixed_idx) {
    std::vector<ParameterEstimate> out;
    const auto info = blockParamInfo(block_name, cameras, P, placements);
    const int off = ambientIndex(blk);
    for (int j = 0; j < n; ++j) {
      ParameterEstimate e;
      e.name = info[j].name;
      e.description = info[j].description;
      e.unit = info[j].unit;
      e.value = blk[j];
      e.fixed = off < 0 || std::binary_search(fixed_idx.begin(), fixed_idx.end(), j);
      e.observable = e.fixed || !isUnobservable(e.name);
      if (!e.fixed && e.observable && have_cov) e.sigma = std::sqrt(std::max(0.0, cov_all(off + j, off + j)));
      out.push_back(e);
    }
    return out;
  };

  // ---- Cameras.
  for (int c = 0; c < nc; ++c) {
    CameraResult cr;
    cr.name = cameras[c].name;
    cr.model = cameras[c].model;
    cr.intrinsics = cameras[c].initial;
    fromParameters(cr.model, P.intrinsics[c].data(), &cr.intrinsics);
    cr.T_platform_camera = fromPose6(P.T_P_C[c]);
    const int n = numParameters(cr.model);
    cr.intrinsic_parameters = makeEstimates(cr.name + ".intrinsics", P.intrinsics[c].data(), n, intrinsicsFixedIndices(cameras[c]));
    cr.pose_parameters = makeEstimates(cr.name + ".T_platform_camera", P.T_P_C[c].data(), 6, {});
    cr.intrinsics_covariance = Eigen::MatrixXd::Zero(n, n);
    const int oi = ambientIndex(P.intrinsics[c].data()), op = ambientIndex(P.T_P_C[c].data());
    if (have_cov && oi >= 0) cr.intrinsics_covariance = cov_all.block(oi, oi, n, n);
    if (have_cov && op >= 0) cr.pose_covariance = cov_all.block<6, 6>(op, op);
    cr.distortion_monotonic = cr.intrinsics.isDistortionMonotonicInImage();
    if (!cr.distortion_monotonic)
      R.errors.push_back(cr.name + ": the fitted distortion folds back " + fmt(cr.intrinsics.foldBackRadiusPixels(), 0) +
                         " px from the principal point, inside its " + std::to_string(cr.intrinsics.width) + "x" +
                         std::to_string(cr.intrinsics.height) + " image, which no real lens does: the image corners "
                         "were not observed well enough. Add views that bring the board into the image corners, "
                         "or hold k3 fixed.");
    for (const auto& e : cr.intrinsic_parameters)
      if (!e.observable) R.errors.push_back(e.name + " (" + e.description + ") is not constrained by the data; no value is reported");
    for (const auto& e : cr.pose_parameters)
      if (!e.observable) R.errors.push_back(e.name + " (" + e.description + ") is not constrained by the data; no value is reported");
    R.cameras.push_back(cr);
  }
  // ---- Board units.
  for (int u = 0; u < nu; ++u) {
    PlacementResult pr;
    pr.name = placements[P.unit_placement[u]].name;
    pr.board = placements[P.unit_placement[u]].board;
    pr.camera = P.unit_camera[u];
    pr.T_base_board = fromPose6(P.T_B_W[u]);
    std::set<int> cams;
    for (size_t i = 0; i < observations.size(); ++i)
      if (P.unit_of_obs[i] == u) { cams.insert(observations[i].camera); ++pr.num_images; }
    pr.cameras.assign(cams.begin(), cams.end());
    pr.pose_parameters = makeEstimates("unit" + std::to_string(u), P.T_B_W[u].data(), 6, {});
    const int pl = P.unit_placement[u];
    pr.scale_error = makeEstimates("scale" + std::to_string(pl), P.scale[pl].data(), 1, {}).front();
    pr.square_size = pr.board.square_size * (1.0 + P.scale[pl][0]);
    {
      size_t f = 0;
      for (size_t i = 0; i < observations.size(); ++i)
        for (size_t k = 0; k < observations[i].corners.size(); ++k, ++f)
          if (P.unit_of_obs[i] == u && use[f]) ++pr.num_corners;
    }
    R.placements.push_back(pr);
  }
  // ---- Turntable.
  R.turntable = TurntableErrorModel::fromArray(P.turntable.data());
  {
    const auto tfree = turntableFreeIndices(options);
    std::vector<int> tfixed;
    for (int j = 0; j < 4; ++j)
      if (std::find(tfree.begin(), tfree.end(), j) == tfree.end()) tfixed.push_back(j);
    R.turntable_parameters = makeEstimates("turntable", P.turntable.data(), 4, tfixed);
    for (const auto& e : R.turntable_parameters)
      if (!e.fixed && !e.observable)
        R.warnings.push_back(e.name + " (" + e.description + ") is not constrained by the data; no value is reported");
  }
  // ---- Camera-to-camera transforms.
  for (int c = 1; c < nc; ++c) {
    Eigen::Matrix<double, 12, 12> cov = Eigen::Matrix<double, 12, 12>::Zero();
    const int o0 = ambientIndex(P.T_P_C[0].data()), o1 = ambientIndex(P.T_P_C[c].data());
    if (have_cov && o0 >= 0 && o1 >= 0) {
      cov.block<6, 6>(0, 0) = cov_all.block<6, 6>(o0, o0);
      cov.block<6, 6>(6, 6) = cov_all.block<6, 6>(o1, o1);
      cov.block<6, 6>(0, 6) = cov_all.block<6, 6>(o0, o1);
      cov.block<6, 6>(6, 0) = cov_all.block<6, 6>(o1, o0);
    }
    bool observable = true;
    for (const auto* cr : {&R.cameras[0], &R.cameras[c]})
      for (const auto& e : cr->pose_parameters) observable = observable && e.observable;
    auto rp = relativePose(cameras[0].name, cameras[c].name, P.T_P_C[0], P.T_P_C[c], cov, observable);
    if (!have_cov || !observable) {
      rp.rotation_sigma.setConstant(std::numeric_limits<double>::quiet_NaN());
      rp.translation_sigma.setConstant(std::numeric_limits<double>::quiet_NaN());
    }
    R.camera_to_camera.push_back(rp);
  }

  // ---- What each placement constrains, and what the boards' printed scale costs.
  observabilityReport(R, P, B, N, col_of, cameras, placements, observations, options, deficiency);

  // ---- Residuals per corner and per image.
  {
    size_t f = 0;
    std::vector<double> image_rms;
    for (size_t i = 0; i < observations.size(); ++i) {
      const auto& o = observations[i];
      ImageResidual ir;
      ir.image_id = o.image_id;
      ir.observation = static_cast<int>(i);
      ir.camera = o.camera;
      ir.placement = o.placement;
      ir.stamp = o.stamp;
      ir.outer = o.outer;
      ir.inner = o.inner;
      double s2 = 0.0;
      for (size_t k = 0; k < o.corners.size(); ++k, ++f) {
        CornerResidual cr;
        cr.observation = static_cast<int>(i);
        cr.corner_id = o.corner_ids[k];
        cr.observed = o.corners[k];
        cr.residual = res[f];
        cr.outlier = outlier[f];
        R.corners.push_back(cr);
        if (!use[f]) continue;
        s2 += res[f].squaredNorm();
        ++ir.num_corners;
        ir.max_px = std::max(ir.max_px, res[f].norm());
      }
      ir.rms_px = ir.num_corners ? std::sqrt(s2 / ir.num_corners) : 0.0;
      image_rms.push_back(ir.rms_px);
      R.images.push_back(ir);
    }
    std::vector<double> sorted = image_rms;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double med = sorted[sorted.size() / 2];
    for (auto& ir : R.images) ir.outlier = ir.rms_px > 3.0 * med && ir.rms_px > 3.0 * R.sigma0_px * std::sqrt(2.0);
    for (int c = 0; c < nc; ++c) {
      double s2 = 0.0;
      int n = 0, images = 0;
      for (const auto& ir : R.images)
        if (ir.camera == c) { s2 += ir.rms_px * ir.rms_px * ir.num_corners; n += ir.num_corners; ++images; }
      R.cameras[c].num_images = images;
      R.cameras[c].num_corners = n;
      R.cameras[c].rms_px = n ? std::sqrt(s2 / n) : 0.0;
    }
  }
  return R;
}

}  // namespace

}  // namespace turntable_calibration
