// The joint solve on the synthetic paper rig: exact recovery, honest uncertainty, the turntable
// error model, observability, and bad input.
#include "synthetic_rig.h"
#include "turntable_calibration_core/cost_functions.h"
#include "turntable_calibration_core/covariance.h"
#include "turntable_calibration_core/exceptions.h"
#include "turntable_calibration_core/parameter_layout.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

using namespace turntable_calibration;
using namespace turntable_calibration::testing;

namespace {

std::vector<PlacementSetup> onePlacement(const SyntheticRig& rig) {
  PlacementSetup p;
  p.board = rig.board;
  return {p};
}

}  // namespace

TEST(CameraModel, ProjectUnprojectRoundTrip) {
  const auto rig = paperRig();
  const auto& K = rig.intrinsics[0];
  for (double u = 0; u <= 1919; u += 240)
    for (double v = 0; v <= 1079; v += 180) {
      const Eigen::Vector3d ray = K.unproject(Eigen::Vector2d(u, v));
      Eigen::Vector2d uv;
      ASSERT_TRUE(K.project(ray, &uv));
      EXPECT_NEAR(uv.x(), u, 1e-6);
      EXPECT_NEAR(uv.y(), v, 1e-6);
    }
}

TEST(CameraModel, DistortionFoldBack) {
  // The paper's k3 = -0.09 folds back about 960 px from the centre, before the image corners.
  auto bad = paperRig(-0.09).intrinsics[0];
  EXPECT_FALSE(bad.isDistortionMonotonicInImage());
  EXPECT_NEAR(bad.foldBackRadiusPixels(), 966.0, 20.0);
  EXPECT_TRUE(paperRig(-0.05).intrinsics[0].isDistortionMonotonicInImage());
}

TEST(Kinematics, TemplateMatchesIsometry) {
  TurntableErrorModel m;
  m.non_orthogonality = 1e-3;
  m.axis_offset = 2e-3;
  m.outer_scale = 1e-4;
  m.inner_scale = -2e-4;
  const double b = 0.3, a = -0.2;
  const Eigen::Vector3d X(0.1, -0.2, 0.9);
  double e[4];
  m.toArray(e);
  Eigen::Vector3d Xp;
  baseToPlatform(e, b, a, X.data(), Xp.data());
  const Eigen::Vector3d ref = platformPose(b, a, m).inverse() * X;
  EXPECT_LT((Xp - ref).norm(), 1e-14);
  // Ideal kinematics: RotY(β)·RotX(α).
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(b, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX())).toRotationMatrix();
  EXPECT_LT((platformPose(b, a).linear() - R).norm(), 1e-15);
}

TEST(CostFunctions, PerImageBlockEqualsPerCornerBlocks) {
  const auto rig = paperRig();
  const auto obs = testOnlyObservations(rig, 0.3, 2);
  const auto& o = obs[20];
  std::vector<double> intr = PlumbBobModel::toParameters(rig.intrinsics[o.camera]);
  const Pose6 pc = toPose6(rig.T_P_C[o.camera]), bw = toPose6(rig.T_B_W);
  double tt[4];
  rig.turntable.toArray(tt);
  tt[2] = 3e-4;
  tt[3] = -2e-4;
  std::vector<Eigen::Vector3d> X;
  for (int id : o.corner_ids) X.push_back(rig.board.cornerPosition(id));
  ImageReprojectionError<PlumbBobModel> all(o.corners, X, o.outer, o.inner);
  std::vector<double> r_all(2 * o.corners.size());
  ASSERT_TRUE(all(intr.data(), pc.data(), bw.data(), tt, r_all.data()));
  for (size_t k = 0; k < o.corners.size(); ++k) {
    ReprojectionError<PlumbBobModel> one(o.corners[k], X[k], o.outer, o.inner);
    double r[2];
    ASSERT_TRUE(one(intr.data(), pc.data(), bw.data(), tt, r));
    EXPECT_NEAR(r[0], r_all[2 * k], 1e-9);
    EXPECT_NEAR(r[1], r_all[2 * k + 1], 1e-9);
  }
  // With per-corner weights: each corner's residuals scaled by its weight, in both functors.
  std::vector<double> w;
  for (size_t k = 0; k < o.corners.size(); ++k) w.push_back(0.5 + 0.1 * k);
  ImageReprojectionError<PlumbBobModel> all_w(o.corners, X, o.outer, o.inner, w);
  std::vector<double> r_w(2 * o.corners.size());
  ASSERT_TRUE(all_w(intr.data(), pc.data(), bw.data(), tt, r_w.data()));
  for (size_t k = 0; k < o.corners.size(); ++k) {
    ReprojectionError<PlumbBobModel> one(o.corners[k], X[k], o.outer, o.inner, w[k]);
    double r[2];
    ASSERT_TRUE(one(intr.data(), pc.data(), bw.data(), tt, r));
    EXPECT_NEAR(r[0], w[k] * r_all[2 * k], 1e-9);
    EXPECT_NEAR(r_w[2 * k + 1], w[k] * r_all[2 * k + 1], 1e-9);
  }
}

// Exact corners of a board turned about the camera's y axis only: IPPE answers NaN at some of
// these angles (4, 5, 5.5, 12, 15, 18.5, 23.5, 26.5 deg for this board and offset, OpenCV 4.6); the
// board pose must still come back finite and true (it seeds the hand-eye of a planned sweep).
TEST(Initialisation, BoardPoseOfExactCornersIsFiniteAtEveryAngle) {
  const BoardSpec board = BoardSpec::checkerboard(9, 6, 0.05);
  CameraIntrinsics K;
  K.width = 1920;
  K.height = 1080;
  K.fx = K.fy = 1200.0;
  K.cx = 960.0;
  K.cy = 540.0;
  for (double deg = 1.0; deg < 60.0; deg += 0.5) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(-0.2, -0.125, 0.6);
    Observation o;
    o.image_id = "turned " + std::to_string(deg);
    for (int id = 0; id < board.numCorners(); ++id) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(K.project(T * board.cornerPosition(id), &uv));
      o.corner_ids.push_back(id);
      o.corners.push_back(uv);
    }
    const Eigen::Isometry3d got = solveBoardPose(o, board, K);
    ASSERT_TRUE(got.matrix().allFinite()) << o.image_id;
    EXPECT_LT((got.translation() - T.translation()).norm(), 1e-6) << o.image_id;
    EXPECT_LT(rotationVector(got.linear() * T.linear().transpose()).norm(), 1e-6) << o.image_id;
  }
}

TEST(JointSolve, NoiseFreeRecoversEveryParameter) {
  const auto rig = paperRig();
  const auto obs = testOnlyObservations(rig, 0.0, 1);
  ASSERT_EQ(obs.size(), 32u);
  const auto res = calibrate(dataSheetSetups(rig), onePlacement(rig), obs);
  ASSERT_TRUE(res.usable()) << (res.errors.empty() ? "" : res.errors[0]);
  EXPECT_LT(res.rms_px, 1e-6);
  for (int c = 0; c < 2; ++c) {
    const auto& K = res.cameras[c].intrinsics;
    const auto& T = rig.intrinsics[c];
    EXPECT_NEAR(K.fx, T.fx, 1e-5);
    EXPECT_NEAR(K.fy, T.fy, 1e-5);
    EXPECT_NEAR(K.cx, T.cx, 1e-5);
    EXPECT_NEAR(K.cy, T.cy, 1e-5);
    for (int i = 0; i < 5; ++i) EXPECT_NEAR(K.dist[i], T.dist[i], 1e-8) << "cam" << c << " dist " << i;
    EXPECT_LT((res.cameras[c].T_platform_camera.translation() - rig.T_P_C[c].translation()).norm(), 1e-8);
    EXPECT_LT(rotationVector(res.cameras[c].T_platform_camera.linear() * rig.T_P_C[c].linear().transpose()).norm(), 1e-9);
  }
  EXPECT_NEAR(res.turntable.non_orthogonality, rig.turntable.non_orthogonality, 1e-9);
  EXPECT_NEAR(res.turntable.axis_offset, rig.turntable.axis_offset, 1e-9);
  ASSERT_EQ(res.camera_to_camera.size(), 1u);
  const auto err = relativeError(res.camera_to_camera[0], rig, 1);
  EXPECT_LT(err.head<3>().norm(), 1e-9);
  EXPECT_LT(err.tail<3>().norm(), 1e-9);
  EXPECT_EQ(res.rank, res.num_parameters);
  EXPECT_TRUE(res.unobservable.empty());
}

TEST(JointSolve, ReportedSigmasAreHonest) {
  // With 0.1 px corner noise, errors divided by the reported sigmas must have an RMS near 1.
  const auto rig = paperRig();
  double sum2_params = 0.0, sum2_rel = 0.0;
  int n_params = 0, n_rel = 0;
  const int seeds = 20;
  int folded = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    const auto obs = testOnlyObservations(rig, 0.1, 100 + seed);
    SolveOptions refuse;
    refuse.refit_folded_with_k3_fixed = false;
    const auto res = calibrate(dataSheetSetups(rig), onePlacement(rig), obs, refuse);
    // The paper's grid leaves k3 loose enough that some seeds fit a distortion folding back in
    // the unobserved image corners (refused, see RefusesDistortionThatFoldsBackInTheImage); the
    // uncertainty must be honest all the same.
    ASSERT_EQ(res.rank, res.num_parameters);
    folded += res.usable() ? 0 : 1;
    EXPECT_NEAR(res.sigma0_px, 0.1, 0.01);
    for (int c = 0; c < 2; ++c) {
      const auto truth = PlumbBobModel::toParameters(rig.intrinsics[c]);
      for (int j = 0; j < 9; ++j) {
        const auto& e = res.cameras[c].intrinsic_parameters[j];
        ASSERT_TRUE(std::isfinite(e.sigma) && e.sigma > 0) << e.name;
        const double z = (e.value - truth[j]) / e.sigma;
        sum2_params += z * z;
        ++n_params;
      }
    }
    const auto err = relativeError(res.camera_to_camera[0], rig, 1);
    for (int i = 0; i < 3; ++i) {
      const double zr = err[i] / res.camera_to_camera[0].rotation_sigma[i];
      const double zt = err[3 + i] / res.camera_to_camera[0].translation_sigma[i];
      sum2_rel += zr * zr + zt * zt;
      n_rel += 2;
    }
  }
  const double rms_params = std::sqrt(sum2_params / n_params);
  const double rms_rel = std::sqrt(sum2_rel / n_rel);
  std::cout << "normalised error RMS: intrinsics " << rms_params << ", camera-to-camera " << rms_rel
            << "; " << folded << " of " << seeds << " seeds refused for fold-back\n";
  EXPECT_GT(rms_params, 0.7);
  EXPECT_LT(rms_params, 1.4);
  EXPECT_GT(rms_rel, 0.7);
  EXPECT_LT(rms_rel, 1.4);
}

// The paired angles' error reaches every corner of an image at once; with sharp corners it is
// the larger part of the camera-to-camera uncertainty. Its sandwich term (covariance.h,
// AngleNoise) keeps the sigmas honest: 0.02 px corners, 4 arcsec per angle.
namespace {
struct Honesty {
  double intrinsics = 0.0, relative = 0.0;
};
// Angle errors of 1-sigma `angle_sigma` per image (images k and k+1 of a camera share one when
// `pairs`); the observations say `told_sigma` (and the pairs' groups when `pairs`).
Honesty angleNoiseHonesty(double angle_sigma, double told_sigma, bool pairs, int seeds) {
  const auto rig = paperRig();
  double s2p = 0.0, s2r = 0.0;
  int np = 0, nr = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    auto obs = testOnlyObservations(rig, 0.02, 300 + seed);
    std::mt19937 rng(900 + seed);
    std::normal_distribution<double> g(0.0, 1.0);
    double eo = 0.0, ei = 0.0;
    for (size_t k = 0; k < obs.size(); ++k) {
      if (!pairs || k % 2 == 0) {
        eo = angle_sigma * g(rng);
        ei = angle_sigma * g(rng);
      }
      obs[k].outer += eo;
      obs[k].inner += ei;
      obs[k].outer_sigma = obs[k].inner_sigma = told_sigma;
      obs[k].angle_group = pairs ? static_cast<int>(k / 2) : -1;
    }
    SolveOptions o;
    o.covariance_sigma_px = 0.02;
    const auto res = calibrate(dataSheetSetups(rig), onePlacement(rig), obs, o);
    EXPECT_EQ(res.rank, res.num_parameters);
    for (int c = 0; c < 2; ++c) {
      const auto truth = PlumbBobModel::toParameters(rig.intrinsics[c]);
      for (int j = 0; j < 9; ++j) {
        const auto& e = res.cameras[c].intrinsic_parameters[j];
        if (!(std::isfinite(e.sigma) && e.sigma > 0)) continue;
        s2p += std::pow((e.value - truth[j]) / e.sigma, 2);
        ++np;
      }
    }
    const auto err = relativeError(res.camera_to_camera[0], rig, 1);
    for (int i = 0; i < 3; ++i) {
      s2r += std::pow(err[i] / res.camera_to_camera[0].rotation_sigma[i], 2) +
             std::pow(err[3 + i] / res.camera_to_camera[0].translation_sigma[i], 2);
      nr += 2;
    }
  }
  return {std::sqrt(s2p / std::max(1, np)), std::sqrt(s2r / std::max(1, nr))};
}
}  // namespace

TEST(JointSolve, AngleNoiseEntersTheSigmasAndKeepsThemHonest) {
  const double a = 4.0 * kArcsec;
  const Honesty told = angleNoiseHonesty(a, a, false, 12), untold = angleNoiseHonesty(a, 0.0, false, 12);
  const Honesty pairs = angleNoiseHonesty(a, a, true, 12);
  std::cout << "error / sigma RMS (intrinsics, camera-to-camera): angle sigma given " << told.intrinsics << ", "
            << told.relative << "; shared by pairs, grouped " << pairs.intrinsics << ", " << pairs.relative
            << "; angles taken as exact " << untold.intrinsics << ", " << untold.relative << "\n";
  EXPECT_GT(told.relative, 0.7);
  EXPECT_LT(told.relative, 1.4);
  EXPECT_GT(told.intrinsics, 0.7);
  EXPECT_LT(told.intrinsics, 1.4);
  EXPECT_GT(pairs.relative, 0.7);
  EXPECT_LT(pairs.relative, 1.4);
  // Without the term the same data give sigmas far too small: the term is what makes them honest.
  EXPECT_GT(untold.relative, 1.8);
}

TEST(JointSolve, AngleNoiseShareIsReported) {
  const auto rig = paperRig();
  auto obs = testOnlyObservations(rig, 0.02, 77);
  for (auto& o : obs) o.outer_sigma = o.inner_sigma = 2.0 * kArcsec;
  SolveOptions so;
  so.covariance_sigma_px = 0.02;
  const auto with = calibrate(dataSheetSetups(rig), onePlacement(rig), obs, so);
  for (auto& o : obs) o.outer_sigma = o.inner_sigma = 0.0;
  const auto without = calibrate(dataSheetSetups(rig), onePlacement(rig), obs, so);
  // The same estimate (a sandwich changes no value), larger sigmas, and the report says how much.
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(with.camera_to_camera[0].T_from_to.translation()[i],
                without.camera_to_camera[0].T_from_to.translation()[i], 1e-9);
    EXPECT_GT(with.camera_to_camera[0].rotation_sigma[i], without.camera_to_camera[0].rotation_sigma[i]);
    EXPECT_GT(with.camera_to_camera[0].translation_sigma[i], without.camera_to_camera[0].translation_sigma[i]);
  }
  bool reported = false;
  for (const auto& line : with.observability_report) reported = reported || line.rfind("turntable angles: ", 0) == 0;
  EXPECT_TRUE(reported);
  for (const auto& line : without.observability_report) EXPECT_NE(line.rfind("turntable angles: ", 0), 0u) << line;
}

TEST(JointSolve, PerCornerSigmasWeightTheSolveAndKeepTheSigmasHonest) {
  // Every third image blurred (0.3 px corner noise), the others sharp (0.05 px), each corner's
  // sigma given as the detector gives it: weighted, sigma0 is the median corner sigma, the
  // reported sigmas stay honest, and the camera-to-camera error is smaller than unweighted.
  const auto rig = paperRig();
  double z2 = 0.0, e2_weighted = 0.0, e2_plain = 0.0;
  int nz = 0;
  const int seeds = 8;
  for (int seed = 0; seed < seeds; ++seed) {
    auto obs = testOnlyObservations(rig, 0.0, 1);
    std::mt19937 rng(300 + seed);
    std::normal_distribution<double> g(0.0, 1.0);
    for (size_t i = 0; i < obs.size(); ++i) {
      const double s = i % 3 == 0 ? 0.3 : 0.05;
      for (auto& c : obs[i].corners) c += s * Eigen::Vector2d(g(rng), g(rng));
      obs[i].corner_sigmas.assign(obs[i].corners.size(), s);
    }
    auto plain_obs = obs;
    for (auto& o : plain_obs) o.corner_sigmas.clear();
    const auto res = calibrate(dataSheetSetups(rig), onePlacement(rig), obs);
    const auto plain = calibrate(dataSheetSetups(rig), onePlacement(rig), plain_obs);
    ASSERT_TRUE(res.usable() && plain.usable());
    EXPECT_NEAR(res.sigma0_px, 0.05, 0.01);
    EXPECT_GT(plain.sigma0_px, 0.12);
    const auto err = relativeError(res.camera_to_camera[0], rig, 1);
    const auto err_plain = relativeError(plain.camera_to_camera[0], rig, 1);
    for (int i = 0; i < 3; ++i) {
      const double zr = err[i] / res.camera_to_camera[0].rotation_sigma[i];
      const double zt = err[3 + i] / res.camera_to_camera[0].translation_sigma[i];
      z2 += zr * zr + zt * zt;
      nz += 2;
    }
    e2_weighted += err.head<3>().squaredNorm();
    e2_plain += err_plain.head<3>().squaredNorm();
  }
  const double z = std::sqrt(z2 / nz);
  std::cout << "weighted: camera-to-camera error/sigma RMS " << z << "; rotation error RMS weighted "
            << std::sqrt(e2_weighted / seeds) << " rad, unweighted " << std::sqrt(e2_plain / seeds) << " rad\n";
  EXPECT_GT(z, 0.6);
  EXPECT_LT(z, 1.5);
  EXPECT_LT(e2_weighted, e2_plain);
}

TEST(BadInput, CornerSigmasOfAnotherLengthOrNotPositive) {
  const auto rig = paperRig();
  auto obs = testOnlyObservations(rig, 0.1, 3);
  obs[2].corner_sigmas.assign(obs[2].corners.size() - 1, 0.1);
  try {
    calibrate(dataSheetSetups(rig), onePlacement(rig), obs);
    FAIL() << "sigmas of another length accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("corner sigmas"), std::string::npos) << e.what();
  }
  obs[2].corner_sigmas.assign(obs[2].corners.size(), 0.1);
  obs[2].corner_sigmas[5] = 0.0;
  EXPECT_THROW(calibrate(dataSheetSetups(rig), onePlacement(rig), obs), InvalidInput);
}

TEST(JointSolve, ErrorModelRecoversAxisImperfectionsAndIdealModelIsBiased) {
  auto rig = paperRig();
  rig.turntable.non_orthogonality = 20.0 * kArcsec;
  rig.turntable.axis_offset = 0.0002;
  const auto obs = testOnlyObservations(rig, 0.0, 3);
  const auto with = calibrate(dataSheetSetups(rig), onePlacement(rig), obs);
  ASSERT_TRUE(with.usable());
  EXPECT_NEAR(with.turntable.non_orthogonality / kArcsec, 20.0, 1e-3);
  EXPECT_NEAR(with.turntable.axis_offset, 0.0002, 1e-9);
  const double err_with = relativeError(with.camera_to_camera[0], rig, 1).head<3>().norm() / kArcsec;

  SolveOptions ideal;
  ideal.estimate_non_orthogonality = false;
  ideal.estimate_axis_offset = false;
  const auto without = calibrate(dataSheetSetups(rig), onePlacement(rig), obs, ideal);
  const double err_without = relativeError(without.camera_to_camera[0], rig, 1).head<3>().norm() / kArcsec;
  const double terr_without = relativeError(without.camera_to_camera[0], rig, 1).tail<3>().norm();
  std::cout << "camera-to-camera rotation error: error model " << err_with << " arcsec, ideal model "
            << err_without << " arcsec (translation " << terr_without * 1e3 << " mm); RMS ideal "
            << without.rms_px << " px\n";
  EXPECT_LT(err_with, 1e-3);
  EXPECT_GT(err_without, 5.0);  // the bias the imperfections cause
  EXPECT_LT(without.rms_px, 0.05); // ... which hides in the residuals

  // With noise the error model's estimates are consistent with their sigmas.
  const auto noisy = calibrate(dataSheetSetups(rig), onePlacement(rig), testOnlyObservations(rig, 0.1, 4));
  const auto& g = noisy.turntable_parameters[TurntableErrorModel::kNonOrthogonality];
  const auto& d = noisy.turntable_parameters[TurntableErrorModel::kAxisOffset];
  EXPECT_LT(std::abs(g.value - 20.0 * kArcsec), 4.0 * g.sigma);
  EXPECT_LT(std::abs(d.value - 0.0002), 4.0 * d.sigma);
}

TEST(JointSolve, SingleAxisGridIsReportedUnobservable) {
  const auto rig = paperRig();
  const auto obs = testOnlyObservations(rig, 0.0, 5, 6, 1);  // inner angle never changes
  const auto res = calibrate(dataSheetSetups(rig), onePlacement(rig), obs);
  EXPECT_FALSE(res.usable());
  EXPECT_LT(res.rank, res.num_parameters);
  ASSERT_FALSE(res.unobservable.empty());
  bool mentions_inner = false;
  for (const auto& w : res.warnings) mentions_inner |= w.find("inner axis never moved") != std::string::npos;
  EXPECT_TRUE(mentions_inner);
  // No number is presented for an unconstrained parameter.
  for (const auto& p : res.allParameters())
    if (!p.observable) EXPECT_TRUE(std::isnan(p.sigma)) << p.name;
  EXPECT_TRUE(std::isnan(res.camera_to_camera[0].translation_sigma[0]));
}

TEST(JointSolve, PerCameraBoardPosesAsInThePaper) {
  const auto rig = paperRig();
  SolveOptions o;
  o.shared_board_pose = false;
  const auto res = calibrate(dataSheetSetups(rig), onePlacement(rig), testOnlyObservations(rig, 0.0, 6), o);
  ASSERT_TRUE(res.usable());
  EXPECT_EQ(res.placements.size(), 2u);
  EXPECT_LT(relativeError(res.camera_to_camera[0], rig, 1).norm(), 1e-8);
}

TEST(JointSolve, SingleFocalLengthModel) {
  auto rig = paperRig();
  for (auto& K : rig.intrinsics) K.fy = K.fx;
  auto setups = dataSheetSetups(rig);
  for (auto& s : setups) s.model = CameraModelKind::kPlumbBobSingleF;
  const auto res = calibrate(setups, onePlacement(rig), testOnlyObservations(rig, 0.0, 7));
  ASSERT_TRUE(res.usable());
  EXPECT_NEAR(res.cameras[0].intrinsics.fx, rig.intrinsics[0].fx, 1e-5);
  EXPECT_EQ(res.cameras[0].intrinsic_parameters.size(), 8u);
}

TEST(JointSolve, FixedParametersStayFixed) {
  const auto rig = paperRig();
  auto setups = dataSheetSetups(rig);
  setups[0].initial.dist[4] = rig.intrinsics[0].dist[4];
  setups[0].fixed = {"k3", "p1"};
  const auto res = calibrate(setups, onePlacement(rig), testOnlyObservations(rig, 0.0, 8));
  EXPECT_EQ(res.cameras[0].intrinsics.dist[4], rig.intrinsics[0].dist[4]);
  EXPECT_EQ(res.cameras[0].intrinsics.dist[2], 0.0);
  EXPECT_TRUE(res.cameras[0].intrinsic_parameters[8].fixed);
  EXPECT_TRUE(std::isnan(res.cameras[0].intrinsic_parameters[8].sigma));
}

TEST(JointSolve, RefusesDistortionThatFoldsBackInTheImage) {
  // Fitted on the paper's k3 = -0.09 truth, the distortion folds back inside the image.
  const auto rig = paperRig(-0.09);
  SolveOptions refuse;
  refuse.refit_folded_with_k3_fixed = false;
  const auto res = calibrate(dataSheetSetups(rig), onePlacement(rig), testOnlyObservations(rig, 0.0, 9), refuse);
  EXPECT_FALSE(res.usable());
  ASSERT_FALSE(res.errors.empty());
  EXPECT_NE(res.errors[0].find("folds back"), std::string::npos) << res.errors[0];
}

TEST(BadInput, NoObservations) {
  const auto rig = paperRig();
  EXPECT_THROW(calibrate(dataSheetSetups(rig), onePlacement(rig), {}), InsufficientData);
}

TEST(BadInput, NaNAndInfiniteAngles) {
  const auto rig = paperRig();
  auto obs = testOnlyObservations(rig, 0.0, 1);
  obs[3].outer = std::numeric_limits<double>::quiet_NaN();
  try {
    calibrate(dataSheetSetups(rig), onePlacement(rig), obs);
    FAIL() << "NaN accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(obs[3].image_id), std::string::npos) << e.what();
  }
  obs[3].outer = 0.0;
  obs[5].inner = std::numeric_limits<double>::infinity();
  EXPECT_THROW(calibrate(dataSheetSetups(rig), onePlacement(rig), obs), InvalidInput);
  obs[5].inner = 0.0;
  obs[6].corners[2].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(calibrate(dataSheetSetups(rig), onePlacement(rig), obs), InvalidInput);
}

TEST(BadInput, WrongBoardSize) {
  const auto rig = paperRig();
  const auto obs = testOnlyObservations(rig, 0.0, 1);
  auto placements = onePlacement(rig);
  placements[0].board.cols = 7;  // the images show 9x6
  EXPECT_THROW(calibrate(dataSheetSetups(rig), placements, obs), BoardSizeError);
  placements[0].board.cols = 6;  // symmetric 6x6 is ambiguous
  EXPECT_THROW(calibrate(dataSheetSetups(rig), placements, obs), BoardSizeError);
}

TEST(BadInput, CameraWithTooFewImages) {
  const auto rig = paperRig();
  auto obs = testOnlyObservations(rig, 0.0, 1);
  obs.erase(std::remove_if(obs.begin(), obs.end(), [](const Observation& o) { return o.camera == 1 && o.image_id != "cam1_0_0"; }),
            obs.end());
  try {
    calibrate(dataSheetSetups(rig), onePlacement(rig), obs);
    FAIL() << "a camera with one image was accepted";
  } catch (const InsufficientData& e) {
    EXPECT_NE(std::string(e.what()).find("cam1"), std::string::npos) << e.what();
  }
}

TEST(BadInput, UnknownFixedParameterAndLoss) {
  const auto rig = paperRig();
  auto setups = dataSheetSetups(rig);
  setups[0].fixed = {"k4"};
  EXPECT_THROW(calibrate(setups, onePlacement(rig), testOnlyObservations(rig, 0.0, 1)), InvalidInput);
  SolveOptions o;
  o.robust_loss = "tukey-ish";
  EXPECT_THROW(calibrate(dataSheetSetups(rig), onePlacement(rig), testOnlyObservations(rig, 0.0, 1), o), InvalidInput);
}

TEST(JointSolve, FoldedDistortionIsRefittedWithK3Held) {
  // Noisy paper grid: where the fit folds back, the camera is solved again with k3 = 0, and the
  // result says so.
  const auto rig = paperRig();
  int refits = 0;
  for (int seed = 0; seed < 6; ++seed) {
    const auto res = calibrate(dataSheetSetups(rig), onePlacement(rig), testOnlyObservations(rig, 0.1, 300 + seed));
    ASSERT_TRUE(res.usable()) << (res.errors.empty() ? "" : res.errors[0]);
    for (const auto& c : res.cameras) EXPECT_TRUE(c.distortion_monotonic);
    for (const auto& w : res.warnings) refits += w.find("held at 0") != std::string::npos;
  }
  EXPECT_GT(refits, 0);
}

TEST(RobustSolve, FalseDetectionsAreListedAndDoNotSpoilTheResult) {
  // 5 % of the corners moved by 5 to 20 px: the robust solve's camera-to-camera errors stay
  // within 1.5 times those of the clean data, and the moved corners are listed as outliers.
  const auto rig = paperRig();
  SolveOptions robust;
  robust.robust_loss = "cauchy";
  robust.robust_scale_px = 0.5;
  robust.outlier_sigmas = 5.0;
  double clean2 = 0.0, dirty2 = 0.0;
  int moved_total = 0, flagged_moved = 0, flagged_clean = 0;
  for (int seed = 0; seed < 5; ++seed) {
    const auto obs = testOnlyObservations(rig, 0.1, 500 + seed);
    auto bad = obs;
    std::mt19937 rng(900 + seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::set<std::pair<int, int>> moved;
    for (size_t i = 0; i < bad.size(); ++i)
      for (size_t k = 0; k < bad[i].corners.size(); ++k)
        if (u(rng) < 0.05) {
          const double len = 5.0 + 15.0 * u(rng), ang = 2 * M_PI * u(rng);
          bad[i].corners[k] += len * Eigen::Vector2d(std::cos(ang), std::sin(ang));
          moved.insert({static_cast<int>(i), bad[i].corner_ids[k]});
        }
    moved_total += static_cast<int>(moved.size());
    const auto clean = calibrate(dataSheetSetups(rig), onePlacement(rig), obs);
    const auto res = calibrate(dataSheetSetups(rig), onePlacement(rig), bad, robust);
    ASSERT_TRUE(res.usable()) << (res.errors.empty() ? "" : res.errors[0]);
    clean2 += relativeError(clean.camera_to_camera[0], rig, 1).squaredNorm();
    dirty2 += relativeError(res.camera_to_camera[0], rig, 1).squaredNorm();
    for (const auto& c : res.corners)
      if (c.outlier) (moved.count({c.observation, c.corner_id}) ? flagged_moved : flagged_clean)++;
  }
  std::cout << "camera-to-camera error RMS: clean " << std::sqrt(clean2 / 5) << ", robust with 5% false corners "
            << std::sqrt(dirty2 / 5) << "; outliers listed: " << flagged_moved << " of " << moved_total
            << " moved corners, " << flagged_clean << " good ones\n";
  EXPECT_LT(std::sqrt(dirty2), 1.5 * std::sqrt(clean2));
  EXPECT_EQ(flagged_moved, moved_total);
  EXPECT_LT(flagged_clean, moved_total / 20 + 2);
}

TEST(JointSolve, PredictedSigmasFromExactCornersMatchTheNoisySolve) {
  // The planner's use: exact corners with an assumed noise give the sigmas a real sweep reports.
  const auto rig = paperRig();
  SolveOptions predict;
  predict.covariance_sigma_px = 0.1;
  const auto pred = calibrate(dataSheetSetups(rig), onePlacement(rig), testOnlyObservations(rig, 0.0, 1), predict);
  const auto noisy = calibrate(dataSheetSetups(rig), onePlacement(rig), testOnlyObservations(rig, 0.1, 2));
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(pred.camera_to_camera[0].rotation_sigma[i] / noisy.camera_to_camera[0].rotation_sigma[i], 1.0, 0.15);
    EXPECT_NEAR(pred.camera_to_camera[0].translation_sigma[i] / noisy.camera_to_camera[0].translation_sigma[i], 1.0, 0.15);
  }
}

TEST(ParameterLayout, ColumnsAreTheFreeParametersOfTheSolve) {
  // The layout's columns are the solve's free parameters, named as its estimates; held
  // intrinsics and turntable coordinates not estimated have no column.
  const auto rig = paperRig();
  auto setups = dataSheetSetups(rig);
  setups[0].fixed = {"k3", "p1"};
  const auto obs = testOnlyObservations(rig, 0.1, 21);
  SolveOptions o;
  o.estimate_inner_scale = true;
  o.refit_folded_with_k3_fixed = false;  // the setups as given
  const auto res = calibrate(setups, onePlacement(rig), obs, o);
  const BoardUnits units = BoardUnits::assign(obs, o.shared_board_pose);
  const ParameterLayout layout(setups, onePlacement(rig), obs, units, std::vector<char>(obs.size(), 1), o);
  ASSERT_EQ(layout.numColumns(), res.num_parameters);
  std::vector<std::string> free_names;
  for (const auto& p : res.allParameters())
    if (!p.fixed) free_names.push_back(p.name);
  std::vector<std::string> columns;
  for (int j = 0; j < layout.numColumns(); ++j) columns.push_back(layout.columnInfo(j).name);
  std::sort(free_names.begin(), free_names.end());
  std::sort(columns.begin(), columns.end());
  EXPECT_EQ(columns, free_names);
  EXPECT_EQ(layout.column(BlockKind::kIntrinsics, 0, 8), -1);  // k3 held
  EXPECT_EQ(layout.column(BlockKind::kIntrinsics, 0, 6), -1);  // p1 held
  EXPECT_GE(layout.column(BlockKind::kIntrinsics, 1, 8), 0);
  using E = TurntableErrorModel;
  EXPECT_EQ(layout.column(BlockKind::kTurntable, 0, E::kOuterScale), -1);
  const int ci = layout.column(BlockKind::kTurntable, 0, E::kInnerScale);
  ASSERT_GE(ci, 0);
  EXPECT_EQ(layout.columnInfo(ci).name, "turntable.inner_scale");
  EXPECT_EQ(layout.columnInfo(layout.column(BlockKind::kTurntable, 0, E::kNonOrthogonality)).name,
            "turntable.non_orthogonality");
  // Pose columns are 6 consecutive ones.
  const int p1 = layout.column(BlockKind::kCameraPose, 1, 0);
  for (int j = 0; j < 6; ++j) EXPECT_EQ(layout.column(BlockKind::kCameraPose, 1, j), p1 + j);
}

TEST(Covariance, NormalMatrixAndScaledInverse) {
  // JᵀJ from a compressed-row Jacobian equals the dense product; the scaled-eigen inverse
  // equals the plain inverse of a well-conditioned matrix and refuses a singular one.
  std::mt19937 rng(4);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(20, 5);
  ceres::CRSMatrix crs;
  crs.num_rows = 20;
  crs.num_cols = 5;
  crs.rows.push_back(0);
  for (int r = 0; r < 20; ++r) {
    for (int c = 0; c < 5; ++c) {
      if ((r + c) % 3 == 0) continue;  // sparse
      J(r, c) = g(rng) * std::pow(10.0, c - 2);
      crs.cols.push_back(c);
      crs.values.push_back(J(r, c));
    }
    crs.rows.push_back(static_cast<int>(crs.cols.size()));
  }
  const Eigen::MatrixXd N = normalMatrix(crs);
  EXPECT_LT((N - J.transpose() * J).norm(), 1e-12 * N.norm());
  Eigen::MatrixXd inv;
  ASSERT_TRUE(scaledInverse(N, {0, 1, 2, 3, 4}, 1e-10, &inv));
  EXPECT_LT((inv * N - Eigen::MatrixXd::Identity(5, 5)).norm(), 1e-9);
  Eigen::MatrixXd S = N;
  S.col(4) = S.col(3);
  S.row(4) = S.row(3);
  EXPECT_FALSE(scaledInverse(S, {0, 1, 2, 3, 4}, 1e-10, &inv));
  EXPECT_TRUE(scaledInverse(S, {0, 1, 2, 3}, 1e-10, &inv));
  Eigen::MatrixXd cov;
  ASSERT_TRUE(marginalCovariance(N, {4}, {1, -1, 2}, 0.5, 1e-10, &cov));
  EXPECT_DOUBLE_EQ(cov(1, 1), 0.0);
  Eigen::MatrixXd inv4;
  ASSERT_TRUE(scaledInverse(N, {0, 1, 2, 3}, 1e-10, &inv4));
  EXPECT_NEAR(cov(0, 2), 0.25 * inv4(1, 2), 1e-12 * std::abs(inv4(1, 2)));
}

namespace {

// A small non-linear fit with the shapes of the calibration: a block held in part (a
// SubsetManifold), blocks every residual touches, a robust loss on some residual blocks.
// r = y - (a0 + a1 x + a2 sin(b0 x) + b1 x² + (a3 + c0) cos(x) + c1 x³ + a4 e^(-x)), a2 held.
struct FitResidual {
  double x, y;
  template <typename T>
  bool operator()(const T* a, const T* b, const T* c, T* r) const {
    using std::cos;
    using std::exp;
    using std::sin;
    r[0] = T(y) - (a[0] + a[1] * x + a[2] * sin(b[0] * x) + b[1] * x * x + (a[3] + c[0]) * cos(x) +
                   c[1] * x * x * x + a[4] * exp(-x));
    r[1] = T(0.5 * y) - (a[0] * x - b[0] * cos(x) + c[1]);
    return true;
  }
};

struct SmallFit {
  double a[5] = {1.0, -0.5, 0.3, 0.2, 0.1}, b[2] = {1.3, 0.05}, c[2] = {0.4, -0.02};
  ceres::Problem problem;
  explicit SmallFit(bool deficient) {
    std::mt19937 rng(9);
    std::normal_distribution<double> g(0.0, 0.05);
    for (int i = 0; i < 60; ++i) {
      const double x = -2.0 + 4.0 * i / 59.0;
      const double y = 1.0 - 0.5 * x + 0.3 * std::sin(1.3 * x) + 0.05 * x * x + 0.6 * std::cos(x) - 0.02 * x * x * x +
                       0.1 * std::exp(-x) + g(rng);
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<FitResidual, 2, 5, 2, 2>(new FitResidual{x, y}),
                               i % 4 == 0 ? new ceres::HuberLoss(0.02) : nullptr, a, b, c);
    }
    // a3 and c0 enter only as their sum: one direction without information unless c0 is held.
    problem.SetManifold(a, new ceres::SubsetManifold(5, {2}));
    if (!deficient) problem.SetManifold(c, new ceres::SubsetManifold(2, {0}));
    ceres::Solver::Options so;
    so.max_num_iterations = 50;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
  }
  std::vector<double*> blocks() { return {a, b, c}; }
};

// The independent oracle: ceres::Covariance itself.
Eigen::MatrixXd ceresCovariance(SmallFit& f, ceres::CovarianceAlgorithmType type, int null_space_rank) {
  ceres::Covariance::Options co;
  co.algorithm_type = type;
  co.null_space_rank = null_space_rank;
  co.apply_loss_function = true;
  ceres::Covariance cov(co);
  const auto b = f.blocks();
  std::vector<std::pair<const double*, const double*>> pairs;
  for (size_t i = 0; i < b.size(); ++i)
    for (size_t j = i; j < b.size(); ++j) pairs.emplace_back(b[i], b[j]);
  EXPECT_TRUE(cov.Compute(pairs, &f.problem));
  Eigen::Matrix<double, 9, 9, Eigen::RowMajor> m;
  EXPECT_TRUE(cov.GetCovarianceMatrix(std::vector<const double*>(b.begin(), b.end()), m.data()));
  return m;
}

}  // namespace

TEST(Covariance, AmbientCovarianceEqualsCeresCovariance) {
  // The covariance from the normal matrix (no factorisation of the Jacobian: memory of large
  // problems) equals ceres::Covariance's: SPARSE_QR on a full-rank problem, DENSE_SVD with the
  // null-space rank on a deficient one; held entries (SubsetManifold) have zero rows and columns.
  for (const bool deficient : {false, true}) {
    SCOPED_TRACE(deficient ? "rank-deficient" : "full rank");
    SmallFit f(deficient);
    const int null_rank = deficient ? 1 : 0;
    const Eigen::MatrixXd N = normalMatrix(f.problem, f.blocks(), {});
    ASSERT_EQ(N.rows(), deficient ? 8 : 7);
    Eigen::MatrixXd mine, mine2;
    ASSERT_TRUE(ambientCovariance(f.problem, f.blocks(), N, null_rank, 0.5, &mine));
    ASSERT_TRUE(ambientCovariance(f.problem, f.blocks(), null_rank, 0.5, 1, &mine2));
    EXPECT_EQ((mine - mine2).norm(), 0.0);
    const Eigen::MatrixXd oracle =
        0.25 * ceresCovariance(f, deficient ? ceres::DENSE_SVD : ceres::SPARSE_QR, null_rank);
    ASSERT_EQ(mine.rows(), 9);
    for (int i = 0; i < 9; ++i) {
      EXPECT_NEAR(std::sqrt(mine(i, i)), std::sqrt(oracle(i, i)), 1e-8 * std::sqrt(oracle.diagonal().maxCoeff()))
          << "parameter " << i;
      for (int j = 0; j < 9; ++j) EXPECT_NEAR(mine(i, j), oracle(i, j), 1e-9 * oracle.norm()) << i << "," << j;
    }
    EXPECT_EQ(mine(2, 2), 0.0);  // a2 held
    if (!deficient) {
      EXPECT_EQ(mine(7, 7), 0.0);  // c0 held
      EXPECT_GT(mine(8, 8), 0.0);
    }
  }
  // A singular normal matrix is refused without a null-space rank.
  SmallFit f(true);
  Eigen::MatrixXd cov;
  EXPECT_FALSE(ambientCovariance(f.problem, f.blocks(), 0, 1.0, 1, &cov));
}
