#include "turntable_calibration/results_io.h"

#include <turntable_calibration_core/exceptions.h>

#include <camera_calibration_parsers/parse.h>
#include <sensor_msgs/CameraInfo.h>
#include <yaml-cpp/yaml.h>

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>

namespace turntable_calibration {

ResultFileContext resultFileContext(const CalibrationConfig& config, const PreparedData& data) {
  ResultFileContext ctx;
  ctx.turntable_frame = config.turntable_frame;
  for (const auto& c : config.cameras) ctx.image_topics[c.name] = c.image_topic;
  ctx.num_observations = static_cast<int>(data.observations.size());
  return ctx;
}

std::string cameraInfoYaml(const CameraResult& c) {
  sensor_msgs::CameraInfo ci;
  const auto& K = c.intrinsics;
  ci.width = K.width;
  ci.height = K.height;
  // ROS camera_info's names and D order are the core's (camera_model.h).
  ci.distortion_model = toString(K.distortion_model);
  ci.D = K.distortionCoefficients();
  ci.K = {K.fx, 0.0, K.cx, 0.0, K.fy, K.cy, 0.0, 0.0, 1.0};
  ci.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  ci.P = {K.fx, 0.0, K.cx, 0.0, 0.0, K.fy, K.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
  // camera_calibration_parsers writes files only and picks the format from the extension: a
  // temporary name ending in .yaml, read back and removed.
  char tmpl[] = "/tmp/turntable_camera_info_XXXXXX";
  const int fd = ::mkstemp(tmpl);
  if (fd < 0) throw FileFormatError("cannot create a temporary file for the camera_info of " + c.name);
  ::close(fd);
  std::remove(tmpl);
  const std::string tmp = std::string(tmpl) + ".yaml";
  if (!camera_calibration_parsers::writeCalibration(tmp, c.name, ci)) {
    std::remove(tmp.c_str());
    throw FileFormatError("camera_calibration_parsers could not write the camera_info of " + c.name + " (" + tmp + ")");
  }
  const std::string text = readFileText(tmp);
  std::remove(tmp.c_str());
  return text;
}

std::string writeObservations(const std::string& dir, const CalibrationConfig& config, const PreparedData& data) {
  makeDirs(dir);
  const std::string path = dir + "/observations.yaml";
  writeFileAtomically(path, observationsYaml(data, config.turntable_frame), false);
  return path;
}

WrittenFiles writeResults(const std::string& dir, const CalibrationConfig& config, const PreparedData& data,
                          const CalibrationResult& R) {
  makeDirs(dir);
  WrittenFiles out;
  out.files.push_back(writeObservations(dir, config, data));
  if (!R.usable()) {
    writeFileAtomically(dir + "/calibration_failed.yaml", calibrationFailedYaml(R), true);
    std::string msg = "the calibration is not usable, so no calibration.yaml was written:";
    for (const auto& s : R.errors) msg += "\n  - " + s;
    throw CalibrationError(msg);
  }
  const ResultFileContext ctx = resultFileContext(config, data);
  // Every text first (a camera that cannot be written refuses the whole result, nothing is
  // half-replaced), then the files; the contract file last: its presence means the rest is complete.
  const std::string calibration = calibrationResultYaml(R, ctx);
  std::vector<std::pair<std::string, std::string>> files = {{"residuals.yaml", residualsYaml(data, R)},
                                                            {"camchain.yaml", camchainYaml(R, ctx.image_topics)}};
  for (const auto& c : R.cameras) {
    files.emplace_back(c.name + ".yaml", cameraInfoYaml(c));
    const double shift = c.intrinsics.k3CornerShiftPixels();
    if (shift > 0.1) {
      char buf[256];
      std::snprintf(buf, sizeof(buf),
                    "%s: Kalibr's radtan model has no k3 (%.4f); dropping it moves the image corners by %.1f px, so "
                    "camchain.yaml is only approximate there (calibration.yaml has the full model)",
                    c.name.c_str(), c.intrinsics.dist[4], shift);
      out.warnings.push_back(buf);
    }
    if (c.intrinsics.distortion_model == DistortionModel::kRationalPolynomial)
      out.warnings.push_back(c.name + ": Kalibr has no rational_polynomial model; camchain.yaml carries only its k1 k2 "
                             "p1 p2 as radtan (calibration.yaml and " + c.name + ".yaml have the full model)");
  }
  files.emplace_back("calibration.yaml", calibration);
  for (const auto& [name, content] : files) {
    const std::string path = dir + "/" + name;
    const std::string kept = writeFileAtomically(path, content, true);
    out.files.push_back(path);
    if (!kept.empty()) out.kept.push_back(kept);
  }
  return out;
}

std::string writePredicted(const std::string& dir, const std::string& text) {
  const std::string where = std::string(kPredictedTopic) + " (the sequencer's predicted.yaml)";
  YAML::Node doc;
  try {
    doc = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw FileFormatError(where + ": not YAML: " + e.what());
  }
  if (!doc.IsMap() || !doc["camera_to_camera"])
    throw FileFormatError(where + ": not a predicted.yaml (no camera_to_camera mapping key)");
  makeDirs(dir);
  const std::string path = dir + "/predicted.yaml";
  writeFileAtomically(path, text, true);
  return path;
}

PreparedData readObservations(const std::string& path) { return readObservationsFile(path); }

}  // namespace turntable_calibration
