// Normal matrix, observability and covariance of the joint calibration, in the columns of the
// parameter layout (parameter_layout.h). Used by the solve and by the uncertainty predictor.
//
// Conventions: N = JᵀJ is the normal matrix of the (unscaled, loss-weighted) reprojection
// residuals in pixels; a covariance is sigma² N⁻¹ with sigma the corner noise in pixels per
// coordinate. Rank and inverses are taken on the scaled normal matrix Ns = D N D,
// D = diag(N)^-1/2 (Jacobi scaling), so that parameters of different units compare: a direction
// whose eigenvalue of Ns is at most `tolerance` times the largest is not constrained by the data.
#pragma once

#include "turntable_calibration_core/calibration.h"
#include "turntable_calibration_core/pose.h"
#include "turntable_calibration_core/problem.h"

#include <ceres/crs_matrix.h>
#include <ceres/problem.h>

#include <Eigen/Core>

#include <string>
#include <vector>

namespace turntable_calibration {

/// N = JᵀJ of a Jacobian in Ceres' compressed-row form (row by row: each row has few non-zeros).
Eigen::MatrixXd normalMatrix(const ceres::CRSMatrix& J);

/// The normal matrix of the residual blocks `residual_blocks` of `problem` (every block when
/// empty) over the tangent space of `free_blocks` (their order gives the columns), the loss
/// function applied. `cost` (optional) receives their cost.
Eigen::MatrixXd normalMatrix(ceres::Problem& problem, const std::vector<double*>& free_blocks,
                             const std::vector<ceres::ResidualBlockId>& residual_blocks, int num_threads = 1,
                             double* cost = nullptr);

/// Eigen-decomposition of the scaled normal matrix Ns = D N D (D = 1 where N's diagonal is not
/// positive: a column without information then shows as a zero eigenvalue).
struct ScaledEigen {
  Eigen::VectorXd D;             // the scaling
  Eigen::VectorXd eigenvalues;   // ascending
  Eigen::MatrixXd eigenvectors;  // columns, of Ns
  double lmax = 0.0;             // largest eigenvalue (at least 1e-300)
  /// True when eigenvalue e is at most `tolerance` times the largest (a null-space direction).
  bool isNull(int e, double tolerance) const { return !(eigenvalues[e] > tolerance * lmax); }
};
ScaledEigen scaledEigen(const Eigen::MatrixXd& N);

/// N restricted to `cols` (rows and columns, in that order) and inverted through the
/// eigen-decomposition of its scaled form. Returns false when a column has no information or
/// the restriction's smallest relative eigenvalue is at most `tolerance`.
bool scaledInverse(const Eigen::MatrixXd& N, const std::vector<int>& cols, double tolerance,
                   Eigen::MatrixXd* inverse);

/// Covariance sigma² N⁻¹ of the columns `want` (-1 entries give zero rows), with the columns
/// `drop` removed first (their parameters taken as known, or gone with the data that
/// constrained them). Returns false when the rest is not of full rank.
/// With `G` (AngleNoise::term, over N's columns; null or empty: none) the covariance is
/// sigma² N⁻¹ + N⁻¹ G N⁻¹ over the kept columns (the dropped ones' rows of G go with them).
bool marginalCovariance(const Eigen::MatrixXd& N, const std::vector<int>& drop, const std::vector<int>& want,
                        double sigma, double tolerance, Eigen::MatrixXd* cov, const Eigen::MatrixXd* G = nullptr);

/// sigma-free covariance N⁻¹ of a normal matrix: for null_space_rank 0 the inverse (through the
/// Jacobi-scaled form; false when it is not positive definite), else the Moore-Penrose inverse
/// without the null_space_rank smallest eigenvalues of N (what ceres::Covariance's DENSE_SVD
/// gives). False also when a kept eigenvalue is below 1e-14 of the largest.
bool tangentCovariance(const Eigen::MatrixXd& N, int null_space_rank, Eigen::MatrixXd* cov);

/// Covariance of the ambient parameters of `free_blocks` (their order, full storage) times
/// sigma², equal to what ceres::Covariance (SPARSE_QR; DENSE_SVD with `null_space_rank` when the
/// problem is rank-deficient) gives, from the normal matrix N (normalMatrix() over the same free
/// blocks) and the blocks' manifolds: no factorisation of the Jacobian, whose sparse QR took
/// hundreds of MB on large problems (its fronts are dense: every corner row touches the shared
/// blocks). Returns false when it cannot be computed.
/// With `G` (AngleNoise::term over the same tangent columns; null or empty: none) the tangent
/// covariance is sigma² N⁻¹ + N⁻¹ G N⁻¹ before the lift.
bool ambientCovariance(ceres::Problem& problem, const std::vector<double*>& free_blocks, const Eigen::MatrixXd& N,
                       int null_space_rank, double sigma, Eigen::MatrixXd* cov, const Eigen::MatrixXd* G = nullptr);
/// The same, with N computed here.
bool ambientCovariance(ceres::Problem& problem, const std::vector<double*>& free_blocks, int null_space_rank,
                       double sigma, int num_threads, Eigen::MatrixXd* cov);

/// The turntable angles' share of the covariance (a sandwich term; the estimate is unchanged).
/// The solve takes each image's paired encoder angles as exact. An error δ of them (1-sigma
/// Observation::outer_sigma / inner_sigma; one error shared by the images of one
/// Observation::angle_group) moves the solution by −N⁻¹ Σ Jₖᵀ Aₖ δ, with Jₖ an image's residual
/// Jacobian (the tangent columns of the free blocks, weighted and with the loss as normalMatrix
/// has them; a robust block's angle derivative is scaled by √ρ′ only) and Aₖ the derivative of
/// its residuals with respect to its two angles (autodiff, cost_functions.h AngleSensitivity).
/// With Bg = Σ_{k in group g} Jₖᵀ Aₖ, G = Σ_g Bg diag(σ_outer², σ_inner²) Bgᵀ, and the
/// covariance of the estimate is sigma² N⁻¹ + N⁻¹ G N⁻¹.
/// Images paired during a sweep from joint-state samples (Observation::angle_sample_stamps): an
/// image's angle error is Σ_j w_kj n_j, n_j the noise of sample j (σ_s per axis, independent), so
/// the samples are the independent sources: with C_j = Σ_k w_kj Bₖ (the images that used sample j),
/// G gains Σ_j σ_s² C_j C_jᵀ (per axis), and the image's own group keeps only what its sigma holds
/// beyond σ_s |w_k| (the encoders' accuracy, a curvature). Consecutive 30 Hz images of a 0.2 s
/// window share most of their samples: counted as independent their errors would make the sigmas
/// of a dense sweep several times too small.
struct AngleNoise {
  int num_columns = 0;
  // One entry per (group, placement): Σ Jₖᵀ Aₖ over the group's images of that placement
  // (num_columns x 2), the group's index and angle sigmas (rad; the largest over its images).
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, 2>> B;
  std::vector<int> group, placement;
  std::vector<Eigen::Vector2d> sigma;
  std::vector<Eigen::Matrix2d> AtA;  // per entry: Σ Aₖᵀ Aₖ over its images
  int num_groups = 0;
  // The joint-state samples: per sample its noise σ_s (rad) and the entries that used it with
  // their weights; per entry Σ_j w_j² σ_s² (its samples' share of its variance, per axis alike).
  std::vector<double> sample_sigma;
  std::vector<std::vector<std::pair<int, double>>> sample_users;
  std::vector<double> sample_variance;  // per entry (0 without samples)
  bool empty() const { return B.empty(); }
  /// G over every image, or without the images of placement `without_placement` (>= 0).
  Eigen::MatrixXd term(int without_placement = -1) const;
  /// The angle errors' expected share of the residuals' sum of squares at the solution,
  /// Σ_g tr(S_g Aᵍᵀ (I - J N⁻¹ Jᵀ) Aᵍ) = Σ_g tr(S_g (Σ Aₖᵀ Aₖ - Bgᵀ N⁻¹ Bg)), with `Ninv` the
  /// tangent N⁻¹ (tangentCovariance): what an a-posteriori corner sigma must not count twice.
  double expectedResidualSquares(const Eigen::MatrixXd& Ninv) const;
  /// The a-posteriori corner sigma without the angles' share: sqrt((sum_squares −
  /// expectedResidualSquares(Ninv)) / dof), sum_squares the residuals' (2 × the cost), never below
  /// a tenth of the plain sqrt(sum_squares / dof). *floored: whether that floor applied (the
  /// angle sigmas are too large for the residuals).
  double cornerSigma(double sum_squares, int dof, const Eigen::MatrixXd& Ninv, bool* floored = nullptr) const;
};

/// AngleNoise of the problem `B` (built with ProblemOptions::angle_sensitivity, at the solution)
/// for the observations it was built from. Empty when no observation has an angle sigma.
AngleNoise angleNoise(BuiltProblem& B, const std::vector<Observation>& observations);

/// The camera-to-camera transform T_a⁻¹·T_b with its covariance propagated from the joint
/// (12x12, a then b) covariance of the two camera poses (relativePoseJacobian, pose.h).
RelativePose relativePose(const std::string& from, const std::string& to, const Pose6& a, const Pose6& b,
                          const Eigen::Matrix<double, 12, 12>& cov, bool observable);

}  // namespace turntable_calibration
