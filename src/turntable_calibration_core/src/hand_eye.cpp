// Initial camera mounts T_P_C and board poses T_B_W of calibrate(): PnP board poses in the
// cameras, robot-world hand-eye (cv::calibrateRobotWorldHandEye, platform = gripper,
// board = world) and a rotation-axis alignment on the best-seen (camera, board unit) pair, the
// candidate with the smallest reprojection error kept, then propagated through the camera / unit
// graph by composition. Ideal kinematics (the error model starts at zero).
#include "calibration_internal.h"

#include <opencv2/calib3d.hpp>

#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>

namespace turntable_calibration {
namespace detail {

void initialPoses(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                  const std::vector<Observation>& observations, const std::vector<std::vector<int>>& obs_of_cam,
                  const BoardUnits& units, const std::vector<CameraIntrinsics>& K, ParameterValues* P) {
  const int nc = static_cast<int>(cameras.size());
  const int nu = units.size();
  P->T_P_C.assign(nc, Pose6{});
  P->T_B_W.assign(nu, Pose6{});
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
      if (units.of_observation[i] == u) v.push_back(i);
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
          if (unit_known[units.of_observation[i]]) cand.push_back(T_B_P[i].inverse() * Tbw[units.of_observation[i]] * T_C_W[i].inverse());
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
  for (int c = 0; c < nc; ++c) P->T_P_C[c] = toPose6(Tpc[c]);
  for (int u = 0; u < nu; ++u) P->T_B_W[u] = toPose6(Tbw[u]);
}

}  // namespace detail
}  // namespace turntable_calibration
