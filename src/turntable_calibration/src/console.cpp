#include "turntable_calibration/console.h"

#include <turntable_calibration_core/pose.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

namespace turntable_calibration {

namespace {

std::string num(double v, int prec) {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", prec, v);
  return buf;
}

}  // namespace

std::string rejectionReport(const PreparedData& data, size_t max_per_reason) {
  std::map<std::string, std::vector<const Rejection*>> by;
  for (const auto& r : data.rejections) {
    // Group by the reason's wording without its numbers.
    std::string key = r.camera + ": ";
    for (char ch : r.reason) key += (std::isdigit(static_cast<unsigned char>(ch)) || ch == '.') ? '#' : ch;
    by[key].push_back(&r);
  }
  std::ostringstream s;
  for (const auto& [key, list] : by) {
    s << "  " << list.size() << " image(s) of " << list[0]->camera << ": " << list[0]->reason << "\n    stamps:";
    for (size_t i = 0; i < list.size() && i < max_per_reason; ++i) s << " " << num(list[i]->stamp, 3);
    if (list.size() > max_per_reason) s << " ... (" << list.size() - max_per_reason << " more)";
    s << "\n";
  }
  return s.str();
}

std::string summaryTable(const PreparedData& data, const CalibrationResult& R) {
  std::ostringstream s;
  char line[512];
  s << "\n=== Calibration summary ===\n";
  std::snprintf(line, sizeof(line), "%-8s %6s %6s %6s %6s %6s %6s %7s %9s %9s %8s %8s %8s %8s %8s\n", "camera",
                "images", "board", "noboard", "moving", "unpair", "used", "rms_px", "fx", "fy", "cx", "cy", "k1",
                "k2", "k3");
  s << line;
  for (size_t c = 0; c < R.cameras.size(); ++c) {
    const auto& cr = R.cameras[c];
    const auto& st = c < data.stats.size() ? data.stats[c] : CameraStats();
    const auto& K = cr.intrinsics;
    std::snprintf(line, sizeof(line), "%-8s %6d %6d %6d %6d %6d %6d %7.3f %9.2f %9.2f %8.2f %8.2f %8.4f %8.4f %8.4f\n",
                  cr.name.c_str(), st.images, st.detected, st.no_board, st.rejected_moving, st.unpaired, st.used,
                  cr.rms_px, K.fx, K.fy, K.cx, K.cy, K.dist[0], K.dist[1], K.dist[4]);
    s << line;
    std::string sig = "           1-sigma:";
    for (const auto& p : cr.intrinsic_parameters) {
      if (p.name.find(".k") == std::string::npos && p.name.find(".f") == std::string::npos &&
          p.name.find(".c") == std::string::npos)
        continue;
      sig += " " + p.name.substr(p.name.find('.') + 1) + "=" + (p.fixed ? "fixed" : p.observable ? num(p.sigma, 4) : "UNOBSERVABLE");
    }
    s << sig << "\n";
  }
  // model: auto, per camera: the candidates' held-out errors and the one chosen.
  for (const auto& mc : R.model_choices) s << mc.summary << "\n";
  if (!R.camera_to_camera.empty()) {
    s << "\ncamera-to-camera (T_from_to; rotation as RPY in degrees, translation in mm; ± 1-sigma):\n";
    for (const auto& rp : R.camera_to_camera) {
      // R = Rz(yaw)·Ry(pitch)·Rx(roll) with pitch in [-90°, 90°] (Eigen's eulerAngles() puts the
      // first angle in [0°, 180°], which shows a 31° turn as yaw 180, pitch 149, roll 180).
      const Eigen::Matrix3d Rm = rp.T_from_to.linear();
      const Eigen::Vector3d ypr =
          Eigen::Vector3d(std::atan2(Rm(1, 0), Rm(0, 0)), std::asin(std::clamp(-Rm(2, 0), -1.0, 1.0)),
                          std::atan2(Rm(2, 1), Rm(2, 2))) * 180.0 / M_PI;
      const Eigen::Vector3d t = rp.T_from_to.translation() * 1e3;
      const double rs = rp.rotation_sigma.norm() * 180.0 / M_PI * 3600.0;
      std::snprintf(line, sizeof(line),
                    "  %s -> %s: yaw %.4f pitch %.4f roll %.4f deg (± %s arcsec), t = (%.3f, %.3f, %.3f) mm (± %s, %s, %s)\n",
                    rp.from.c_str(), rp.to.c_str(), ypr[0], ypr[1], ypr[2], num(rs, 1).c_str(), t.x(), t.y(), t.z(),
                    num(rp.translation_sigma[0] * 1e3, 3).c_str(), num(rp.translation_sigma[1] * 1e3, 3).c_str(),
                    num(rp.translation_sigma[2] * 1e3, 3).c_str());
      s << line;
    }
  }
  s << "\nturntable:";
  for (const auto& p : R.turntable_parameters) {
    if (p.fixed) continue;
    const bool ang = p.unit == "rad";
    const double k = ang ? 180.0 / M_PI * 3600.0 : (p.unit == "m" ? 1e3 : 1.0);
    s << " " << p.name.substr(p.name.find('.') + 1) << " = "
      << (p.observable ? num(p.value * k, 3) + " ± " + num(p.sigma * k, 3) : "UNOBSERVABLE")
      << (ang ? " arcsec" : p.unit == "m" ? " mm" : "") << ";";
  }
  std::snprintf(line, sizeof(line), "\nresiduals: RMS %.4f px, sigma0 %.4f px, %d observations, %d outlier corners, rank %d of %d, solve %.3f s\n",
                R.rms_px, R.sigma0_px, static_cast<int>(data.observations.size()), R.num_outliers, R.rank,
                R.num_parameters, R.solve_seconds + R.covariance_seconds);
  s << line;
  // How much of the camera-to-camera uncertainty the paired angles make up (observability.cpp).
  // And each camera's time where it is modelled: clock offset, rolling-shutter line delay (core
  // calibration.cpp's time report).
  for (const auto& l : R.observability_report)
    if (l.rfind("turntable angles: ", 0) == 0 || l.find(": clock offset ") != std::string::npos) s << l << "\n";
  // The fit check (fit_check.h): one line per camera that passed; a failure is an error or a
  // MISFIT warning below.
  if (R.fit.checked)
    for (const auto& c : R.fit.cameras)
      if (c.passed())
        s << "fit check: " << c.camera << " fits (the turntable model costs " << num(c.pose_ratio, 2)
          << "x what the noise explains, limit " << num(c.pose_ratio_limit, 1) << "; each image with its own pose "
          << num(c.free_rms_px, 4) << " px)\n";
  for (const auto& w : R.warnings) s << "WARNING: " << w << "\n";
  for (const auto& e : R.errors) s << "ERROR: " << e << "\n";
  return s.str();
}

}  // namespace turntable_calibration
