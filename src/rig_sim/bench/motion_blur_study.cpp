// The blur the corners can afford (issue 32; a study that prints figures, not a test): the core's
// detector (detectBoard: search, cornerSubPix, the edge-model fit with its per-corner sigma) on
// frames of the sim renderer exposed while the turntable turns at a constant angular speed,
// against the true corner positions at the exposure's MIDPOINT, per (speed, exposure):
//   - the RMS error per image coordinate of the corners found (px), and its mean along the motion
//     (u for the outer axis, v for the inner: a blur that shifted the corners would show here);
//   - the RMS of the detector's reported 1-sigma, and the ratio of the two (1 = the sigma
//     describes the error; > 1: the blur costs more than the sigma says);
//   - the blur length at the image centre, f·ω·e (px), and the frames in which the board was found.
// Each cell: the renderer test's poses of every camera (rig_sim/test/corner_check.h, the poses
// being the exposures' midpoints) and --seeds noise seeds; the same seeds in every cell, so the
// cells differ by the motion only.
//   rosrun rig_sim motion_blur_study [--world sim_world.yaml] [--seeds N] [--axis outer|inner]
//       [--speeds 0,0.5,1,2,5,10] [--exposures 1,2,5,10]
#include "../test/corner_check.h"
#include "rig_sim/renderer.h"

#include <turntable_calibration_core/command_line.h>
#include <turntable_calibration_core/detection.h>

#include <boost/program_options.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>
#include "build_paths.h"

namespace {

constexpr double kDeg = M_PI / 180.0;

std::vector<double> parseList(const std::string& text, const char* option) {
  std::vector<double> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    try {
      std::size_t used = 0;
      out.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw std::runtime_error(std::string("--") + option + ": '" + item + "' is not a number");
    }
  }
  if (out.empty()) throw std::runtime_error(std::string("--") + option + " is empty");
  return out;
}

struct Cell {
  int frames = 0, found = 0, corners = 0, failures = 0;
  double err2 = 0.0, along = 0.0, along2 = 0.0, across2 = 0.0, sigma2 = 0.0, normalised2 = 0.0;
  double subframes = 0.0;
};

}  // namespace

int main(int argc, char** argv) {
  std::string world_path = rig_sim::build_paths::installedConfig("sim_world.yaml"), axis = "outer";
  std::string speeds_text = "0,0.5,1,2,5,10", exposures_text = "1,2,5,10";
  int seeds = 4;
  {
    namespace po = boost::program_options;
    po::options_description opts(
        "usage: motion_blur_study [--world FILE] [--seeds N] [--axis outer|inner] [--speeds LIST] [--exposures LIST]\n\n"
        "Corner error of the core's detector on frames exposed while the turntable turns, against the\n"
        "truth at the exposure's midpoint, per angular speed and exposure time.\n\noptions");
    opts.add_options()("world", po::value<std::string>(&world_path), "sim world file (the installed sim_world.yaml)")(
        "seeds", po::value<int>(&seeds), "noise seeds per pose (4)")(
        "axis", po::value<std::string>(&axis), "the axis that turns: outer (image motion along u) or inner (along v)")(
        "speeds", po::value<std::string>(&speeds_text), "angular speeds, deg/s (0,0.5,1,2,5,10)")(
        "exposures", po::value<std::string>(&exposures_text), "exposure times, ms (1,2,5,10)")("help,h", "this help");
    turntable_calibration::parseCommandLine("motion_blur_study", opts, argc, argv);
  }
  std::vector<double> speeds, exposures;
  std::optional<rig_sim::SimWorld> loaded;
  try {
    if (axis != "outer" && axis != "inner") throw std::runtime_error("--axis must be outer or inner, got '" + axis + "'");
    if (seeds < 1) throw std::runtime_error("--seeds must be at least 1");
    speeds = parseList(speeds_text, "speeds");
    exposures = parseList(exposures_text, "exposures");
    loaded = rig_sim::SimWorld::loadFile(world_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "motion_blur_study: %s\n", e.what());
    return 2;
  }
  const rig_sim::SimWorld& world = *loaded;
  const bool outer_axis = axis == "outer";
  double focal = 0.0;
  for (const auto& c : world.cameras()) focal += (outer_axis ? c.intrinsics.fx : c.intrinsics.fy) / world.cameras().size();
  std::printf("motion blur study: %s, %s, the %s axis turning; %zu poses (the renderer test's) x %d noise seeds a cell;\n"
              "the corners of core detectBoard (edge model) against the truth at the exposure's midpoint\n",
              world_path.c_str(), world.board().describe().c_str(), axis.c_str(), rig_sim::test::testPoses().size(),
              seeds);
  std::printf("%7s %7s %8s %7s %7s %10s %10s %10s %11s %10s %8s %9s %6s\n", "deg/s", "exp ms", "blur px", "found",
              "corners", "RMS err", "RMS along", "RMS across", "mean along", "RMS sigma", "err/sig", "RMS(e/s)", "subfr");
  std::map<std::string, std::unique_ptr<rig_sim::Renderer>> renderers;
  const auto t0 = std::chrono::steady_clock::now();
  for (const double speed_deg : speeds) {
    for (const double exposure_ms : exposures) {
      Cell cell;
      const double w = speed_deg * kDeg, e = exposure_ms * 1e-3;
      rig_sim::Exposure x;
      x.duration = e;
      for (const auto& pose : rig_sim::test::testPoses()) {
        auto& renderer = renderers[pose.camera];
        if (!renderer) renderer = std::make_unique<rig_sim::Renderer>(world, pose.camera);
        const rig_sim::CameraSpec& camera = world.camera(pose.camera);
        const double outer = pose.outer_deg * kDeg, inner = pose.inner_deg * kDeg;  // at the midpoint
        const auto path = outer_axis ? rig_sim::constantRatePath(outer - 0.5 * w * e, inner, w, 0.0)
                                     : rig_sim::constantRatePath(outer, inner - 0.5 * w * e, 0.0, w);
        const auto truth = world.projectCorners(camera, outer, inner);
        for (int seed = 0; seed < seeds; ++seed) {
          renderer->setNoiseSeed(1000 + seed);
          const cv::Mat image = renderer->renderMono8(path, x);
          cell.subframes += renderer->lastSubframes();
          ++cell.frames;
          const auto det = turntable_calibration::detectBoard(image, world.board().core());
          if (!det.found) continue;
          ++cell.found;
          cell.failures += det.refinement_failures;
          for (std::size_t k = 0; k < det.corners.size(); ++k) {
            const Eigen::Vector2d d = det.corners[k] - truth[det.ids[k]].uv;
            const double sigma = det.corner_sigmas.empty() ? NAN : det.corner_sigmas[k];
            cell.err2 += 0.5 * d.squaredNorm();
            cell.along += outer_axis ? d.x() : d.y();
            cell.along2 += outer_axis ? d.x() * d.x() : d.y() * d.y();
            cell.across2 += outer_axis ? d.y() * d.y() : d.x() * d.x();
            cell.sigma2 += sigma * sigma;
            cell.normalised2 += 0.5 * d.squaredNorm() / (sigma * sigma);
            ++cell.corners;
          }
        }
      }
      const double n = std::max(1, cell.corners);
      const double rms = std::sqrt(cell.err2 / n), rms_sigma = std::sqrt(cell.sigma2 / n);
      char found[32];
      std::snprintf(found, sizeof found, "%d/%d", cell.found, cell.frames);
      std::printf("%7.1f %7.1f %8.3f %7s %7d %10.4f %10.4f %10.4f %+11.4f %10.4f %8.2f %9.2f %6.1f\n", speed_deg,
                  exposure_ms, focal * w * e, found, cell.corners, rms, std::sqrt(cell.along2 / n),
                  std::sqrt(cell.across2 / n), cell.along / n, rms_sigma, rms / rms_sigma,
                  std::sqrt(cell.normalised2 / n), cell.subframes / std::max(1, cell.frames));
      std::fflush(stdout);
    }
  }
  std::printf("(%.0f s; px throughout; blur = f·ω·e at the image centre; RMS err per image coordinate, along and\n"
              " across the motion; err/sig = RMS err / RMS sigma; RMS(e/s) = RMS of each corner's error per coordinate\n"
              " over its own sigma; subfr = sub-frames a frame)\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}
