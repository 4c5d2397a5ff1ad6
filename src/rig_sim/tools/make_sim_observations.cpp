// make_sim_observations: the observations.yaml a sweep of the sim world would give, without
// rendering or detecting (rig_sim's synthetic corners: the true projections plus Gaussian noise),
// for `calibrate_bag --observations` at sizes a bag would take hours to render (e.g. the memory
// of an 8-camera, 2000-image re-solve).
//
//   rosrun rig_sim make_sim_observations --world W.yaml --poses FILE --output observations.yaml
//       [--corner-px 0.05] [--seed N] [--focal-length-mm 3.6] [--pixel-size-um 3]
//
// Poses file: make_sim_bag's (`camera outer_rad inner_rad [segment] [moving]`, '#' comments;
// `moving` lines are skipped). Only images that see the whole board are kept (what the detector
// returns). The initial intrinsics are the data sheet's (--focal-length-mm, --pixel-size-um:
// 3.6 mm, 3 µm pixels; centred, no distortion), as make_sim_bag's nominal camera_info: give the
// pixel pitch of a world whose cameras are not the sim's 1920x1080 (e.g. 9 µm at 640x360).
#include "rig_sim/sim_world.h"
#include "rig_sim/synthetic_observations.h"

#include <turntable_calibration_core/command_line.h>
#include <turntable_calibration_io/atomic_file.h>
#include <turntable_calibration_io/observations_file.h>

#include <boost/program_options.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace tc = turntable_calibration;
namespace po = boost::program_options;

int main(int argc, char** argv) {
  std::string world_path, poses_path, output;
  double corner_px = 0.05, seed = 1, focal_length_mm = 3.6, pixel_size_um = 3.0;
  po::options_description opts(
      "usage: make_sim_observations --world SIM_WORLD.yaml --poses FILE --output observations.yaml [options]\n\noptions");
  opts.add_options()
      ("world", po::value<std::string>(&world_path), "the sim world YAML (required)")
      ("poses", po::value<std::string>(&poses_path), "make_sim_bag's poses file (required)")
      ("output", po::value<std::string>(&output), "the observations.yaml to write (required)")
      ("corner-px", po::value<double>(&corner_px), "1-sigma of each corner coordinate, px (0.05)")
      ("seed", po::value<double>(&seed), "noise seed (1)")
      ("focal-length-mm", po::value<double>(&focal_length_mm), "data-sheet focal length for the initial K (3.6)")
      ("pixel-size-um", po::value<double>(&pixel_size_um), "data-sheet pixel pitch for the initial K (3.0)")
      ("help,h", "this help");
  tc::parseCommandLine("make_sim_observations", opts, argc, argv);
  if (world_path.empty() || poses_path.empty() || output.empty()) {
    std::fprintf(stderr, "make_sim_observations: --world, --poses and --output are required\n");
    std::cerr << opts << "\n";
    return 2;
  }
  if (!(corner_px >= 0) || !(seed >= 0) || seed != std::floor(seed)) {
    std::fprintf(stderr, "make_sim_observations: --corner-px must be >= 0 and --seed a whole number >= 0\n");
    return 2;
  }
  if (!(focal_length_mm > 0) || !(pixel_size_um > 0) || !std::isfinite(focal_length_mm) || !std::isfinite(pixel_size_um)) {
    std::fprintf(stderr, "make_sim_observations: --focal-length-mm and --pixel-size-um must be positive\n");
    return 2;
  }
  try {
    const rig_sim::SimWorld world = rig_sim::SimWorld::loadFile(world_path);
    tc::PreparedData data;
    for (const auto& c : world.cameras()) {
      tc::CameraSetup s;
      s.name = c.name;
      s.initial = tc::CameraIntrinsics::fromDataSheet(c.intrinsics.width, c.intrinsics.height, focal_length_mm,
                                                      pixel_size_um * 1e-3);
      data.cameras.push_back(s);
      data.intrinsics_source.push_back("data sheet (make_sim_observations)");
    }
    data.stats.resize(data.cameras.size());
    for (const auto& p : world.placements()) {
      tc::PlacementSetup s;
      s.name = p.name;
      s.board = p.board.core();
      data.placements.push_back(s);
    }
    std::ifstream f(poses_path);
    if (!f) throw std::runtime_error(poses_path + ": cannot be read");
    rig_sim::ObservationNoise noise;
    noise.corner_px = corner_px;
    noise.encoder_rad = world.turntable().encoder_noise;
    rig_sim::NoisyObservations noisy(noise, static_cast<unsigned>(seed));
    std::string line;
    int n = 0, skipped = 0;
    while (std::getline(f, line)) {
      ++n;
      if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
      std::istringstream ss(line);
      std::string camera, word, segment;
      double outer = 0, inner = 0;
      bool moving = false;
      if (!(ss >> camera)) continue;
      if (!(ss >> outer >> inner) || !std::isfinite(outer) || !std::isfinite(inner))
        throw std::runtime_error(poses_path + ":" + std::to_string(n) + ": expected `camera outer_rad inner_rad [segment]`");
      while (ss >> word) {
        if (word == "moving") moving = true;
        else segment = word;
      }
      if (moving) continue;
      const int c = world.cameraIndex(camera);
      if (c < 0) throw std::runtime_error(poses_path + ":" + std::to_string(n) + ": no camera '" + camera + "' in the world");
      int pl = segment.empty() ? -1 : world.placementIndex(segment);
      if (pl < 0) pl = world.upPlacements().front();
      tc::Observation o = rig_sim::exactSimObservation(world, c, pl, outer, inner);
      ++data.stats[c].images;
      if (static_cast<int>(o.corners.size()) < world.placements()[pl].board.core().numCorners()) {
        ++skipped;
        ++data.stats[c].no_board;
        continue;
      }
      ++data.stats[c].detected;
      o.stamp = 1700000000.0 + n;
      char id[64];
      std::snprintf(id, sizeof(id), "%s@%.6f", camera.c_str(), o.stamp);
      o.image_id = id;
      data.observations.push_back(noisy(std::move(o)));
    }
    tc::writeFileAtomically(output, tc::observationsYaml(data, "turntable_platform"), false);
    std::fprintf(stderr, "make_sim_observations: %zu observations of %zu cameras written to %s (%d poses without the "
                 "whole board skipped)\n", data.observations.size(), data.cameras.size(), output.c_str(), skipped);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_sim_observations: %s\n", e.what());
    return 1;
  }
  return 0;
}
