#include "turntable_calibration_prediction/rig_io.h"

#include "turntable_calibration_core/board_yaml.h"
#include "turntable_calibration_core/exceptions.h"
#include "turntable_calibration_core/yaml_keys.h"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace turntable_calibration_prediction {

namespace {

constexpr double kArcsec = M_PI / (180.0 * 3600.0);

// Every read goes through the core's key-path validator (yaml_keys.h): "request: <key.path>: <what>",
// InvalidInput.
namespace yk = tc::yaml_keys;

yk::Key at(const YAML::Node& n, const std::string& where) {
  return yk::at(n, "request", where, &yk::raiseAs<tc::InvalidInput>);
}

[[noreturn]] void bad(const std::string& key, const std::string& what) { at(YAML::Node(), key).fail(what); }

YAML::Node need(const YAML::Node& n, const std::string& key, const std::string& where) {
  if (!n.IsMap()) bad(where, "expected a mapping");
  return yk::child(at(n, where), key).node;
}

double num(const YAML::Node& n, const std::string& where) { return yk::number(at(n, where)); }

template <typename T>
T read(const yk::Key& k);
template <>
double read<double>(const yk::Key& k) { return yk::number(k); }
template <>
bool read<bool>(const yk::Key& k) { return yk::boolean(k); }
template <>
int read<int>(const yk::Key& k) { return yk::integer(k); }
template <>
std::string read<std::string>(const yk::Key& k) { return yk::text(k); }
template <>
std::vector<std::string> read<std::vector<std::string>>(const yk::Key& k) { return yk::texts(k); }
template <>
std::vector<int> read<std::vector<int>>(const yk::Key& k) { return yk::integers(k); }
template <>
std::vector<unsigned> read<std::vector<unsigned>>(const yk::Key& k) {
  std::vector<unsigned> out;
  const auto v = yk::integers(k);
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (v[i] < 0) yk::element(k, i).fail("must not be negative");
    out.push_back(static_cast<unsigned>(v[i]));
  }
  return out;
}

template <typename T>
T opt(const YAML::Node& n, const std::string& key, const T& def, const std::string& where) {
  const yk::Key parent = at(n, where);
  return yk::has(parent, key) ? read<T>(yk::child(parent, key)) : def;
}

Eigen::Isometry3d matrix4(const YAML::Node& n, const std::string& where) {
  if (!n.IsSequence() || n.size() != 16) bad(where, "expected 16 numbers (row-major 4x4)");
  Eigen::Matrix4d M;
  for (int i = 0; i < 16; ++i) M(i / 4, i % 4) = num(n[i], where + "[" + std::to_string(i) + "]");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = M.topLeftCorner<3, 3>();
  T.translation() = M.topRightCorner<3, 1>();
  if ((T.linear() * T.linear().transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6)
    bad(where, "the rotation part is not orthonormal");
  return T;
}

tc::CameraIntrinsics intrinsics(const YAML::Node& c, const std::string& where) {
  tc::CameraIntrinsics K;
  K.width = need(c, "width", where).as<int>();
  K.height = need(c, "height", where).as<int>();
  K.fx = num(need(c, "fx", where), where + ".fx");
  K.fy = num(need(c, "fy", where), where + ".fy");
  K.cx = num(need(c, "cx", where), where + ".cx");
  K.cy = num(need(c, "cy", where), where + ".cy");
  // The lens model (camera_model.h; plumb_bob when absent) and its coefficients in D order.
  tc::DistortionModel lens = tc::DistortionModel::kPlumbBob;
  if (c["distortion_model"]) {
    try {
      lens = tc::distortionModelFromString(c["distortion_model"].as<std::string>());
    } catch (const std::exception& e) {
      bad(where + ".distortion_model", e.what());
    }
  }
  if (c["distortion"]) {
    const YAML::Node d = c["distortion"];
    const auto names = tc::distortionCoefficientNames(lens);
    if (!d.IsSequence() || d.size() != names.size()) {
      std::string list;
      for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
      bad(where + ".distortion", "expected " + tc::toString(lens) + " [" + list + "]");
    }
    std::vector<double> v;
    for (size_t i = 0; i < names.size(); ++i) v.push_back(num(d[i], where + ".distortion"));
    K.setDistortion(lens, v);
  } else {
    K.distortion_model = lens;
  }
  if (K.width <= 0 || K.height <= 0 || !(K.fx > 0) || !(K.fy > 0)) bad(where, "image size and focal lengths must be positive");
  return K;
}

RigDescription parseRig(const YAML::Node& r, const std::string& where) {
  RigDescription rig;
  const YAML::Node cams = need(r, "cameras", where);
  if (!cams.IsSequence() || cams.size() == 0) bad(where + ".cameras", "expected a non-empty list");
  for (size_t i = 0; i < cams.size(); ++i) {
    const std::string w = where + ".cameras[" + std::to_string(i) + "]";
    RigCamera c;
    c.name = need(cams[i], "name", w).as<std::string>();
    c.intrinsics = intrinsics(cams[i], w);
    c.model = tc::cameraModelKindFromString(
        opt<std::string>(cams[i], "model", tc::toString(tc::cameraModelKindOf(c.intrinsics.distortion_model)), w));
    c.fixed = opt<std::vector<std::string>>(cams[i], "fixed", {}, w);
    c.T_platform_camera = matrix4(need(cams[i], "T_platform_camera", w), w + ".T_platform_camera");
    rig.cameras.push_back(c);
  }
  const YAML::Node pls = need(r, "placements", where);
  if (!pls.IsSequence() || pls.size() == 0) bad(where + ".placements", "expected a non-empty list");
  for (size_t i = 0; i < pls.size(); ++i) {
    const std::string w = where + ".placements[" + std::to_string(i) + "]";
    RigPlacement p;
    p.name = need(pls[i], "name", w).as<std::string>();
    if (pls[i]["type"] || pls[i]["kalibr_target"] || pls[i]["target_type"]) {
      // A ChArUco board or an AprilGrid (or a Kalibr target): the core's one board reader.
      p.board = tc::readBoard(at(pls[i], w));
    } else {
      const YAML::Node ic = need(pls[i], "inner_corners", w);
      if (!ic.IsSequence() || ic.size() != 2) bad(w + ".inner_corners", "expected [cols, rows]");
      p.board.cols = ic[0].as<int>();
      p.board.rows = ic[1].as<int>();
      p.board.square_size = num(need(pls[i], "square_size", w), w + ".square_size");
    }
    p.board.validate(w);
    p.T_base_board = matrix4(need(pls[i], "T_base_board", w), w + ".T_base_board");
    rig.placements.push_back(p);
  }
  if (r["turntable"]) {
    const YAML::Node t = r["turntable"];
    const std::string w = where + ".turntable";
    rig.turntable.non_orthogonality = opt<double>(t, "non_orthogonality", 0.0, w);
    rig.turntable.axis_offset = opt<double>(t, "axis_offset", 0.0, w);
    rig.turntable.outer_scale = opt<double>(t, "outer_scale", 0.0, w);
    rig.turntable.inner_scale = opt<double>(t, "inner_scale", 0.0, w);
    rig.estimate_non_orthogonality = opt<bool>(t, "estimate_non_orthogonality", true, w);
    rig.estimate_axis_offset = opt<bool>(t, "estimate_axis_offset", true, w);
    rig.estimate_outer_scale = opt<bool>(t, "estimate_outer_scale", false, w);
    rig.estimate_inner_scale = opt<bool>(t, "estimate_inner_scale", false, w);
  }
  rig.shared_board_pose = opt<bool>(r, "shared_board_pose", true, where);
  rig.corner_sigma_px = opt<double>(r, "corner_sigma_px", 0.05, where);
  rig.margin_px = opt<double>(r, "margin_px", 0.0, where);
  rig.require_full_board = opt<bool>(r, "require_full_board", true, where);
  rig.min_corners = opt<int>(r, "min_corners", 4, where);
  rig.encoder_sigma_rad = opt<double>(r, "encoder_sigma_arcsec", 0.0, where) * kArcsec;
  if (!(rig.encoder_sigma_rad >= 0)) bad(where + ".encoder_sigma_arcsec", "must be >= 0");
  if (r["moving_pairing"]) {
    // Images exposed while the turntable moves (poses with time_s): predictor.h RigDescription::moving.
    const YAML::Node m = r["moving_pairing"];
    const std::string w = where + ".moving_pairing";
    rig.moving.joint_state_rate_hz = num(need(m, "joint_state_rate_hz", w), w + ".joint_state_rate_hz");
    rig.moving.window = opt<double>(m, "window_s", rig.moving.window, w);
    rig.moving.exposure = opt<double>(m, "exposure_s", 0.0, w);
    rig.moving.encoder_noise_rad = opt<double>(m, "encoder_noise_arcsec", 0.0, w) * kArcsec;
    if (!(rig.moving.joint_state_rate_hz > 0)) bad(w + ".joint_state_rate_hz", "must be > 0");
    if (!(rig.moving.window >= 0)) bad(w + ".window_s", "must be >= 0");
    if (!(rig.moving.exposure >= 0)) bad(w + ".exposure_s", "must be >= 0");
    if (!(rig.moving.encoder_noise_rad >= 0)) bad(w + ".encoder_noise_arcsec", "must be >= 0");
  }
  if (rig.min_corners < 1) bad(where + ".min_corners", "must be >= 1");
  if (!(rig.corner_sigma_px > 0)) bad(where + ".corner_sigma_px", "must be > 0");
  return rig;
}

std::vector<PlannedPose> parsePoses(const YAML::Node& n, const RigDescription& rig, const std::string& where) {
  std::vector<PlannedPose> out;
  if (!n.IsSequence()) bad(where, "expected a list of {camera, outer, inner, placement}");
  for (size_t i = 0; i < n.size(); ++i) {
    const std::string w = where + "[" + std::to_string(i) + "]";
    PlannedPose p;
    p.camera = rig.cameraIndex(need(n[i], "camera", w).as<std::string>());
    p.placement = n[i]["placement"] ? rig.placementIndex(n[i]["placement"].as<std::string>()) : 0;
    p.outer = num(need(n[i], "outer", w), w + ".outer");
    p.inner = num(need(n[i], "inner", w), w + ".inner");
    if (n[i]["time_s"]) {
      p.time = num(n[i]["time_s"], w + ".time_s");
      if (!(rig.moving.joint_state_rate_hz > 0))
        bad(w + ".time_s", "a pose exposed while the turntable moves needs rig.moving_pairing (joint_state_rate_hz, ...)");
    }
    out.push_back(p);
  }
  return out;
}

// ---- JSON writing
std::string jnum(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s << std::setprecision(9) << v;
  return s.str();
}
std::string jstr(const std::string& v) {
  std::string o = "\"";
  for (char ch : v) {
    if (ch == '"' || ch == '\\') o += '\\';
    if (ch == '\n') { o += "\\n"; continue; }
    o += ch;
  }
  return o + "\"";
}
std::string jlist(const std::vector<std::string>& v) {
  std::string o = "[";
  for (size_t i = 0; i < v.size(); ++i) o += (i ? ", " : "") + jstr(v[i]);
  return o + "]";
}
template <typename V>
std::string jvec(const V& v, double scale = 1.0) {
  std::string o = "[";
  for (int i = 0; i < static_cast<int>(v.size()); ++i) o += (i ? ", " : "") + jnum(v[i] * scale);
  return o + "]";
}

std::string pairJson(const PairSigmas& s) {
  std::ostringstream o;
  o << "{\"from\": " << jstr(s.from) << ", \"to\": " << jstr(s.to)
    << ", \"rotation_sigma_arcsec\": " << jvec(s.rotation_sigma, 1.0 / kArcsec)
    << ", \"translation_sigma_mm\": " << jvec(s.translation_sigma, 1e3)
    << ", \"rotation_sigma_max_arcsec\": " << jnum(s.rotationMax() / kArcsec)
    << ", \"translation_sigma_max_mm\": " << jnum(s.translationMax() * 1e3) << "}";
  return o.str();
}

std::string predictionBody(const Prediction& p) {
  std::ostringstream o;
  o << "\"method\": " << jstr(p.method) << ", \"usable\": " << (p.usable ? "true" : "false")
    << ", \"num_images\": " << p.num_images << ", \"num_corners\": " << p.num_corners << ", \"seconds\": " << jnum(p.seconds)
    << ",\n  \"cameras\": [";
  for (size_t c = 0; c < p.cameras.size(); ++c) {
    const auto& cs = p.cameras[c];
    o << (c ? ",\n    " : "\n    ") << "{\"name\": " << jstr(cs.name) << ", \"intrinsics_sigma\": {";
    for (size_t j = 0; j < cs.names.size(); ++j) o << (j ? ", " : "") << jstr(cs.names[j]) << ": " << jnum(cs.sigma[j]);
    o << "}, \"projection_sigma_max_px\": " << jnum(cs.projection_sigma_max_px)
      << ", \"projection_sigma_rms_px\": " << jnum(cs.projection_sigma_rms_px) << "}";
  }
  o << "],\n  \"camera_to_camera\": [";
  for (size_t i = 0; i < p.pairs.size(); ++i) o << (i ? ",\n    " : "\n    ") << pairJson(p.pairs[i]);
  o << "],\n  \"warnings\": " << jlist(p.warnings) << ",\n  \"errors\": " << jlist(p.errors);
  return o.str();
}

}  // namespace

Request parseRequest(const YAML::Node& doc) {
  Request q;
  if (!doc.IsMap()) bad("(document)", "expected a mapping");
  q.mode = opt<std::string>(doc, "mode", "predict", "");
  if (q.mode != "predict" && q.mode != "select" && q.mode != "simulate" && q.mode != "verify")
    bad("mode", "expected predict, select, simulate or verify");
  q.method = opt<std::string>(doc, "method", "core", "");
  if (q.method != "core" && q.method != "information" && q.method != "both") bad("method", "expected core, information or both");
  q.rig = parseRig(need(doc, "rig", ""), "rig");
  q.poses = parsePoses(need(doc, "poses", ""), q.rig, "poses");
  for (size_t k = 0; k < q.poses.size(); ++k)
    if (q.poses[k].timed() && (q.mode != "predict" || q.method != "information"))
      bad("poses[" + std::to_string(k) + "].time_s",
          "poses exposed while the turntable moves are predicted with mode predict, method information only "
          "(their correlated angle errors are the information model's)");
  if (doc["select"]) {
    const YAML::Node s = doc["select"];
    q.select.target_rotation = opt<double>(s, "target_rotation_arcsec", 0.0, "select") * kArcsec;
    q.select.target_translation = opt<double>(s, "target_translation_mm", 0.0, "select") * 1e-3;
    q.select.max_poses = opt<int>(s, "max_poses", 0, "select");
    q.select.min_images_per_camera = opt<int>(s, "min_images_per_camera", 3, "select");
    q.select.initial = opt<std::vector<int>>(s, "initial", {}, "select");
    q.select.fill_budget = opt<bool>(s, "fill_budget", false, "select");
    q.select.batch = opt<int>(s, "batch", 1, "select");
    if (q.select.batch < 1) bad("select.batch", "must be >= 1");
    q.verify = opt<bool>(s, "verify", true, "select");
  }
  if (doc["verify"]) {
    const YAML::Node v = doc["verify"];
    auto& r = q.verification;
    r.false_alarm_rate = opt<double>(v, "false_alarm_rate", r.false_alarm_rate, "verify");
    r.detection_probability = opt<double>(v, "detection_probability", r.detection_probability, "verify");
    r.target_rotation = opt<double>(v, "target_rotation_arcsec", r.target_rotation / kArcsec, "verify") * kArcsec;
    r.target_translation = opt<double>(v, "target_translation_mm", r.target_translation * 1e3, "verify") * 1e-3;
    r.min_poses_per_camera = opt<int>(v, "min_poses_per_camera", r.min_poses_per_camera, "verify");
    r.max_poses_per_camera = opt<int>(v, "max_poses_per_camera", r.max_poses_per_camera, "verify");
    if (v["model_covariance"]) {  // the stored calibration's (calibration.yaml's model_covariance)
      const yk::Key mc = yk::map(at(v["model_covariance"], "verify.model_covariance"));
      r.covariance_parameters = yk::texts(yk::child(mc, "parameters"));
      const size_t n = r.covariance_parameters.size();
      const auto m = yk::numbers(yk::child(mc, "matrix"), n * n);
      r.covariance.resize(static_cast<int>(n), static_cast<int>(n));
      for (size_t a = 0; a < n; ++a)
        for (size_t b = 0; b < n; ++b) r.covariance(a, b) = m[a * n + b];
    }
    if (!(r.false_alarm_rate > 0 && r.false_alarm_rate < 0.5)) bad("verify.false_alarm_rate", "must lie in (0, 0.5)");
    if (!(r.detection_probability > r.false_alarm_rate && r.detection_probability < 1))
      bad("verify.detection_probability", "must lie between the false-alarm rate and 1");
  }
  if (doc["simulate"]) {
    const YAML::Node s = doc["simulate"];
    q.simulation.corner_noise_px = opt<double>(s, "corner_noise_px", 0.05, "simulate");
    q.simulation.encoder_noise_rad = opt<double>(s, "encoder_noise_arcsec", 0.0, "simulate") * kArcsec;
    q.simulation.seeds = opt<std::vector<unsigned>>(s, "seeds", {1}, "simulate");
    if (s["initial_intrinsics"]) {
      const YAML::Node ii = s["initial_intrinsics"];
      for (size_t i = 0; i < ii.size(); ++i)
        q.simulation.initial.push_back(intrinsics(ii[i], "simulate.initial_intrinsics[" + std::to_string(i) + "]"));
    }
    if (s["initial_mounts"]) {
      const YAML::Node im = s["initial_mounts"];
      for (size_t i = 0; i < im.size(); ++i)
        q.simulation.initial_mounts.push_back(matrix4(im[i], "simulate.initial_mounts[" + std::to_string(i) + "]"));
    }
  }
  return q;
}

Request loadRequest(const std::string& path) {
  YAML::Node doc;
  try {
    doc = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw tc::InvalidInput(path + ": cannot read: " + e.what());
  }
  return parseRequest(doc);
}

Request parseRequestText(const std::string& text, const std::string& source) {
  YAML::Node doc;
  try {
    doc = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw tc::InvalidInput(source + ": cannot parse: " + e.what());
  }
  return parseRequest(doc);
}

std::string answerRequest(const Request& q) {
  if (q.mode == "predict") {
    if (q.method == "core") return toJson(predict(q.rig, q.poses), q.rig);
    InformationModel m(q.rig, q.poses, false);  // every pose together: their sum only
    std::vector<int> all(q.poses.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    const Eigen::MatrixXd G = m.encoderTerm(all);
    Prediction p = m.sigmasFrom(m.information(all), &G);
    if (m.anyTimed()) {
      // What the moving pairing gives each image: its own angle noise, and how far it is shared.
      double w2 = 0.0, shared = 0.0;
      int n = 0;
      for (size_t k = 0; k < q.poses.size(); ++k) {
        const auto& w = m.movingWeights(static_cast<int>(k));
        if (w.empty()) continue;
        double s2 = 0.0;
        for (const auto& x : w) s2 += x.second * x.second;
        w2 += s2;
        ++n;
      }
      for (size_t k = 1; k < q.poses.size(); ++k) {
        const auto &a = m.movingWeights(static_cast<int>(k - 1)), &b = m.movingWeights(static_cast<int>(k));
        if (a.empty() || b.empty()) continue;
        double ab = 0.0, aa = 0.0, bb = 0.0;
        for (const auto& x : a) aa += x.second * x.second;
        for (const auto& y : b) bb += y.second * y.second;
        for (const auto& x : a)
          for (const auto& y : b)
            if (x.first == y.first) ab += x.second * y.second;
        shared = std::max(shared, ab / std::sqrt(aa * bb));
      }
      std::ostringstream o;
      o << std::setprecision(3) << n << " images paired in motion: angle noise "
        << q.rig.moving.encoder_noise_rad * std::sqrt(w2 / std::max(1, n)) / kArcsec << " arcsec per image (RMS; "
        << q.rig.moving.encoder_noise_rad / kArcsec << " arcsec per joint state at " << q.rig.moving.joint_state_rate_hz
        << " Hz, the pairing's quadratic over " << q.rig.moving.window << " s), correlation of consecutive images "
        << "up to " << shared << ": counted in every sigma";
      p.warnings.push_back(o.str());
    }
    for (size_t k = 0; k < q.poses.size(); ++k) {
      p.corners_per_pose.push_back(m.corners(static_cast<int>(k)));
      p.pose_notes.push_back(m.note(static_cast<int>(k)));
      if (m.corners(static_cast<int>(k)) > 0) {
        ++p.num_images;
        p.num_corners += m.corners(static_cast<int>(k));
      }
    }
    if (q.method == "both") {
      const Prediction c = predict(q.rig, q.poses);
      return "{\"information\": " + toJson(p, q.rig) + ",\n\"core\": " + toJson(c, q.rig) + "}";
    }
    return toJson(p, q.rig);
  }
  if (q.mode == "select") {
    InformationModel m(q.rig, q.poses);
    const Selection s = selectGrid(m, q.select);
    Prediction verified;
    const bool verify = q.verify && !s.chosen.empty();
    if (verify) {
      std::vector<PlannedPose> chosen;
      for (int k : s.chosen) chosen.push_back(q.poses[k]);
      verified = predict(q.rig, chosen);
    }
    return toJson(s, m, q.poses, q.rig, verify ? &verified : nullptr);
  }
  if (q.mode == "verify") return toJson(planVerification(q.rig, q.poses, q.verification));
  return toJson(simulate(q.rig, q.poses, q.simulation), q.rig);
}

std::string toJson(const VerificationPlan& v) {
  std::ostringstream o;
  o << "{\"chosen\": " << jvec(v.chosen) << ", \"target_met\": " << (v.target_met ? "true" : "false")
    << ", \"threshold\": " << jnum(v.threshold) << ", \"seconds\": " << jnum(v.seconds) << ",\n \"cameras\": [";
  for (size_t c = 0; c < v.cameras.size(); ++c)
    o << (c ? ",\n   " : "\n   ") << "{\"name\": " << jstr(v.cameras[c]) << ", \"poses\": " << v.poses_per_camera[c]
      << ", \"mdc_rotation_arcsec\": " << jnum(v.mdc_rotation[c] / kArcsec)
      << ", \"mdc_translation_mm\": " << jnum(v.mdc_translation[c] * 1e3) << "}";
  o << "],\n \"notes\": " << jlist(v.notes) << "}";
  return o.str();
}

std::string toJson(const Prediction& p, const RigDescription&) {
  std::ostringstream o;
  o << "{" << predictionBody(p) << ",\n  \"corners_per_pose\": " << jvec(p.corners_per_pose) << ",\n  \"pose_notes\": "
    << jlist(p.pose_notes) << "}";
  return o.str();
}

std::string toJson(const Selection& s, const InformationModel& m, const std::vector<PlannedPose>&,
                   const RigDescription&, const Prediction* verified) {
  std::ostringstream o;
  o << "{\"chosen\": " << jvec(s.chosen) << ", \"target_met\": " << (s.target_met ? "true" : "false")
    << ", \"reachable\": " << (s.reachable ? "true" : "false") << ", \"seconds\": " << jnum(s.seconds)
    << ",\n \"valid_candidates\": ";
  int nv = 0;
  std::vector<int> cpp;
  for (int k = 0; k < m.numCandidates(); ++k) {
    nv += m.corners(k) > 0;
    cpp.push_back(m.corners(k));
  }
  o << nv << ", \"corners_per_candidate\": " << jvec(cpp);
  o << ",\n \"selected\": {" << predictionBody(s.selected) << "}";
  o << ",\n \"best_possible\": {" << predictionBody(s.best_possible) << "}";
  if (verified) o << ",\n \"verified\": {" << predictionBody(*verified) << "}";
  o << ",\n \"history\": [";
  for (size_t i = 0; i < s.history.size(); ++i)
    o << (i ? ", " : "") << "[" << s.history[i].first << ", " << jnum(s.history[i].second.rotationMax() / kArcsec) << ", "
      << jnum(s.history[i].second.translationMax() * 1e3) << "]";
  o << "]}";
  return o.str();
}

std::string toJson(const std::vector<SimulationRun>& runs, const RigDescription& rig) {
  std::ostringstream o;
  o << "{\"runs\": [";
  for (size_t i = 0; i < runs.size(); ++i) {
    const auto& r = runs[i];
    o << (i ? ",\n  " : "\n  ") << "{\"seed\": " << r.seed << ", \"ok\": " << (r.ok ? "true" : "false")
      << ", \"error\": " << jstr(r.error) << ", \"rms_px\": " << jnum(r.rms_px) << ", \"pairs\": [";
    for (size_t p = 0; p < r.pair_error.size(); ++p) {
      o << (p ? ", " : "") << "{\"rotation_error_arcsec\": " << jvec(r.pair_error[p].head<3>(), 1.0 / kArcsec)
        << ", \"translation_error_mm\": " << jvec(r.pair_error[p].tail<3>(), 1e3) << ", \"reported\": "
        << pairJson(r.pair_sigma[p]) << "}";
    }
    o << "], \"cameras\": [";
    for (size_t c = 0; c < r.intrinsic_error.size(); ++c)
      o << (c ? ", " : "") << "{\"name\": " << jstr(rig.cameras[c].name) << ", \"intrinsics_error\": "
        << jvec(r.intrinsic_error[c]) << ", \"intrinsics_sigma\": " << jvec(r.intrinsic_sigma[c]) << "}";
    o << "]}";
  }
  o << "]}";
  return o.str();
}

}  // namespace turntable_calibration_prediction
