// Normal matrix, scaled eigen-decomposition, inverses and covariances (covariance.h).
#include "turntable_calibration_core/covariance.h"

#include <ceres/covariance.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <utility>

namespace turntable_calibration {

Eigen::MatrixXd normalMatrix(const ceres::CRSMatrix& J) {
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(J.num_cols, J.num_cols);
  for (int r = 0; r < J.num_rows; ++r)
    for (int a = J.rows[r]; a < J.rows[r + 1]; ++a)
      for (int b = J.rows[r]; b < J.rows[r + 1]; ++b) N(J.cols[a], J.cols[b]) += J.values[a] * J.values[b];
  return N;
}

Eigen::MatrixXd normalMatrix(ceres::Problem& problem, const std::vector<double*>& free_blocks,
                             const std::vector<ceres::ResidualBlockId>& residual_blocks, int num_threads,
                             double* cost) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = free_blocks;
  eo.residual_blocks = residual_blocks;
  eo.apply_loss_function = true;
  eo.num_threads = std::max(1, num_threads);
  ceres::CRSMatrix crs;
  double c = 0.0;
  problem.Evaluate(eo, &c, nullptr, nullptr, &crs);
  if (cost) *cost = c;
  return normalMatrix(crs);
}

ScaledEigen scaledEigen(const Eigen::MatrixXd& N) {
  ScaledEigen s;
  const int np = static_cast<int>(N.rows());
  s.D.resize(np);
  for (int j = 0; j < np; ++j) s.D[j] = N(j, j) > 0 ? 1.0 / std::sqrt(N(j, j)) : 1.0;
  const Eigen::MatrixXd Ns = s.D.asDiagonal() * N * s.D.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Ns);
  s.eigenvalues = es.eigenvalues();
  s.eigenvectors = es.eigenvectors();
  s.lmax = std::max(np > 0 ? s.eigenvalues.maxCoeff() : 0.0, 1e-300);
  return s;
}

bool scaledInverse(const Eigen::MatrixXd& N, const std::vector<int>& cols, double tolerance,
                   Eigen::MatrixXd* inverse) {
  const int m = static_cast<int>(cols.size());
  if (m == 0) return false;
  Eigen::MatrixXd M(m, m);
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b) M(a, b) = N(cols[a], cols[b]);
  for (int j = 0; j < m; ++j)
    if (!(M(j, j) > 0)) return false;  // a parameter no residual touches
  const ScaledEigen s = scaledEigen(M);
  if (s.isNull(0, tolerance)) return false;
  const Eigen::MatrixXd inv =
      s.eigenvectors * s.eigenvalues.cwiseInverse().asDiagonal() * s.eigenvectors.transpose();
  *inverse = s.D.asDiagonal() * inv * s.D.asDiagonal();
  return true;
}

bool marginalCovariance(const Eigen::MatrixXd& N, const std::vector<int>& drop, const std::vector<int>& want,
                        double sigma, double tolerance, Eigen::MatrixXd* cov) {
  const int np = static_cast<int>(N.rows());
  std::vector<int> keep, pos(np, -1);
  for (int j = 0; j < np; ++j)
    if (std::find(drop.begin(), drop.end(), j) == drop.end()) {
      pos[j] = static_cast<int>(keep.size());
      keep.push_back(j);
    }
  Eigen::MatrixXd inv;
  if (!scaledInverse(N, keep, tolerance, &inv)) return false;
  cov->setZero(want.size(), want.size());
  for (size_t a = 0; a < want.size(); ++a)
    for (size_t b = 0; b < want.size(); ++b) {
      if (want[a] < 0 || want[b] < 0 || pos[want[a]] < 0 || pos[want[b]] < 0) continue;
      (*cov)(a, b) = sigma * sigma * inv(pos[want[a]], pos[want[b]]);
    }
  return true;
}

bool ambientCovariance(ceres::Problem& problem, const std::vector<double*>& free_blocks, int null_space_rank,
                       double sigma, int num_threads, Eigen::MatrixXd* cov) {
  int ambient = 0;
  for (double* blk : free_blocks) ambient += problem.ParameterBlockSize(blk);
  ceres::Covariance::Options co;
  co.num_threads = std::max(1, num_threads);
  co.apply_loss_function = true;
  if (null_space_rank > 0) {
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = null_space_rank;
  } else {
    co.algorithm_type = ceres::SPARSE_QR;
  }
  ceres::Covariance covariance(co);
  std::vector<std::pair<const double*, const double*>> pairs;
  for (size_t a = 0; a < free_blocks.size(); ++a)
    for (size_t b = a; b < free_blocks.size(); ++b) pairs.emplace_back(free_blocks[a], free_blocks[b]);
  if (!covariance.Compute(pairs, &problem)) return false;
  const std::vector<const double*> blocks(free_blocks.begin(), free_blocks.end());
  cov->resize(ambient, ambient);
  if (!covariance.GetCovarianceMatrix(blocks, cov->data())) return false;
  *cov = cov->transpose().eval();  // row-major into column-major storage
  *cov *= sigma * sigma;
  return true;
}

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

}  // namespace turntable_calibration
