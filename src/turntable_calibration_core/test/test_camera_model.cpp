// The camera model alone: the inverse (unproject) on strong barrel lenses, its convergence flag
// where the distortion folds back, and the autodiff Jacobians against central differences.
#include "synthetic_rig.h"
#include "turntable_calibration_core/camera_model.h"
#include "turntable_calibration_core/pose.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace turntable_calibration;
using namespace turntable_calibration::testing;

namespace {

// Distorted normalised radius of an undistorted radius r (radial terms only).
double distortedRadius(const CameraIntrinsics& c, double r) {
  const double r2 = r * r;
  return r * (1.0 + r2 * (c.dist[0] + r2 * (c.dist[1] + r2 * c.dist[4])));
}

}  // namespace

TEST(CameraModel, UnprojectConvergesOnEveryPixelOfAStrongBarrelLens) {
  // The sim world's 3.6 mm lens (k1 = -0.41): every border pixel, corners included.
  const auto K = paperRig(-0.05).intrinsics[0];
  ASSERT_TRUE(K.isDistortionMonotonicInImage());
  int n = 0;
  for (int i = 0; i <= 64; ++i) {
    const double t = i / 64.0;
    const Eigen::Vector2d border[4] = {{t * (K.width - 1), 0.0}, {t * (K.width - 1), K.height - 1.0},
                                       {0.0, t * (K.height - 1)}, {K.width - 1.0, t * (K.height - 1)}};
    for (const auto& uv : border) {
      bool ok = false;
      const Eigen::Vector3d ray = K.unproject(uv, &ok);
      ASSERT_TRUE(ok) << "pixel " << uv.transpose();
      EXPECT_LT(std::hypot(ray.x(), ray.y()), K.monotonicRadius()) << "a root beyond the fold";
      Eigen::Vector2d back;
      ASSERT_TRUE(K.project(ray, &back));
      EXPECT_LT((back - uv).norm(), 1e-6) << "pixel " << uv.transpose();
      ++n;
    }
  }
  EXPECT_EQ(n, 4 * 65);
}

TEST(CameraModel, UnprojectFlagsPixelsBeyondTheFold) {
  // k3 = -0.09 folds back about 966 px from the centre: the image corners (1100 px away) are the
  // projection of no ray; the inverse must say so rather than return a number that looks fine.
  const auto K = paperRig(-0.09).intrinsics[0];
  const double rd_fold = distortedRadius(K, K.monotonicRadius());
  for (const Eigen::Vector2d uv : {Eigen::Vector2d(0, 0), Eigen::Vector2d(1919, 1079),
                                   Eigen::Vector2d(0, 1079), Eigen::Vector2d(1919, 0)}) {
    ASSERT_GT(std::hypot((uv.x() - K.cx) / K.fx, (uv.y() - K.cy) / K.fy), rd_fold);
    bool ok = true;
    const Eigen::Vector3d ray = K.unproject(uv, &ok);
    EXPECT_FALSE(ok) << "pixel " << uv.transpose();
    EXPECT_TRUE(ray.allFinite()) << "pixel " << uv.transpose();
  }
  // Inside the fold the same lens inverts exactly, to the root before the fold.
  bool ok = false;
  const Eigen::Vector3d ray = K.unproject(Eigen::Vector2d(K.cx + 800.0, K.cy + 100.0), &ok);
  EXPECT_TRUE(ok);
  EXPECT_LT(std::hypot(ray.x(), ray.y()), K.monotonicRadius());
  // NaN in, not converged out.
  K.unproject(Eigen::Vector2d(std::nan(""), 3.0), &ok);
  EXPECT_FALSE(ok);
}

TEST(CameraModel, JacobiansMatchCentralDifferences) {
  const auto K0 = paperRig(-0.05).intrinsics[0];
  const Eigen::Vector3d X(0.31, -0.17, 0.8);
  for (CameraModelKind kind : {CameraModelKind::kPlumbBob, CameraModelKind::kPlumbBobSingleF}) {
    CameraIntrinsics K = K0;  // the intrinsics as the model represents them (one f for single-f)
    fromParameters(kind, toParameters(kind, K0).data(), &K);
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, 3> Jx;
    Eigen::MatrixXd Jp;
    ASSERT_TRUE(projectWithJacobians(K, kind, X, &uv, &Jx, &Jp));
    ASSERT_EQ(Jp.cols(), numParameters(kind));
    const double h = 1e-6;
    for (int i = 0; i < 3; ++i) {
      Eigen::Vector3d a = X, b = X;
      a[i] += h;
      b[i] -= h;
      Eigen::Vector2d ua, ub;
      ASSERT_TRUE(K.project(a, &ua));
      ASSERT_TRUE(K.project(b, &ub));
      EXPECT_LT((Jx.col(i) - (ua - ub) / (2 * h)).norm(), 1e-4) << "d uv / d X[" << i << "]";
    }
    std::vector<double> p = toParameters(kind, K);
    for (int i = 0; i < numParameters(kind); ++i) {
      std::vector<double> a = p, b = p;
      a[i] += h;
      b[i] -= h;
      CameraIntrinsics Ka = K, Kb = K;
      fromParameters(kind, a.data(), &Ka);
      fromParameters(kind, b.data(), &Kb);
      Eigen::Vector2d ua, ub;
      ASSERT_TRUE(Ka.project(X, &ua));
      ASSERT_TRUE(Kb.project(X, &ub));
      EXPECT_LT((Jp.col(i) - (ua - ub) / (2 * h)).norm(), 1e-4 * (1.0 + Jp.col(i).norm()))
          << toString(kind) << " d uv / d " << parameterNames(kind)[i];
    }
  }
  Eigen::Vector2d uv;
  EXPECT_FALSE(projectWithJacobians(K0, CameraModelKind::kPlumbBob, Eigen::Vector3d(0, 0, -1), &uv,
                                    nullptr, nullptr));
}

TEST(Pose, RpyRoundTrip) {
  for (const Eigen::Vector3d rpy : {Eigen::Vector3d(0.1, -0.4, 0.7), Eigen::Vector3d(-2.9, 1.2, -3.0),
                                    Eigen::Vector3d(0.0, 0.0, 0.0)}) {
    const Eigen::Isometry3d T = poseFromRpy(Eigen::Vector3d(1, 2, 3), rpy[0], rpy[1], rpy[2]);
    EXPECT_LT((rpyFromRotation(T.linear()) - rpy).norm(), 1e-12) << rpy.transpose();
  }
}
