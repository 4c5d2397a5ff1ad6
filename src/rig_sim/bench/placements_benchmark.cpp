// Camera-to-camera accuracy against the number of board placements (issue 10), on the sim world:
// corners are the sim truth's projections plus Gaussian noise (rig_sim/synthetic_observations.h), the joint solve runs per noise
// seed, and the obtained errors (against the sim truth) are printed beside the reported sigmas.
//
//   rosrun rig_sim placements_benchmark [sim_world.yaml] [--seeds N] [--noise PX] [--grid OxI]
//       [--design name=p1+p2+...]... [--scale-sigma S] [--encoder-noise]
//
// Default world: config/sim_world_placements.yaml; default designs: one (mid, 0.9 m), two
// (near 0.6 m + far 1.2 m), four (near/far x ±30° yaw). Per camera and placement the grid is
// OxI poses (default 7x5) on the 3° lattice around the lattice pose that centres the board in
// that camera. The encoders are exact unless --encoder-noise (the world's noise). Rotation and
// translation figures are root-sum-squares of the three components; "err" is the RMS over the
// seeds of the obtained error, "sigma" the mean reported 1-sigma (a-posteriori, sigma0-scaled).
#include "rig_sim/sim_world.h"
#include "rig_sim/synthetic_observations.h"
#include "turntable_calibration_core/calibration.h"
#include "turntable_calibration_core/pose.h"
#include "turntable_calibration_core/visibility.h"

#include <turntable_calibration_core/command_line.h>

#include <boost/program_options.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>
#include "build_paths.h"

namespace tc = turntable_calibration;

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kArcsecPerRad = 206264.806;

struct Design {
  std::string name;
  std::vector<std::string> placements;
};

}  // namespace

int main(int argc, char** argv) {
  std::string world_path = rig_sim::build_paths::installedConfig("sim_world_placements.yaml");
  int seeds = 10, n_outer = 7, n_inner = 5;
  double noise_px = 0.05, scale_sigma = 0.0;
  bool encoder_noise = false;
  std::vector<Design> designs;
  {
    namespace po = boost::program_options;
    std::string grid;
    std::vector<std::string> design_args;
    po::options_description opts(
        "usage: placements_benchmark [sim_world.yaml] [--seeds N] [--noise PX] [--grid OxI] "
        "[--design name=p1+p2]... [--scale-sigma S] [--encoder-noise]\n\noptions");
    opts.add_options()
        ("world", po::value<std::string>(&world_path), "the sim world (also the positional argument)")
        ("seeds", po::value<int>(&seeds), "noise seeds per design (10)")
        ("noise", po::value<double>(&noise_px), "corner noise, px (0.05)")
        ("scale-sigma", po::value<double>(&scale_sigma), "encoder scale error sigma (0)")
        ("encoder-noise", "add the sim world's encoder noise")
        ("grid", po::value<std::string>(&grid), "OxI poses per camera, e.g. 7x5")
        ("design", po::value<std::vector<std::string>>(&design_args)->composing(), "name=p1+p2 (repeat)")
        ("help,h", "this help");
    po::positional_options_description pos;
    pos.add("world", 1);
    const po::variables_map vm = turntable_calibration::parseCommandLine("placements_benchmark", opts, argc, argv, &pos);
    encoder_noise = vm.count("encoder-noise") > 0;
    if (!grid.empty() && std::sscanf(grid.c_str(), "%dx%d", &n_outer, &n_inner) != 2) {
      std::cerr << "--grid OxI, e.g. 7x5\n";
      return 2;
    }
    for (const auto& d : design_args) {
      const auto eq = d.find('=');
      if (eq == std::string::npos) { std::cerr << "--design name=p1+p2\n"; return 2; }
      Design ds{d.substr(0, eq), {}};
      std::stringstream ss(d.substr(eq + 1));
      std::string p;
      while (std::getline(ss, p, '+')) ds.placements.push_back(p);
      designs.push_back(ds);
    }
  }
  if (designs.empty())
    designs = {{"one", {"mid"}}, {"two", {"near", "far"}}, {"four", {"near_left", "near_right", "far_left", "far_right"}}};

  const rig_sim::SimWorld w = rig_sim::SimWorld::loadFile(world_path);
  const auto& cams = w.cameras();
  const double enc = encoder_noise ? w.turntable().encoder_noise : 0.0;
  std::printf("world %s: %zu cameras; %dx%d poses per camera per placement at 3 deg; corner noise %.3f px; "
              "encoder noise %.2f arcsec; %d seeds%s\n",
              world_path.c_str(), cams.size(), n_outer, n_inner, noise_px, enc * kArcsecPerRad, seeds,
              scale_sigma > 0 ? (", printed scale prior " + std::to_string(scale_sigma)).c_str() : "");
  // The Cramér-Rao figures (2 cameras, 9x6 of 50 mm, 0.05 px) for the designs named so.
  const std::map<std::string, std::pair<double, double>> cr = {
      {"one", {20.0, 0.37}}, {"two", {10.5, 0.011}}, {"four", {7.8, 0.006}}};

  std::printf("\n%-6s %-5s %-6s | %-28s | %-28s | %s\n", "design", "plc", "images", "rotation err / sigma (arcsec)",
              "translation err / sigma (mm)", "issue CR (arcsec, mm)");
  for (const auto& d : designs) {
    std::vector<int> pidx;
    for (const auto& n : d.placements) {
      const int p = w.placementIndex(n);
      if (p < 0) { std::cerr << "no placement '" << n << "' in " << world_path << "\n"; return 2; }
      pidx.push_back(p);
    }
    for (size_t c = 1; c < cams.size(); ++c) {
      double se_r = 0, se_t = 0, ss_r = 0, ss_t = 0;
      int n_images = 0, ok = 0;
      double secs = 0;
      for (int seed = 1; seed <= seeds; ++seed) {
        std::vector<tc::PlacementSetup> setups;
        for (int p : pidx) {
          tc::PlacementSetup s;
          s.name = w.placements()[p].name;
          s.board = w.placements()[p].board.core();
          s.square_size_sigma = scale_sigma;
          setups.push_back(s);
        }
        // The sim truth's corners at the true angles, then the suite's noise (synthetic_observations.h).
        std::vector<tc::Observation> obs;
        for (size_t k = 0; k < pidx.size(); ++k)
          for (size_t ci = 0; ci < cams.size(); ++ci) {
            const auto centre = rig_sim::centredLatticeIndices(w, static_cast<int>(ci), pidx[k], 3.0 * kDeg);
            for (int a = 0; a < n_outer; ++a)
              for (int b = 0; b < n_inner; ++b) {
                const double outer = (centre.first + a - (n_outer - 1) / 2) * 3.0 * kDeg;
                const double inner = (centre.second + b - (n_inner - 1) / 2) * 3.0 * kDeg;
                tc::Observation o = rig_sim::exactSimObservation(w, static_cast<int>(ci), pidx[k], outer, inner);
                o.placement = static_cast<int>(k);  // index into this design's setups
                o.image_id = setups[k].name + "/" + cams[ci].name + "/" + std::to_string(obs.size());
                if (o.corners.size() >= 8) obs.push_back(o);
              }
          }
        rig_sim::ObservationNoise noise;
        noise.corner_px = noise_px;
        noise.encoder_rad = enc;
        obs = rig_sim::NoisyObservations(noise, 1000u * seed + 17u)(obs);
        std::vector<tc::CameraSetup> cs;
        for (const auto& cam : cams) {
          tc::CameraSetup s;
          s.name = cam.name;
          s.initial = tc::CameraIntrinsics::fromDataSheet(cam.intrinsics.width, cam.intrinsics.height, 3.6e-3, 3e-6);
          cs.push_back(s);
        }
        const auto t0 = std::chrono::steady_clock::now();
        tc::CalibrationResult r;
        try {
          r = tc::calibrate(cs, setups, obs);
        } catch (const std::exception& e) {
          std::fprintf(stderr, "%s seed %d: %s\n", d.name.c_str(), seed, e.what());
          continue;
        }
        secs += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (!r.usable()) { std::fprintf(stderr, "%s seed %d: not usable: %s\n", d.name.c_str(), seed, r.errors[0].c_str()); continue; }
        const auto& rp = r.camera_to_camera[c - 1];
        const Eigen::Isometry3d truth = cams[0].T_platform_camera.inverse() * cams[c].T_platform_camera;
        const double er = tc::rotationVector(rp.T_from_to.linear() * truth.linear().transpose()).norm();
        const double et = (rp.T_from_to.translation() - truth.translation()).norm();
        se_r += er * er;
        se_t += et * et;
        ss_r += rp.rotation_sigma.norm();
        ss_t += rp.translation_sigma.norm();
        n_images = static_cast<int>(obs.size());
        ++ok;
        if (seed == 1 && std::getenv("PLACEMENTS_BENCH_REPORT"))
          for (const auto& l : r.observability_report) std::fprintf(stderr, "  %s\n", l.c_str());
      }
      if (ok == 0) { std::printf("%-6s: no usable solve\n", d.name.c_str()); continue; }
      char crs[64] = "";
      if (cr.count(d.name) && cams.size() == 2)
        std::snprintf(crs, sizeof(crs), "%5.1f  %6.3f", cr.at(d.name).first, cr.at(d.name).second);
      std::printf("%-6s %-5zu %-6d | %8.2f / %8.2f           | %8.4f / %8.4f           | %s   (%s→%s, %d solves, %.1f s each)\n",
                  d.name.c_str(), pidx.size(), n_images, std::sqrt(se_r / ok) * kArcsecPerRad, ss_r / ok * kArcsecPerRad,
                  std::sqrt(se_t / ok) * 1e3, ss_t / ok * 1e3, crs, cams[0].name.c_str(), cams[c].name.c_str(), ok,
                  secs / ok);
      std::fflush(stdout);
    }
  }
  return 0;
}
