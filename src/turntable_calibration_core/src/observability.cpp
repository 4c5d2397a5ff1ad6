// Observability of calibrate()'s solution (covariance.h conventions): the rank of the scaled
// normal matrix and the parameters in its null space in words, in terms of the grid too; and
// what each board placement brings to the camera-to-camera uncertainty (its residual blocks'
// information left out), and what the boards' printed scale costs.
#include "calibration_internal.h"

#include "turntable_calibration_core/exceptions.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

namespace turntable_calibration {
namespace detail {

Observability analyseObservability(BuiltProblem& B, const std::vector<CameraSetup>& cameras,
                                   const std::vector<Observation>& observations,
                                   const std::vector<std::vector<int>>& obs_of_cam, const SolveOptions& options,
                                   CalibrationResult* R) {
  Observability O;
  const ParameterLayout& layout = *B.layout;
  const int nc = static_cast<int>(cameras.size());
  O.N = normalMatrix(*B.problem, B.free_blocks, {}, options.num_threads, &O.cost);
  O.angles = angleNoise(B, observations);
  if (!O.angles.empty()) O.G = O.angles.term();
  const int np = layout.numColumns();
  if (O.N.rows() != np)
    throw SolverFailure("internal: Jacobian has " + std::to_string(O.N.rows()) + " columns, expected " +
                        std::to_string(np));
  R->num_parameters = np;
  const ScaledEigen es = scaledEigen(O.N);
  std::vector<char> unobservable_col(np, 0);
  for (int e = 0; e < np; ++e) {
    if (!es.isNull(e, options.null_space_tolerance)) continue;
    ++O.deficiency;
    const Eigen::VectorXd v = es.eigenvectors.col(e);
    std::vector<std::string> parts;
    for (int j = 0; j < np; ++j)
      if (std::abs(v[j]) > 0.1) { unobservable_col[j] = 1; parts.push_back(layout.columnInfo(j).description); }
    std::string w = "the data do not constrain ";
    for (size_t q = 0; q < parts.size(); ++q) w += (q ? (q + 1 == parts.size() ? " and " : ", ") : "") + parts[q];
    w += parts.size() > 1 ? ": they can change together without changing any reprojection" : ": it can change without changing any reprojection";
    R->warnings.push_back(w);
  }
  R->rank = np - O.deficiency;
  for (int j = 0; j < np; ++j)
    if (unobservable_col[j]) R->unobservable.push_back(layout.columnInfo(j).name);
  if (O.deficiency > 0) {
    // Say why, in terms of the grid.
    for (int c = 0; c < nc; ++c) {
      double omin = 1e9, omax = -1e9, imin = 1e9, imax = -1e9;
      for (int i : obs_of_cam[c]) {
        omin = std::min(omin, observations[i].outer); omax = std::max(omax, observations[i].outer);
        imin = std::min(imin, observations[i].inner); imax = std::max(imax, observations[i].inner);
      }
      if (imax - imin < 1e-9)
        R->warnings.push_back(cameras[c].name + ": the inner axis never moved while it looked at the board; rotation "
                             "about one axis leaves the camera's offset along that axis free. Add poses that turn both axes.");
      if (omax - omin < 1e-9)
        R->warnings.push_back(cameras[c].name + ": the outer axis never moved while it looked at the board; rotation "
                             "about one axis leaves the camera's offset along that axis free. Add poses that turn both axes.");
    }
  }
  return O;
}

namespace {
std::string arcsecMm(double rot_rad, double trans_m) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(rot_rad * 206264.806 < 10 ? 2 : 1);
  s << rot_rad * 206264.806 << " arcsec / ";
  s.precision(trans_m * 1e3 < 0.1 ? 4 : 3);
  s << trans_m * 1e3 << " mm";
  return s.str();
}

}  // namespace

Eigen::MatrixXd addTerms(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.size() == 0 ? b : b.size() == 0 ? a : Eigen::MatrixXd(a + b);
}

Eigen::MatrixXd sumTerms(const std::vector<Eigen::MatrixXd>& terms) {
  Eigen::MatrixXd sum;
  for (const auto& t : terms) sum = addTerms(sum, t);
  return sum;
}

std::vector<Eigen::MatrixXd> imageInflationTerms(BuiltProblem& B, const std::vector<Observation>& observations,
                                                 const SolveOptions& options, double sigma, int num_placements) {
  const auto& f = options.image_variance_inflation;
  if (std::none_of(f.begin(), f.end(), [](double x) { return x > 1.0; }) || !(sigma > 0)) return {};
  // The residual blocks of each inflated camera, per placement.
  std::vector<std::vector<std::vector<ceres::ResidualBlockId>>> ids(
      num_placements, std::vector<std::vector<ceres::ResidualBlockId>>(f.size()));
  for (size_t b = 0; b < B.block_ids.size(); ++b) {
    const int o = B.block_observation[b], p = B.block_placement[b];
    if (o < 0 || p < 0 || p >= num_placements) continue;
    const int c = observations[o].camera;
    if (c >= 0 && c < static_cast<int>(f.size()) && f[c] > 1.0) ids[p][c].push_back(B.block_ids[b]);
  }
  std::vector<Eigen::MatrixXd> H(num_placements);
  for (int p = 0; p < num_placements; ++p)
    for (size_t c = 0; c < f.size(); ++c)
      if (!ids[p][c].empty())
        H[p] = addTerms(H[p], (f[c] - 1.0) * sigma * sigma *
                                  normalMatrix(*B.problem, B.free_blocks, ids[p][c], options.num_threads));
  return H;
}

// Fills PlacementResult's c2c sigmas and summary, CalibrationResult::observability_report, and
// the warning when the printed scale dominates. Works on the normal matrix of the solution: the
// contribution of one placement is the information of its residual blocks.
void observabilityReport(CalibrationResult& R, const ParameterValues& P, BuiltProblem& B, const Eigen::MatrixXd& N,
                         const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                         const std::vector<Observation>& observations, const SolveOptions& options, int deficiency,
                         const AngleNoise& angles, const std::vector<Eigen::MatrixXd>& inflation) {
  const ParameterLayout& layout = *B.layout;
  const int np = static_cast<int>(N.rows());
  const int nc = static_cast<int>(cameras.size());
  const double sigma = R.covariance_sigma_px > 0 ? R.covariance_sigma_px : R.sigma0_px;
  // Root-sum-square camera-to-camera sigmas (first camera → c) from a tangent-space covariance.
  // With G (AngleNoise::term) the paired angles' uncertainty is included.
  auto c2cSigmas = [&](const Eigen::MatrixXd& M, const std::vector<int>& drop, std::vector<double>* rot,
                       std::vector<double>* trans, const Eigen::MatrixXd* G) {
    rot->clear();
    trans->clear();
    for (int c = 1; c < nc; ++c) {
      std::vector<int> want = layout.columns(BlockKind::kCameraPose, 0, 6),
                       wc = layout.columns(BlockKind::kCameraPose, c, 6);
      want.insert(want.end(), wc.begin(), wc.end());
      Eigen::MatrixXd cov;
      if (!(sigma > 0) || !marginalCovariance(M, drop, want, sigma, options.null_space_tolerance, &cov, G)) {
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

  // The images' correlated errors (imageInflationTerms): in every sigma below, beside the angles'.
  const Eigen::MatrixXd H = sumTerms(inflation);
  const Eigen::MatrixXd G = addTerms(angles.empty() ? Eigen::MatrixXd() : angles.term(), H);
  const Eigen::MatrixXd* Gp = G.size() ? &G : nullptr;
  const Eigen::MatrixXd* Hp = H.size() ? &H : nullptr;
  std::vector<double> rot_all, trans_all;
  if (reportable) c2cSigmas(N, {}, &rot_all, &trans_all, Gp);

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
      std::vector<ceres::ResidualBlockId> ids;
      for (size_t b = 0; b < B.block_ids.size(); ++b)
        if (B.block_placement[b] == pl) ids.push_back(B.block_ids[b]);
      const Eigen::MatrixXd Np = normalMatrix(*B.problem, B.free_blocks, ids);
      std::vector<int> drop;
      for (int j = 0; j < np; ++j) {
        const LayoutBlock& blk = layout.blocks()[layout.columnBlock(j).first];
        if ((blk.kind == BlockKind::kBoardPose && layout.units().placement[blk.index] == pl) ||
            (blk.kind == BlockKind::kBoardScale && blk.index == pl))
          drop.push_back(j);
      }
      std::vector<double> rot_wo, trans_wo;
      const Eigen::MatrixXd H_wo =
          pl < static_cast<int>(inflation.size()) && inflation[pl].size() && H.size() ? Eigen::MatrixXd(H - inflation[pl]) : H;
      const Eigen::MatrixXd G_wo = addTerms(angles.empty() ? Eigen::MatrixXd() : angles.term(pl), H_wo);
      c2cSigmas(N - Np, drop, &rot_wo, &trans_wo, G_wo.size() ? &G_wo : nullptr);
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
      if (layout.blocks()[layout.columnBlock(j).first].kind == BlockKind::kBoardScale) drop.push_back(j);
    std::vector<double> rot_exact, trans_exact;
    c2cSigmas(N, drop, &rot_exact, &trans_exact, Gp);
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

  // The paired angles: the camera-to-camera sigmas if the angles were exact.
  if (reportable && !angles.empty()) {
    std::vector<double> rot_exact, trans_exact, s_all;
    c2cSigmas(N, {}, &rot_exact, &trans_exact, Hp);
    for (const auto& o : observations) s_all.push_back(std::max(o.outer_sigma, o.inner_sigma));
    std::nth_element(s_all.begin(), s_all.begin() + s_all.size() / 2, s_all.end());
    const double median_arcsec = s_all[s_all.size() / 2] * 206264.806;
    for (int c = 1; c < nc; ++c) {
      const auto share = [](double with, double without) {
        return std::isfinite(with) && with > 0 ? std::max(0.0, 1.0 - std::pow(without / with, 2)) : 0.0;
      };
      const double sr = share(rot_all[c - 1], rot_exact[c - 1]), st = share(trans_all[c - 1], trans_exact[c - 1]);
      std::ostringstream s;
      s.setf(std::ios::fixed);
      s.precision(2);
      s << "turntable angles: " << static_cast<int>(std::round(100.0 * sr)) << "% of the " << fmtPair(c)
        << " rotation variance and " << static_cast<int>(std::round(100.0 * st))
        << "% of its translation variance come from the paired angles' uncertainty (median " << median_arcsec
        << " arcsec per image; 1-sigma " << arcsecMm(rot_all[c - 1], trans_all[c - 1]) << ", "
        << arcsecMm(rot_exact[c - 1], trans_exact[c - 1]) << " if the angles were exact)";
      R.observability_report.push_back(s.str());
      if (std::max(sr, st) > 0.5)
        R.warnings.push_back("the turntable's angle uncertainty dominates the " + fmtPair(c) + " uncertainty (" +
                             std::to_string(static_cast<int>(std::round(100 * std::max(sr, st)))) +
                             "% of its variance): more corners per image will not help; a longer settle dwell, "
                             "longer standstill windows or a more accurate turntable will");
    }
  }
}

}  // namespace detail
}  // namespace turntable_calibration
