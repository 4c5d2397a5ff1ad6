#include "multicam_positioning/calibration_file.h"

#include "yaml_keys.h"

#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <fstream>
#include <sstream>

namespace multicam_positioning {

using namespace yaml_keys;

const CalibratedCamera* RigCalibration::camera(const std::string& name) const {
  for (const auto& c : cameras)
    if (c.name == name) return &c;
  return nullptr;
}

Eigen::Isometry3d RigCalibration::cameraToCamera(const std::string& from, const std::string& to) const {
  const auto* a = camera(from);
  const auto* b = camera(to);
  if (!a || !b) throw InvalidInput("calibration has no camera '" + std::string(a ? to : from) + "'");
  return a->T_platform_camera.inverse() * b->T_platform_camera;
}

RigCalibration readCalibrationString(const std::string& text_in, const std::string& source) {
  Key root;
  try {
    root = {YAML::Load(text_in), source};
  } catch (const YAML::Exception& e) {
    throw TargetFileError(source + ": not valid YAML: " + e.what());
  }
  RigCalibration c;
  if (!root.node.IsMap()) throw TargetFileError(source + ": expected a map at the top level");
  if (has(root, "turntable_frame")) c.platform_frame = text(child(root, "turntable_frame"));
  if (has(root, "method")) c.method = text(child(root, "method"));
  const Key cams = child(root, "cameras");
  if (!cams.node.IsMap() || cams.node.size() == 0) throw TargetFileError(cams.path + ": expected a map of cameras");
  for (auto it = cams.node.begin(); it != cams.node.end(); ++it) {
    const Key k{it->second, cams.path + "." + it->first.Scalar()};
    CalibratedCamera cc;
    cc.name = it->first.Scalar();
    auto& K = cc.intrinsics;
    K.width = integer(child(k, "image_width"));
    K.height = integer(child(k, "image_height"));
    const auto m = numbers(child(k, "camera_matrix"), 9);
    K.fx = m[0];
    K.cx = m[2];
    K.fy = m[4];
    K.cy = m[5];
    if (has(k, "distortion_model")) {
      const std::string model = text(child(k, "distortion_model"));
      if (model != "plumb_bob")
        throw TargetFileError(k.path + ".distortion_model: only plumb_bob is supported, got '" + model + "'");
    }
    const auto d = numbers(child(k, "distortion_coefficients"), 5);
    for (int i = 0; i < 5; ++i) K.dist[i] = d[i];
    if (!(K.fx > 0.0) || !(K.fy > 0.0) || K.width <= 0 || K.height <= 0)
      throw TargetFileError(k.path + ": image size and focal lengths must be positive");
    cc.T_platform_camera = rigidMatrix(child(k, "T_platform_camera"));
    if (has(k, "num_views")) cc.num_views = integer(child(k, "num_views"));
    c.cameras.push_back(cc);
  }
  return c;
}

RigCalibration readCalibrationFile(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw TargetFileError(path + ": cannot open the calibration file");
  std::stringstream ss;
  ss << f.rdbuf();
  return readCalibrationString(ss.str(), path);
}

std::string calibrationToYaml(const RigCalibration& c, const std::string& header_comment) {
  YAML::Emitter e;
  e.SetDoublePrecision(12);
  e << YAML::BeginMap;
  e << YAML::Key << "turntable_frame" << YAML::Value << c.platform_frame;
  if (!c.method.empty()) e << YAML::Key << "method" << YAML::Value << c.method;
  e << YAML::Key << "cameras" << YAML::Value << YAML::BeginMap;
  for (const auto& cc : c.cameras) {
    const auto& K = cc.intrinsics;
    e << YAML::Key << cc.name << YAML::Value << YAML::BeginMap;
    e << YAML::Key << "image_width" << YAML::Value << K.width;
    e << YAML::Key << "image_height" << YAML::Value << K.height;
    e << YAML::Key << "camera_matrix" << YAML::Value << YAML::Flow << YAML::BeginSeq << K.fx << 0.0 << K.cx << 0.0
      << K.fy << K.cy << 0.0 << 0.0 << 1.0 << YAML::EndSeq;
    e << YAML::Key << "distortion_model" << YAML::Value << "plumb_bob";
    e << YAML::Key << "distortion_coefficients" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (double d : K.dist) e << d;
    e << YAML::EndSeq;
    e << YAML::Key << "T_platform_camera" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int r = 0; r < 4; ++r)
      for (int q = 0; q < 4; ++q) e << cc.T_platform_camera.matrix()(r, q);
    e << YAML::EndSeq;
    if (cc.num_views > 0) {
      e << YAML::Key << "num_views" << YAML::Value << cc.num_views;
      e << YAML::Key << "rotation_spread_rad" << YAML::Value << YAML::Flow << YAML::BeginSeq
        << cc.rotation_spread_rad.x() << cc.rotation_spread_rad.y() << cc.rotation_spread_rad.z() << YAML::EndSeq;
      e << YAML::Key << "translation_spread_m" << YAML::Value << YAML::Flow << YAML::BeginSeq
        << cc.translation_spread_m.x() << cc.translation_spread_m.y() << cc.translation_spread_m.z() << YAML::EndSeq;
    }
    e << YAML::EndMap;
  }
  e << YAML::EndMap << YAML::EndMap;
  return header_comment + e.c_str() + "\n";
}

void writeCalibrationFile(const std::string& path, const RigCalibration& c, const std::string& header_comment) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    if (!f) throw TargetFileError(path + ": cannot write");
    f << calibrationToYaml(c, header_comment);
    if (!f) throw TargetFileError(path + ": write failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw TargetFileError(path + ": cannot move " + tmp + " into place");
}

}  // namespace multicam_positioning
