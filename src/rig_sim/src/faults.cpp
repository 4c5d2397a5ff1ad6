#include "rig_sim/faults.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace rig_sim {
namespace {

constexpr double kArcsec = M_PI / (180.0 * 3600.0);

// "a,b,c,..." -> numbers; empty on any malformed or non-finite item.
std::vector<double> numbers(const std::string& text) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !std::isfinite(x)) return {};
    v.push_back(x);
  }
  if (!text.empty() && text.back() == ',') return {};
  return v;
}

bool nonNegativeInt(const std::string& text, int* out) {
  if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos || text.size() > 9) return false;
  *out = std::atoi(text.c_str());
  return true;
}

bool poseChange(const std::string& text, PoseChange* out) {
  const std::vector<double> v = numbers(text);
  if (v.size() != 6) return false;
  out->rotation_arcsec = Eigen::Vector3d(v[0], v[1], v[2]);
  out->translation_mm = Eigen::Vector3d(v[3], v[4], v[5]);
  return true;
}

std::string describeChange(const PoseChange& c, const char* frame) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), "rotated by (%g, %g, %g) arcsec about and shifted by (%g, %g, %g) mm along the %s axes",
                c.rotation_arcsec.x(), c.rotation_arcsec.y(), c.rotation_arcsec.z(), c.translation_mm.x(),
                c.translation_mm.y(), c.translation_mm.z(), frame);
  return buf;
}

}  // namespace

Eigen::Vector3d PoseChange::rotation() const { return rotation_arcsec * kArcsec; }
Eigen::Vector3d PoseChange::shift() const { return translation_mm * 1e-3; }

BoardMove parseBoardMove(const std::string& spec) {
  BoardMove m;
  const auto colon = spec.find(':');
  if (colon == std::string::npos || !nonNegativeInt(spec.substr(0, colon), &m.after_image) ||
      !poseChange(spec.substr(colon + 1), &m.change))
    throw std::invalid_argument("--move-board '" + spec + "': expected AFTER:RX,RY,RZ,TX,TY,TZ (image count, arcsec, "
                                "mm), e.g. 16:0,0,0,5,0,0");
  return m;
}

CameraKnock parseCameraKnock(const std::string& spec) {
  CameraKnock k;
  const auto c1 = spec.find(':');
  const auto c2 = c1 == std::string::npos ? std::string::npos : spec.find(':', c1 + 1);
  if (c2 == std::string::npos || c1 == 0 || !nonNegativeInt(spec.substr(c1 + 1, c2 - c1 - 1), &k.after_image) ||
      !poseChange(spec.substr(c2 + 1), &k.change))
    throw std::invalid_argument("--knock-camera '" + spec + "': expected CAM:AFTER:RX,RY,RZ,TX,TY,TZ (camera, its "
                                "image count, arcsec, mm), e.g. cam0:8:360,0,0,0,0,0");
  k.camera = spec.substr(0, c1);
  return k;
}

EncoderScale parseEncoderScale(const std::string& spec) {
  EncoderScale e;
  const auto colon = spec.find(':');
  const std::string axis = colon == std::string::npos ? "" : spec.substr(0, colon);
  const std::vector<double> v = colon == std::string::npos ? std::vector<double>{} : numbers(spec.substr(colon + 1));
  if ((axis != "outer" && axis != "inner") || v.size() != 1 || !(v[0] > -1.0))
    throw std::invalid_argument("--encoder-scale '" + spec + "': expected outer:S or inner:S (the reading is (1 + S) "
                                "times the true angle, S > -1), e.g. outer:0.01");
  e.axis = axis == "outer" ? 0 : 1;
  e.scale = v[0];
  return e;
}

FaultSchedule scheduleFaults(const SimWorld& world, const std::vector<std::string>& cameras,
                             const std::vector<std::string>& segments, const std::vector<BoardMove>& moves,
                             const std::vector<CameraKnock>& knocks, const std::vector<EncoderScale>& scales) {
  if (segments.size() != cameras.size()) throw std::invalid_argument("scheduleFaults: one segment per image");
  const int n = static_cast<int>(cameras.size());
  SimWorld base = world;
  FaultSchedule out;
  for (const auto& s : scales) {
    AppliedFault a;
    a.kind = "encoder_scale";
    a.axis = s.axis == 0 ? "outer" : "inner";
    a.reading_scale = s.scale;
    a.from_image = 0;
    base.scaleEncoderReading(s.axis, s.scale);
    const auto& m = base.turntable().error_model;
    a.true_per_reading = 1.0 + (s.axis == 0 ? m.outer_scale : m.inner_scale);
    char buf[256];
    std::snprintf(buf, sizeof(buf),
                  "the %s encoder reads %.6g times the true angle in every image (the world's %s_scale is now %.9g)",
                  a.axis.c_str(), 1.0 + s.scale, a.axis.c_str(), a.true_per_reading - 1.0);
    a.description = buf;
    out.applied.push_back(a);
  }

  // The events in the order of the bag's images (stable: as given for the same image).
  struct Event {
    int image;
    int order;
    const BoardMove* move;
    const CameraKnock* knock;
  };
  std::vector<Event> events;
  int order = 0;
  for (const auto& m : moves) {
    if (m.after_image >= n)
      throw std::invalid_argument("--move-board " + std::to_string(m.after_image) + ":...: the bag has only " +
                                  std::to_string(n) + " images (0-based count over all cameras)");
    events.push_back({m.after_image, order++, &m, nullptr});
  }
  for (const auto& k : knocks) {
    base.camera(k.camera);  // throws UnknownCameraError naming the known cameras
    int seen = 0, at = -1;
    for (int i = 0; i < n && at < 0; ++i)
      if (cameras[i] == k.camera && seen++ == k.after_image) at = i;
    if (at < 0)
      throw std::invalid_argument("--knock-camera " + k.camera + ":" + std::to_string(k.after_image) + ":...: " +
                                  k.camera + " has only " + std::to_string(seen) + " images in the bag (0-based count)");
    events.push_back({at, order++, nullptr, &k});
  }
  std::sort(events.begin(), events.end(),
            [](const Event& a, const Event& b) { return a.image != b.image ? a.image < b.image : a.order < b.order; });

  out.worlds.push_back(base);
  out.world_of_image.assign(n, 0);
  for (const auto& e : events) {
    SimWorld w = out.worlds.back();
    AppliedFault a;
    a.from_image = e.image;
    if (e.move) {
      // The board standing in that image: its segment's placement, or the world's first up placement.
      const std::string& seg = segments[e.image];
      a.kind = "move_board";
      a.frame = "board";
      a.placement = w.placementIndex(seg) >= 0 ? seg : w.placements()[w.upPlacements().front()].name;
      a.change = e.move->change;
      a.pose_before = w.placements()[w.placementIndex(a.placement)].board.T_base_board;
      w.moveBoard(a.placement, a.change.rotation(), a.change.shift());
      a.pose_after = w.placements()[w.placementIndex(a.placement)].board.T_base_board;
      a.description = "board placement " + a.placement + " " + describeChange(a.change, "board's") +
                      " from image " + std::to_string(e.image) + " of the bag on (0-based, all cameras)";
    } else {
      a.kind = "knock_camera";
      a.frame = "camera";
      a.camera = e.knock->camera;
      a.from_camera_image = e.knock->after_image;
      a.change = e.knock->change;
      a.pose_before = w.camera(a.camera).T_platform_camera;
      w.changeCamera(a.camera, a.change.rotation(), a.change.shift());
      a.pose_after = w.camera(a.camera).T_platform_camera;
      a.description = a.camera + "'s mount " + describeChange(a.change, "camera's") + " from its image " +
                      std::to_string(a.from_camera_image) + " on (0-based; image " + std::to_string(e.image) +
                      " of the bag)";
    }
    out.worlds.push_back(std::move(w));
    const int k = static_cast<int>(out.worlds.size()) - 1;
    for (int i = e.image; i < n; ++i) out.world_of_image[i] = k;
    out.applied.push_back(a);
  }
  return out;
}

}  // namespace rig_sim
