#include "turntable_calibration_io/calibration_file.h"

#include "emit.h"
#include "turntable_calibration_io/atomic_file.h"

#include <turntable_calibration_core/board_yaml.h>
#include <turntable_calibration_core/exceptions.h>

#include <cmath>

namespace turntable_calibration {

using namespace yaml_keys;

namespace {

bool finite(const Eigen::Isometry3d& T) { return T.matrix().allFinite(); }

bool rigid(const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d R = T.linear();
  return finite(T) && (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() <= 1e-6 && R.determinant() > 0.0;
}

// What a reader would refuse, refused before anything is written.
void validate(const CalibrationFile& c, const std::string& what) {
  if (c.cameras.empty()) throw InvalidInput(what + ": no camera to write");
  if (c.platform_frame.empty()) throw InvalidInput(what + ": turntable_frame is empty");
  for (const auto& cc : c.cameras) {
    const std::string w = what + ": camera '" + cc.name + "'";
    if (cc.name.empty()) throw InvalidInput(what + ": a camera without a name");
    const auto& K = cc.intrinsics;
    if (!K.isFinite() || !(K.fx > 0.0) || !(K.fy > 0.0) || K.width <= 0 || K.height <= 0)
      throw InvalidInput(w + ": intrinsics not finite, or non-positive image size or focal length");
    if (!rigid(cc.T_platform_camera)) throw InvalidInput(w + ": T_platform_camera is not a finite rigid transform");
  }
}

// The contract keys of one camera (the one place they are written).
void emitContractCamera(YAML::Emitter& e, const CalibrationFileCamera& c) {
  const auto& K = c.intrinsics;
  e << YAML::Key << "image_width" << YAML::Value << K.width;
  e << YAML::Key << "image_height" << YAML::Value << K.height;
  e << YAML::Key << "camera_matrix" << YAML::Value;
  emit::seq(e, std::vector<double>{K.fx, 0.0, K.cx, 0.0, K.fy, K.cy, 0.0, 0.0, 1.0});
  e << YAML::Key << "distortion_model" << YAML::Value << toString(K.distortion_model);
  e << YAML::Key << "distortion_coefficients" << YAML::Value;
  emit::seq(e, K.distortionCoefficients());
  e << YAML::Key << "T_platform_camera" << YAML::Value;
  emit::matrix4(e, c.T_platform_camera);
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

std::string topicOf(const ResultFileContext& ctx, const std::string& name) {
  const auto it = ctx.image_topics.find(name);
  return it != ctx.image_topics.end() ? it->second : "/" + name + "/image_raw";
}

}  // namespace

const CalibrationFileCamera* CalibrationFile::camera(const std::string& name) const {
  for (const auto& c : cameras)
    if (c.name == name) return &c;
  return nullptr;
}

Eigen::Isometry3d CalibrationFile::cameraToCamera(const std::string& from, const std::string& to) const {
  const auto* a = camera(from);
  const auto* b = camera(to);
  if (!a || !b) throw InvalidInput("calibration has no camera '" + std::string(a ? to : from) + "'");
  return a->T_platform_camera.inverse() * b->T_platform_camera;
}

CalibrationFile parseCalibrationYaml(const std::string& text_in, const std::string& source, RaiseFn raise,
                                     const std::string& sep) {
  const Key root = parse(text_in, source, raise, sep);
  if (!root.node.IsMap()) root.fail(KeyError::kWrongType, "expected a map at the top level");
  CalibrationFile c;
  c.platform_frame = yaml_keys::text(root, "turntable_frame", c.platform_frame);
  c.method = yaml_keys::text(root, "method", "");
  const Key cams = child(root, "cameras");
  if (!cams.node.IsMap() || cams.node.size() == 0) cams.fail(KeyError::kWrongType, "expected a map of cameras");
  for (const auto& [name, k] : entries(cams)) {
    CalibrationFileCamera cc;
    cc.name = name;
    auto& K = cc.intrinsics;
    K.width = integer(child(k, "image_width"));
    K.height = integer(child(k, "image_height"));
    const auto m = numbers(child(k, "camera_matrix"), 9);
    K.fx = m[0];
    K.cx = m[2];
    K.fy = m[4];
    K.cy = m[5];
    DistortionModel lens = DistortionModel::kPlumbBob;  // absent: plumb_bob (older files)
    if (has(k, "distortion_model")) {
      const Key dm = child(k, "distortion_model");
      const std::string model = text(dm);
      try {
        lens = distortionModelFromString(model);
      } catch (const CalibrationError&) {
        dm.fail("supported: plumb_bob, rational_polynomial, equidistant; got '" + model + "'");
      }
    }
    K.setDistortion(lens, numbers(child(k, "distortion_coefficients"), numDistortionCoefficients(lens)));
    if (!(K.fx > 0.0) || !(K.fy > 0.0) || K.width <= 0 || K.height <= 0)
      k.fail("image size and focal lengths must be positive");
    cc.T_platform_camera = rigidMatrix(child(k, "T_platform_camera"));
    cc.model = cameraModelKindOf(lens);
    if (has(k, "model")) {
      const Key mk = child(k, "model");
      try {
        cc.model = cameraModelKindFromString(text(mk));
      } catch (const CalibrationError& e) {
        mk.fail(e.what());
      }
      if (distortionModelOf(cc.model) != lens)
        mk.fail("model " + toString(cc.model) + " does not fit distortion_model " + toString(lens));
    }
    cc.image_topic = yaml_keys::text(k, "image_topic", "");
    cc.num_views = yaml_keys::integer(k, "num_views", 0);
    cc.time_offset_s = yaml_keys::number(k, "time_offset_s", 0.0);
    cc.time_offset_sigma_s = yaml_keys::number(k, "time_offset_sigma_s", cc.time_offset_sigma_s);
    cc.time_offset_estimated = yaml_keys::boolean(k, "time_offset_estimated", false);
    cc.rolling_shutter_line_delay_us = yaml_keys::number(k, "rolling_shutter_line_delay_us", 0.0);
    cc.rolling_shutter_line_delay_sigma_us =
        yaml_keys::number(k, "rolling_shutter_line_delay_sigma_us", cc.rolling_shutter_line_delay_sigma_us);
    cc.rolling_shutter_line_delay_estimated = yaml_keys::boolean(k, "rolling_shutter_line_delay_estimated", false);
    if (has(k, "rotation_spread_rad")) {
      const auto v = numbers(child(k, "rotation_spread_rad"), 3);
      cc.rotation_spread_rad = Eigen::Vector3d(v[0], v[1], v[2]);
    }
    if (has(k, "translation_spread_m")) {
      const auto v = numbers(child(k, "translation_spread_m"), 3);
      cc.translation_spread_m = Eigen::Vector3d(v[0], v[1], v[2]);
    }
    c.cameras.push_back(cc);
  }
  if (has(root, "turntable")) {
    const Key t = map(child(root, "turntable"));
    auto part = [&](const char* name, double* v) {
      if (!has(t, name)) return;
      const Key p = map(child(t, name));
      const Key value = child(p, "value");
      if (value.node.IsScalar() && value.node.Scalar() == "unobservable") return;
      *v = number(value);
    };
    part("non_orthogonality", &c.turntable.non_orthogonality);
    part("axis_offset", &c.turntable.axis_offset);
    part("outer_scale", &c.turntable.outer_scale);
    part("inner_scale", &c.turntable.inner_scale);
  }
  if (has(root, "boards")) {
    const Key bl = sequence(child(root, "boards"));
    for (std::size_t i = 0; i < bl.node.size(); ++i) {
      const Key b = map(element(bl, i));
      BoardSpec spec;
      if (hasExtendedBoardKeys(b)) {
        spec = readBoard(b);  // a ChArUco board or an AprilGrid (board_yaml.h)
      } else {
        const auto ic = integers(child(b, "inner_corners"), 2);
        spec.cols = ic[0];
        spec.rows = ic[1];
        spec.square_size = number(child(b, "square_size"));
      }
      c.boards.push_back(spec);
    }
  }
  c.sigma0_px = yaml_keys::number(root, "sigma0_px", 0.0);
  c.covariance_sigma_px = yaml_keys::number(root, "covariance_sigma_px", 0.0);
  if (has(root, "model_covariance")) {
    const Key mc = map(child(root, "model_covariance"));
    c.covariance_parameters = yaml_keys::texts(child(mc, "parameters"));
    const std::size_t n = c.covariance_parameters.size();
    const auto v = yaml_keys::numbers(child(mc, "matrix"), n * n);
    c.covariance.resize(static_cast<int>(n), static_cast<int>(n));
    for (std::size_t a = 0; a < n; ++a)
      for (std::size_t b = 0; b < n; ++b) c.covariance(a, b) = v[a * n + b];
  }
  return c;
}

CalibrationFile readCalibrationFile(const std::string& path, RaiseFn raise, const std::string& sep) {
  return parseCalibrationYaml(yaml_keys::readText(path, "the calibration file", raise), path, raise, sep);
}

std::string calibrationFileYaml(const CalibrationFile& c, const std::string& header_comment, int precision) {
  validate(c, "calibration file");
  YAML::Emitter e;
  e.SetDoublePrecision(precision);
  e << YAML::BeginMap;
  e << YAML::Key << "turntable_frame" << YAML::Value << c.platform_frame;
  if (!c.method.empty()) e << YAML::Key << "method" << YAML::Value << c.method;
  e << YAML::Key << "cameras" << YAML::Value << YAML::BeginMap;
  for (const auto& cc : c.cameras) {
    e << YAML::Key << cc.name << YAML::Value << YAML::BeginMap;
    emitContractCamera(e, cc);
    if (cc.num_views > 0) {
      e << YAML::Key << "num_views" << YAML::Value << cc.num_views;
      e << YAML::Key << "rotation_spread_rad" << YAML::Value;
      emit::seq(e, std::vector<double>{cc.rotation_spread_rad.x(), cc.rotation_spread_rad.y(), cc.rotation_spread_rad.z()});
      e << YAML::Key << "translation_spread_m" << YAML::Value;
      emit::seq(e, std::vector<double>{cc.translation_spread_m.x(), cc.translation_spread_m.y(),
                                       cc.translation_spread_m.z()});
    }
    e << YAML::EndMap;
  }
  e << YAML::EndMap << YAML::EndMap;
  return header_comment + e.c_str() + "\n";
}

void writeCalibrationFile(const std::string& path, const CalibrationFile& c, const std::string& header_comment) {
  writeFileAtomically(path, calibrationFileYaml(c, header_comment), false);
}

CalibrationFile toCalibrationFile(const CalibrationResult& R, const ResultFileContext& ctx) {
  CalibrationFile f;
  f.platform_frame = ctx.turntable_frame;
  for (const auto& c : R.cameras) {
    CalibrationFileCamera cc;
    cc.name = c.name;
    cc.model = c.model;
    cc.intrinsics = c.intrinsics;
    cc.T_platform_camera = c.T_platform_camera;
    cc.image_topic = topicOf(ctx, c.name);
    f.cameras.push_back(cc);
  }
  return f;
}

std::string calibrationResultYaml(const CalibrationResult& R, const ResultFileContext& ctx) {
  const CalibrationFile contract = toCalibrationFile(R, ctx);
  validate(contract, "calibration.yaml");
  YAML::Emitter e;
  e.SetDoublePrecision(12);
  e << YAML::BeginMap;
  e << YAML::Key << "turntable_frame" << YAML::Value << ctx.turntable_frame;
  e << YAML::Key << "cameras" << YAML::Value << YAML::BeginMap;
  for (size_t i = 0; i < R.cameras.size(); ++i) {
    const auto& c = R.cameras[i];
    e << YAML::Key << c.name << YAML::Value << YAML::BeginMap;
    emitContractCamera(e, contract.cameras[i]);
    // Extensions (the keys above are the contract).
    e << YAML::Key << "model" << YAML::Value << toString(c.model);
    e << YAML::Key << "image_topic" << YAML::Value << contract.cameras[i].image_topic;
    e << YAML::Key << "rms_px" << YAML::Value << c.rms_px;
    e << YAML::Key << "num_images" << YAML::Value << c.num_images;
    e << YAML::Key << "num_corners" << YAML::Value << c.num_corners;
    if (!c.time_offset.name.empty()) {
      // The camera's time, where it is modelled (given or estimated; CameraResult).
      auto emitTime = [&](const ParameterEstimate& p, const std::string& key, const std::string& unit) {
        e << YAML::Key << key + "_" + unit << YAML::Value << p.value;
        if (!p.fixed && p.observable && std::isfinite(p.sigma))
          e << YAML::Key << key + "_sigma_" + unit << YAML::Value << p.sigma;
        e << YAML::Key << key + "_estimated" << YAML::Value << !p.fixed;
      };
      emitTime(c.time_offset, "time_offset", "s");
      emitTime(c.line_delay, "rolling_shutter_line_delay", "us");
    }
    e << YAML::Key << "intrinsics" << YAML::Value << YAML::BeginMap;
    for (const auto& p : c.intrinsic_parameters) emitEstimate(e, p);
    e << YAML::EndMap;
    e << YAML::Key << "T_platform_camera_parameters" << YAML::Value << YAML::BeginMap;
    for (const auto& p : c.pose_parameters) emitEstimate(e, p);
    e << YAML::EndMap;
    if (!c.projection_uncertainty.empty()) {
      // A contract other tools read (issue 16): the 1-sigma of the projection of a point at
      // distance_m, sigma_px[row v][column u]; null where the pixel has no ray.
      const auto& pu = c.projection_uncertainty;
      e << YAML::Key << "projection_uncertainty" << YAML::Value << YAML::BeginMap;
      e << YAML::Key << "distance_m" << YAML::Value << pu.distance_m;
      e << YAML::Key << "u" << YAML::Value;
      emit::seq(e, pu.u);
      e << YAML::Key << "v" << YAML::Value;
      emit::seq(e, pu.v);
      e << YAML::Key << "sigma_px" << YAML::Value << YAML::BeginSeq;
      for (const auto& row : pu.sigma_px) {
        e << YAML::Flow << YAML::BeginSeq;
        for (double x : row) {
          if (std::isfinite(x))
            e << YAML::DoublePrecision(6) << x;
          else
            e << YAML::Null;
        }
        e << YAML::EndSeq;
      }
      e << YAML::EndSeq;
      e << YAML::EndMap;
    }
    e << YAML::EndMap;
  }
  e << YAML::EndMap;
  e << YAML::Key << "camera_to_camera" << YAML::Value << YAML::BeginSeq;
  for (const auto& rp : R.camera_to_camera) {
    e << YAML::BeginMap;
    e << YAML::Key << "from" << YAML::Value << rp.from << YAML::Key << "to" << YAML::Value << rp.to;
    e << YAML::Key << "T_from_to" << YAML::Value;
    emit::matrix4(e, rp.T_from_to);
    e << YAML::Key << "rotation_sigma_rad" << YAML::Value;
    emit::seq(e, std::vector<double>{rp.rotation_sigma[0], rp.rotation_sigma[1], rp.rotation_sigma[2]});
    e << YAML::Key << "translation_sigma_m" << YAML::Value;
    emit::seq(e, std::vector<double>{rp.translation_sigma[0], rp.translation_sigma[1], rp.translation_sigma[2]});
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
    if (p.camera >= 0) e << YAML::Key << "camera" << YAML::Value << R.cameras.at(p.camera).name;
    emitBoardKeys(e, p.board);
    e << YAML::Key << "num_images" << YAML::Value << p.num_images;
    e << YAML::Key << "T_base_board" << YAML::Value;
    emit::matrix4(e, p.T_base_board);
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  e << YAML::Key << "rms_px" << YAML::Value << R.rms_px;
  e << YAML::Key << "sigma0_px" << YAML::Value << R.sigma0_px;
  if (R.covariance_sigma_px > 0 && R.covariance_sigma_px != R.sigma0_px)  // sigma0 less the angles' share
    e << YAML::Key << "covariance_sigma_px" << YAML::Value << R.covariance_sigma_px;
  if (!R.model_covariance_parameters.empty()) {
    // The joint covariance of the camera and turntable parameters (a re-verification's uncertainty
    // of the stored model): parameter names as the calibration's ("cam1.fx",
    // "cam1.T_platform_camera.rx", ...), the matrix row-major.
    const auto n = static_cast<Eigen::Index>(R.model_covariance_parameters.size());
    std::vector<double> m;
    for (Eigen::Index a = 0; a < n; ++a)
      for (Eigen::Index b = 0; b < n; ++b) m.push_back(R.model_covariance(a, b));
    e << YAML::Key << "model_covariance" << YAML::Value << YAML::BeginMap;
    e << YAML::Key << "parameters" << YAML::Value;
    emit::seq(e, R.model_covariance_parameters);
    e << YAML::Key << "matrix" << YAML::Value;
    emit::seq(e, m);
    e << YAML::EndMap;
  }
  emit::choicesAndFit(e, R);
  e << YAML::Key << "num_observations" << YAML::Value << ctx.num_observations;
  e << YAML::Key << "num_residuals" << YAML::Value << R.num_residuals;
  e << YAML::Key << "num_parameters" << YAML::Value << R.num_parameters;
  e << YAML::Key << "rank" << YAML::Value << R.rank;
  e << YAML::Key << "num_outliers" << YAML::Value << R.num_outliers;
  e << YAML::Key << "warnings" << YAML::Value << YAML::BeginSeq;
  for (const auto& w : R.warnings) e << w;
  e << YAML::EndSeq;
  e << YAML::Key << "created" << YAML::Value << (ctx.created.empty() ? isoTimeUtc() : ctx.created);
  e << YAML::EndMap;
  return std::string("# Turntable multi-camera calibration. T_platform_camera maps points from the camera's optical\n"
                     "# frame to the platform frame (row-major 4x4, metres). Sigmas are 1-sigma.\n") +
         e.c_str() + "\n";
}

namespace emit {

void fitCheck(YAML::Emitter& e, const FitCheck& f) {
  e << YAML::BeginMap;
  e << YAML::Key << "passed" << YAML::Value << f.passed();
  const std::string advice = f.advice();
  if (!advice.empty()) e << YAML::Key << "advice" << YAML::Value << advice;
  e << YAML::Key << "left_out" << YAML::Value;
  seq(e, f.left_out);
  e << YAML::Key << "cameras" << YAML::Value << YAML::BeginMap;
  for (const auto& c : f.cameras) {
    e << YAML::Key << c.camera << YAML::Value << YAML::BeginMap;
    e << YAML::Key << "passed" << YAML::Value << c.passed();
    e << YAML::Key << "num_images" << YAML::Value << c.num_images;
    e << YAML::Key << "rms_px" << YAML::Value << c.rms_px;
    e << YAML::Key << "free_rms_px" << YAML::Value << c.free_rms_px;
    e << YAML::Key << "noise_px" << YAML::Value << c.noise_px;
    e << YAML::Key << "corner_sigma_px" << YAML::Value << c.corner_sigma_px;
    e << YAML::Key << "pose_ratio" << YAML::Value << c.pose_ratio;
    e << YAML::Key << "pose_ratio_limit" << YAML::Value << c.pose_ratio_limit;
    e << YAML::Key << "pose_dof" << YAML::Value << c.pose_dof;
    e << YAML::Key << "angle_share" << YAML::Value << c.angle_share;
    e << YAML::Key << "lens_pattern_px" << YAML::Value << c.lens_pattern_px;
    e << YAML::Key << "lens_ratio" << YAML::Value << c.lens_ratio;
    e << YAML::Key << "error_correlation" << YAML::Value << c.error_correlation;
    e << YAML::Key << "error_correlation_z" << YAML::Value << c.error_correlation_z;
    e << YAML::Key << "error_correlation_radius_px" << YAML::Value << c.error_correlation_radius_px;
    e << YAML::Key << "variance_inflation" << YAML::Value << c.variance_inflation;
    if (!c.correlation_by_radius.empty()) {
      e << YAML::Key << "error_correlation_by_radius" << YAML::Value << YAML::Flow << c.correlation_by_radius;
      e << YAML::Key << "error_correlation_z_by_radius" << YAML::Value << YAML::Flow << c.correlation_z_by_radius;
    }
    if (!c.alternative_model.empty()) {
      e << YAML::Key << "alternative_model" << YAML::Value << c.alternative_model;
      e << YAML::Key << "alternative_rms_px" << YAML::Value << c.alternative_rms_px;
    }
    if (!c.explanation.empty()) {
      e << YAML::Key << "explanation" << YAML::Value << c.explanation;
      e << YAML::Key << "explained_share" << YAML::Value << c.explained_share;
      if (!c.step_first_image.empty()) {
        e << YAML::Key << "moved_between" << YAML::Value;
        seq(e, std::vector<std::string>{c.step_last_before, c.step_first_image});
        e << YAML::Key << "move_rotation_rad" << YAML::Value << c.step_rotation_rad;
        e << YAML::Key << "move_translation_m" << YAML::Value << c.step_translation_m;
      }
      if (c.scale_error != 0.0) e << YAML::Key << "scale_error" << YAML::Value << c.scale_error;
    }
    if (!c.collateral_of.empty()) e << YAML::Key << "collateral_of" << YAML::Value << c.collateral_of;
    e << YAML::Key << "outlier_images" << YAML::Value;
    seq(e, c.outlier_images);
    e << YAML::Key << "summary" << YAML::Value << c.summary;
    e << YAML::Key << "causes" << YAML::Value << YAML::BeginSeq;
    for (const auto& s : c.causes) e << s;
    e << YAML::EndSeq;
    if (!c.advice.empty()) e << YAML::Key << "advice" << YAML::Value << c.advice;
    e << YAML::EndMap;
  }
  e << YAML::EndMap << YAML::EndMap;
}

void choicesAndFit(YAML::Emitter& e, const CalibrationResult& R) {
  if (!R.model_choices.empty()) {
    e << YAML::Key << "model_choices" << YAML::Value;
    modelChoices(e, R.model_choices);
  }
  if (R.fit.checked) {
    e << YAML::Key << "fit_check" << YAML::Value;
    fitCheck(e, R.fit);
  }
}

void modelChoices(YAML::Emitter& e, const std::vector<ModelChoice>& choices) {
  e << YAML::BeginMap;
  for (const auto& m : choices) {
    std::vector<std::string> names;
    for (auto k : m.candidates) names.push_back(toString(k));
    e << YAML::Key << m.camera << YAML::Value << YAML::BeginMap;
    e << YAML::Key << "chosen" << YAML::Value << toString(m.chosen);
    e << YAML::Key << "candidates" << YAML::Value;
    seq(e, names);
    e << YAML::Key << "heldout_rms_px" << YAML::Value;
    seq(e, m.heldout_rms_px);
    e << YAML::Key << "fit_rms_px" << YAML::Value;
    seq(e, m.fit_rms_px);
    e << YAML::Key << "summary" << YAML::Value << m.summary;
    e << YAML::EndMap;
  }
  e << YAML::EndMap;
}

}  // namespace emit

std::string calibrationFailedYaml(const CalibrationResult& R) {
  YAML::Emitter e;
  e << YAML::BeginMap << YAML::Key << "usable" << YAML::Value << false << YAML::Key << "errors" << YAML::Value
    << YAML::BeginSeq;
  for (const auto& s : R.errors) e << s;
  e << YAML::EndSeq << YAML::Key << "warnings" << YAML::Value << YAML::BeginSeq;
  for (const auto& s : R.warnings) e << s;
  e << YAML::EndSeq;
  emit::choicesAndFit(e, R);
  e << YAML::Key << "created" << YAML::Value << isoTimeUtc() << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

}  // namespace turntable_calibration
