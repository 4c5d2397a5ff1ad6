#include "turntable_calibration/results_io.h"

#include <turntable_calibration_core/exceptions.h>
#include <turntable_calibration_core/pose.h>

#include <camera_calibration_parsers/parse.h>
#include <sensor_msgs/CameraInfo.h>
#include <yaml-cpp/yaml.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>

namespace turntable_calibration {

namespace {

std::string utcStamp() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y%m%dT%H%M%SZ", std::gmtime(&t));
  return buf;
}

std::string isoTime() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

void makeDirs(const std::string& dir) {
  std::string cur;
  std::stringstream ss(dir);
  std::string part;
  if (!dir.empty() && dir[0] == '/') cur = "/";
  while (std::getline(ss, part, '/')) {
    if (part.empty()) continue;
    cur += part + "/";
    if (mkdir(cur.c_str(), 0755) != 0 && errno != EEXIST)
      throw FileFormatError("cannot create folder " + cur + ": " + std::strerror(errno));
  }
}

bool exists(const std::string& p) {
  struct stat st;
  return stat(p.c_str(), &st) == 0;
}

std::string previousName(const std::string& path, const std::string& stamp) {
  const auto slash = path.find_last_of('/');
  const auto dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return path + ".previous-" + stamp;
  return path.substr(0, dot) + ".previous-" + stamp + path.substr(dot);
}

void emitMatrix4(YAML::Emitter& e, const Eigen::Isometry3d& T) {
  e << YAML::Flow << YAML::BeginSeq;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) e << T.matrix()(r, c);
  e << YAML::EndSeq;
}

template <typename V>
void emitSeq(YAML::Emitter& e, const V& v) {
  e << YAML::Flow << YAML::BeginSeq;
  for (const auto& x : v) e << x;
  e << YAML::EndSeq;
}

void emitEstimate(YAML::Emitter& e, const ParameterEstimate& p) {
  e << YAML::Key << p.name.substr(p.name.find_last_of('.') + 1) << YAML::Value << YAML::Flow << YAML::BeginMap;
  if (p.observable) {
    e << YAML::Key << "value" << YAML::Value << p.value;
    if (std::isfinite(p.sigma)) e << YAML::Key << "sigma" << YAML::Value << p.sigma;
  } else {
    e << YAML::Key << "value" << YAML::Value << "unobservable";
  }
  if (p.fixed) e << YAML::Key << "fixed" << YAML::Value << true;
  if (!p.unit.empty()) e << YAML::Key << "unit" << YAML::Value << p.unit;
  e << YAML::EndMap;
}

std::string cameraTopic(const CalibrationConfig& config, const std::string& name) {
  const int i = config.cameraIndex(name);
  return i >= 0 ? config.cameras[i].image_topic : "/" + name + "/image_raw";
}

std::string calibrationYaml(const CalibrationConfig& config, const PreparedData& data, const CalibrationResult& R) {
  YAML::Emitter e;
  e.SetDoublePrecision(12);
  e << YAML::BeginMap;
  e << YAML::Key << "turntable_frame" << YAML::Value << config.turntable_frame;
  e << YAML::Key << "cameras" << YAML::Value << YAML::BeginMap;
  for (const auto& c : R.cameras) {
    const auto& K = c.intrinsics;
    e << YAML::Key << c.name << YAML::Value << YAML::BeginMap;
    e << YAML::Key << "image_width" << YAML::Value << K.width;
    e << YAML::Key << "image_height" << YAML::Value << K.height;
    e << YAML::Key << "camera_matrix" << YAML::Value;
    emitSeq(e, std::vector<double>{K.fx, 0.0, K.cx, 0.0, K.fy, K.cy, 0.0, 0.0, 1.0});
    e << YAML::Key << "distortion_model" << YAML::Value << "plumb_bob";
    e << YAML::Key << "distortion_coefficients" << YAML::Value;
    emitSeq(e, std::vector<double>(K.dist.begin(), K.dist.end()));
    e << YAML::Key << "T_platform_camera" << YAML::Value;
    emitMatrix4(e, c.T_platform_camera);
    // Extensions (the keys above are the contract).
    e << YAML::Key << "model" << YAML::Value << toString(c.model);
    e << YAML::Key << "image_topic" << YAML::Value << cameraTopic(config, c.name);
    e << YAML::Key << "rms_px" << YAML::Value << c.rms_px;
    e << YAML::Key << "num_images" << YAML::Value << c.num_images;
    e << YAML::Key << "num_corners" << YAML::Value << c.num_corners;
    e << YAML::Key << "intrinsics" << YAML::Value << YAML::BeginMap;
    for (const auto& p : c.intrinsic_parameters) emitEstimate(e, p);
    e << YAML::EndMap;
    e << YAML::Key << "T_platform_camera_parameters" << YAML::Value << YAML::BeginMap;
    for (const auto& p : c.pose_parameters) emitEstimate(e, p);
    e << YAML::EndMap;
    e << YAML::EndMap;
  }
  e << YAML::EndMap;
  e << YAML::Key << "camera_to_camera" << YAML::Value << YAML::BeginSeq;
  for (const auto& rp : R.camera_to_camera) {
    e << YAML::BeginMap;
    e << YAML::Key << "from" << YAML::Value << rp.from << YAML::Key << "to" << YAML::Value << rp.to;
    e << YAML::Key << "T_from_to" << YAML::Value;
    emitMatrix4(e, rp.T_from_to);
    e << YAML::Key << "rotation_sigma_rad" << YAML::Value;
    emitSeq(e, std::vector<double>{rp.rotation_sigma[0], rp.rotation_sigma[1], rp.rotation_sigma[2]});
    e << YAML::Key << "translation_sigma_m" << YAML::Value;
    emitSeq(e, std::vector<double>{rp.translation_sigma[0], rp.translation_sigma[1], rp.translation_sigma[2]});
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  e << YAML::Key << "turntable" << YAML::Value << YAML::BeginMap;
  for (const auto& p : R.turntable_parameters) emitEstimate(e, p);
  e << YAML::EndMap;
  e << YAML::Key << "boards" << YAML::Value << YAML::BeginSeq;
  for (const auto& p : R.placements) {
    e << YAML::BeginMap;
    e << YAML::Key << "name" << YAML::Value << p.name;
    if (p.camera >= 0) e << YAML::Key << "camera" << YAML::Value << R.cameras[p.camera].name;
    e << YAML::Key << "inner_corners" << YAML::Value;
    emitSeq(e, std::vector<int>{p.board.cols, p.board.rows});
    e << YAML::Key << "square_size" << YAML::Value << p.board.square_size;
    e << YAML::Key << "num_images" << YAML::Value << p.num_images;
    e << YAML::Key << "T_base_board" << YAML::Value;
    emitMatrix4(e, p.T_base_board);
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  e << YAML::Key << "rms_px" << YAML::Value << R.rms_px;
  e << YAML::Key << "sigma0_px" << YAML::Value << R.sigma0_px;
  e << YAML::Key << "num_observations" << YAML::Value << static_cast<int>(data.observations.size());
  e << YAML::Key << "num_residuals" << YAML::Value << R.num_residuals;
  e << YAML::Key << "num_parameters" << YAML::Value << R.num_parameters;
  e << YAML::Key << "rank" << YAML::Value << R.rank;
  e << YAML::Key << "num_outliers" << YAML::Value << R.num_outliers;
  e << YAML::Key << "warnings" << YAML::Value << YAML::BeginSeq;
  for (const auto& w : R.warnings) e << w;
  e << YAML::EndSeq;
  e << YAML::Key << "created" << YAML::Value << isoTime();
  e << YAML::EndMap;
  return std::string("# Turntable multi-camera calibration. T_platform_camera maps points from the camera's optical\n"
                     "# frame to the platform frame (row-major 4x4, metres). Sigmas are 1-sigma.\n") +
         e.c_str() + "\n";
}

std::string kalibrYaml(const CalibrationConfig& config, const CalibrationResult& R) {
  YAML::Emitter e;
  e.SetDoublePrecision(12);
  e << YAML::BeginMap;
  for (size_t i = 0; i < R.cameras.size(); ++i) {
    const auto& c = R.cameras[i];
    const auto& K = c.intrinsics;
    e << YAML::Key << ("cam" + std::to_string(i)) << YAML::Value << YAML::BeginMap;
    if (i > 0) {
      // T_cn_cnm1 maps points from camera n-1 into camera n.
      const Eigen::Isometry3d T = c.T_platform_camera.inverse() * R.cameras[i - 1].T_platform_camera;
      e << YAML::Key << "T_cn_cnm1" << YAML::Value << YAML::BeginSeq;
      for (int r = 0; r < 4; ++r) {
        e << YAML::Flow << YAML::BeginSeq;
        for (int q = 0; q < 4; ++q) e << T.matrix()(r, q);
        e << YAML::EndSeq;
      }
      e << YAML::EndSeq;
    }
    e << YAML::Key << "camera_model" << YAML::Value << "pinhole";
    e << YAML::Key << "intrinsics" << YAML::Value;
    emitSeq(e, std::vector<double>{K.fx, K.fy, K.cx, K.cy});
    e << YAML::Key << "distortion_model" << YAML::Value << "radtan";
    e << YAML::Key << "distortion_coeffs" << YAML::Value;
    emitSeq(e, std::vector<double>{K.dist[0], K.dist[1], K.dist[2], K.dist[3]});
    e << YAML::Key << "resolution" << YAML::Value;
    emitSeq(e, std::vector<int>{K.width, K.height});
    e << YAML::Key << "rostopic" << YAML::Value << cameraTopic(config, c.name);
    e << YAML::Key << "camera_name" << YAML::Value << c.name;
    e << YAML::EndMap;
  }
  e << YAML::EndMap;
  return std::string("# Kalibr camchain (pinhole-radtan). radtan has no k3: see calibration.yaml for the full model.\n") +
         e.c_str() + "\n";
}

std::string observationsYaml(const CalibrationConfig& config, const PreparedData& data) {
  YAML::Emitter e;
  e.SetDoublePrecision(10);
  e << YAML::BeginMap;
  e << YAML::Key << "format" << YAML::Value << 1;
  e << YAML::Key << "turntable_frame" << YAML::Value << config.turntable_frame;
  e << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (size_t c = 0; c < data.cameras.size(); ++c) {
    const auto& s = data.cameras[c];
    const auto& K = s.initial;
    e << YAML::BeginMap;
    e << YAML::Key << "name" << YAML::Value << s.name;
    e << YAML::Key << "model" << YAML::Value << toString(s.model);
    e << YAML::Key << "image_width" << YAML::Value << K.width;
    e << YAML::Key << "image_height" << YAML::Value << K.height;
    e << YAML::Key << "initial_camera_matrix" << YAML::Value;
    emitSeq(e, std::vector<double>{K.fx, 0.0, K.cx, 0.0, K.fy, K.cy, 0.0, 0.0, 1.0});
    e << YAML::Key << "initial_distortion" << YAML::Value;
    emitSeq(e, std::vector<double>(K.dist.begin(), K.dist.end()));
    e << YAML::Key << "fixed" << YAML::Value;
    emitSeq(e, s.fixed);
    if (c < data.intrinsics_source.size()) e << YAML::Key << "initial_source" << YAML::Value << data.intrinsics_source[c];
    if (c < data.stats.size()) {
      const auto& st = data.stats[c];
      e << YAML::Key << "stats" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "images" << YAML::Value
        << st.images << YAML::Key << "detected" << YAML::Value << st.detected << YAML::Key << "no_board" << YAML::Value
        << st.no_board << YAML::Key << "rejected_moving" << YAML::Value << st.rejected_moving << YAML::Key
        << "unpaired" << YAML::Value << st.unpaired << YAML::Key << "used" << YAML::Value << st.used << YAML::EndMap;
    }
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  e << YAML::Key << "placements" << YAML::Value << YAML::BeginSeq;
  for (const auto& p : data.placements) {
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << p.name << YAML::Key << "inner_corners"
      << YAML::Value << YAML::Flow << YAML::BeginSeq << p.board.cols << p.board.rows << YAML::EndSeq << YAML::Key
      << "square_size" << YAML::Value << p.board.square_size << YAML::EndMap;
  }
  e << YAML::EndSeq;
  e << YAML::Key << "observations" << YAML::Value << YAML::BeginSeq;
  for (const auto& o : data.observations) {
    e << YAML::BeginMap;
    e << YAML::Key << "image" << YAML::Value << o.image_id;
    e << YAML::Key << "camera" << YAML::Value << data.cameras[o.camera].name;
    e << YAML::Key << "placement" << YAML::Value << data.placements[o.placement].name;
    e << YAML::Key << "stamp" << YAML::Value << YAML::DoublePrecision(16) << o.stamp;
    e << YAML::Key << "outer" << YAML::Value << o.outer;
    e << YAML::Key << "inner" << YAML::Value << o.inner;
    e << YAML::Key << "ids" << YAML::Value;
    emitSeq(e, o.corner_ids);
    e << YAML::Key << "corners" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const auto& p : o.corners) e << p.x() << p.y();
    e << YAML::EndSeq;
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  e << YAML::Key << "rejected" << YAML::Value << YAML::BeginSeq;
  for (const auto& r : data.rejections)
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "camera" << YAML::Value << r.camera << YAML::Key << "stamp"
      << YAML::Value << YAML::DoublePrecision(16) << r.stamp << YAML::Key << "reason" << YAML::Value << r.reason << YAML::EndMap;
  e << YAML::EndSeq;
  e << YAML::EndMap;
  return std::string("# Detections paired with the settled turntable angles (radians); corners as flat [u0, v0, u1, v1, ...]\n") +
         e.c_str() + "\n";
}

std::string residualsYaml(const PreparedData& data, const CalibrationResult& R) {
  YAML::Emitter e;
  e.SetDoublePrecision(6);
  e << YAML::BeginMap;
  e << YAML::Key << "images" << YAML::Value << YAML::BeginSeq;
  for (const auto& ir : R.images) {
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "image" << YAML::Value << ir.image_id << YAML::Key << "camera"
      << YAML::Value << data.cameras[ir.camera].name << YAML::Key << "placement" << YAML::Value
      << data.placements[ir.placement].name << YAML::Key << "stamp" << YAML::Value << YAML::DoublePrecision(16) << ir.stamp << YAML::Key << "outer"
      << YAML::Value << ir.outer << YAML::Key << "inner" << YAML::Value << ir.inner << YAML::Key << "rms_px"
      << YAML::Value << ir.rms_px << YAML::Key << "max_px" << YAML::Value << ir.max_px << YAML::Key << "outlier"
      << YAML::Value << ir.outlier << YAML::EndMap;
  }
  e << YAML::EndSeq;
  e << YAML::Key << "corners" << YAML::Value << YAML::BeginSeq;
  for (const auto& c : R.corners) {
    e << YAML::Flow << YAML::BeginSeq << c.observation << c.corner_id << c.observed.x() << c.observed.y()
      << c.residual.x() << c.residual.y() << (c.outlier ? 1 : 0) << YAML::EndSeq;
  }
  e << YAML::EndSeq;
  e << YAML::EndMap;
  return std::string("# Residuals (projected - observed, px). corners: [observation, corner_id, u, v, du, dv, outlier]\n") +
         e.c_str() + "\n";
}

}  // namespace

double k3CornerShiftPixels(const CameraIntrinsics& K) {
  // Radial term k3·r⁶ at the farthest image corner, in pixels (normalised radius from unproject).
  double worst = 0.0;
  const double us[2] = {0.0, K.width - 1.0}, vs[2] = {0.0, K.height - 1.0};
  for (double u : us)
    for (double v : vs) {
      const Eigen::Vector3d ray = K.unproject(Eigen::Vector2d(u, v));
      const double r2 = ray.x() * ray.x() + ray.y() * ray.y();
      worst = std::max(worst, std::abs(K.dist[4]) * r2 * r2 * r2 * std::sqrt(r2) * std::max(K.fx, K.fy));
    }
  return worst;
}

std::string writeFileAtomically(const std::string& path, const std::string& content, bool keep_previous) {
  const std::string tmp = path + ".tmp-" + std::to_string(getpid());
  {
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) throw FileFormatError("cannot write " + tmp + ": " + std::strerror(errno));
    size_t off = 0;
    while (off < content.size()) {
      const ssize_t n = ::write(fd, content.data() + off, content.size() - off);
      if (n < 0) {
        const int err = errno;
        ::close(fd);
        std::remove(tmp.c_str());
        throw FileFormatError("cannot write " + tmp + ": " + std::strerror(err) + "; " + path + " is unchanged");
      }
      off += static_cast<size_t>(n);
    }
    if (::fsync(fd) != 0 || ::close(fd) != 0) {
      const int err = errno;
      std::remove(tmp.c_str());
      throw FileFormatError("cannot write " + tmp + ": " + std::strerror(err) + "; " + path + " is unchanged");
    }
  }
  // Keep the previous file under a second name first (a hard link; a copy where the file system
  // has none), then rename the new one over it: at every instant `path` exists and is complete
  // (renaming the previous away first would leave a moment without it).
  std::string kept;
  if (keep_previous && exists(path)) {
    kept = previousName(path, utcStamp());
    for (int i = 1; exists(kept); ++i) kept = previousName(path, utcStamp() + "-" + std::to_string(i));
    if (::link(path.c_str(), kept.c_str()) != 0) {
      std::ifstream in(path, std::ios::binary);
      std::stringstream previous;
      previous << in.rdbuf();
      if (!in.good() && !in.eof()) {
        std::remove(tmp.c_str());
        throw FileFormatError("cannot keep the previous " + path + ": cannot read it");
      }
      writeFileAtomically(kept, previous.str(), false);
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw FileFormatError("cannot move " + tmp + " to " + path + ": " + std::strerror(err));
  }
  return kept;
}

std::string writeObservations(const std::string& dir, const CalibrationConfig& config, const PreparedData& data) {
  makeDirs(dir);
  const std::string path = dir + "/observations.yaml";
  writeFileAtomically(path, observationsYaml(config, data), false);
  return path;
}

WrittenFiles writeResults(const std::string& dir, const CalibrationConfig& config, const PreparedData& data,
                          const CalibrationResult& R) {
  makeDirs(dir);
  WrittenFiles out;
  out.files.push_back(writeObservations(dir, config, data));
  if (!R.usable()) {
    YAML::Emitter e;
    e << YAML::BeginMap << YAML::Key << "usable" << YAML::Value << false << YAML::Key << "errors" << YAML::Value
      << YAML::BeginSeq;
    for (const auto& s : R.errors) e << s;
    e << YAML::EndSeq << YAML::Key << "warnings" << YAML::Value << YAML::BeginSeq;
    for (const auto& s : R.warnings) e << s;
    e << YAML::EndSeq << YAML::Key << "created" << YAML::Value << isoTime() << YAML::EndMap;
    writeFileAtomically(dir + "/calibration_failed.yaml", std::string(e.c_str()) + "\n", true);
    std::string msg = "the calibration is not usable, so no calibration.yaml was written:";
    for (const auto& s : R.errors) msg += "\n  - " + s;
    throw CalibrationError(msg);
  }
  auto put = [&](const std::string& name, const std::string& content) {
    const std::string path = dir + "/" + name;
    const std::string kept = writeFileAtomically(path, content, true);
    out.files.push_back(path);
    if (!kept.empty()) out.kept.push_back(kept);
  };
  put("residuals.yaml", residualsYaml(data, R));
  put("camchain.yaml", kalibrYaml(config, R));
  for (const auto& c : R.cameras) {
    sensor_msgs::CameraInfo ci;
    const auto& K = c.intrinsics;
    ci.width = K.width;
    ci.height = K.height;
    ci.distortion_model = "plumb_bob";
    ci.D.assign(K.dist.begin(), K.dist.end());
    ci.K = {K.fx, 0.0, K.cx, 0.0, K.fy, K.cy, 0.0, 0.0, 1.0};
    ci.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    ci.P = {K.fx, 0.0, K.cx, 0.0, 0.0, K.fy, K.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
    const std::string path = dir + "/" + c.name + ".yaml";
    // camera_calibration_parsers picks the format from the extension: the temporary name ends in .yaml.
    const std::string tmp = dir + "/." + c.name + ".tmp-cp-" + std::to_string(getpid()) + ".yaml";
    if (!camera_calibration_parsers::writeCalibration(tmp, c.name, ci))
      throw FileFormatError("camera_calibration_parsers could not write " + tmp);
    std::ifstream f(tmp);
    std::stringstream ss;
    ss << f.rdbuf();
    std::remove(tmp.c_str());
    put(c.name + ".yaml", ss.str());
    const double shift = k3CornerShiftPixels(K);
    if (shift > 0.1) {
      char buf[256];
      std::snprintf(buf, sizeof(buf),
                    "%s: Kalibr's radtan model has no k3 (%.4f); dropping it moves the image corners by %.1f px, so "
                    "camchain.yaml is only approximate there (calibration.yaml has the full model)",
                    c.name.c_str(), K.dist[4], shift);
      out.warnings.push_back(buf);
    }
  }
  // The contract file last: its presence means the rest is complete.
  put("calibration.yaml", calibrationYaml(config, data, R));
  return out;
}

PreparedData readObservations(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw FileFormatError(path + ": cannot be read as YAML: " + e.what());
  }
  PreparedData P;
  try {
    if (!root["format"] || root["format"].as<int>() != 1) throw FileFormatError(path + ": format: expected 1");
    std::map<std::string, int> cam_index, placement_index;
    for (const auto& c : root["cameras"]) {
      CameraSetup s;
      s.name = c["name"].as<std::string>();
      s.model = cameraModelKindFromString(c["model"].as<std::string>());
      s.initial.width = c["image_width"].as<int>();
      s.initial.height = c["image_height"].as<int>();
      const auto K = c["initial_camera_matrix"].as<std::vector<double>>();
      const auto D = c["initial_distortion"].as<std::vector<double>>();
      if (K.size() != 9 || D.size() != 5) throw FileFormatError(path + ": camera " + s.name + ": bad intrinsics");
      s.initial.fx = K[0]; s.initial.cx = K[2]; s.initial.fy = K[4]; s.initial.cy = K[5];
      for (int i = 0; i < 5; ++i) s.initial.dist[i] = D[i];
      if (c["fixed"]) s.fixed = c["fixed"].as<std::vector<std::string>>();
      cam_index[s.name] = static_cast<int>(P.cameras.size());
      P.cameras.push_back(s);
      P.intrinsics_source.push_back(c["initial_source"] ? c["initial_source"].as<std::string>() : "observations file");
      P.stats.emplace_back();
    }
    for (const auto& p : root["placements"]) {
      PlacementSetup ps;
      ps.name = p["name"].as<std::string>();
      const auto ic = p["inner_corners"].as<std::vector<int>>();
      if (ic.size() != 2) throw FileFormatError(path + ": placement " + ps.name + ": inner_corners");
      ps.board.cols = ic[0];
      ps.board.rows = ic[1];
      ps.board.square_size = p["square_size"].as<double>();
      placement_index[ps.name] = static_cast<int>(P.placements.size());
      P.placements.push_back(ps);
    }
    int k = 0;
    for (const auto& o : root["observations"]) {
      Observation ob;
      ob.image_id = o["image"].as<std::string>();
      const std::string cam = o["camera"].as<std::string>(), pl = o["placement"].as<std::string>();
      if (!cam_index.count(cam)) throw FileFormatError(path + ": observations[" + std::to_string(k) + "]: unknown camera " + cam);
      if (!placement_index.count(pl)) throw FileFormatError(path + ": observations[" + std::to_string(k) + "]: unknown placement " + pl);
      ob.camera = cam_index[cam];
      ob.placement = placement_index[pl];
      ob.stamp = o["stamp"].as<double>();
      ob.outer = o["outer"].as<double>();
      ob.inner = o["inner"].as<double>();
      ob.corner_ids = o["ids"].as<std::vector<int>>();
      const auto flat = o["corners"].as<std::vector<double>>();
      if (flat.size() != 2 * ob.corner_ids.size())
        throw FileFormatError(path + ": observations[" + std::to_string(k) + "]: corners and ids differ in length");
      for (size_t i = 0; i < ob.corner_ids.size(); ++i) ob.corners.emplace_back(flat[2 * i], flat[2 * i + 1]);
      ++P.stats[ob.camera].used;
      P.observations.push_back(ob);
      ++k;
    }
  } catch (const YAML::Exception& e) {
    throw FileFormatError(path + ": malformed observations file: " + e.what());
  }
  return P;
}

}  // namespace turntable_calibration
