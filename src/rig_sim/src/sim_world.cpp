#include "rig_sim/sim_world.h"

#include "turntable_calibration_core/pose.h"
#include "turntable_calibration_core/visibility.h"

#include <turntable_calibration_core/board_yaml.h>
#include <turntable_calibration_core/yaml_keys.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

namespace rig_sim {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kArcsec = kDeg / 3600.0;

// A YAML node with its key path: the core's key-path validator (yaml_keys.h), raising the sim
// world's typed errors (MissingKeyError, WrongTypeError, InvalidValueError) with the key path.
namespace yk = turntable_calibration::yaml_keys;
using yk::Key;
using yk::child;
using yk::element;
using yk::describe;
using yk::has;

[[noreturn]] void raiseSimWorld(yk::KeyError kind, const std::string& path, const std::string& what) {
  switch (kind) {
    case yk::KeyError::kMissing: throw MissingKeyError(path, what);
    case yk::KeyError::kInvalidValue: throw InvalidValueError(path, what);
    default: throw WrongTypeError(path, what);
  }
}

double asDouble(const Key& k) { return yk::number(k); }

long long asInteger(const Key& k) {
  if (!k.node.IsScalar())
    throw WrongTypeError(k.path, "expected an integer, got " + describe(k.node));
  try {
    return k.node.as<long long>();
  } catch (const YAML::Exception&) {
    throw WrongTypeError(k.path, "expected an integer, got " + describe(k.node));
  }
}

std::string asString(const Key& k) { return yk::text(k); }

Key asList(const Key& k, std::size_t expected_size) {
  if (!k.node.IsSequence())
    throw WrongTypeError(k.path, "expected a list of " + std::to_string(expected_size) +
                                     " values, got " + describe(k.node));
  if (k.node.size() != expected_size)
    throw WrongTypeError(k.path, "expected a list of " + std::to_string(expected_size) +
                                     " values, got " + std::to_string(k.node.size()));
  return k;
}

double number(const Key& parent, const std::string& name) { return asDouble(child(parent, name)); }

double numberInRange(const Key& parent, const std::string& name, double lo, double hi,
                     const std::string& range_text) {
  const Key k = child(parent, name);
  const double v = asDouble(k);
  if (!(v >= lo && v <= hi)) {
    std::ostringstream s;
    s << v << " is out of range: must be " << range_text;
    throw InvalidValueError(k.path, s.str());
  }
  return v;
}

double positive(const Key& parent, const std::string& name) {
  const Key k = child(parent, name);
  const double v = asDouble(k);
  if (!(v > 0.0)) {
    std::ostringstream s;
    s << "must be positive, got " << v;
    throw InvalidValueError(k.path, s.str());
  }
  return v;
}

Eigen::Isometry3d pose(const Key& parent, const std::string& name) {
  const Key k = child(parent, name);
  const Key t = asList(child(k, "translation"), 3);
  const Key r = asList(child(k, "rpy_deg"), 3);
  const Eigen::Vector3d translation(asDouble(element(t, 0)), asDouble(element(t, 1)), asDouble(element(t, 2)));
  // rpy_deg = [roll, pitch, yaw]: R = Rz(yaw) · Ry(pitch) · Rx(roll), the core's poseFromRpy.
  return turntable_calibration::poseFromRpy(translation, asDouble(element(r, 0)) * kDeg,
                                            asDouble(element(r, 1)) * kDeg, asDouble(element(r, 2)) * kDeg);
}

TurntableTruth parseTurntable(const Key& root) {
  const Key k = child(root, "turntable");
  TurntableTruth t;
  t.error_model.non_orthogonality = number(k, "non_orthogonality_arcsec") * kArcsec;
  t.error_model.axis_offset = number(k, "axis_offset_mm") * 1e-3;
  t.error_model.outer_scale = number(k, "outer_scale");
  t.error_model.inner_scale = number(k, "inner_scale");
  t.encoder_noise = numberInRange(k, "encoder_noise_arcsec", 0.0, 3600.0, "in [0, 3600]") * kArcsec;
  return t;
}

// The folder of the sim world file being read (a Kalibr target file is relative to it).
thread_local std::string g_base_dir;

bool validPlacementName(const std::string& n) {
  if (n.empty() || !std::isalpha(static_cast<unsigned char>(n[0]))) return false;
  for (char c : n)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  return true;
}

// One board map: inner_corners, square_size, margin (optional when `margin_default` >= 0),
// T_base_board.
BoardSpec parseBoardBody(const Key& k, double margin_default) {
  BoardSpec b;
  if (turntable_calibration::hasExtendedBoardKeys(k)) {
    // A ChArUco board, an AprilGrid or a Kalibr target: the core's board reader (board_yaml.h).
    static_cast<turntable_calibration::BoardSpec&>(b) = turntable_calibration::readBoard(k, g_base_dir);
  } else {
  const Key ic = asList(child(k, "inner_corners"), 2);
  for (int i = 0; i < 2; ++i) {
    const Key e = element(ic, i);
    const long long n = asInteger(e);
    if (n < 2 || n > 100) throw InvalidValueError(e.path, "inner corner count must be in [2, 100]");
    (i == 0 ? b.cols : b.rows) = static_cast<int>(n);
  }
  b.square_size = positive(k, "square_size");
  }
  const YAML::Node m = k.node["margin"];
  b.margin = (margin_default >= 0.0 && (!m.IsDefined() || m.IsNull()))
                 ? margin_default
                 : numberInRange(k, "margin", 0.0, 10.0, "in [0, 10] m");
  b.T_base_board = pose(k, "T_base_board");
  return b;
}


// `board:` (the single board of the original format, placement "board0" unless it has a name)
// and/or `placements:` (a list of named boards); `placements_up:` names those standing at the
// start (default: the first placement).
void parsePlacements(const Key& root, std::vector<BoardPlacement>* out, std::vector<int>* up) {
  std::set<std::string> names;
  auto add = [&](BoardPlacement p, const std::string& key) {
    if (!validPlacementName(p.name))
      throw InvalidValueError(key, "placement name '" + p.name +
                                       "' must start with a letter and hold only letters, digits and '_'");
    if (!names.insert(p.name).second) throw InvalidValueError(key, "duplicate placement name '" + p.name + "'");
    out->push_back(std::move(p));
  };
  const bool has_list = has(root, "placements");
  if (has(root, "board") || !has_list) {
    const Key k = child(root, "board");
    BoardPlacement p;
    p.name = has(k, "name") ? asString(child(k, "name")) : "board0";
    p.board = parseBoardBody(k, -1.0);
    add(std::move(p), k.path + ".name");
  }
  if (has_list) {
    const Key list = child(root, "placements");
    if (!list.node.IsSequence() || list.node.size() == 0)
      throw WrongTypeError(list.path, "expected a non-empty list of board placements");
    for (std::size_t i = 0; i < list.node.size(); ++i) {
      const Key k = element(list, i);
      BoardPlacement p;
      p.name = asString(child(k, "name"));
      p.board = parseBoardBody(k, 0.03);
      add(std::move(p), k.path + ".name");
    }
  }
  up->clear();
  if (has(root, "placements_up")) {
    const Key u = child(root, "placements_up");
    if (!u.node.IsSequence() || u.node.size() == 0)
      throw WrongTypeError(u.path, "expected a non-empty list of placement names");
    for (std::size_t i = 0; i < u.node.size(); ++i) {
      const Key e = element(u, i);
      const std::string n = asString(e);
      int idx = -1;
      for (std::size_t j = 0; j < out->size(); ++j)
        if ((*out)[j].name == n) idx = static_cast<int>(j);
      if (idx < 0) throw InvalidValueError(e.path, "no placement named '" + n + "'");
      if (std::find(up->begin(), up->end(), idx) == up->end()) up->push_back(idx);
    }
  } else {
    up->push_back(0);
  }
}

ImageModel parseImageModel(const Key& cam) {
  const Key k = child(cam, "image");
  ImageModel m;
  m.noise_sigma = numberInRange(k, "noise_sigma", 0.0, 100.0, "in [0, 100] DN");
  m.blur_sigma = numberInRange(k, "blur_sigma", 0.0, 20.0, "in [0, 20] px");
  m.vignetting = numberInRange(k, "vignetting", 0.0, 0.95, "in [0, 0.95]");
  m.black_level = numberInRange(k, "black_level", 0.0, 255.0, "in [0, 255] DN");
  m.white_level = numberInRange(k, "white_level", 0.0, 255.0, "in [0, 255] DN");
  if (!(m.white_level > m.black_level))
    throw InvalidValueError(k.path + ".white_level", "must be greater than black_level");
  m.background_level = numberInRange(k, "background_level", 0.0, 1.0, "in [0, 1]");
  const Key ss = child(k, "supersampling");
  const long long s = asInteger(ss);
  if (s < 1 || s > 32) throw InvalidValueError(ss.path, "must be an integer in [1, 32]");
  m.supersampling = static_cast<int>(s);
  if (has(k, "exposure_s")) m.exposure_s = numberInRange(k, "exposure_s", 0.0, 1.0, "in [0, 1] s");
  if (has(k, "rolling_shutter_line_delay_us"))
    m.rolling_shutter_line_delay_us =
        numberInRange(k, "rolling_shutter_line_delay_us", 0.0, 1000.0, "in [0, 1000] µs per row");
  return m;
}

bool validCameraName(const std::string& n) {
  if (n.empty()) return false;
  for (char c : n)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  return std::isalpha(static_cast<unsigned char>(n[0]));
}

// Exp(rotation, shift): the rotation vector (rad), then the shift (m), as the core's Pose6.
Eigen::Isometry3d smallChange(const Eigen::Vector3d& rotation, const Eigen::Vector3d& shift) {
  const turntable_calibration::Pose6 p{rotation.x(), rotation.y(), rotation.z(), shift.x(), shift.y(), shift.z()};
  return turntable_calibration::fromPose6(p);
}

// T_P_C · Exp(rotation, shift) (about / along the camera's own axes), focal lengths + df.
void applyCameraChange(CameraSpec* c, const Eigen::Vector3d& rotation, const Eigen::Vector3d& shift, double df) {
  c->T_platform_camera = c->T_platform_camera * smallChange(rotation, shift);
  c->intrinsics.fx += df;
  c->intrinsics.fy += df;
}

CameraSpec parseCamera(const Key& k) {
  CameraSpec c;
  const Key name = child(k, "name");
  c.name = asString(name);
  if (!validCameraName(c.name))
    throw InvalidValueError(name.path, "camera name '" + c.name +
                                           "' must start with a letter and hold only letters, "
                                           "digits and '_' (it becomes a ROS namespace)");
  auto& in = c.intrinsics;
  for (const char* dim : {"width", "height"}) {
    const Key d = child(k, dim);
    const long long v = asInteger(d);
    if (v < 16 || v > 20000) throw InvalidValueError(d.path, "image size must be in [16, 20000] px");
    (std::string(dim) == "width" ? in.width : in.height) = static_cast<int>(v);
  }
  in.fx = positive(k, "fx");
  in.fy = positive(k, "fy");
  in.cx = numberInRange(k, "cx", 0.0, in.width - 1.0, "inside the image, [0, width-1]");
  in.cy = numberInRange(k, "cy", 0.0, in.height - 1.0, "inside the image, [0, height-1]");
  // The lens model (ROS camera_info's names; plumb_bob when absent) and its coefficients.
  using turntable_calibration::DistortionModel;
  DistortionModel lens = DistortionModel::kPlumbBob;
  if (has(k, "distortion_model")) {
    const Key dm = child(k, "distortion_model");
    try {
      lens = turntable_calibration::distortionModelFromString(asString(dm));
    } catch (const turntable_calibration::CalibrationError& e) {
      throw InvalidValueError(dm.path, e.what());
    }
  }
  const int nd = turntable_calibration::numDistortionCoefficients(lens);
  const Key dist = asList(child(k, "distortion"), nd);
  std::vector<double> d;
  for (int i = 0; i < nd; ++i) d.push_back(asDouble(element(dist, i)));
  in.setDistortion(lens, d);
  if (!in.isDistortionMonotonicInImage()) {
    std::ostringstream s;
    s << "the " << turntable_calibration::toString(lens) << " radial distortion [";
    for (int i = 0; i < nd; ++i) s << (i ? ", " : "") << d[i];
    s << "] folds back " << in.foldBackRadiusPixels()
      << " px from the principal point, inside the image (corners at "
      << std::hypot(std::max(in.cx, in.width - in.cx), std::max(in.cy, in.height - in.cy))
      << " px); a real lens cannot do that";
    throw NonMonotonicDistortionError(dist.path, s.str());
  }
  c.T_platform_camera = pose(k, "T_platform_camera");
  c.image = parseImageModel(k);
  // Optional: the camera knocked or refocused since the calibration (SimWorld::changeCamera):
  // change: {rotation_arcsec: [x, y, z], translation_mm: [x, y, z], focal_px: d}, about and along
  // the camera's own axes; every part optional.
  if (yk::has(k, "change")) {
    const Key ch = child(k, "change");
    yk::onlyKeys(ch, {"rotation_arcsec", "translation_mm", "focal_px"});
    Eigen::Vector3d r = Eigen::Vector3d::Zero(), t = Eigen::Vector3d::Zero();
    if (yk::has(ch, "rotation_arcsec")) {
      const Key l = asList(child(ch, "rotation_arcsec"), 3);
      for (int i = 0; i < 3; ++i) r[i] = asDouble(element(l, i)) * M_PI / (180.0 * 3600.0);
    }
    if (yk::has(ch, "translation_mm")) {
      const Key l = asList(child(ch, "translation_mm"), 3);
      for (int i = 0; i < 3; ++i) t[i] = asDouble(element(l, i)) * 1e-3;
    }
    applyCameraChange(&c, r, t, yk::has(ch, "focal_px") ? asDouble(child(ch, "focal_px")) : 0.0);
  }
  return c;
}

// Prefixes the key of any error with the source (file name).
template <typename F>
auto withSource(const std::string& source, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const NonMonotonicDistortionError& e) {
    throw NonMonotonicDistortionError(source + ": " + e.key(), e.detail());
  } catch (const InvalidValueError& e) {
    throw InvalidValueError(source + ": " + e.key(), e.detail());
  } catch (const MissingKeyError& e) {
    throw MissingKeyError(source + ": " + e.key(), e.detail());
  } catch (const WrongTypeError& e) {
    throw WrongTypeError(source + ": " + e.key(), e.detail());
  } catch (const UnknownPlacementError& e) {
    throw UnknownPlacementError(source + ": " + e.key(), e.detail());
  }
}

}  // namespace

std::vector<Eigen::Vector3d> BoardSpec::corners() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(numCorners());
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) out.push_back(corner(r, c));
  return out;
}

SimWorld SimWorld::loadFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw SimWorldFileError(path, "cannot open the sim world file");
  std::stringstream buf;
  buf << in.rdbuf();
  return loadString(buf.str(), path);
}

SimWorld SimWorld::loadString(const std::string& yaml_text, const std::string& source) {
  YAML::Node root_node;
  try {
    root_node = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw SimWorldFileError(source, std::string("not valid YAML: ") + e.what());
  }
  {
    const auto slash = source.find_last_of('/');
    g_base_dir = slash == std::string::npos ? std::string(".") : source.substr(0, slash);
  }
  return withSource(source, [&]() {
    const Key root = yk::root(root_node, "", &raiseSimWorld);
    if (!root_node.IsMap()) throw WrongTypeError("(top level)", "expected a map of sections");
    SimWorld w;
    const Key seed = child(root, "seed");
    const long long s = asInteger(seed);
    if (s < 0) throw InvalidValueError(seed.path, "must be a non-negative integer");
    w.seed_ = static_cast<std::uint64_t>(s);
    w.turntable_ = parseTurntable(root);
    parsePlacements(root, &w.placements_, &w.up_);
    const Key cams = child(root, "cameras");
    if (!cams.node.IsSequence() || cams.node.size() == 0)
      throw WrongTypeError(cams.path, "expected a non-empty list of cameras");
    std::set<std::string> names;
    for (std::size_t i = 0; i < cams.node.size(); ++i) {
      const Key ck = element(cams, i);
      CameraSpec c = parseCamera(ck);
      if (!names.insert(c.name).second)
        throw InvalidValueError(ck.path + ".name", "duplicate camera name '" + c.name + "'");
      w.cameras_.push_back(std::move(c));
    }
    return w;
  });
}

int SimWorld::cameraIndex(const std::string& name) const {
  for (std::size_t i = 0; i < cameras_.size(); ++i)
    if (cameras_[i].name == name) return static_cast<int>(i);
  return -1;
}

const CameraSpec& SimWorld::camera(const std::string& name) const {
  const int i = cameraIndex(name);
  if (i >= 0) return cameras_[i];
  std::string known;
  for (const auto& c : cameras_) known += (known.empty() ? "" : ", ") + c.name;
  throw UnknownCameraError("cameras", "no camera named '" + name + "' (the sim world has: " + known + ")");
}

void SimWorld::changeCamera(const std::string& name, const Eigen::Vector3d& rotation, const Eigen::Vector3d& shift,
                            double focal_change_px) {
  camera(name);  // throws UnknownCameraError naming the known cameras
  applyCameraChange(&cameras_[cameraIndex(name)], rotation, shift, focal_change_px);
}

void SimWorld::moveBoard(const std::string& placement, const Eigen::Vector3d& rotation, const Eigen::Vector3d& shift) {
  const int i = placementIndex(placement);
  if (i < 0) {
    std::string known;
    for (const auto& p : placements_) known += (known.empty() ? "" : ", ") + p.name;
    throw UnknownPlacementError("placements", "no board placement named '" + placement + "' (the sim world has: " +
                                                  known + ")");
  }
  auto& T = placements_[i].board.T_base_board;
  T = T * smallChange(rotation, shift);
}

void SimWorld::scaleEncoderReading(int axis, double reading_scale) {
  if ((axis != 0 && axis != 1) || !std::isfinite(reading_scale) || !(reading_scale > -1.0))
    throw InvalidValueError("turntable", "an encoder reading scale needs axis 0 (outer) or 1 (inner) and a factor "
                                         "1 + scale > 0");
  double& s = axis == 0 ? turntable_.error_model.outer_scale : turntable_.error_model.inner_scale;
  s = (1.0 + s) / (1.0 + reading_scale) - 1.0;
}

Eigen::Isometry3d SimWorld::T_base_platform(double outer, double inner) const {
  return turntable_calibration::platformPose(outer, inner, turntable_.error_model);
}

Eigen::Isometry3d SimWorld::T_base_camera(const CameraSpec& camera, double outer,
                                          double inner) const {
  return T_base_platform(outer, inner) * camera.T_platform_camera;
}

int SimWorld::placementIndex(const std::string& name) const {
  for (std::size_t i = 0; i < placements_.size(); ++i)
    if (placements_[i].name == name) return static_cast<int>(i);
  return -1;
}

std::string SimWorld::upPlacementNames() const {
  std::string s;
  for (int i : up_) s += (s.empty() ? "" : ",") + placements_[i].name;
  return s;
}

void SimWorld::setUpPlacements(const std::vector<std::string>& names) {
  std::string known;
  for (const auto& p : placements_) known += (known.empty() ? "" : ", ") + p.name;
  if (names.empty())
    throw UnknownPlacementError("placements", "at least one placement must be up (the sim world has: " + known + ")");
  std::vector<int> up;
  for (const auto& n : names) {
    const int i = placementIndex(n);
    if (i < 0)
      throw UnknownPlacementError("placements", "no board placement named '" + n + "' (the sim world has: " + known + ")");
    if (std::find(up.begin(), up.end(), i) == up.end()) up.push_back(i);
  }
  up_ = up;
}

Eigen::Isometry3d SimWorld::T_camera_board(const CameraSpec& camera, double outer,
                                           double inner) const {
  return T_camera_board(camera, outer, inner, up_.front());
}

Eigen::Isometry3d SimWorld::T_camera_board(const CameraSpec& camera, double outer, double inner,
                                           int placement) const {
  return T_base_camera(camera, outer, inner).inverse() * placements_.at(placement).board.T_base_board;
}

std::vector<CornerProjection> SimWorld::projectCorners(const CameraSpec& camera, double outer,
                                                       double inner) const {
  return projectCorners(camera, outer, inner, up_.front());
}

std::vector<CornerProjection> SimWorld::projectCorners(const CameraSpec& camera, double outer,
                                                       double inner, int placement) const {
  const BoardSpec& board = placements_.at(placement).board;
  const Eigen::Isometry3d T_C_W = T_camera_board(camera, outer, inner, placement);
  const auto& in = camera.intrinsics;
  const double fold_radius = in.monotonicRadius();
  std::vector<CornerProjection> out;
  out.reserve(board.numCorners());
  for (int r = 0; r < board.rows; ++r) {
    for (int c = 0; c < board.cols; ++c) {
      CornerProjection p;
      p.row = r;
      p.col = c;
      const Eigen::Vector3d X = T_C_W * board.corner(r, c);
      p.in_front = in.project(X, &p.uv);
      // The core's visibility rule (visibility.h) with the pixel area as the image (margin -0.5
      // px) and no board-side test: a point far outside the image that maps back inside through
      // the polynomial distortion (beyond the fold-back radius) is not in the image.
      p.in_image = turntable_calibration::cornerVisibility(in, X, -0.5, 0.0, fold_radius, nullptr) ==
                   turntable_calibration::CornerVisibility::kVisible;
      out.push_back(p);
    }
  }
  return out;
}

SimWorld SimWorld::withBoard(const std::string& world_path, const std::string& board_yaml, double distance,
                            double width, double height, const std::string& source) {
  std::ifstream in(world_path);
  if (!in) throw SimWorldFileError(world_path, "cannot open the sim world file");
  std::stringstream ss;
  ss << in.rdbuf();
  YAML::Node root = YAML::Load(ss.str());
  YAML::Node board = YAML::Load(board_yaml);
  board["margin"] = 0.03;
  YAML::Node pose;
  pose["translation"] = std::vector<double>{-0.5 * width, -0.5 * height, distance};
  pose["rpy_deg"] = std::vector<double>{1.0, -1.5, 0.5};
  board["T_base_board"] = pose;
  root["board"] = board;
  YAML::Emitter e;
  e << root;
  return loadString(e.c_str(), source);
}

}  // namespace rig_sim
