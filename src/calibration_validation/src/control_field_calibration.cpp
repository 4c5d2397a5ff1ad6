#include "calibration_validation/control_field_calibration.h"

#include <turntable_calibration_core/pose.h>

#include <cmath>

namespace calibration_validation {

using turntable_calibration::CalibrationFile;
using turntable_calibration::CalibrationFileCamera;
using multicam_positioning::InsufficientTargets;
using multicam_positioning::InvalidInput;
using multicam_positioning::PnpOptions;
using multicam_positioning::solveCameraPose;

CalibrationFile calibrateFromControlField(const std::vector<ControlFieldView>& views, const PnpOptions& options,
                                         int min_views) {
  if (views.empty()) throw InsufficientTargets("control-field calibration: no rig poses");
  const std::size_t n = views.front().cameras.size();
  if (n == 0) throw InvalidInput("control-field calibration: the first view has no cameras");
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (views[v].cameras.size() != n)
      throw InvalidInput("control-field calibration: view " + std::to_string(v) + " has " +
                         std::to_string(views[v].cameras.size()) + " cameras, the first has " + std::to_string(n));
    for (std::size_t c = 0; c < n; ++c)
      if (views[v].cameras[c].name != views.front().cameras[c].name)
        throw InvalidInput("control-field calibration: view " + std::to_string(v) + " lists the cameras in another order");
  }
  CalibrationFile out;
  out.platform_frame = views.front().cameras[0].name;
  out.method = "control_field";
  std::vector<std::vector<Eigen::Isometry3d>> rel(n);
  std::vector<std::string> why(n);
  for (std::size_t v = 0; v < views.size(); ++v) {
    std::vector<Eigen::Isometry3d> T_W_C(n);
    std::vector<bool> ok(n, false);
    for (std::size_t c = 0; c < n; ++c) {
      try {
        T_W_C[c] = solveCameraPose(views[v].cameras[c], options).T_world_rig;
        ok[c] = true;
      } catch (const turntable_calibration::CalibrationError& e) {
        why[c] = e.what();
      }
    }
    if (!ok[0]) continue;
    for (std::size_t c = 0; c < n; ++c)
      if (ok[c]) rel[c].push_back(T_W_C[0].inverse() * T_W_C[c]);
  }
  for (std::size_t c = 0; c < n; ++c) {
    const auto& cam0 = views.front().cameras[c];
    if (static_cast<int>(rel[c].size()) < min_views)
      throw InsufficientTargets("control-field calibration: " + cam0.name + " and " + out.platform_frame +
                                " were solved together in " + std::to_string(rel[c].size()) + " rig poses, need " +
                                std::to_string(min_views) + (why[c].empty() ? "" : " (last failure: " + why[c] + ")"));
    CalibrationFileCamera cc;
    cc.name = cam0.name;
    cc.intrinsics = cam0.intrinsics;
    cc.T_platform_camera = turntable_calibration::averagePoses(rel[c]);
    cc.num_views = static_cast<int>(rel[c].size());
    Eigen::Vector3d sr = Eigen::Vector3d::Zero(), st = Eigen::Vector3d::Zero();
    for (const auto& T : rel[c]) {
      const Eigen::Vector3d dr =
          turntable_calibration::rotationVector(T.linear() * cc.T_platform_camera.linear().transpose());
      const Eigen::Vector3d dt = T.translation() - cc.T_platform_camera.translation();
      sr += dr.cwiseProduct(dr);
      st += dt.cwiseProduct(dt);
    }
    const double k = rel[c].size() > 1 ? 1.0 / (rel[c].size() - 1.0) : 0.0;
    cc.rotation_spread_rad = (sr * k).cwiseSqrt();
    cc.translation_spread_m = (st * k).cwiseSqrt();
    if (c == 0) cc.T_platform_camera = Eigen::Isometry3d::Identity();
    out.cameras.push_back(cc);
  }
  return out;
}

}  // namespace calibration_validation
