#include "turntable_calibration/calibration_config.h"

#include <turntable_calibration_core/board_yaml.h>
#include <turntable_calibration_core/exceptions.h>
#include <turntable_calibration_core/yaml_keys.h>

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace turntable_calibration {

namespace {

// Every read goes through the core's key-path validator (yaml_keys.h): "<file>: <key.path>: <what>".
namespace yk = yaml_keys;

[[noreturn]] void fail(const std::string& where, const std::string& key, const std::string& what) {
  yk::at(YAML::Node(), where, key).fail(what);
}

void checkKeys(const YAML::Node& n, const std::string& where, const std::string& path,
               const std::set<std::string>& known) {
  if (!n.IsMap()) fail(where, path.empty() ? "top level" : path, "must be a mapping");
  yk::onlyKeys(yk::at(n, where, path), known);
}

template <typename T>
T read(const yk::Key& k);
template <>
std::string read<std::string>(const yk::Key& k) { return yk::text(k); }
template <>
bool read<bool>(const yk::Key& k) { return yk::boolean(k); }
template <>
int read<int>(const yk::Key& k) { return yk::integer(k); }
template <>
double read<double>(const yk::Key& k) { return yk::number(k); }
template <>
std::vector<std::string> read<std::vector<std::string>>(const yk::Key& k) { return yk::texts(k); }

template <typename T>
T get(const YAML::Node& n, const std::string& key, const std::string& where, const std::string& path, const T& dflt,
      bool required = false) {
  if (!n[key]) {
    if (required) fail(where, path.empty() ? key : path + "." + key, "missing (required)");
    return dflt;
  }
  return read<T>(yk::child(yk::at(n, where, path), key));
}

double getNumber(const YAML::Node& n, const std::string& key, const std::string& where, const std::string& path,
                 double dflt, bool positive = false, bool required = false) {
  const double v = get<double>(n, key, where, path, dflt, required);
  if (positive && !(v > 0)) fail(where, path.empty() ? key : path + "." + key, "must be positive");
  return v;
}

// The keys of a board map (board_yaml.h) and a placement's own.
std::set<std::string> withBoardKeys(std::set<std::string> own) {
  own.insert(boardKeys().begin(), boardKeys().end());
  return own;
}

BoardSpec parseBoard(const YAML::Node& n, const std::string& where, const std::string& path) {
  BoardSpec b;
  {
    // A ChArUco board, an AprilGrid or a Kalibr target (`kalibr_target: FILE`, relative to the
    // configuration's folder, or Kalibr's keys): the core's board reader.
    const yk::Key k = yk::at(n, where, path);
    if (hasExtendedBoardKeys(k)) {
      const auto slash = where.find_last_of('/');
      return readBoard(k, slash == std::string::npos ? std::string(".") : where.substr(0, slash));
    }
  }
  if (!n[std::string("inner_corners")]) fail(where, path + ".inner_corners", "missing (required): [columns, rows]");
  std::vector<int> ic;
  try {
    ic = n["inner_corners"].as<std::vector<int>>();
  } catch (const YAML::Exception&) {
    fail(where, path + ".inner_corners", "must be a list of two integers [columns, rows]");
  }
  if (ic.size() != 2) fail(where, path + ".inner_corners", "must be a list of two integers [columns, rows]");
  b.cols = ic[0];
  b.rows = ic[1];
  b.square_size = getNumber(n, "square_size", where, path, 0.0, true, true);
  try {
    b.validate(where + ": " + path);
  } catch (const BoardSizeError& e) {
    throw FileFormatError(e.what());
  }
  return b;
}

// calibration.yaml is the name of the solver's RESULT; a result passed as the configuration
// (--config / ~config) is refused in words instead of as an unknown key.
void refuseResultFile(const YAML::Node& root, const std::string& where) {
  if (!root.IsMap()) return;
  const bool result = (root["cameras"] && root["cameras"].IsMap()) || root["turntable_frame"] ||
                      root["camera_to_camera"];
  if (result)
    throw FileFormatError(where +
                          ": this is a calibration result (cameras with camera_matrix and T_platform_camera, as "
                          "calibrate_bag and the calibration node write calibration.yaml), not a solver "
                          "configuration: pass the solver configuration, e.g. config/solver.yaml");
}

}  // namespace

int CalibrationConfig::cameraIndex(const std::string& name) const {
  for (size_t i = 0; i < cameras.size(); ++i)
    if (cameras[i].name == name) return static_cast<int>(i);
  return -1;
}

int CalibrationConfig::placementIndex(const std::string& name) const {
  for (size_t i = 0; i < placements.size(); ++i)
    if (placements[i].name == name) return static_cast<int>(i);
  return -1;
}

CalibrationConfig parseCalibrationConfig(const std::string& text, const std::string& where) {
  const YAML::Node root = yk::parse(text, where).node;
  if (!root || root.IsNull()) throw FileFormatError(where + ": empty configuration");
  refuseResultFile(root, where);
  CalibrationConfig c;
  checkKeys(root, where, "", {"board", "placements", "turntable", "cameras", "pairing", "clock", "solver", "detection",
                              "output", "sweep"});
  // Board(s).
  if (!root["board"]) fail(where, "board", "missing (required)");
  checkKeys(root["board"], where, "board", withBoardKeys({"name", "square_size_sigma"}));
  PlacementSetup first;
  first.board = parseBoard(root["board"], where, "board");
  first.name = get<std::string>(root["board"], "name", where, "board", "board0");
  first.square_size_sigma = getNumber(root["board"], "square_size_sigma", where, "board", 0.0);
  if (first.square_size_sigma < 0) fail(where, "board.square_size_sigma", "must not be negative");
  c.placements.push_back(first);
  if (root["placements"]) {
    if (!root["placements"].IsSequence()) fail(where, "placements", "must be a list");
    for (size_t i = 0; i < root["placements"].size(); ++i) {
      const std::string path = "placements[" + std::to_string(i) + "]";
      const YAML::Node p = root["placements"][i];
      checkKeys(p, where, path, withBoardKeys({"name", "square_size_sigma"}));
      PlacementSetup ps;
      ps.name = get<std::string>(p, "name", where, path, "", true);
      ps.board = (p["inner_corners"] || hasExtendedBoardKeys(yk::at(p, where, path))) ? parseBoard(p, where, path)
                                                                                       : first.board;
      ps.square_size_sigma = getNumber(p, "square_size_sigma", where, path, first.square_size_sigma);
      if (ps.square_size_sigma < 0) fail(where, path + ".square_size_sigma", "must not be negative");
      if (c.placementIndex(ps.name) >= 0) fail(where, path + ".name", "placement '" + ps.name + "' appears twice");
      c.placements.push_back(ps);
    }
  }
  // Every image is searched for every board: boards with markers are told apart by their ids, so
  // two different boards must not share one (the same board moved is one board).
  for (size_t i = 1; i < c.placements.size(); ++i)
    for (size_t j = 0; j < i; ++j) {
      const BoardSpec& a = c.placements[j].board;
      const BoardSpec& b = c.placements[i].board;
      if (a.sameBoard(b) || !a.sharesMarkerIds(b)) continue;
      auto words = [](const BoardSpec& x) {
        return x.describe() + (x.type == BoardType::kAprilGrid ? " (ids " + std::to_string(x.firstMarkerId()) + ".." +
                                                                     std::to_string(x.lastMarkerId()) + ")"
                                                               : std::string());
      };
      fail(where, "placements[" + std::to_string(i - 1) + "]",
           "the markers of placement '" + c.placements[i].name + "' (" + words(b) +
               ") share ids with those of placement '" + c.placements[j].name + "' (" + words(a) +
               "): every image is searched for every board and boards are told apart by their marker ids, so "
               "a marker could be taken for the other board's; give each ChArUco board its own id range "
               "(first_marker_id) or a dictionary of its own (two AprilGrids always share tag36h11 ids from 0)");
    }
  // Turntable.
  if (root["turntable"]) {
    const YAML::Node t = root["turntable"];
    checkKeys(t, where, "turntable", {"joint_states_topic", "outer_joint", "inner_joint", "frame", "capture_log_topic"});
    c.joint_states_topic = get<std::string>(t, "joint_states_topic", where, "turntable", c.joint_states_topic);
    c.outer_joint = get<std::string>(t, "outer_joint", where, "turntable", c.outer_joint);
    c.inner_joint = get<std::string>(t, "inner_joint", where, "turntable", c.inner_joint);
    c.turntable_frame = get<std::string>(t, "frame", where, "turntable", c.turntable_frame);
    c.capture_log_topic = get<std::string>(t, "capture_log_topic", where, "turntable", c.capture_log_topic);
  }
  // Cameras.
  if (!root["cameras"] || !root["cameras"].IsSequence() || root["cameras"].size() == 0)
    fail(where, "cameras", "missing or empty (required: a list of {name, image_topic})");
  for (size_t i = 0; i < root["cameras"].size(); ++i) {
    const std::string path = "cameras[" + std::to_string(i) + "]";
    const YAML::Node n = root["cameras"][i];
    checkKeys(n, where, path, {"name", "image_topic", "camera_info_topic", "model", "fixed", "focal_length_mm",
                               "pixel_size_um", "default_fov_deg", "free_running", "exposure_s", "time_offset_s",
                               "rolling_shutter_line_delay_us"});
    CameraConfig cc;
    cc.name = get<std::string>(n, "name", where, path, "", true);
    cc.image_topic = get<std::string>(n, "image_topic", where, path, "", true);
    if (c.cameraIndex(cc.name) >= 0) fail(where, path + ".name", "camera '" + cc.name + "' appears twice");
    // The camera's namespace: /cam0/image_raw -> /cam0, also for an image_transport sub-topic
    // (/cam0/image_raw/compressed -> /cam0).
    std::string base_topic = cc.image_topic;
    const std::string compressed = "/compressed";
    if (base_topic.size() > compressed.size() &&
        base_topic.compare(base_topic.size() - compressed.size(), compressed.size(), compressed) == 0)
      base_topic.resize(base_topic.size() - compressed.size());
    std::string ns = base_topic.substr(0, base_topic.find_last_of('/'));
    cc.camera_info_topic = get<std::string>(n, "camera_info_topic", where, path, ns + "/camera_info");
    const std::string model = get<std::string>(n, "model", where, path, "plumb_bob");
    cc.auto_model = model == "auto";
    cc.model_given = static_cast<bool>(n["model"]);
    try {
      cc.model = cc.auto_model ? CameraModelKind::kPlumbBob : cameraModelKindFromString(model);
    } catch (const InvalidInput& e) {
      fail(where, path + ".model", std::string(e.what()) + " or auto");
    }
    cc.fixed = get<std::vector<std::string>>(n, "fixed", where, path, {});
    if (cc.auto_model && !cc.fixed.empty())
      fail(where, path + ".fixed", "model: auto holds no parameter (the names differ per model); choose a model to hold some");
    const auto names = parameterNames(cc.model);
    for (const auto& f : cc.fixed)
      if (std::find(names.begin(), names.end(), f) == names.end())
        fail(where, path + ".fixed", "'" + f + "' is not a parameter of model " + toString(cc.model));
    cc.focal_length_mm = getNumber(n, "focal_length_mm", where, path, 0.0);
    cc.pixel_size_um = getNumber(n, "pixel_size_um", where, path, 0.0);
    if ((cc.focal_length_mm > 0) != (cc.pixel_size_um > 0))
      fail(where, path, "focal_length_mm and pixel_size_um go together (both or neither)");
    cc.default_fov_deg = getNumber(n, "default_fov_deg", where, path, 60.0, true);
    cc.free_running = get<bool>(n, "free_running", where, path, false);
    cc.exposure = getNumber(n, "exposure_s", where, path, -1.0);
    if (n["exposure_s"] && !(cc.exposure >= 0)) fail(where, path + ".exposure_s", "must be >= 0 (seconds)");
    cc.time_offset_s = getNumber(n, "time_offset_s", where, path, 0.0);
    if (!std::isfinite(cc.time_offset_s) || std::abs(cc.time_offset_s) > 10.0)
      fail(where, path + ".time_offset_s", "must be a finite number of seconds within +-10 (camera clock minus turntable clock)");
    cc.rolling_shutter_line_delay_us = getNumber(n, "rolling_shutter_line_delay_us", where, path, 0.0);
    if (!std::isfinite(cc.rolling_shutter_line_delay_us) || std::abs(cc.rolling_shutter_line_delay_us) > 1000.0)
      fail(where, path + ".rolling_shutter_line_delay_us", "must be a finite number of microseconds per row within +-1000");
    c.cameras.push_back(cc);
  }
  if (root["pairing"]) {
    // The standstill definition's parameters (turntable_calibration_core/standstill.h).
    const YAML::Node p = root["pairing"];
    constexpr double kArcsec = M_PI / (180.0 * 3600.0);
    StandstillCriterion& st = c.pairing.standstill;
    checkKeys(p, where, "pairing", {"mode", "window", "max_gap", "max_velocity", "max_spread_arcsec",
                                    "encoder_noise_arcsec", "noise_sigmas", "min_samples", "exposure_s",
                                    "angle_accuracy_arcsec", "moving_window", "max_acceleration"});
    if (p["mode"]) {
      // standstill: images at a standstill only (standstill.h); moving: every image's angles
      // interpolated at its exposure's midpoint (exposure_interpolation.h).
      const std::string mode = get<std::string>(p, "mode", where, "pairing", "standstill");
      if (mode == "standstill") c.pairing.mode = PairingMode::kStandstill;
      else if (mode == "moving") c.pairing.mode = PairingMode::kMoving;
      else fail(where, "pairing.mode", "must be standstill or moving, got '" + mode + "'");
    }
    c.pairing.moving_window = getNumber(p, "moving_window", where, "pairing", c.pairing.moving_window);
    if (!(c.pairing.moving_window >= 0) || !std::isfinite(c.pairing.moving_window))
      fail(where, "pairing.moving_window", "must be a finite number >= 0 (seconds)");
    c.pairing.max_acceleration = getNumber(p, "max_acceleration", where, "pairing", c.pairing.max_acceleration);
    if (!(c.pairing.max_acceleration >= 0) || !std::isfinite(c.pairing.max_acceleration))
      fail(where, "pairing.max_acceleration", "must be a finite number >= 0 (rad/s^2)");
    st.before = getNumber(p, "window", where, "pairing", st.before, true);
    c.pairing.max_gap = getNumber(p, "max_gap", where, "pairing", c.pairing.max_gap, true);
    st.max_velocity = getNumber(p, "max_velocity", where, "pairing", st.max_velocity, true);
    st.encoder_noise = getNumber(p, "encoder_noise_arcsec", where, "pairing", st.encoder_noise / kArcsec) * kArcsec;
    st.noise_sigmas = getNumber(p, "noise_sigmas", where, "pairing", st.noise_sigmas);
    if (p["max_spread_arcsec"]) {
      // The old key: a fixed angle band instead of noise_sigmas x encoder_noise.
      if (p["encoder_noise_arcsec"] || p["noise_sigmas"])
        fail(where, "pairing.max_spread_arcsec", "the old fixed band; give it or encoder_noise_arcsec / noise_sigmas, not both");
      st.encoder_noise = getNumber(p, "max_spread_arcsec", where, "pairing", 0.0) * kArcsec;
      st.noise_sigmas = 1.0;
    }
    st.min_samples = static_cast<int>(getNumber(p, "min_samples", where, "pairing", st.min_samples, true));
    if (st.min_samples < 1) fail(where, "pairing.min_samples", "must be >= 1");
    c.pairing.angle_accuracy =
        getNumber(p, "angle_accuracy_arcsec", where, "pairing", c.pairing.angle_accuracy / kArcsec) * kArcsec;
    if (!(c.pairing.angle_accuracy >= 0) || !std::isfinite(c.pairing.angle_accuracy))
      fail(where, "pairing.angle_accuracy_arcsec", "must be a finite number >= 0 (arcsec)");
    c.pairing.exposure = getNumber(p, "exposure_s", where, "pairing", c.pairing.exposure);
    if (!(c.pairing.exposure >= 0)) fail(where, "pairing.exposure_s", "must be >= 0 (seconds)");
    try {
      st.validate();
      c.pairing.interpolation().validate();
    } catch (const InvalidInput& e) {
      fail(where, "pairing", e.what());
    }
  }
  if (root["clock"]) {
    const YAML::Node k = root["clock"];
    checkKeys(k, where, "clock", {"max_offset_s", "warn_offset_s", "max_latency_s"});
    c.clock.max_offset = getNumber(k, "max_offset_s", where, "clock", c.clock.max_offset, true);
    c.clock.warn_offset = getNumber(k, "warn_offset_s", where, "clock", c.clock.warn_offset, true);
    c.clock.max_latency = getNumber(k, "max_latency_s", where, "clock", c.clock.max_latency, true);
    if (c.clock.warn_offset > c.clock.max_offset)
      fail(where, "clock.warn_offset_s", "must not exceed clock.max_offset_s");
  }
  if (root["solver"]) {
    const YAML::Node s = root["solver"];
    const std::string P = "solver";
    checkKeys(s, where, P, {"shared_board_pose", "estimate_non_orthogonality", "estimate_axis_offset",
                            "estimate_outer_scale", "estimate_inner_scale", "init_with_calibrate_camera",
                            "robust_loss", "robust_scale_px", "outlier_sigmas", "max_iterations", "threads",
                            "min_images_per_camera", "projection_uncertainty_distance_m",
                            "projection_uncertainty_limit_px", "check_fit", "accept_misfit", "estimate_time_offset",
                            "estimate_rolling_shutter"});
    auto& o = c.solver;
    o.shared_board_pose = get<bool>(s, "shared_board_pose", where, P, o.shared_board_pose);
    o.estimate_non_orthogonality = get<bool>(s, "estimate_non_orthogonality", where, P, o.estimate_non_orthogonality);
    o.estimate_axis_offset = get<bool>(s, "estimate_axis_offset", where, P, o.estimate_axis_offset);
    o.estimate_outer_scale = get<bool>(s, "estimate_outer_scale", where, P, o.estimate_outer_scale);
    o.estimate_inner_scale = get<bool>(s, "estimate_inner_scale", where, P, o.estimate_inner_scale);
    o.estimate_time_offset = get<bool>(s, "estimate_time_offset", where, P, o.estimate_time_offset);
    o.estimate_rolling_shutter = get<bool>(s, "estimate_rolling_shutter", where, P, o.estimate_rolling_shutter);
    o.init_with_calibrate_camera = get<bool>(s, "init_with_calibrate_camera", where, P, o.init_with_calibrate_camera);
    o.robust_loss = get<std::string>(s, "robust_loss", where, P, o.robust_loss);
    if (o.robust_loss != "none" && o.robust_loss != "huber" && o.robust_loss != "cauchy")
      fail(where, "solver.robust_loss", "must be none, huber or cauchy");
    o.robust_scale_px = getNumber(s, "robust_scale_px", where, P, o.robust_scale_px, true);
    o.outlier_sigmas = getNumber(s, "outlier_sigmas", where, P, o.outlier_sigmas);
    o.max_iterations = get<int>(s, "max_iterations", where, P, o.max_iterations);
    o.check_fit = get<bool>(s, "check_fit", where, P, o.check_fit);
    o.accept_misfit = get<bool>(s, "accept_misfit", where, P, o.accept_misfit);
    o.num_threads = get<int>(s, "threads", where, P, o.num_threads);
    o.min_images_per_camera = get<int>(s, "min_images_per_camera", where, P, o.min_images_per_camera);
    o.projection_uncertainty_distance_m =
        getNumber(s, "projection_uncertainty_distance_m", where, P, o.projection_uncertainty_distance_m);
    if (o.projection_uncertainty_distance_m < 0)
      fail(where, "solver.projection_uncertainty_distance_m", "must be >= 0 (0 = the boards' mean distance)");
    o.projection_uncertainty_limit_px =
        getNumber(s, "projection_uncertainty_limit_px", where, P, o.projection_uncertainty_limit_px);
    if (o.projection_uncertainty_limit_px < 0)
      fail(where, "solver.projection_uncertainty_limit_px", "must be >= 0 (0 = no warning)");
  }
  if (root["detection"]) {
    const YAML::Node d = root["detection"];
    checkKeys(d, where, "detection", {"max_search_dimension", "min_contrast", "min_sharpness", "threads", "fallback_classic",
                                      "min_corners", "min_line_spread"});
    c.detection.min_corners = get<int>(d, "min_corners", where, "detection", c.detection.min_corners);
    if (c.detection.min_corners < 4) fail(where, "detection.min_corners", "must be at least 4");
    c.detection.min_line_spread = getNumber(d, "min_line_spread", where, "detection", c.detection.min_line_spread);
    if (!(c.detection.min_line_spread >= 0)) fail(where, "detection.min_line_spread", "must not be negative");
    c.detection.max_search_dimension = get<int>(d, "max_search_dimension", where, "detection", c.detection.max_search_dimension);
    c.detection.min_contrast = getNumber(d, "min_contrast", where, "detection", c.detection.min_contrast);
    c.detection.min_sharpness = getNumber(d, "min_sharpness", where, "detection", c.detection.min_sharpness);
    c.detection.fallback_classic = get<bool>(d, "fallback_classic", where, "detection", c.detection.fallback_classic);
    c.detection_threads = get<int>(d, "threads", where, "detection", 0);
  }
  if (root["sweep"]) {
    const YAML::Node w = root["sweep"];
    checkKeys(w, where, "sweep", {"log_topic", "max_frames_per_second", "wait_s", "wait_buffer_mb", "max_images"});
    c.sweep_log_topic = get<std::string>(w, "log_topic", where, "sweep", c.sweep_log_topic);
    if (c.sweep_log_topic.empty()) fail(where, "sweep.log_topic", "must not be empty");
    auto& f = c.frames;
    f.load.max_frames_per_second = getNumber(w, "max_frames_per_second", where, "sweep", 0.0);
    if (!(f.load.max_frames_per_second >= 0) || !std::isfinite(f.load.max_frames_per_second))
      fail(where, "sweep.max_frames_per_second", "must be a finite number >= 0 (frames/s per camera; 0 = no cap)");
    f.sweep_wait = getNumber(w, "wait_s", where, "sweep", f.sweep_wait);
    if (!(f.sweep_wait > 0) || !std::isfinite(f.sweep_wait))
      fail(where, "sweep.wait_s", "must be a finite number > 0 (seconds)");
    const double mb = getNumber(w, "wait_buffer_mb", where, "sweep", static_cast<double>(f.max_bytes >> 20));
    if (!(mb >= 1) || !std::isfinite(mb)) fail(where, "sweep.wait_buffer_mb", "must be a finite number >= 1 (MiB)");
    f.max_bytes = static_cast<size_t>(mb * 1048576.0);
    const double mi = getNumber(w, "max_images", where, "sweep", static_cast<double>(c.sweep_max_images));
    if (!(mi >= 0) || !std::isfinite(mi) || mi != std::floor(mi))
      fail(where, "sweep.max_images", "must be a whole number >= 0 (row frames kept for the solve, all cameras; 0 = no limit)");
    c.sweep_max_images = static_cast<size_t>(mi);
  }
  {
    // Each free-running camera its equal share of the detection budget.
    size_t free_running = 0;
    for (const auto& cam : c.cameras) free_running += cam.free_running;
    c.frames.max_images_per_camera =
        c.sweep_max_images == 0 || free_running == 0 ? 0 : std::max<size_t>(1, c.sweep_max_images / free_running);
  }
  if (root["output"]) {
    checkKeys(root["output"], where, "output", {"turntable_frame"});
    c.turntable_frame = get<std::string>(root["output"], "turntable_frame", where, "output", c.turntable_frame);
  }
  // The clock check says an offset is estimated in the solve rather than a clock to fix.
  c.clock.estimated_in_solve = c.solver.estimate_time_offset;
  return c;
}

CalibrationConfig loadCalibrationConfig(const std::string& path) {
  return parseCalibrationConfig(yaml_keys::readText(path, "the calibration configuration"), path);
}

}  // namespace turntable_calibration
