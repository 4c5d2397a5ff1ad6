// Initialisation of calibrate(): intrinsics from the setup (data sheet) or cv::calibrateCamera on
// a subset of each camera's views, and board poses per image by cv::solvePnP (IPPE).
#include "calibration_internal.h"

#include "turntable_calibration_core/exceptions.h"

#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cmath>

namespace turntable_calibration {
namespace detail {

namespace {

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
  const DistortionModel lens = distortionModelOf(cam.model);
  CameraIntrinsics start = cam.initial;
  if (!(start.fx > 0)) start = CameraIntrinsics::fromFieldOfView(size.width, size.height, 60.0 * M_PI / 180.0);
  if (start.distortion_model != lens) {
    // A data-sheet start (zero distortion) in the model to be fitted; toParameters refuses a
    // start whose coefficients belong to another model.
    std::vector<double> p = toParameters(cam.model, start);
    fromParameters(cam.model, p.data(), &start);
  }
  cv::Mat K = (cv::Mat_<double>(3, 3) << start.fx, 0, start.cx, 0, start.fy, start.cy, 0, 0, 1);
  auto isFixed = [&](const char* n) { return std::find(cam.fixed.begin(), cam.fixed.end(), n) != cam.fixed.end(); };
  CameraIntrinsics out = start;
  double rms = 0.0;
  if (lens == DistortionModel::kEquidistant) {
    // OpenCV's fisheye calibration is the equidistant model's own initialiser.
    cv::Mat D(4, 1, CV_64F);
    for (int i = 0; i < 4; ++i) D.at<double>(i) = start.dist[i];
    int flags = cv::fisheye::CALIB_USE_INTRINSIC_GUESS | cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC |
                cv::fisheye::CALIB_FIX_SKEW;
    if (isFixed("cx") && isFixed("cy")) flags |= cv::fisheye::CALIB_FIX_PRINCIPAL_POINT;
    if (isFixed("k1")) flags |= cv::fisheye::CALIB_FIX_K1;
    if (isFixed("k2")) flags |= cv::fisheye::CALIB_FIX_K2;
    if (isFixed("k3")) flags |= cv::fisheye::CALIB_FIX_K3;
    if (isFixed("k4")) flags |= cv::fisheye::CALIB_FIX_K4;
    std::vector<std::vector<cv::Point3d>> object_d;
    std::vector<std::vector<cv::Point2d>> image_d;
    for (size_t v = 0; v < object.size(); ++v) {
      object_d.emplace_back(object[v].begin(), object[v].end());
      image_d.emplace_back(image[v].begin(), image[v].end());
    }
    std::vector<cv::Mat> rvecs, tvecs;
    try {
      rms = cv::fisheye::calibrate(object_d, image_d, size, K, D, rvecs, tvecs, flags,
                                   cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 50, 1e-10));
    } catch (const cv::Exception&) {
      return start;
    }
    for (int i = 0; i < 4; ++i) out.dist[i] = D.at<double>(i);
  } else {
    // plumb_bob's fit is the start of the rational model too (k4 = k5 = k6 = 0).
    cv::Mat D = cv::Mat::zeros(5, 1, CV_64F);
    for (int i = 0; i < 5; ++i) D.at<double>(i) = start.dist[i];
    // k3 is held in the initialisation: views near the image centre leave it free to fold the
    // distortion back; the joint solve estimates it.
    int flags = cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3;
    if (cam.model == CameraModelKind::kPlumbBobSingleF) flags |= cv::CALIB_FIX_ASPECT_RATIO;
    if (isFixed("cx") && isFixed("cy")) flags |= cv::CALIB_FIX_PRINCIPAL_POINT;
    if (isFixed("p1") && isFixed("p2")) flags |= cv::CALIB_FIX_TANGENT_DIST;
    if (isFixed("k1")) flags |= cv::CALIB_FIX_K1;
    if (isFixed("k2")) flags |= cv::CALIB_FIX_K2;
    if ((isFixed("fx") && isFixed("fy")) || isFixed("f")) flags |= cv::CALIB_FIX_FOCAL_LENGTH;
    std::vector<cv::Mat> rvecs, tvecs;
    try {
      rms = cv::calibrateCamera(object, image, size, K, D, rvecs, tvecs, flags,
                                cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 1e-8));
    } catch (const cv::Exception&) {
      return start;
    }
    for (int i = 0; i < 5; ++i) out.dist[i] = D.at<double>(i);
  }
  out.fx = K.at<double>(0, 0);
  out.fy = K.at<double>(1, 1);
  out.cx = K.at<double>(0, 2);
  out.cy = K.at<double>(1, 2);
  // Sanity: views of small diversity can leave calibrateCamera far off; keep the guess then.
  // A fisheye fit that folds back inside the image is no start either.
  const bool folds = lens == DistortionModel::kEquidistant && !out.isDistortionMonotonicInImage();
  const bool plausible = !folds && out.isFinite() && rms < 5.0 && out.fx > 0.5 * start.fx && out.fx < 2.0 * start.fx &&
                         out.fy > 0.5 * start.fy && out.fy < 2.0 * start.fy && out.cx > 0 && out.cx < size.width &&
                         out.cy > 0 && out.cy < size.height;
  return plausible ? out : start;
}

}  // namespace

std::vector<CameraIntrinsics> initialIntrinsics(const std::vector<CameraSetup>& cameras,
                                                const std::vector<PlacementSetup>& placements,
                                                const std::vector<Observation>& observations,
                                                const std::vector<std::vector<int>>& obs_of_cam,
                                                const SolveOptions& options, ParameterValues* P) {
  const int nc = static_cast<int>(cameras.size());
  std::vector<CameraIntrinsics> K(nc);
  P->intrinsics.clear();
  for (int c = 0; c < nc; ++c) {
    K[c] = cameras[c].initial;
    if (!(K[c].fx > 0) || options.init_with_calibrate_camera) {
      std::vector<const Observation*> obs;
      for (int i : obs_of_cam[c]) obs.push_back(&observations[i]);
      K[c] = calibrateCameraInit(cameras[c], placements, obs);
    }
    P->intrinsics.push_back(toParameters(cameras[c].model, K[c]));
    {
      // Parameters held fixed keep exactly the setup's values.
      const auto given = toParameters(cameras[c].model, cameras[c].initial);
      for (int j : intrinsicsFixedIndices(cameras[c])) P->intrinsics[c][j] = given[j];
    }
    fromParameters(cameras[c].model, P->intrinsics[c].data(), &K[c]);
  }
  return K;
}

}  // namespace detail

Eigen::Isometry3d solveBoardPose(const Observation& obs, const BoardSpec& board, const CameraIntrinsics& K) {
  if (obs.corners.size() < 4) throw InvalidInput("solveBoardPose: '" + obs.image_id + "' has fewer than 4 corners");
  std::vector<cv::Point3d> op;
  std::vector<cv::Point2d> ip;
  for (size_t k = 0; k < obs.corners.size(); ++k) {
    const auto X = board.cornerPosition(obs.corner_ids[k]);
    op.emplace_back(X.x(), X.y(), X.z());
    ip.emplace_back(obs.corners[k].x(), obs.corners[k].y());
  }
  // The corners undistorted by the camera model itself (any lens model), so PnP runs on
  // normalised coordinates with K = I and no distortion.
  std::vector<cv::Point2d> np;
  for (const auto& p : ip) {
    const Eigen::Vector3d ray = K.unproject(Eigen::Vector2d(p.x, p.y));
    np.emplace_back(ray.x(), ray.y());
  }
  ip = np;
  const cv::Mat Km = cv::Mat::eye(3, 3, CV_64F);
  const cv::Mat D;
  cv::Mat rvec, tvec;
  // IPPE is exact for a planar target once the points are undistorted; the joint solve refines.
  // On exact corners (the planner's prediction) IPPE can answer NaN although it reports success:
  // a board turned about one image axis only, e.g. 4 deg about y (its rounding). The iterative
  // solver (homography start, then Levenberg-Marquardt) answers those.
  bool ok = cv::solvePnP(op, ip, Km, D, rvec, tvec, false, cv::SOLVEPNP_IPPE);
  if (!ok || !cv::checkRange(rvec) || !cv::checkRange(tvec))
    ok = cv::solvePnP(op, ip, Km, D, rvec, tvec, false, cv::SOLVEPNP_ITERATIVE);
  if (!ok || !cv::checkRange(rvec) || !cv::checkRange(tvec))
    throw SolverFailure("solvePnP failed for '" + obs.image_id + "' (no finite board pose)");
  const double p[6] = {rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2),
                       tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)};
  return fromPose6(p);
}

}  // namespace turntable_calibration
