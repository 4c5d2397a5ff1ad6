// verification.yaml (verification_file.h).
#include "turntable_calibration_io/verification_file.h"

#include "emit.h"
#include "turntable_calibration_io/atomic_file.h"

#include <turntable_calibration_core/exceptions.h>

#include <cmath>

namespace turntable_calibration {

using namespace yaml_keys;

namespace {

constexpr double kArcsecPerRad = 180.0 / M_PI * 3600.0;


}  // namespace

bool VerificationFile::anyChanged() const {
  for (const auto& c : cameras)
    if (c.verdict == "changed") return true;
  return false;
}

const VerificationFileCamera* VerificationFile::camera(const std::string& name) const {
  for (const auto& c : cameras)
    if (c.name == name) return &c;
  return nullptr;
}

StoredCalibration toStoredCalibration(const CalibrationFile& f) {
  StoredCalibration s;
  for (const auto& c : f.cameras) {
    CameraSetup cs;
    cs.name = c.name;
    cs.model = c.model;
    cs.initial = c.intrinsics;
    cs.has_initial_pose = true;
    cs.pose_fixed = true;
    cs.T_platform_camera = c.T_platform_camera;
    s.cameras.push_back(cs);
  }
  s.turntable = f.turntable;
  s.sigma0_px = f.covariance_sigma_px > 0 ? f.covariance_sigma_px : f.sigma0_px;  // the corners' share alone
  s.covariance_parameters = f.covariance_parameters;
  s.covariance = f.covariance;
  return s;
}

std::string verificationYaml(const VerificationResult& R, const std::string& calibration_path,
                             const std::vector<std::string>& placement_names, double detection_probability,
                             const std::string& created) {
  if (R.cameras.empty()) throw InvalidInput("verification.yaml: no camera to write");
  YAML::Emitter e;
  e.SetDoublePrecision(8);
  e << YAML::BeginMap;
  e << YAML::Key << "calibration" << YAML::Value << calibration_path;
  e << YAML::Key << "cameras" << YAML::Value << YAML::BeginMap;
  for (const auto& c : R.cameras) {
    if (c.verified) {
      for (double v : {c.statistic, c.threshold, c.rotation_change, c.rotation_change_sigma, c.translation_change,
                       c.translation_change_sigma})
        if (!std::isfinite(v))
          throw InvalidInput("verification.yaml: camera '" + c.name + "' has a verdict with a non-finite number");
      if (!c.pose_change.allFinite() || !c.pose_change_covariance.allFinite())
        throw InvalidInput("verification.yaml: camera '" + c.name + "': non-finite pose change");
    }
    e << YAML::Key << c.name << YAML::Value << YAML::BeginMap;
    e << YAML::Key << "verdict" << YAML::Value << (!c.verified ? "no_verdict" : c.changed ? "changed" : "unchanged");
    if (c.verified) {
      e << YAML::Key << "statistic" << YAML::Value << c.statistic;
      e << YAML::Key << "threshold" << YAML::Value << c.threshold;
      e << YAML::Key << "rotation_change_arcsec" << YAML::Value << c.rotation_change * kArcsecPerRad;
      e << YAML::Key << "rotation_change_sigma_arcsec" << YAML::Value << c.rotation_change_sigma * kArcsecPerRad;
      e << YAML::Key << "translation_change_mm" << YAML::Value << c.translation_change * 1e3;
      e << YAML::Key << "translation_change_sigma_mm" << YAML::Value << c.translation_change_sigma * 1e3;
      e << YAML::Key << "dof" << YAML::Value << c.dof;
      if (std::isfinite(c.p_value)) e << YAML::Key << "p_value" << YAML::Value << c.p_value;
      e << YAML::Key << "pose_change" << YAML::Value << YAML::BeginMap;
      e << YAML::Key << "rotation_arcsec" << YAML::Value;
      emit::seq(e, std::vector<double>{c.pose_change[0] * kArcsecPerRad, c.pose_change[1] * kArcsecPerRad,
                                       c.pose_change[2] * kArcsecPerRad});
      e << YAML::Key << "translation_mm" << YAML::Value;
      emit::seq(e, std::vector<double>{c.pose_change[3] * 1e3, c.pose_change[4] * 1e3, c.pose_change[5] * 1e3});
      e << YAML::EndMap;
      const auto& S = c.pose_change_covariance;
      e << YAML::Key << "pose_change_sigma" << YAML::Value << YAML::BeginMap;
      e << YAML::Key << "rotation_arcsec" << YAML::Value;
      emit::seq(e, std::vector<double>{std::sqrt(S(0, 0)) * kArcsecPerRad, std::sqrt(S(1, 1)) * kArcsecPerRad,
                                       std::sqrt(S(2, 2)) * kArcsecPerRad});
      e << YAML::Key << "translation_mm" << YAML::Value;
      emit::seq(e, std::vector<double>{std::sqrt(S(3, 3)) * 1e3, std::sqrt(S(4, 4)) * 1e3, std::sqrt(S(5, 5)) * 1e3});
      e << YAML::EndMap;
      if (std::isfinite(c.mdc_rotation) && std::isfinite(c.mdc_translation)) {
        e << YAML::Key << "mdc_rotation_arcsec" << YAML::Value << c.mdc_rotation * kArcsecPerRad;
        e << YAML::Key << "mdc_translation_mm" << YAML::Value << c.mdc_translation * 1e3;
      }
      if (c.intrinsics_estimated) {
        e << YAML::Key << "intrinsics_change" << YAML::Value << YAML::BeginMap;
        for (const auto& x : c.intrinsics_change)
          e << YAML::Key << x.name << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "value"
            << YAML::Value << x.value << YAML::Key << "sigma" << YAML::Value << x.sigma << YAML::Key << "unit"
            << YAML::Value << x.unit << YAML::EndMap;
        e << YAML::EndMap;
      }
    }
    e << YAML::Key << "num_images" << YAML::Value << c.num_images;
    e << YAML::Key << "num_corners" << YAML::Value << c.num_corners;
    e << YAML::Key << "rms_px" << YAML::Value << c.rms_px;
    if (!c.note.empty()) e << YAML::Key << "note" << YAML::Value << c.note;
    e << YAML::EndMap;
  }
  e << YAML::EndMap;
  e << YAML::Key << "false_alarm_rate" << YAML::Value << R.false_alarm_rate;
  e << YAML::Key << "detection_probability" << YAML::Value << detection_probability;
  e << YAML::Key << "sigma_reference_px" << YAML::Value << R.sigma_reference_px;
  e << YAML::Key << "sigma_posterior_px" << YAML::Value << R.sigma_posterior_px;
  e << YAML::Key << "sigma_used_px" << YAML::Value << R.sigma_used_px;
  e << YAML::Key << "board_poses" << YAML::Value << YAML::BeginMap;
  for (size_t p = 0; p < R.T_base_board.size(); ++p) {
    e << YAML::Key << (p < placement_names.size() ? placement_names[p] : "board" + std::to_string(p)) << YAML::Value;
    emit::matrix4(e, R.T_base_board[p]);
  }
  e << YAML::EndMap;
  if (R.fit.checked) {
    e << YAML::Key << "fit_check" << YAML::Value;
    emit::fitCheck(e, R.fit);
  }
  e << YAML::Key << "warnings" << YAML::Value << YAML::BeginSeq;
  for (const auto& w : R.warnings) e << w;
  e << YAML::EndSeq;
  e << YAML::Key << "created" << YAML::Value << (created.empty() ? isoTimeUtc() : created);
  e << YAML::EndMap;
  return std::string(
             "# Re-verification of a turntable calibration. Per camera: the chi-square statistic of its estimated\n"
             "# pose change against the threshold at the false-alarm rate, and the change (rotation about / shift\n"
             "# along the camera's own axes) with its 1-sigma.\n") +
         e.c_str() + "\n";
}

std::string writeVerificationFile(const std::string& path, const VerificationResult& result,
                                  const std::string& calibration_path, const std::vector<std::string>& placement_names,
                                  double detection_probability) {
  return writeFileAtomically(path, verificationYaml(result, calibration_path, placement_names, detection_probability),
                             true);
}

VerificationFile parseVerificationYaml(const std::string& text_in, const std::string& source) {
  const Key root = parse(text_in, source);
  if (!root.node.IsMap()) root.fail(KeyError::kWrongType, "expected a map at the top level");
  VerificationFile v;
  v.calibration = text(child(root, "calibration"));
  v.false_alarm_rate = number(root, "false_alarm_rate", v.false_alarm_rate);
  const Key cams = child(root, "cameras");
  if (!cams.node.IsMap() || cams.node.size() == 0) cams.fail(KeyError::kWrongType, "expected a map of cameras");
  for (const auto& [name, k] : entries(cams)) {
    VerificationFileCamera c;
    c.name = name;
    const Key vk = child(k, "verdict");
    c.verdict = text(vk);
    if (c.verdict != "changed" && c.verdict != "unchanged" && c.verdict != "no_verdict")
      vk.fail(KeyError::kInvalidValue, "expected changed, unchanged or no_verdict, got '" + c.verdict + "'");
    if (c.verdict != "no_verdict") {
      c.statistic = number(child(k, "statistic"));
      c.threshold = number(child(k, "threshold"));
      c.rotation_change_arcsec = number(child(k, "rotation_change_arcsec"));
      c.rotation_change_sigma_arcsec = number(child(k, "rotation_change_sigma_arcsec"));
      c.translation_change_mm = number(child(k, "translation_change_mm"));
      c.translation_change_sigma_mm = number(child(k, "translation_change_sigma_mm"));
      c.dof = integer(k, "dof", c.dof);
      c.p_value = number(k, "p_value", 0.0);
      if (has(k, "pose_change")) {
        const Key pc = map(child(k, "pose_change"));
        const auto r = numbers(child(pc, "rotation_arcsec"), 3);
        const auto t = numbers(child(pc, "translation_mm"), 3);
        c.rotation_arcsec = Eigen::Vector3d(r[0], r[1], r[2]);
        c.translation_mm = Eigen::Vector3d(t[0], t[1], t[2]);
      }
      c.mdc_rotation_arcsec = number(k, "mdc_rotation_arcsec", 0.0);
      c.mdc_translation_mm = number(k, "mdc_translation_mm", 0.0);
      if (has(k, "intrinsics_change"))
        for (const auto& [pname, pk] : entries(child(k, "intrinsics_change"))) {
          ChangeEstimate x;
          x.name = pname;
          x.value = number(child(pk, "value"));
          x.sigma = number(child(pk, "sigma"));
          x.unit = yaml_keys::text(pk, "unit", "");
          c.intrinsics_change.push_back(x);
        }
    }
    c.num_images = integer(k, "num_images", 0);
    c.num_corners = integer(k, "num_corners", 0);
    c.rms_px = number(k, "rms_px", 0.0);
    c.note = yaml_keys::text(k, "note", "");
    v.cameras.push_back(c);
  }
  if (has(root, "warnings")) v.warnings = texts(child(root, "warnings"));
  v.created = yaml_keys::text(root, "created", "");
  return v;
}

VerificationFile readVerificationFile(const std::string& path) {
  return parseVerificationYaml(readText(path, "the verification file"), path);
}

}  // namespace turntable_calibration
