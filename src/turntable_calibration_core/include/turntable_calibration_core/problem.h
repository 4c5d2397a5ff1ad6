// The Ceres problem of the joint calibration, built on the parameter layout (parameter_layout.h)
// with the cost functors of cost_functions.h. Used by the solve passes and by the uncertainty
// predictor (the Jacobian of planned observations at nominal values).
//
// Residual blocks: without a robust loss one block per image (ImageReprojectionError: all its
// corners); with a robust loss one block per corner (ReprojectionError), so that the loss acts on
// each corner. A placement whose printed scale is estimated wraps them in BoardScaled and adds one
// ScalePrior block (weighted like a reprojection residual of `scale_sigma_ref_px`). A camera whose
// time is modelled (timeModelled: a clock offset or line delay given or estimated) has its blocks
// wrapped in Timed, its time block last (each corner at the angles of its exposure). Only the
// corners with `use` set take part; an observation without such corners adds nothing.
// Each corner residual is weighted by sigma_ref / sigma (Observation::corner_sigmas; sigma_ref
// their median over the observations given; 1 for observations without sigmas).
// Held parameters: the intrinsics named in CameraSetup::fixed and the turntable coordinates not
// estimated through a SubsetManifold; a block without free coordinate is set constant (the gauge
// is fixed by the error model's restriction to (γ, d), kinematics.h).
#pragma once

#include "turntable_calibration_core/calibration.h"
#include "turntable_calibration_core/parameter_layout.h"

#include <ceres/cost_function.h>
#include <ceres/problem.h>

#include <memory>
#include <vector>

namespace turntable_calibration {

struct ProblemOptions {
  bool robust = false;               // one block per corner, with SolveOptions' robust loss
  bool intrinsics_constant = false;  // every camera's intrinsics held (poses-only pass)
  double scale_sigma_ref_px = 0.1;   // the corner noise the printed-scale priors are weighted with
  // Also build BuiltProblem::angle_costs (the residuals' derivative with respect to the angles,
  // for the covariance's angle-noise term).
  bool angle_sensitivity = false;
};

/// The reference corner sigma of the per-corner weights sigma_ref / sigma: the median of the
/// observations' corner sigmas (0: none given).
double referenceCornerSigma(const std::vector<Observation>& observations);

struct BuiltProblem {
  std::unique_ptr<ceres::Problem> problem;
  std::unique_ptr<ParameterLayout> layout;
  std::vector<double*> free_blocks;                 // storage of the layout's free blocks, column order
  std::vector<ceres::ResidualBlockId> block_ids;    // every residual block ...
  std::vector<int> block_placement;                 // ... its placement (-1: a scale prior)
  std::vector<int> block_observation;               // ... its observation (-1: a scale prior)
  // With ProblemOptions::angle_sensitivity: per residual block the same residuals with the
  // image's encoder angles as a last parameter block [2] (cost_functions.h, AngleSensitivity),
  // on the block's parameter blocks; null for a scale prior.
  std::vector<std::unique_ptr<ceres::CostFunction>> angle_costs;
  std::vector<std::vector<double*>> block_parameters;  // ... the block's parameter blocks
};

/// Builds the problem on `values` (which must outlive it). `use` has one flag per corner, the
/// observations' corners one after the other.
BuiltProblem buildProblem(ParameterValues& values, const std::vector<CameraSetup>& cameras,
                          const std::vector<PlacementSetup>& placements,
                          const std::vector<Observation>& observations, const BoardUnits& units,
                          const std::vector<char>& use, const SolveOptions& options,
                          const ProblemOptions& problem_options);

/// The robust loss of SolveOptions ("none" or empty: nullptr). Throws InvalidInput on an unknown name.
ceres::LossFunction* makeLoss(const std::string& name, double scale);

}  // namespace turntable_calibration
