// Input validation of calibrate(): every refusal names what is wrong and where (exceptions.h).
#include "calibration_internal.h"

#include "turntable_calibration_core/exceptions.h"

#include <ceres/loss_function.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

namespace turntable_calibration {
namespace detail {

std::string fmt(double v, int prec) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(prec);
  s << v;
  return s.str();
}

void validateInput(const std::vector<CameraSetup>& cameras, const std::vector<PlacementSetup>& placements,
                   const std::vector<Observation>& observations, const SolveOptions& options) {
  if (cameras.empty()) throw InvalidInput("calibrate: no cameras given");
  if (placements.empty()) throw InvalidInput("calibrate: no board placements given");
  if (observations.empty())
    throw InsufficientData("calibrate: no observations (no image with a detected board)");
  std::set<std::string> names;
  for (const auto& c : cameras) {
    if (c.name.empty()) throw InvalidInput("calibrate: a camera has no name");
    if (!names.insert(c.name).second) throw InvalidInput("calibrate: camera name '" + c.name + "' appears twice");
    if (c.initial.width <= 0 || c.initial.height <= 0)
      throw InvalidInput("calibrate: camera '" + c.name + "' has no image size");
    if (!c.initial.isFinite())
      throw InvalidInput("calibrate: camera '" + c.name + "' has NaN or infinite initial intrinsics");
    if (!std::isfinite(c.time_offset_s) || !std::isfinite(c.rolling_shutter_line_delay_us))
      throw InvalidInput("calibrate: camera '" + c.name + "': time_offset_s / rolling_shutter_line_delay_us is NaN "
                         "or infinite");
    const auto known = parameterNames(c.model);
    for (const auto& f : c.fixed)
      if (std::find(known.begin(), known.end(), f) == known.end())
        throw InvalidInput("calibrate: camera '" + c.name + "': cannot fix unknown parameter '" + f +
                           "' of model " + toString(c.model));
  }
  for (size_t p = 0; p < placements.size(); ++p)
    placements[p].board.validate("board placement '" + placements[p].name + "'");
  for (size_t i = 0; i < observations.size(); ++i) {
    const auto& o = observations[i];
    const std::string where = "observation " + std::to_string(i) + " ('" + o.image_id + "')";
    if (o.camera < 0 || o.camera >= static_cast<int>(cameras.size()))
      throw InvalidInput(where + ": camera index " + std::to_string(o.camera) + " out of range");
    if (o.placement < 0 || o.placement >= static_cast<int>(placements.size()))
      throw InvalidInput(where + ": placement index " + std::to_string(o.placement) + " out of range");
    if (!std::isfinite(o.outer) || !std::isfinite(o.inner))
      throw InvalidInput(where + ": turntable angle is NaN or infinite (outer " + fmt(o.outer, 6) +
                         ", inner " + fmt(o.inner, 6) + ")");
    if (!std::isfinite(o.outer_rate) || !std::isfinite(o.inner_rate))
      throw InvalidInput(where + ": angular rate is NaN or infinite (outer " + fmt(o.outer_rate, 6) + ", inner " +
                         fmt(o.inner_rate, 6) + " rad/s)");
    if (std::abs(o.outer) > 2 * M_PI || std::abs(o.inner) > 2 * M_PI)
      throw InvalidInput(where + ": turntable angle beyond ±2π rad; angles must be in radians");
    if (o.corners.size() != o.corner_ids.size())
      throw InvalidInput(where + ": " + std::to_string(o.corners.size()) + " corners but " +
                         std::to_string(o.corner_ids.size()) + " corner ids");
    if (!o.corner_sigmas.empty() && o.corner_sigmas.size() != o.corners.size())
      throw InvalidInput(where + ": " + std::to_string(o.corners.size()) + " corners but " +
                         std::to_string(o.corner_sigmas.size()) + " corner sigmas");
    for (size_t k = 0; k < o.corner_sigmas.size(); ++k)
      if (!(o.corner_sigmas[k] > 0) || !std::isfinite(o.corner_sigmas[k]))
        throw InvalidInput(where + ": corner " + std::to_string(k) + " has sigma " + fmt(o.corner_sigmas[k], 4) +
                           " px; a corner sigma must be positive and finite");
    const BoardSpec& b = placements[o.placement].board;
    std::set<int> seen;
    for (size_t k = 0; k < o.corners.size(); ++k) {
      if (!o.corners[k].allFinite()) throw InvalidInput(where + ": corner " + std::to_string(k) + " is NaN or infinite");
      const int id = o.corner_ids[k];
      if (id < 0 || id >= b.numCorners())
        throw BoardSizeError(where + ": corner id " + std::to_string(id) + " does not exist on the " +
                             std::to_string(b.cols) + "x" + std::to_string(b.rows) + " board '" +
                             placements[o.placement].name + "' (wrong board size?)");
      if (!seen.insert(id).second) throw InvalidInput(where + ": corner id " + std::to_string(id) + " appears twice");
      const auto& ci = cameras[o.camera].initial;
      if (o.corners[k].x() < -1.0 || o.corners[k].y() < -1.0 || o.corners[k].x() > ci.width ||
          o.corners[k].y() > ci.height)
        throw InvalidInput(where + ": corner " + std::to_string(k) + " at (" + fmt(o.corners[k].x(), 1) + ", " +
                           fmt(o.corners[k].y(), 1) + ") lies outside the " + std::to_string(ci.width) + "x" +
                           std::to_string(ci.height) + " image of camera '" + cameras[o.camera].name + "'");
    }
  }
  delete makeLoss(options.robust_loss, 1.0);  // throws on an unknown name
  if (options.robust_loss != "none" && !(options.robust_scale_px > 0))
    throw InvalidInput("robust_scale_px must be positive");
}

std::vector<std::vector<int>> usableObservations(const std::vector<CameraSetup>& cameras,
                                                 const std::vector<Observation>& observations,
                                                 const SolveOptions& options) {
  const int nc = static_cast<int>(cameras.size());
  std::vector<std::vector<int>> obs_of_cam(nc);
  for (size_t i = 0; i < observations.size(); ++i)
    if (observations[i].corners.size() >= 4) obs_of_cam[observations[i].camera].push_back(static_cast<int>(i));
  for (int c = 0; c < nc; ++c)
    if (static_cast<int>(obs_of_cam[c].size()) < options.min_images_per_camera)
      throw InsufficientData("camera '" + cameras[c].name + "' has " + std::to_string(obs_of_cam[c].size()) +
                             " usable image(s) with the board; at least " +
                             std::to_string(options.min_images_per_camera) + " are needed");
  return obs_of_cam;
}

}  // namespace detail
}  // namespace turntable_calibration
