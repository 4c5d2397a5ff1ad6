#include "turntable_calibration_io/observations_file.h"

#include "emit.h"
#include "turntable_calibration_io/atomic_file.h"

#include <turntable_calibration_core/board_yaml.h>
#include <turntable_calibration_core/exceptions.h>
#include <turntable_calibration_core/yaml_keys.h>

#include <cmath>
#include <map>

namespace turntable_calibration {

using namespace yaml_keys;

std::string observationsYaml(const PreparedData& data, const std::string& turntable_frame) {
  for (size_t k = 0; k < data.observations.size(); ++k) {
    const auto& o = data.observations[k];
    if (o.camera < 0 || o.camera >= static_cast<int>(data.cameras.size()) || o.placement < 0 ||
        o.placement >= static_cast<int>(data.placements.size()))
      throw InvalidInput("observations[" + std::to_string(k) + "] (" + o.image_id +
                         "): camera or placement index out of range");
    if (o.corners.size() != o.corner_ids.size())
      throw InvalidInput("observations[" + std::to_string(k) + "] (" + o.image_id + "): corners and ids differ in length");
  }
  YAML::Emitter e;
  e.SetDoublePrecision(10);
  e << YAML::BeginMap;
  e << YAML::Key << "format" << YAML::Value << 1;
  e << YAML::Key << "turntable_frame" << YAML::Value << turntable_frame;
  e << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (size_t c = 0; c < data.cameras.size(); ++c) {
    const auto& s = data.cameras[c];
    const auto& K = s.initial;
    e << YAML::BeginMap;
    e << YAML::Key << "name" << YAML::Value << s.name;
    e << YAML::Key << "model" << YAML::Value << (s.choose_model ? std::string("auto") : toString(s.model));
    e << YAML::Key << "image_width" << YAML::Value << K.width;
    e << YAML::Key << "image_height" << YAML::Value << K.height;
    e << YAML::Key << "initial_camera_matrix" << YAML::Value;
    emit::seq(e, std::vector<double>{K.fx, 0.0, K.cx, 0.0, K.fy, K.cy, 0.0, 0.0, 1.0});
    e << YAML::Key << "initial_distortion_model" << YAML::Value << toString(K.distortion_model);
    e << YAML::Key << "initial_distortion" << YAML::Value;
    emit::seq(e, K.distortionCoefficients());
    e << YAML::Key << "fixed" << YAML::Value;
    emit::seq(e, s.fixed);
    if (c < data.intrinsics_source.size()) e << YAML::Key << "initial_source" << YAML::Value << data.intrinsics_source[c];
    if (c < data.stats.size()) {
      const auto& st = data.stats[c];
      e << YAML::Key << "stats" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "images" << YAML::Value
        << st.images << YAML::Key << "detected" << YAML::Value << st.detected << YAML::Key << "no_board" << YAML::Value
        << st.no_board << YAML::Key << "rejected_moving" << YAML::Value << st.rejected_moving << YAML::Key
        << "unpaired" << YAML::Value << st.unpaired << YAML::Key << "used" << YAML::Value << st.used << YAML::EndMap;
      if (st.skipped_load || st.outside_sweep || st.not_chosen || st.undecodable)  // a free-running camera's frames
        e << YAML::Key << "frames" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "skipped_load"
          << YAML::Value << st.skipped_load << YAML::Key << "outside_sweep" << YAML::Value << st.outside_sweep
          << YAML::Key << "not_chosen" << YAML::Value << st.not_chosen << YAML::Key << "undecodable" << YAML::Value
          << st.undecodable << YAML::EndMap;
    }
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  e << YAML::Key << "placements" << YAML::Value << YAML::BeginSeq;
  for (const auto& p : data.placements) {
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << p.name;
    emitBoardKeys(e, p.board);
    e << YAML::EndMap;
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
    if (o.outer_sigma > 0 || o.inner_sigma > 0) {  // 1-sigma of the paired angles (rad): the covariance's angle term
      e << YAML::Key << "angle_sigmas" << YAML::Value << YAML::Flow << YAML::BeginSeq << o.outer_sigma << o.inner_sigma
        << YAML::EndSeq;
      if (o.angle_group >= 0) e << YAML::Key << "angle_group" << YAML::Value << o.angle_group;
    }
    if (o.outer_rate != 0.0 || o.inner_rate != 0.0)  // rad/s at the angles' moment (paired at speed)
      e << YAML::Key << "angle_rates" << YAML::Value << YAML::Flow << YAML::BeginSeq << o.outer_rate << o.inner_rate
        << YAML::EndSeq;
    if (!o.angle_sample_stamps.empty()) {
      // Paired at speed: the joint-state samples of the fit (their stamps: a sample is known by
      // its stamp), its weights and one sample's noise (rad): the covariance's shared angle errors.
      e << YAML::Key << "angle_samples" << YAML::Value << YAML::Flow << YAML::BeginMap;
      e << YAML::Key << "stamps" << YAML::Value << YAML::Flow << YAML::BeginSeq;
      for (const double t : o.angle_sample_stamps) e << YAML::DoublePrecision(17) << t;
      e << YAML::EndSeq;
      e << YAML::Key << "weights" << YAML::Value << YAML::Flow << YAML::BeginSeq;
      for (const double w : o.angle_sample_weights) e << YAML::DoublePrecision(17) << w;
      e << YAML::EndSeq;
      e << YAML::Key << "sigma" << YAML::Value << o.angle_sample_sigma << YAML::EndMap;
    }
    e << YAML::Key << "ids" << YAML::Value;
    emit::seq(e, o.corner_ids);
    e << YAML::Key << "corners" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const auto& p : o.corners) e << p.x() << p.y();
    e << YAML::EndSeq;
    if (!o.corner_sigmas.empty()) {  // the detector's 1-sigma per corner (px): the solve's weights
      e << YAML::Key << "sigmas" << YAML::Value << YAML::Flow << YAML::BeginSeq;
      for (const double s : o.corner_sigmas) e << s;
      e << YAML::EndSeq;
    }
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  e << YAML::Key << "rejected" << YAML::Value << YAML::BeginSeq;
  for (const auto& r : data.rejections)
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "camera" << YAML::Value << r.camera << YAML::Key << "stamp"
      << YAML::Value << YAML::DoublePrecision(16) << r.stamp << YAML::Key << "reason" << YAML::Value << r.reason << YAML::EndMap;
  e << YAML::EndSeq;
  e << YAML::EndMap;
  return std::string("# Detections paired with the settled turntable angles (radians); corners as flat [u0, v0, u1, v1, ...]; sigmas: 1-sigma per corner (px); angle_sigmas: 1-sigma of the paired angles (rad), one error per angle_group\n") +
         e.c_str() + "\n";
}

PreparedData parseObservationsYaml(const std::string& text_in, const std::string& source) {
  const Key root = parse(text_in, source);
  if (!root.node.IsMap()) root.fail(KeyError::kWrongType, "expected a map at the top level (a malformed observations file)");
  {
    const Key f = child(root, "format");
    if (integer(f) != 1) f.fail("expected 1 (this observations file is of another format)");
  }
  PreparedData P;
  std::map<std::string, int> cam_index, placement_index;
  const Key cams = sequence(child(root, "cameras"));
  for (std::size_t i = 0; i < cams.node.size(); ++i) {
    const Key c = element(cams, i);
    CameraSetup s;
    s.name = text(child(c, "name"));
    {
      const Key mk = child(c, "model");
      try {
        s.choose_model = text(mk) == "auto";
        if (!s.choose_model) s.model = cameraModelKindFromString(text(mk));
      } catch (const CalibrationError& e) {
        mk.fail(std::string(e.what()) + " or auto");
      }
    }
    s.initial.width = integer(child(c, "image_width"));
    s.initial.height = integer(child(c, "image_height"));
    const auto K = numbers(child(c, "initial_camera_matrix"), 9);
    DistortionModel lens = DistortionModel::kPlumbBob;  // absent: plumb_bob (older files)
    if (has(c, "initial_distortion_model")) {
      const Key dm = child(c, "initial_distortion_model");
      try {
        lens = distortionModelFromString(text(dm));
      } catch (const CalibrationError& e) {
        dm.fail(e.what());
      }
    }
    s.initial.fx = K[0]; s.initial.cx = K[2]; s.initial.fy = K[4]; s.initial.cy = K[5];
    s.initial.setDistortion(lens, numbers(child(c, "initial_distortion"), numDistortionCoefficients(lens)));
    if (has(c, "fixed")) s.fixed = texts(child(c, "fixed"));
    if (cam_index.count(s.name)) child(c, "name").fail("camera " + s.name + " is listed twice");
    cam_index[s.name] = static_cast<int>(P.cameras.size());
    P.cameras.push_back(s);
    P.intrinsics_source.push_back(yaml_keys::text(c, "initial_source", "observations file"));
    P.stats.emplace_back();
  }
  const Key pls = sequence(child(root, "placements"));
  for (std::size_t i = 0; i < pls.node.size(); ++i) {
    const Key p = element(pls, i);
    PlacementSetup ps;
    ps.name = text(child(p, "name"));
    if (hasExtendedBoardKeys(p)) {
      ps.board = readBoard(p);  // a ChArUco board or an AprilGrid (board_yaml.h)
    } else {
      const auto ic = integers(child(p, "inner_corners"), 2);
      ps.board.cols = ic[0];
      ps.board.rows = ic[1];
      ps.board.square_size = number(child(p, "square_size"));
    }
    if (placement_index.count(ps.name)) child(p, "name").fail("placement " + ps.name + " is listed twice");
    placement_index[ps.name] = static_cast<int>(P.placements.size());
    P.placements.push_back(ps);
  }
  const Key obs = sequence(child(root, "observations"));
  for (std::size_t k = 0; k < obs.node.size(); ++k) {
    const Key o = element(obs, k);
    Observation ob;
    ob.image_id = text(child(o, "image"));
    const Key ck = child(o, "camera"), pk = child(o, "placement");
    const std::string cam = text(ck), pl = text(pk);
    if (!cam_index.count(cam)) ck.fail("unknown camera " + cam);
    if (!placement_index.count(pl)) pk.fail("unknown placement " + pl);
    ob.camera = cam_index[cam];
    ob.placement = placement_index[pl];
    ob.stamp = number(child(o, "stamp"));
    ob.outer = number(child(o, "outer"));
    ob.inner = number(child(o, "inner"));
    if (has(o, "angle_sigmas")) {
      const Key ak = child(o, "angle_sigmas");
      const auto a = numbers(ak);
      if (a.size() != 2) ak.fail("expected [outer, inner] (rad)");
      for (const double v : a)
        if (!(v >= 0) || !std::isfinite(v)) ak.fail("an angle sigma must be finite and >= 0 (rad)");
      ob.outer_sigma = a[0];
      ob.inner_sigma = a[1];
    }
    if (has(o, "angle_group")) {
      ob.angle_group = integer(child(o, "angle_group"));
    }
    if (has(o, "angle_rates")) {  // absent (older files, images paired at a standstill): 0
      const Key rk = child(o, "angle_rates");
      const auto v = numbers(rk);
      if (v.size() != 2) rk.fail("expected [outer, inner] (rad/s)");
      for (const double x : v)
        if (!std::isfinite(x)) rk.fail("an angular velocity must be finite (rad/s)");
      ob.outer_rate = v[0];
      ob.inner_rate = v[1];
    }
    if (has(o, "angle_samples")) {  // absent (older files, images paired at a standstill): none
      const Key sk = child(o, "angle_samples");
      ob.angle_sample_stamps = numbers(child(sk, "stamps"));
      ob.angle_sample_weights = numbers(child(sk, "weights"));
      if (ob.angle_sample_weights.size() != ob.angle_sample_stamps.size())
        sk.fail("stamps and weights differ in length");
      ob.angle_sample_sigma = number(child(sk, "sigma"));
      if (!(ob.angle_sample_sigma >= 0)) sk.fail("sigma must be >= 0 (rad)");
    }
    ob.corner_ids = integers(child(o, "ids"));
    const Key ck2 = child(o, "corners");
    const auto flat = numbers(ck2);
    if (flat.size() != 2 * ob.corner_ids.size()) ck2.fail("corners and ids differ in length");
    for (size_t i = 0; i < ob.corner_ids.size(); ++i) ob.corners.emplace_back(flat[2 * i], flat[2 * i + 1]);
    if (has(o, "sigmas")) {
      const Key sk = child(o, "sigmas");
      ob.corner_sigmas = numbers(sk);
      if (ob.corner_sigmas.size() != ob.corner_ids.size()) sk.fail("sigmas and ids differ in length");
      for (const double s : ob.corner_sigmas)
        if (!(s > 0) || !std::isfinite(s)) sk.fail("a corner sigma must be positive and finite");
    }
    ++P.stats[ob.camera].used;
    P.observations.push_back(ob);
  }
  return P;
}

PreparedData readObservationsFile(const std::string& path) {
  return parseObservationsYaml(yaml_keys::readText(path, "the observations file"), path);
}

}  // namespace turntable_calibration
