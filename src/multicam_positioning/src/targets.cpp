#include "multicam_positioning/targets.h"

#include <turntable_calibration_core/yaml_keys.h>

#include <turntable_calibration_core/pose.h>

#include <fstream>
#include <set>
#include <sstream>

namespace multicam_positioning {

using namespace turntable_calibration::yaml_keys;

const ControlPoint* TargetDescription::point(int id) const {
  const auto it = by_id_.find(id);
  return it == by_id_.end() ? nullptr : &points[it->second];
}

void TargetDescription::index() {
  by_id_.clear();
  for (std::size_t i = 0; i < points.size(); ++i) by_id_[points[i].id] = i;
}

namespace {

Eigen::Isometry3d poseKey(const Key& k) {
  if (has(k, "matrix")) return rigidMatrix(child(k, "matrix"));
  const auto t = numbers(child(k, "translation"), 3);
  const auto r = numbers(child(k, "rpy_deg"), 3);
  const double d = M_PI / 180.0;
  return turntable_calibration::poseFromRpy(Eigen::Vector3d(t[0], t[1], t[2]), r[0] * d, r[1] * d, r[2] * d);
}

}  // namespace

TargetDescription loadTargetsFromString(const std::string& yaml_text, const std::string& source) {
  const Key root = parse(yaml_text, source, &raiseAs<TargetFileError>, ".");
  if (!root.node.IsMap()) throw TargetFileError(source + ": expected a map at the top level");
  TargetDescription t;
  if (has(root, "frame_id")) t.frame_id = text(child(root, "frame_id"));
  if (t.frame_id.empty()) throw TargetFileError(source + ".frame_id: empty");
  if (has(root, "control_points")) {
    const Key cp = child(root, "control_points");
    if (has(cp, "sigma_m")) {
      t.point_sigma = number(child(cp, "sigma_m"));
      if (t.point_sigma < 0.0) throw TargetFileError(cp.path + ".sigma_m: must not be negative");
    }
    const Key pts = sequence(child(cp, "points"));
    std::set<int> seen;
    for (std::size_t i = 0; i < pts.node.size(); ++i) {
      const Key p = element(pts, i);
      const auto v = numbers(p, 4);
      ControlPoint c;
      c.id = integer(element(p, 0));
      c.position = Eigen::Vector3d(v[1], v[2], v[3]);
      if (!seen.insert(c.id).second) throw TargetFileError(p.path + ": duplicate point id " + std::to_string(c.id));
      t.points.push_back(c);
    }
  }
  if (has(root, "checkerboards")) {
    const Key bl = sequence(child(root, "checkerboards"));
    std::set<std::string> names;
    for (std::size_t i = 0; i < bl.node.size(); ++i) {
      const Key b = element(bl, i);
      WorldBoard wb;
      wb.name = has(b, "name") ? text(child(b, "name")) : "board" + std::to_string(i);
      if (!names.insert(wb.name).second) throw TargetFileError(b.path + ".name: duplicate board name " + wb.name);
      const Key ic = child(b, "inner_corners");
      sequence(ic, 2);
      wb.board.cols = integer(element(ic, 0));
      wb.board.rows = integer(element(ic, 1));
      wb.board.square_size = number(child(b, "square_size"));
      try {
        wb.board.validate(b.path);
      } catch (const turntable_calibration::BoardSizeError& e) {
        throw TargetFileError(e.what());
      }
      wb.T_world_board = poseKey(child(b, "T_world_board"));
      t.boards.push_back(wb);
    }
  }
  if (t.points.empty() && t.boards.empty())
    throw TargetFileError(source + ": no targets: give control_points.points and/or checkerboards");
  t.index();
  return t;
}

TargetDescription loadTargets(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw TargetFileError(path + ": cannot open the target description");
  std::stringstream ss;
  ss << f.rdbuf();
  return loadTargetsFromString(ss.str(), path);
}

std::string targetsToYaml(const TargetDescription& t, const std::string& header_comment) {
  YAML::Emitter e;
  e.SetDoublePrecision(10);
  e << YAML::BeginMap;
  e << YAML::Key << "frame_id" << YAML::Value << t.frame_id;
  if (!t.points.empty()) {
    e << YAML::Key << "control_points" << YAML::Value << YAML::BeginMap;
    e << YAML::Key << "sigma_m" << YAML::Value << t.point_sigma;
    e << YAML::Key << "points" << YAML::Value << YAML::BeginSeq;
    for (const auto& p : t.points)
      e << YAML::Flow << YAML::BeginSeq << p.id << p.position.x() << p.position.y() << p.position.z() << YAML::EndSeq;
    e << YAML::EndSeq << YAML::EndMap;
  }
  if (!t.boards.empty()) {
    e << YAML::Key << "checkerboards" << YAML::Value << YAML::BeginSeq;
    for (const auto& b : t.boards) {
      e << YAML::BeginMap << YAML::Key << "name" << YAML::Value << b.name;
      e << YAML::Key << "inner_corners" << YAML::Value << YAML::Flow << YAML::BeginSeq << b.board.cols << b.board.rows
        << YAML::EndSeq;
      e << YAML::Key << "square_size" << YAML::Value << b.board.square_size;
      e << YAML::Key << "T_world_board" << YAML::Value << YAML::BeginMap << YAML::Key << "matrix" << YAML::Value
        << YAML::Flow << YAML::BeginSeq;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) e << b.T_world_board.matrix()(r, c);
      e << YAML::EndSeq << YAML::EndMap << YAML::EndMap;
    }
    e << YAML::EndSeq;
  }
  e << YAML::EndMap;
  return header_comment + e.c_str() + "\n";
}

}  // namespace multicam_positioning
