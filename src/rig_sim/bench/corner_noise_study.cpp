// Where the corner error of rendered frames comes from (a study that prints figures, not a test):
// the core's detectBoard on the sim renderer's frames of the given world, against the true
// projections, split into
//   - noise-free: the frame without sensor noise (blur, vignetting and 8-bit levels kept);
//   - fixed: the error's mean over the noise seeds, less what the seeds' noise leaves in a mean:
//     the part that is the same in every seed of a pose (renderer and detector), which a sweep's
//     sigma0 counts as noise though the seeds cannot average it;
//   - seed-varying: the spread about that mean (the image noise's share, what the solve's
//     sigmas are for).
// Per camera, at the renderer test's poses (rig_sim/test/corner_check.h: the paper's grid around
// each camera's view of the board), RMS of |found - true| per corner (px).
// --placement NAME: that board placement of the world instead of its first (e.g. near_charuco of
// sim_world_charuco.yaml).
//   rosrun rig_sim corner_noise_study [--world sim_world.yaml] [--placement NAME] [--seeds N] [--supersampling S]
#include "../test/corner_check.h"
#include "rig_sim/renderer.h"

#include <turntable_calibration_core/command_line.h>
#include <turntable_calibration_core/detection.h>

#include <boost/program_options.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <vector>
#include "build_paths.h"

namespace {

constexpr double kDeg = M_PI / 180.0;

// Error (found - true) per corner id of one frame; empty when the board is not found.
std::map<int, Eigen::Vector2d> cornerErrors(const cv::Mat& image, const rig_sim::SimWorld& world,
                                            const rig_sim::CameraSpec& camera, double outer, double inner) {
  std::map<int, Eigen::Vector2d> errors;
  const auto det = turntable_calibration::detectBoard(image, world.board().core());
  if (!det.found) return errors;
  const auto truth = world.projectCorners(camera, outer, inner);
  for (std::size_t k = 0; k < det.corners.size(); ++k) errors[det.ids[k]] = det.corners[k] - truth[det.ids[k]].uv;
  return errors;
}

struct Sums {
  double noise_free = 0.0, mean2 = 0.0, spread2 = 0.0, total2 = 0.0;
  int noise_free_n = 0, corners = 0;
  void add(const Sums& o) {
    noise_free += o.noise_free, mean2 += o.mean2, spread2 += o.spread2, total2 += o.total2;
    noise_free_n += o.noise_free_n, corners += o.corners;
  }
  void print(const char* label, int seeds) const {
    if (corners == 0 || noise_free_n == 0) {
      std::printf("%-28s  board not found\n", label);
      return;
    }
    const double spread = spread2 / corners;                        // per corner, variance of one seed
    const double fixed = std::max(0.0, mean2 / corners - spread / seeds);  // the mean's own noise removed
    std::printf("%-28s %7d %12.4f %12.4f %12.4f %12.4f %9.0f %%\n", label, corners, std::sqrt(noise_free / noise_free_n),
                std::sqrt(total2 / corners), std::sqrt(fixed), std::sqrt(spread), 100.0 * fixed / (fixed + spread));
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::string world_path = rig_sim::build_paths::installedConfig("sim_world.yaml"), placement;
  int seeds = 8, samples = 0;
  {
    namespace po = boost::program_options;
    po::options_description opts(
        "usage: corner_noise_study [--world FILE] [--placement NAME] [--seeds N] [--supersampling S]\n\n"
        "The corner error of rendered frames against the truth, split into the part that is the same\n"
        "in every noise seed (renderer and detector) and the part the seeds average.\n\noptions");
    opts.add_options()("world", po::value<std::string>(&world_path), "sim world file (the installed sim_world.yaml)")(
        "placement", po::value<std::string>(&placement), "the board placement of the world to render (its first)")(
        "seeds", po::value<int>(&seeds), "noise seeds per pose (8)")(
        "supersampling", po::value<int>(&samples), "samples per side on outline pixels, every camera (the file's)")(
        "help,h", "this help");
    turntable_calibration::parseCommandLine("corner_noise_study", opts, argc, argv);
    if (seeds < 2) {
      std::fprintf(stderr, "corner_noise_study: --seeds must be at least 2 (got %d)\n", seeds);
      return 2;
    }
  }
  std::optional<rig_sim::SimWorld> loaded;
  try {
    loaded = samples > 0 ? rig_sim::test::worldWithSupersampling(world_path, samples)
                         : rig_sim::SimWorld::loadFile(world_path);
    if (!placement.empty()) loaded->setUpPlacements({placement});
  } catch (const std::exception& e) {
    std::fprintf(stderr, "corner_noise_study: %s\n", e.what());
    return 2;
  }
  const rig_sim::SimWorld& world = *loaded;
  std::printf("corner error against the truth (px, RMS of |found - true| per corner), %s, %s, %d noise seeds a pose\n",
              world_path.c_str(), world.board().describe().c_str(), seeds);
  std::printf("%-28s %7s %12s %12s %12s %12s %10s\n", "camera, pose (deg)", "corners", "noise-free", "total",
              "fixed", "seed-varying", "fixed share");
  std::map<std::string, Sums> per_camera;
  Sums all;
  for (const auto& pose : rig_sim::test::testPoses()) {
    const rig_sim::CameraSpec& camera = world.camera(pose.camera);
    rig_sim::Renderer renderer(world, pose.camera);
    const double outer = pose.outer_deg * kDeg, inner = pose.inner_deg * kDeg;
    Sums s;
    renderer.setSensorEffects(true, true, false);
    for (const auto& [id, e] : cornerErrors(renderer.renderMono8(outer, inner), world, camera, outer, inner)) {
      s.noise_free += e.squaredNorm();
      ++s.noise_free_n;
    }
    renderer.setSensorEffects(true, true, true);
    std::map<int, std::vector<Eigen::Vector2d>> per_corner;
    for (int seed = 0; seed < seeds; ++seed) {
      renderer.setNoiseSeed(1000 + seed);
      for (const auto& [id, e] : cornerErrors(renderer.renderMono8(outer, inner), world, camera, outer, inner))
        per_corner[id].push_back(e);
    }
    for (const auto& [id, errors] : per_corner) {
      if (static_cast<int>(errors.size()) != seeds) continue;  // found in every seed only
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (const auto& e : errors) mean += e / seeds;
      s.mean2 += mean.squaredNorm();
      for (const auto& e : errors) {
        s.spread2 += (e - mean).squaredNorm() / (seeds - 1);
        s.total2 += e.squaredNorm() / seeds;
      }
      ++s.corners;
    }
    char label[64];
    std::snprintf(label, sizeof label, "%s (%+.1f, %+.1f)", pose.camera, pose.outer_deg, pose.inner_deg);
    s.print(label, seeds);
    per_camera[pose.camera].add(s);
    all.add(s);
  }
  for (const auto& [name, s] : per_camera) s.print((name + ", all poses").c_str(), seeds);
  all.print("all", seeds);
  return 0;
}
