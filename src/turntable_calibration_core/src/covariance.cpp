// Normal matrix, scaled eigen-decomposition, inverses and covariances (covariance.h).
#include "turntable_calibration_core/covariance.h"

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/manifold.h>

#include "turntable_calibration_core/exceptions.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <map>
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
  std::vector<ceres::ResidualBlockId> all;
  if (residual_blocks.empty()) problem.GetResidualBlocks(&all);
  const std::vector<ceres::ResidualBlockId>& blocks = residual_blocks.empty() ? all : residual_blocks;
  int np = 0;
  for (double* blk : free_blocks) np += problem.ParameterBlockTangentSize(blk);
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(np, np);
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = free_blocks;
  eo.apply_loss_function = true;
  eo.num_threads = std::max(1, num_threads);
  double total = 0.0;
  // In batches of about kBatchRows residuals: the whole Jacobian in compressed rows would cost
  // 12 bytes a non-zero, twice (Ceres' own and the copy), e.g. 130 MB for 2000 images of the
  // 9x6 board, for a normal matrix of a few hundred columns.
  constexpr int kBatchRows = 1 << 16;
  for (size_t first = 0; first < blocks.size();) {
    int rows = 0;
    size_t last = first;
    while (last < blocks.size() && (last == first || rows < kBatchRows))
      rows += problem.GetCostFunctionForResidualBlock(blocks[last++])->num_residuals();
    eo.residual_blocks.assign(blocks.begin() + static_cast<std::ptrdiff_t>(first),
                              blocks.begin() + static_cast<std::ptrdiff_t>(last));
    ceres::CRSMatrix crs;
    double c = 0.0;
    problem.Evaluate(eo, &c, nullptr, nullptr, &crs);
    total += c;
    N += normalMatrix(crs);
    first = last;
  }
  if (cost) *cost = total;
  return N;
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
                        double sigma, double tolerance, Eigen::MatrixXd* cov, const Eigen::MatrixXd* G) {
  const int np = static_cast<int>(N.rows());
  std::vector<int> keep, pos(np, -1);
  for (int j = 0; j < np; ++j)
    if (std::find(drop.begin(), drop.end(), j) == drop.end()) {
      pos[j] = static_cast<int>(keep.size());
      keep.push_back(j);
    }
  Eigen::MatrixXd inv;
  if (!scaledInverse(N, keep, tolerance, &inv)) return false;
  Eigen::MatrixXd full = sigma * sigma * inv;
  if (G && G->rows() == np) {
    Eigen::MatrixXd Gk(keep.size(), keep.size());
    for (size_t a = 0; a < keep.size(); ++a)
      for (size_t b = 0; b < keep.size(); ++b) Gk(a, b) = (*G)(keep[a], keep[b]);
    full += inv * Gk * inv;
  }
  cov->setZero(want.size(), want.size());
  for (size_t a = 0; a < want.size(); ++a)
    for (size_t b = 0; b < want.size(); ++b) {
      if (want[a] < 0 || want[b] < 0 || pos[want[a]] < 0 || pos[want[b]] < 0) continue;
      (*cov)(a, b) = full(pos[want[a]], pos[want[b]]);
    }
  return true;
}

bool tangentCovariance(const Eigen::MatrixXd& N, int null_space_rank, Eigen::MatrixXd* cov) {
  const int np = static_cast<int>(N.rows());
  if (np == 0 || null_space_rank < 0 || null_space_rank >= np) return false;
  constexpr double kMinReciprocalCondition = 1e-14;  // ceres::Covariance::Options' default
  if (null_space_rank == 0) {
    // Full rank: N⁻¹ through the scaled form (D N D, D = diag(N)^-1/2), its Cholesky factor.
    Eigen::VectorXd D(np);
    for (int j = 0; j < np; ++j) {
      if (!(N(j, j) > 0)) return false;  // a parameter no residual touches
      D[j] = 1.0 / std::sqrt(N(j, j));
    }
    const Eigen::MatrixXd Ns = D.asDiagonal() * N * D.asDiagonal();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Ns, Eigen::EigenvaluesOnly);
    const double lmin = es.eigenvalues()[0], lmax = es.eigenvalues()[np - 1];
    if (!(lmax > 0) || !(lmin > kMinReciprocalCondition * lmax)) return false;
    Eigen::LLT<Eigen::MatrixXd> llt(Ns);
    if (llt.info() != Eigen::Success) return false;
    const Eigen::MatrixXd inv = llt.solve(Eigen::MatrixXd::Identity(np, np));
    *cov = D.asDiagonal() * inv * D.asDiagonal();
  } else {
    // Rank-deficient: the Moore-Penrose inverse without the null_space_rank smallest eigenvalues
    // of N (ceres::Covariance's DENSE_SVD: J's singular values are their square roots).
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(N);
    if (es.info() != Eigen::Success) return false;
    const Eigen::VectorXd& l = es.eigenvalues();  // ascending
    const double lmax = l[np - 1];
    if (!(lmax > 0)) return false;
    Eigen::VectorXd inv = Eigen::VectorXd::Zero(np);
    for (int e = null_space_rank; e < np; ++e) {
      if (!(l[e] >= kMinReciprocalCondition * lmax)) return false;
      inv[e] = 1.0 / l[e];
    }
    *cov = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
  }
  *cov = 0.5 * (*cov + cov->transpose());
  return true;
}

bool ambientCovariance(ceres::Problem& problem, const std::vector<double*>& free_blocks, const Eigen::MatrixXd& N,
                       int null_space_rank, double sigma, Eigen::MatrixXd* cov, const Eigen::MatrixXd* G) {
  Eigen::MatrixXd tangent;
  if (!tangentCovariance(N, null_space_rank, &tangent)) return false;
  if (G && G->rows() == tangent.rows()) {
    tangent = sigma * sigma * tangent + tangent * (*G) * tangent;
    tangent = 0.5 * (tangent + tangent.transpose());
    sigma = 1.0;
  }
  // Lifted to the ambient parameters, block by block: cov_ab = P_a tangent_ab P_bᵀ with P the
  // manifold's plus-Jacobian at the solution (identity without a manifold).
  int ambient = 0, nt = 0;
  std::vector<Eigen::MatrixXd> plus;
  std::vector<int> at_ambient, at_tangent;
  for (double* blk : free_blocks) {
    const int a = problem.ParameterBlockSize(blk), t = problem.ParameterBlockTangentSize(blk);
    Eigen::MatrixXd P = Eigen::MatrixXd::Identity(a, t);
    if (const ceres::Manifold* m = problem.GetManifold(blk)) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Pr(a, t);
      if (!m->PlusJacobian(blk, Pr.data())) return false;
      P = Pr;
    }
    plus.push_back(P);
    at_ambient.push_back(ambient);
    at_tangent.push_back(nt);
    ambient += a;
    nt += t;
  }
  if (nt != tangent.rows()) return false;
  cov->setZero(ambient, ambient);
  for (size_t a = 0; a < free_blocks.size(); ++a)
    for (size_t b = 0; b < free_blocks.size(); ++b)
      cov->block(at_ambient[a], at_ambient[b], plus[a].rows(), plus[b].rows()) =
          plus[a] * tangent.block(at_tangent[a], at_tangent[b], plus[a].cols(), plus[b].cols()) * plus[b].transpose();
  *cov *= sigma * sigma;
  return true;
}

bool ambientCovariance(ceres::Problem& problem, const std::vector<double*>& free_blocks, int null_space_rank,
                       double sigma, int num_threads, Eigen::MatrixXd* cov) {
  return ambientCovariance(problem, free_blocks, normalMatrix(problem, free_blocks, {}, num_threads), null_space_rank,
                           sigma, cov);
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

namespace turntable_calibration {

namespace {
// The entries of an AngleNoise summed per group (without placement `without`, >= 0): Bg, the
// groups' Σ AᵀA and their sigmas (the largest of their entries'); a group with no entry left has
// an empty Bg.
struct GroupSums {
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, 2>> B;
  std::vector<Eigen::Matrix2d> AtA;
  std::vector<Eigen::Vector2d> sigma;
};
GroupSums groupSums(const AngleNoise& a, int without) {
  GroupSums g{std::vector<Eigen::Matrix<double, Eigen::Dynamic, 2>>(a.num_groups),
              std::vector<Eigen::Matrix2d>(a.num_groups, Eigen::Matrix2d::Zero()),
              std::vector<Eigen::Vector2d>(a.num_groups, Eigen::Vector2d::Zero())};
  for (size_t e = 0; e < a.B.size(); ++e) {
    if (a.placement[e] == without) continue;
    const int k = a.group[e];
    if (g.B[k].size() == 0) g.B[k] = Eigen::Matrix<double, Eigen::Dynamic, 2>::Zero(a.num_columns, 2);
    g.B[k] += a.B[e];
    g.AtA[k] += a.AtA[e];
    g.sigma[k] = g.sigma[k].cwiseMax(a.sigma[e]);
  }
  return g;
}

// The joint-state samples' share of G: Σ_j σ_j² C_j C_jᵀ per axis, C_j = Σ_e w_ej B_e over the
// entries that used sample j (without placement `without`, >= 0), in chunks of samples.
Eigen::MatrixXd sampleTerm(const AngleNoise& a, int without) {
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(a.num_columns, a.num_columns);
  constexpr size_t kChunk = 256;
  Eigen::MatrixXd C(a.num_columns, 2 * kChunk);
  for (size_t j0 = 0; j0 < a.sample_users.size(); j0 += kChunk) {
    const size_t m = std::min(kChunk, a.sample_users.size() - j0);
    C.setZero();
    for (size_t q = 0; q < m; ++q) {
      const size_t j = j0 + q;
      for (const auto& [e, w] : a.sample_users[j]) {
        if (a.placement[e] == without) continue;
        C.col(2 * q) += (a.sample_sigma[j] * w) * a.B[e].col(0);
        C.col(2 * q + 1) += (a.sample_sigma[j] * w) * a.B[e].col(1);
      }
    }
    const auto Cm = C.leftCols(2 * m);
    G.noalias() += Cm * Cm.transpose();
  }
  return G;
}

}  // namespace

Eigen::MatrixXd AngleNoise::term(int without_placement) const {
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(num_columns, num_columns);
  const GroupSums g = groupSums(*this, without_placement);
  for (int k = 0; k < num_groups; ++k)
    if (g.B[k].size()) G += g.B[k] * g.sigma[k].cwiseAbs2().asDiagonal() * g.B[k].transpose();
  if (!sample_users.empty()) G += sampleTerm(*this, without_placement);
  return G;
}

double AngleNoise::expectedResidualSquares(const Eigen::MatrixXd& Ninv) const {
  const GroupSums g = groupSums(*this, -1);
  double total = 0.0;
  for (int k = 0; k < num_groups; ++k) {
    if (g.B[k].size() == 0) continue;
    const Eigen::Matrix2d M = g.AtA[k] - g.B[k].transpose() * Ninv * g.B[k];
    total += g.sigma[k][0] * g.sigma[k][0] * M(0, 0) + g.sigma[k][1] * g.sigma[k][1] * M(1, 1);
  }
  if (!sample_users.empty()) {
    // The samples' share: each image's own rows carry its samples' variance (Σ w² σ_s² AᵀA: the
    // images' residual rows are disjoint), less what the fit absorbs, tr(N⁻¹ G_samples).
    for (size_t e = 0; e < B.size(); ++e) total += sample_variance[e] * (AtA[e](0, 0) + AtA[e](1, 1));
    total -= (Ninv.cwiseProduct(sampleTerm(*this, -1))).sum();
  }
  return std::max(0.0, total);
}

double AngleNoise::cornerSigma(double sum_squares, int dof, const Eigen::MatrixXd& Ninv, bool* floored) const {
  dof = std::max(1, dof);
  const double plain2 = sum_squares / dof, corner2 = (sum_squares - expectedResidualSquares(Ninv)) / dof;
  const bool low = !(corner2 > 0.01 * plain2);  // angle sigmas far too large must not make corners exact
  if (floored) *floored = low;
  return std::sqrt(low ? 0.01 * plain2 : corner2);
}

AngleNoise angleNoise(BuiltProblem& P, const std::vector<Observation>& observations) {
  AngleNoise out;
  auto hasSamples = [](const Observation& o) {
    return o.angle_sample_sigma > 0 && !o.angle_sample_stamps.empty() &&
           o.angle_sample_stamps.size() == o.angle_sample_weights.size();
  };
  auto noisy = [&](const Observation& o) { return o.outer_sigma > 0 || o.inner_sigma > 0 || hasSamples(o); };
  bool any = false;
  for (const auto& o : observations) any = any || noisy(o);
  if (!any) return out;
  if (P.angle_costs.size() != P.block_ids.size())
    throw InvalidInput("internal: angleNoise needs a problem built with ProblemOptions::angle_sensitivity");
  ceres::Problem& problem = *P.problem;
  int np = 0;
  for (double* blk : P.free_blocks) np += problem.ParameterBlockTangentSize(blk);
  out.num_columns = np;

  // The groups: an angle_group shared by several images, else the image alone.
  std::map<int, int> group_of_angle_group;
  std::vector<int> group_of_obs(observations.size(), -1);
  for (size_t i = 0; i < observations.size(); ++i) {
    const auto& o = observations[i];
    if (!noisy(o)) continue;
    if (o.angle_group >= 0 && !hasSamples(o)) {
      auto it = group_of_angle_group.find(o.angle_group);
      if (it == group_of_angle_group.end()) it = group_of_angle_group.emplace(o.angle_group, out.num_groups++).first;
      group_of_obs[i] = it->second;
    } else {
      group_of_obs[i] = out.num_groups++;
    }
  }
  std::map<std::pair<int, int>, int> entry_of;  // (group, placement) → entry
  std::map<double, int> sample_of;              // a joint-state sample (its stamp) → its index

  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = P.free_blocks;
  eo.apply_loss_function = true;
  // In batches of whole blocks, as normalMatrix does (the Jacobian of every block at once would
  // cost hundreds of MB on large problems).
  constexpr int kBatchRows = 1 << 16;
  std::vector<double> residuals, jac;
  for (size_t first = 0; first < P.block_ids.size();) {
    int rows = 0;
    size_t last = first;
    while (last < P.block_ids.size() && (last == first || rows < kBatchRows))
      rows += problem.GetCostFunctionForResidualBlock(P.block_ids[last++])->num_residuals();
    eo.residual_blocks.assign(P.block_ids.begin() + static_cast<std::ptrdiff_t>(first),
                              P.block_ids.begin() + static_cast<std::ptrdiff_t>(last));
    ceres::CRSMatrix crs;
    problem.Evaluate(eo, nullptr, nullptr, nullptr, &crs);
    int row = 0;
    for (size_t b = first; b < last; ++b) {
      const int nr = problem.GetCostFunctionForResidualBlock(P.block_ids[b])->num_residuals();
      const int obs = P.block_observation[b];
      const int g = obs >= 0 ? group_of_obs[obs] : -1;
      if (g < 0 || !P.angle_costs[b]) {
        row += nr;
        continue;
      }
      const Observation& o = observations[obs];
      // A: d residual / d (outer, inner) at the solution, row-major nr x 2.
      std::vector<const double*> params(P.block_parameters[b].begin(), P.block_parameters[b].end());
      const double angles[2] = {o.outer, o.inner};
      params.push_back(angles);
      residuals.assign(nr, 0.0);
      jac.assign(2 * static_cast<size_t>(nr), 0.0);
      std::vector<double*> jacobians(params.size(), nullptr);
      jacobians.back() = jac.data();
      if (!P.angle_costs[b]->Evaluate(params.data(), residuals.data(), jacobians.data())) {
        row += nr;
        continue;
      }
      double scale = 1.0;
      if (const ceres::LossFunction* loss = problem.GetLossFunctionForResidualBlock(P.block_ids[b])) {
        double s2 = 0.0, rho[3];
        for (double r : residuals) s2 += r * r;
        loss->Evaluate(s2, rho);
        scale = std::sqrt(std::max(0.0, rho[1]));
      }
      const auto key = std::make_pair(g, o.placement);
      auto it = entry_of.find(key);
      if (it == entry_of.end()) {
        it = entry_of.emplace(key, static_cast<int>(out.B.size())).first;
        out.B.push_back(Eigen::Matrix<double, Eigen::Dynamic, 2>::Zero(np, 2));
        out.group.push_back(g);
        out.placement.push_back(o.placement);
        out.sigma.push_back(Eigen::Vector2d::Zero());
        out.AtA.push_back(Eigen::Matrix2d::Zero());
        out.sample_variance.push_back(0.0);
        if (hasSamples(o)) {
          // The image's samples: each a source of its own, shared with every image that used it.
          double w2 = 0.0;
          for (size_t j = 0; j < o.angle_sample_stamps.size(); ++j) {
            auto sj = sample_of.find(o.angle_sample_stamps[j]);
            if (sj == sample_of.end()) {
              sj = sample_of.emplace(o.angle_sample_stamps[j], static_cast<int>(out.sample_users.size())).first;
              out.sample_users.emplace_back();
              out.sample_sigma.push_back(0.0);
            }
            out.sample_users[sj->second].emplace_back(it->second, o.angle_sample_weights[j]);
            out.sample_sigma[sj->second] = std::max(out.sample_sigma[sj->second], o.angle_sample_sigma);
            w2 += o.angle_sample_weights[j] * o.angle_sample_weights[j];
          }
          out.sample_variance.back() = w2 * o.angle_sample_sigma * o.angle_sample_sigma;
        }
      }
      auto& Be = out.B[it->second];
      {
        // Its own error: what its sigma holds beyond its samples' share.
        const double s2 = out.sample_variance[it->second];
        const Eigen::Vector2d own =
            s2 > 0 ? Eigen::Vector2d(std::sqrt(std::max(0.0, o.outer_sigma * o.outer_sigma - s2)),
                                     std::sqrt(std::max(0.0, o.inner_sigma * o.inner_sigma - s2)))
                   : Eigen::Vector2d(o.outer_sigma, o.inner_sigma);
        out.sigma[it->second] = out.sigma[it->second].cwiseMax(own);
      }
      Eigen::Matrix2d& AtA = out.AtA[it->second];
      for (int r = 0; r < nr; ++r, ++row) {
        const double a0 = scale * jac[2 * r], a1 = scale * jac[2 * r + 1];
        AtA(0, 0) += a0 * a0;
        AtA(0, 1) += a0 * a1;
        AtA(1, 1) += a1 * a1;
        for (int k = crs.rows[row]; k < crs.rows[row + 1]; ++k) {
          Be(crs.cols[k], 0) += crs.values[k] * a0;
          Be(crs.cols[k], 1) += crs.values[k] * a1;
        }
      }
    }
    first = last;
  }
  for (auto& m : out.AtA) m(1, 0) = m(0, 1);
  return out;
}

}  // namespace turntable_calibration
