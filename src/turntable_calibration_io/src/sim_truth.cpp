#include "turntable_calibration_io/sim_truth.h"

#include "emit.h"
#include "turntable_calibration_io/atomic_file.h"

#include <turntable_calibration_core/board_yaml.h>

namespace turntable_calibration {

namespace {

void emitBoard(YAML::Emitter& e, const SimTruthBoard& b, bool with_name) {
  e << YAML::Flow << YAML::BeginMap;
  if (with_name) e << YAML::Key << "name" << YAML::Value << b.name;
  emitBoardKeys(e, b.board);
  e << YAML::Key << "T_base_board" << YAML::Value;
  emit::matrix4(e, b.T_base_board);
  e << YAML::EndMap;
}

}  // namespace

std::string simTruthYaml(const SimTruth& t) {
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  e << YAML::BeginMap;
  e << YAML::Key << "turntable" << YAML::Value << YAML::Flow << YAML::BeginMap;
  e << YAML::Key << "non_orthogonality_rad" << YAML::Value << t.turntable.non_orthogonality;
  e << YAML::Key << "axis_offset_m" << YAML::Value << t.turntable.axis_offset;
  e << YAML::Key << "outer_scale" << YAML::Value << t.turntable.outer_scale;
  e << YAML::Key << "inner_scale" << YAML::Value << t.turntable.inner_scale;
  e << YAML::Key << "encoder_noise_rad" << YAML::Value << t.encoder_noise_rad;
  e << YAML::EndMap;
  e << YAML::Key << "board" << YAML::Value;
  emitBoard(e, t.board, false);
  e << YAML::Key << "placements" << YAML::Value << YAML::BeginSeq;
  for (const auto& p : t.placements) emitBoard(e, p, true);
  e << YAML::EndSeq;
  e << YAML::Key << "injected" << YAML::Value << YAML::BeginSeq;
  for (const auto& f : t.injected) {
    e << YAML::BeginMap;
    e << YAML::Key << "kind" << YAML::Value << f.kind;
    e << YAML::Key << "description" << YAML::Value << f.description;
    e << YAML::Key << "from_image" << YAML::Value << f.from_image;
    if (f.kind == "encoder_scale") {
      e << YAML::Key << "axis" << YAML::Value << f.axis;
      e << YAML::Key << "reading_scale" << YAML::Value << f.reading_scale;
      e << YAML::Key << "true_per_reading" << YAML::Value << f.true_per_reading;
    } else {
      if (!f.placement.empty()) e << YAML::Key << "placement" << YAML::Value << f.placement;
      if (!f.camera.empty()) {
        e << YAML::Key << "camera" << YAML::Value << f.camera;
        e << YAML::Key << "from_camera_image" << YAML::Value << f.from_camera_image;
      }
      e << YAML::Key << "frame" << YAML::Value << f.frame;
      e << YAML::Key << "rotation_arcsec" << YAML::Value << YAML::Flow << YAML::BeginSeq << f.rotation_arcsec.x()
        << f.rotation_arcsec.y() << f.rotation_arcsec.z() << YAML::EndSeq;
      e << YAML::Key << "translation_mm" << YAML::Value << YAML::Flow << YAML::BeginSeq << f.translation_mm.x()
        << f.translation_mm.y() << f.translation_mm.z() << YAML::EndSeq;
      e << YAML::Key << "pose_before" << YAML::Value;
      emit::matrix4(e, f.pose_before);
      e << YAML::Key << "pose_after" << YAML::Value;
      emit::matrix4(e, f.pose_after);
    }
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  if (!t.camera_timing.empty()) {
    e << YAML::Key << "camera_timing" << YAML::Value << YAML::BeginMap;
    for (const auto& c : t.camera_timing) {
      e << YAML::Key << c.camera << YAML::Value << YAML::Flow << YAML::BeginMap;
      e << YAML::Key << "clock_offset_s" << YAML::Value << c.clock_offset_s;
      e << YAML::Key << "rolling_shutter_line_delay_us" << YAML::Value << c.rolling_shutter_line_delay_us;
      e << YAML::Key << "exposure_s" << YAML::Value << c.exposure_s;
      e << YAML::EndMap;
    }
    e << YAML::EndMap;
  }
  e << YAML::EndMap;
  // The cameras: the calibration.yaml writer itself (contract keys, exact doubles).
  return "# The sim world's truth (written by make_sim_bag from " + t.source + ")\n" + std::string(e.c_str()) + "\n" +
         calibrationFileYaml(t.rig, "", 17);
}

void writeSimTruthFile(const std::string& path, const SimTruth& truth) {
  writeFileAtomically(path, simTruthYaml(truth), false);
}

}  // namespace turntable_calibration
