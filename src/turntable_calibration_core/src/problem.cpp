// Problem building (problem.h): residual blocks per image or per corner, printed-scale priors,
// held parameters, on the parameter layout.
#include "turntable_calibration_core/problem.h"

#include "turntable_calibration_core/cost_functions.h"
#include "turntable_calibration_core/exceptions.h"

#include <ceres/loss_function.h>
#include <ceres/manifold.h>

#include <algorithm>

namespace turntable_calibration {

namespace {

template <typename Model>
ceres::CostFunction* imageCost(std::vector<Eigen::Vector2d> uv, std::vector<Eigen::Vector3d> X, double outer,
                               double inner, bool scaled, std::vector<double> w) {
  const int n = static_cast<int>(uv.size());
  if (!scaled) return ImageReprojectionError<Model>::Create(std::move(uv), std::move(X), outer, inner, std::move(w));
  return BoardScaled<ImageReprojectionError<Model>>::template CreateImage<Model::kNumParams>(
      ImageReprojectionError<Model>(std::move(uv), std::move(X), outer, inner, std::move(w)), n);
}

// The same for a camera whose time is modelled (Timed: the time block last).
template <typename Model>
ceres::CostFunction* timedImageCost(ImageReprojectionError<Model> f, bool scaled) {
  const int n = static_cast<int>(f.observed_.size());
  return Timed<ImageReprojectionError<Model>>::template CreateImage<Model::kNumParams>(std::move(f), n, scaled);
}

// The residuals of imageCost / cornerCost as a function of the angles too (AngleSensitivity).
template <typename Model, typename Functor>
ceres::CostFunction* angleCost(Functor f, bool scaled, bool timed, int num_residuals) {
  return AngleSensitivity<Functor>::Create(std::move(f), scaled, timed, Model::kNumParams, num_residuals);
}

template <typename Model>
ceres::CostFunction* cornerCost(const Eigen::Vector2d& uv, const Eigen::Vector3d& X, double outer, double inner,
                                bool scaled, double w) {
  if (!scaled) return ReprojectionError<Model>::Create(uv, X, outer, inner, w);
  return BoardScaled<ReprojectionError<Model>>::template CreateCorner<Model::kNumParams>(
      ReprojectionError<Model>(uv, X, outer, inner, w));
}

std::vector<int> complement(const std::vector<int>& free, int n) {
  std::vector<int> held;
  for (int j = 0; j < n; ++j)
    if (!std::binary_search(free.begin(), free.end(), j)) held.push_back(j);
  return held;
}

}  // namespace

double referenceCornerSigma(const std::vector<Observation>& observations) {
  std::vector<double> s;
  for (const auto& o : observations) s.insert(s.end(), o.corner_sigmas.begin(), o.corner_sigmas.end());
  if (s.empty()) return 0.0;
  std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
  return s[s.size() / 2];
}

ceres::LossFunction* makeLoss(const std::string& name, double scale) {
  if (name == "none" || name.empty()) return nullptr;
  if (name == "huber") return new ceres::HuberLoss(scale);
  if (name == "cauchy") return new ceres::CauchyLoss(scale);
  throw InvalidInput("unknown robust_loss '" + name + "' (known: none, huber, cauchy)");
}

BuiltProblem buildProblem(ParameterValues& P, const std::vector<CameraSetup>& cameras,
                          const std::vector<PlacementSetup>& placements,
                          const std::vector<Observation>& observations, const BoardUnits& units,
                          const std::vector<char>& use, const SolveOptions& options,
                          const ProblemOptions& po) {
  BuiltProblem B;
  ceres::Problem::Options cpo;
  cpo.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  B.problem = std::make_unique<ceres::Problem>(cpo);
  std::vector<char> observation_used(observations.size(), 0);
  size_t flat = 0;
  // Per-corner weights sigma_ref / sigma (Observation::corner_sigmas; 1 without).
  const double sigma_ref = referenceCornerSigma(observations);
  auto weight = [&](const Observation& o, size_t k) {
    return o.corner_sigmas.empty() || !(sigma_ref > 0) ? 1.0 : sigma_ref / o.corner_sigmas[k];
  };
  // Cameras whose time is modelled (parameter_layout.h timeModelled): their residuals take the
  // time block too (Timed), and a rolling shutter's per-corner angles.
  std::vector<char> timed(cameras.size(), 0), rolling(cameras.size(), 0);
  for (size_t c = 0; c < cameras.size(); ++c) {
    timed[c] = timeModelled(cameras[c], options);
    rolling[c] = options.estimate_rolling_shutter || cameras[c].rolling_shutter_line_delay_us != 0.0;
  }
  for (size_t i = 0; i < observations.size(); ++i) {
    const auto& o = observations[i];
    const BoardSpec& board = placements[o.placement].board;
    const bool scaled = scaleEstimated(placements[o.placement]);
    const bool is_timed = timed[o.camera];
    double* blocks[6] = {P.data(BlockKind::kIntrinsics, o.camera), P.data(BlockKind::kCameraPose, o.camera),
                         P.data(BlockKind::kBoardPose, units.of_observation[i]), P.data(BlockKind::kTurntable),
                         scaled ? P.data(BlockKind::kBoardScale, o.placement) : nullptr, nullptr};
    int nblocks = scaled ? 5 : 4;
    if (is_timed) blocks[nblocks++] = P.data(BlockKind::kCameraTime, o.camera);
    const CameraModelKind model = cameras[o.camera].model;
    if (!po.robust) {
      // One block per image.
      std::vector<Eigen::Vector2d> uv;
      std::vector<Eigen::Vector3d> X;
      std::vector<double> w;
      for (size_t k = 0; k < o.corners.size(); ++k, ++flat) {
        if (!use[flat]) continue;
        uv.push_back(o.corners[k]);
        X.push_back(board.cornerPosition(o.corner_ids[k]));
        if (!o.corner_sigmas.empty()) w.push_back(weight(o, k));
      }
      if (uv.empty()) continue;
      if (po.angle_sensitivity) {
        const int nr = 2 * static_cast<int>(uv.size());
        B.angle_costs.emplace_back(withCameraModel(model, [&](auto m) {
          using M = decltype(m);
          ImageReprojectionError<M> f(uv, X, o.outer, o.inner, w);
          f.withRates(o.outer_rate, o.inner_rate, rolling[o.camera]);
          return angleCost<M>(std::move(f), scaled, is_timed, nr);
        }));
        B.block_parameters.emplace_back(blocks, blocks + nblocks);
      }
      ceres::CostFunction* cost = withCameraModel(model, [&](auto m) {
        using M = decltype(m);
        if (!is_timed) return imageCost<M>(std::move(uv), std::move(X), o.outer, o.inner, scaled, std::move(w));
        ImageReprojectionError<M> f(std::move(uv), std::move(X), o.outer, o.inner, std::move(w));
        f.withRates(o.outer_rate, o.inner_rate, rolling[o.camera]);
        return timedImageCost<M>(std::move(f), scaled);
      });
      B.block_ids.push_back(B.problem->AddResidualBlock(cost, nullptr, blocks, nblocks));
      B.block_placement.push_back(o.placement);
      B.block_observation.push_back(static_cast<int>(i));
      observation_used[i] = 1;
      continue;
    }
    // Robust: one block per corner, so the loss acts on each corner.
    for (size_t k = 0; k < o.corners.size(); ++k, ++flat) {
      if (!use[flat]) continue;
      const Eigen::Vector3d Xk = board.cornerPosition(o.corner_ids[k]);
      const double wk = weight(o, k);
      if (po.angle_sensitivity) {
        B.angle_costs.emplace_back(withCameraModel(model, [&](auto m) {
          using M = decltype(m);
          ReprojectionError<M> f(o.corners[k], Xk, o.outer, o.inner, wk);
          f.withRates(o.outer_rate, o.inner_rate);
          return angleCost<M>(std::move(f), scaled, is_timed, 2);
        }));
        B.block_parameters.emplace_back(blocks, blocks + nblocks);
      }
      ceres::CostFunction* cost = withCameraModel(model, [&](auto m) {
        using M = decltype(m);
        if (!is_timed) return cornerCost<M>(o.corners[k], Xk, o.outer, o.inner, scaled, wk);
        ReprojectionError<M> f(o.corners[k], Xk, o.outer, o.inner, wk);
        f.withRates(o.outer_rate, o.inner_rate);
        return Timed<ReprojectionError<M>>::template CreateCorner<M::kNumParams>(std::move(f), scaled);
      });
      B.block_ids.push_back(B.problem->AddResidualBlock(cost, makeLoss(options.robust_loss, options.robust_scale_px),
                                                        blocks, nblocks));
      B.block_placement.push_back(o.placement);
      B.block_observation.push_back(static_cast<int>(i));
      observation_used[i] = 1;
    }
  }
  B.layout = std::make_unique<ParameterLayout>(cameras, placements, observations, units, observation_used, options,
                                               po.intrinsics_constant);
  for (const LayoutBlock& blk : B.layout->blocks()) {
    double* data = P.data(blk.kind, blk.index);
    if (blk.kind == BlockKind::kBoardScale) {
      // Printed scale of the board: a prior of square_size_sigma, weighted like a reprojection
      // residual of scale_sigma_ref_px (see ScalePrior).
      B.block_ids.push_back(B.problem->AddResidualBlock(
          ScalePrior::Create(po.scale_sigma_ref_px / placements[blk.index].square_size_sigma), nullptr, data));
      B.block_placement.push_back(-1);
      B.block_observation.push_back(-1);
      if (po.angle_sensitivity) {
        B.angle_costs.emplace_back(nullptr);
        B.block_parameters.push_back({data});
      }
    }
    if (blk.free.empty()) {
      B.problem->SetParameterBlockConstant(data);
      continue;
    }
    if (static_cast<int>(blk.free.size()) < blk.size)
      B.problem->SetManifold(data, new ceres::SubsetManifold(blk.size, complement(blk.free, blk.size)));
    B.free_blocks.push_back(data);
  }
  return B;
}

}  // namespace turntable_calibration
