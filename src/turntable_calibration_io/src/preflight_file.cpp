#include "turntable_calibration_io/preflight_file.h"

#include "turntable_calibration_io/atomic_file.h"
#include "emit.h"

#include <yaml-cpp/yaml.h>

namespace turntable_calibration {

namespace {
constexpr double kArcsecPerRad = 180.0 * 3600.0 / 3.14159265358979323846;
constexpr double kDegPerRad = 180.0 / 3.14159265358979323846;

// NaN as YAML's .nan (yaml-cpp writes it so), numbers otherwise.
void num(YAML::Emitter& e, const char* key, double v) { e << YAML::Key << key << YAML::Value << v; }

void ringing(YAML::Emitter& e, const RingingFit& r) {
  e << YAML::BeginMap;
  e << YAML::Key << "resolved" << YAML::Value << r.resolved;
  num(e, "amplitude_arcsec", r.amplitude * kArcsecPerRad);
  num(e, "frequency_hz", r.frequency_hz);
  num(e, "time_constant_s", r.time_constant_s);
  num(e, "residual_rms_arcsec", r.residual_rms * kArcsecPerRad);
  e << YAML::Key << "samples" << YAML::Value << r.samples;
  e << YAML::Key << "note" << YAML::Value << r.note;
  e << YAML::EndMap;
}

void axis(YAML::Emitter& e, const PreflightAxis& a) {
  e << YAML::BeginMap << YAML::Key << "name" << YAML::Value << a.name;
  e << YAML::Key << "noise" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "measured" << YAML::Value << a.noise_measured;
  num(e, "sample_sigma_arcsec", a.noise.sample_sigma * kArcsecPerRad);
  num(e, "window_mean_sigma_arcsec", a.noise.window_mean_sigma * kArcsecPerRad);
  num(e, "white_window_mean_sigma_arcsec", a.noise.white_window_mean_sigma * kArcsecPerRad);
  num(e, "drift_arcsec_per_s", a.noise.drift_rate * kArcsecPerRad);
  e << YAML::Key << "samples" << YAML::Value << a.noise.samples;
  e << YAML::Key << "windows" << YAML::Value << a.noise.windows;
  e << YAML::Key << "note" << YAML::Value << a.noise_note;
  e << YAML::EndMap;
  e << YAML::Key << "moves" << YAML::Value << YAML::BeginSeq;
  for (const auto& m : a.moves) {
    e << YAML::BeginMap;
    num(e, "target_deg", m.target * kDegPerRad);
    num(e, "step_deg", m.step * kDegPerRad);
    e << YAML::Key << "success" << YAML::Value << m.success;
    e << YAML::Key << "message" << YAML::Value << m.message;
    num(e, "settle_time_s", m.settle_time);
    e << YAML::Key << "ringing" << YAML::Value;
    ringing(e, m.ringing);
    num(e, "left_at_settle_arcsec", m.left_at_settle * kArcsecPerRad);
    num(e, "reached_error_arcsec", m.reached_error * kArcsecPerRad);
    e << YAML::EndMap;
  }
  e << YAML::EndSeq << YAML::EndMap;
}

void camera(YAML::Emitter& e, const PreflightCamera& c) {
  e << YAML::BeginMap << YAML::Key << "name" << YAML::Value << c.name;
  e << YAML::Key << "first_pose_deg" << YAML::Value;
  emit::seq(e, std::vector<double>{c.first_outer * kDegPerRad, c.first_inner * kDegPerRad});
  e << YAML::Key << "captures" << YAML::Value << c.captures;
  e << YAML::Key << "failed" << YAML::Value << c.failed;
  e << YAML::Key << "failures" << YAML::Value << YAML::BeginSeq;
  for (const auto& f : c.failures) e << f;
  e << YAML::EndSeq;
  num(e, "trigger_round_trip_ms", c.trigger_round_trip * 1e3);
  num(e, "delivery_ms", c.delivery * 1e3);
  e << YAML::Key << "clock" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "measured" << YAML::Value << c.clock.measured;
  num(e, "one_way_offset_ms", c.clock.measured ? c.clock.one_way_offset * 1e3 : NAN);
  e << YAML::Key << "bracketed" << YAML::Value << c.clock.bracketed;
  num(e, "lower_ms", c.clock.bracketed ? c.clock.lower * 1e3 : NAN);
  num(e, "upper_ms", c.clock.bracketed ? c.clock.upper * 1e3 : NAN);
  e << YAML::Key << "triggers" << YAML::Value << c.clock.triggers;
  e << YAML::EndMap;
  e << YAML::Key << "images" << YAML::Value << c.images;
  e << YAML::Key << "board" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "seen" << YAML::Value << c.board_seen;
  e << YAML::Key << "corners" << YAML::Value << c.corners;
  e << YAML::Key << "corners_total" << YAML::Value << c.corners_total;
  num(e, "coverage", c.coverage);
  num(e, "sharpness", c.sharpness);
  e << YAML::Key << "reason" << YAML::Value << c.board_reason;
  e << YAML::EndMap;
  e << YAML::Key << "corner_noise" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "measured" << YAML::Value << c.spread_measured;
  num(e, "sigma_px", c.spread_measured ? c.spread.sigma_px : NAN);
  e << YAML::Key << "images" << YAML::Value << c.spread.images;
  e << YAML::Key << "corners" << YAML::Value << c.spread.corners;
  num(e, "max_shift_px", c.spread_measured ? c.spread.max_shift_px : NAN);
  num(e, "detector_sigma_px", c.detector_sigma);
  e << YAML::Key << "note" << YAML::Value << c.spread_note;
  e << YAML::EndMap << YAML::EndMap;
}
}  // namespace

std::string preflightMeasuredYaml(const PreflightMeasurement& m) {
  YAML::Emitter e;
  e.SetDoublePrecision(6);
  e << YAML::BeginMap << YAML::Key << "preflight_measured" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "format" << YAML::Value << 1;
  e << YAML::Key << "created" << YAML::Value << isoTimeUtc();
  e << YAML::Key << "bag" << YAML::Value << m.bag;
  num(e, "joint_state_rate_hz", m.joint_state_rate_hz);
  num(e, "window_s", m.window_s);
  e << YAML::Key << "axes" << YAML::Value << YAML::BeginSeq;
  for (const auto& a : m.axes) axis(e, a);
  e << YAML::EndSeq;
  e << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const auto& c : m.cameras) camera(e, c);
  e << YAML::EndSeq;
  e << YAML::Key << "problems" << YAML::Value << YAML::BeginSeq;
  for (const auto& p : m.problems) e << p;
  e << YAML::EndSeq;
  e << YAML::Key << "failed_moves" << YAML::Value << YAML::BeginSeq;
  for (const auto& p : m.failed_moves) e << p;
  e << YAML::EndSeq;
  e << YAML::Key << "assumed" << YAML::Value << YAML::BeginMap;
  num(e, "encoder_noise_arcsec", m.assumed.encoder_noise * kArcsecPerRad);
  num(e, "angle_accuracy_arcsec", m.assumed.angle_accuracy * kArcsecPerRad);
  num(e, "clock_warn_offset_s", m.assumed.warn_offset);
  num(e, "clock_max_offset_s", m.assumed.max_offset);
  num(e, "clock_max_latency_s", m.assumed.max_latency);
  num(e, "min_sharpness", m.assumed.min_sharpness);
  e << YAML::EndMap;
  e << YAML::EndMap << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

void writePreflightMeasured(const std::string& path, const PreflightMeasurement& m) {
  writeFileAtomically(path, "# What a preflight measured (rosrun turntable_calibration preflight_bag; "
                            "turntable_calibration_io/preflight_file.h)\n" + preflightMeasuredYaml(m), false);
}

}  // namespace turntable_calibration
