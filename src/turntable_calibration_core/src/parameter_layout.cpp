// The parameter layout (parameter_layout.h): board units, block storage, free coordinates, columns
// and the parameters' names in words.
#include "turntable_calibration_core/parameter_layout.h"

#include "turntable_calibration_core/exceptions.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace turntable_calibration {

BoardUnits BoardUnits::assign(const std::vector<Observation>& observations, bool shared_board_pose) {
  BoardUnits u;
  std::map<std::pair<int, int>, int> index;
  u.of_observation.resize(observations.size());
  for (size_t i = 0; i < observations.size(); ++i) {
    const auto& o = observations[i];
    const auto key = std::make_pair(shared_board_pose ? -1 : o.camera, o.placement);
    auto it = index.find(key);
    if (it == index.end()) {
      it = index.emplace(key, u.size()).first;
      u.placement.push_back(o.placement);
      u.camera.push_back(key.first);
    }
    u.of_observation[i] = it->second;
  }
  return u;
}

double* ParameterValues::data(BlockKind kind, int index) {
  return const_cast<double*>(static_cast<const ParameterValues*>(this)->data(kind, index));
}

const double* ParameterValues::data(BlockKind kind, int index) const {
  switch (kind) {
    case BlockKind::kIntrinsics: return intrinsics.at(index).data();
    case BlockKind::kCameraPose: return T_P_C.at(index).data();
    case BlockKind::kBoardPose: return T_B_W.at(index).data();
    case BlockKind::kBoardScale: return scale.at(index).data();
    case BlockKind::kTurntable: return turntable.data();
    case BlockKind::kCameraTime: return time.at(index).data();
  }
  return nullptr;
}

bool timeModelled(const CameraSetup& c, const SolveOptions& o) {
  return o.estimate_time_offset || o.estimate_rolling_shutter || c.time_offset_s != 0.0 ||
         c.rolling_shutter_line_delay_us != 0.0;
}

bool cameraMoves(const std::vector<Observation>& observations, int camera, const std::vector<char>& used) {
  for (size_t i = 0; i < observations.size(); ++i) {
    const auto& o = observations[i];
    if (o.camera != camera || (!used.empty() && !used[i])) continue;
    if (std::abs(o.outer_rate) >= kMinObservableRate || std::abs(o.inner_rate) >= kMinObservableRate) return true;
  }
  return false;
}

std::vector<int> turntableFreeIndices(const SolveOptions& o) {
  using E = TurntableErrorModel;
  std::vector<int> free;
  if (o.estimate_non_orthogonality) free.push_back(E::kNonOrthogonality);
  if (o.estimate_axis_offset) free.push_back(E::kAxisOffset);
  if (o.estimate_outer_scale) free.push_back(E::kOuterScale);
  if (o.estimate_inner_scale) free.push_back(E::kInnerScale);
  return free;
}

std::vector<int> intrinsicsFixedIndices(const CameraSetup& c) {
  const auto names = parameterNames(c.model);
  std::vector<int> fixed;
  for (const auto& f : c.fixed) {
    const auto it = std::find(names.begin(), names.end(), f);
    if (it == names.end())
      throw InvalidInput("camera '" + c.name + "': cannot fix unknown parameter '" + f + "' of model " +
                         toString(c.model));
    fixed.push_back(static_cast<int>(it - names.begin()));
  }
  std::sort(fixed.begin(), fixed.end());
  fixed.erase(std::unique(fixed.begin(), fixed.end()), fixed.end());
  return fixed;
}

ParameterLayout::ParameterLayout(const std::vector<CameraSetup>& cameras,
                                 const std::vector<PlacementSetup>& placements,
                                 const std::vector<Observation>& observations, const BoardUnits& units,
                                 const std::vector<char>& observation_used, const SolveOptions& options,
                                 bool intrinsics_constant)
    : units_(units) {
  const int nc = static_cast<int>(cameras.size());
  for (const auto& c : cameras) {
    camera_names_.push_back(c.name);
    camera_models_.push_back(c.model);
  }
  for (const auto& p : placements) placement_names_.push_back(p.name);
  // What the observations that take part touch.
  std::vector<char> cam_used(nc, 0), unit_used(units.size(), 0), placement_used(placements.size(), 0);
  for (size_t i = 0; i < observations.size(); ++i) {
    if (!observation_used.at(i)) continue;
    cam_used.at(observations[i].camera) = 1;
    unit_used.at(units.of_observation.at(i)) = 1;
    placement_used.at(observations[i].placement) = 1;
  }
  auto range = [](int n) {
    std::vector<int> v(n);
    for (int j = 0; j < n; ++j) v[j] = j;
    return v;
  };
  auto add = [&](BlockKind kind, int index, int size, std::vector<int> free) {
    LayoutBlock b;
    b.kind = kind;
    b.index = index;
    b.size = size;
    b.free = std::move(free);
    blocks_.push_back(b);
  };
  for (int c = 0; c < nc; ++c) {
    if (!cam_used[c]) continue;
    const int n = numParameters(cameras[c].model);
    const auto fixed = intrinsicsFixedIndices(cameras[c]);
    std::vector<int> free;
    if (!intrinsics_constant)
      for (int j = 0; j < n; ++j)
        if (!std::binary_search(fixed.begin(), fixed.end(), j)) free.push_back(j);
    add(BlockKind::kIntrinsics, c, n, free);
  }
  for (int c = 0; c < nc; ++c)
    if (cam_used[c]) add(BlockKind::kCameraPose, c, 6, cameras[c].pose_fixed ? std::vector<int>{} : range(6));
  for (int u = 0; u < units.size(); ++u)
    if (unit_used[u]) add(BlockKind::kBoardPose, u, 6, range(6));
  for (size_t p = 0; p < placements.size(); ++p)
    if (placement_used[p] && scaleEstimated(placements[p])) add(BlockKind::kBoardScale, static_cast<int>(p), 1, {0});
  add(BlockKind::kTurntable, 0, TurntableErrorModel::kNumParams, turntableFreeIndices(options));
  for (int c = 0; c < nc; ++c) {
    if (!cam_used[c] || !timeModelled(cameras[c], options)) continue;
    std::vector<int> free;
    const bool moves = cameraMoves(observations, c, observation_used);
    if (options.estimate_time_offset && moves) free.push_back(0);
    if (options.estimate_rolling_shutter && moves) free.push_back(1);
    add(BlockKind::kCameraTime, c, 2, free);
  }

  for (size_t b = 0; b < blocks_.size(); ++b) {
    LayoutBlock& blk = blocks_[b];
    if (blk.free.empty()) continue;
    blk.column = numColumns();
    blk.ambient_offset = ambient_size_;
    ambient_size_ += blk.size;
    const auto words = info(blk.kind, blk.index);
    for (int j : blk.free) {
      column_info_.push_back(words[j]);
      column_block_.emplace_back(static_cast<int>(b), j);
    }
  }
}

const LayoutBlock* ParameterLayout::block(BlockKind kind, int index) const {
  for (const auto& b : blocks_)
    if (b.kind == kind && b.index == index) return &b;
  return nullptr;
}

bool ParameterLayout::isFree(BlockKind kind, int index) const {
  const LayoutBlock* b = block(kind, index);
  return b && !b->free.empty();
}

int ParameterLayout::column(BlockKind kind, int index, int coordinate) const {
  const LayoutBlock* b = block(kind, index);
  if (!b) return -1;
  const auto it = std::lower_bound(b->free.begin(), b->free.end(), coordinate);
  if (it == b->free.end() || *it != coordinate) return -1;
  return b->column + static_cast<int>(it - b->free.begin());
}

std::vector<int> ParameterLayout::columns(BlockKind kind, int index, int size) const {
  std::vector<int> cols(size, -1);
  for (int j = 0; j < size; ++j) cols[j] = column(kind, index, j);
  return cols;
}

std::vector<ParameterInfo> ParameterLayout::info(BlockKind kind, int index) const {
  std::vector<ParameterInfo> out;
  static const char* axes[3] = {"X", "Y", "Z"};
  switch (kind) {
    case BlockKind::kTurntable: {
      using E = TurntableErrorModel;
      out.resize(E::kNumParams);
      out[E::kNonOrthogonality] = {"turntable.non_orthogonality", "non-orthogonality of the two turntable axes", "rad"};
      out[E::kAxisOffset] = {"turntable.axis_offset", "offset between the two turntable axes", "m"};
      out[E::kOuterScale] = {"turntable.outer_scale", "scale error of the outer-axis encoder", ""};
      out[E::kInnerScale] = {"turntable.inner_scale", "scale error of the inner-axis encoder", ""};
      return out;
    }
    case BlockKind::kBoardScale: {
      const std::string& nm = placement_names_.at(index);
      out.push_back({nm + ".scale_error", "relative error of the printed square size of board " + nm, ""});
      return out;
    }
    case BlockKind::kBoardPose: {
      std::string nm = placement_names_.at(units_.placement.at(index));
      if (units_.camera[index] >= 0) nm += "@" + camera_names_.at(units_.camera[index]);
      const char* axis_role[3] = {" (across the outer axis)", " (along the outer axis)", " (across the outer axis)"};
      for (int j = 0; j < 3; ++j)
        out.push_back({nm + ".T_base_board.r" + std::string(1, "xyz"[j]),
                       "rotation of board " + nm + " about the base " + axes[j] + " axis" +
                           (j == 1 ? " (the outer axis)" : ""),
                       "rad"});
      for (int j = 0; j < 3; ++j)
        out.push_back({nm + ".T_base_board.t" + std::string(1, "xyz"[j]),
                       "position of board " + nm + " along the base " + axes[j] + " axis" + axis_role[j], "m"});
      return out;
    }
    case BlockKind::kCameraTime: {
      const std::string& cam = camera_names_.at(index);
      out.push_back({cam + ".time_offset", cam + " clock offset (camera clock minus turntable clock)", "s"});
      out.push_back({cam + ".rolling_shutter_line_delay", cam + " rolling-shutter line delay (per image row)", "us"});
      return out;
    }
    case BlockKind::kIntrinsics: {
      const std::string& cam = camera_names_.at(index);
      for (const auto& n : parameterNames(camera_models_.at(index))) {
        std::string d;
        if (n == "fx" || n == "fy" || n == "f")
          d = "focal length" + std::string(n == "fx" ? " along x" : n == "fy" ? " along y" : "");
        else if (n == "cx" || n == "cy")
          d = std::string("principal point ") + n.substr(1);
        else if (n[0] == 'k')
          d = "radial distortion " + n;
        else
          d = "tangential distortion " + n;
        out.push_back({cam + "." + n, cam + " " + d, (n[0] == 'f' || n[0] == 'c') ? "px" : ""});
      }
      return out;
    }
    case BlockKind::kCameraPose: {
      const std::string& cam = camera_names_.at(index);
      const char* role[3] = {" (the inner rotation axis)", " (the outer rotation axis at zero inner angle)", ""};
      for (int j = 0; j < 3; ++j)
        out.push_back({cam + ".T_platform_camera.r" + std::string(1, "xyz"[j]),
                       cam + " rotation about the platform " + axes[j] + " axis" + role[j], "rad"});
      for (int j = 0; j < 3; ++j)
        out.push_back({cam + ".T_platform_camera.t" + std::string(1, "xyz"[j]),
                       cam + " position along the platform " + axes[j] + " axis" + role[j], "m"});
      return out;
    }
  }
  return out;
}

}  // namespace turntable_calibration
