// What a near board that overfills the views brings to the lens model (issue 15): the paper's grid
// on the sim world's checkerboard alone, and with a few poses per camera of the near ChArUco
// placement added. Corners are the sim truth's projections plus Gaussian noise
// (rig_sim/synthetic_observations.h; every corner inside the image for the ChArUco board, the
// full board only for the checkerboard, as the detectors see them). Prints per camera the lens
// model error against the truth over the whole frame (RMS over a 16-px grid) and at the four
// image corners (true ray -> estimated projection, the main job's measure), whether k3 was held
// or the fit folds back, the cam0 -> camN error against its reported sigma, and the turntable time.
//
//   rosrun rig_sim target_coverage_study [sim_world.yaml] [--seeds N] [--noise PX] [--grid OxI]
//       [--near-grid OxI] [--near PLACEMENT]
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
#include <iostream>
#include <string>
#include <vector>
#include "build_paths.h"

namespace tc = turntable_calibration;

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kArcsecPerRad = 206264.806;

struct LensError {
  double rms = 0.0, corners_max = 0.0;
};

// True ray of each pixel through the estimated intrinsics (the intrinsics alone compared).
LensError lensError(const tc::CameraIntrinsics& truth, const tc::CameraIntrinsics& est) {
  LensError e;
  double sum = 0.0;
  int n = 0;
  auto at = [&](double u, double v) {
    const Eigen::Vector3d ray = truth.unproject(Eigen::Vector2d(u, v));
    Eigen::Vector2d uv;
    if (!est.project(ray, &uv)) return 1e9;
    return (uv - Eigen::Vector2d(u, v)).norm();
  };
  for (int v = 0; v < truth.height; v += 16)
    for (int u = 0; u < truth.width; u += 16) {
      const double d = at(u, v);
      sum += d * d;
      ++n;
    }
  e.rms = std::sqrt(sum / n);
  const double W = truth.width - 1, H = truth.height - 1;
  for (const auto& [u, v] : {std::pair<double, double>{0, 0}, {W, 0}, {0, H}, {W, H}}) e.corners_max = std::max(e.corners_max, at(u, v));
  return e;
}

}  // namespace

int main(int argc, char** argv) {
  std::string world_path = rig_sim::build_paths::installedConfig("sim_world_charuco.yaml"), near_name = "near_charuco";
  int seeds = 3, n_outer = 4, n_inner = 4, m_outer = 2, m_inner = 2;
  double noise_px = 0.05;
  {
    namespace po = boost::program_options;
    std::string grid, near_grid;
    po::options_description opts(
        "usage: target_coverage_study [sim_world.yaml] [--seeds N] [--noise PX] [--grid OxI] [--near-grid OxI] "
        "[--near PLACEMENT]\n\noptions");
    opts.add_options()
        ("world", po::value<std::string>(&world_path), "the sim world (also the positional argument)")
        ("seeds", po::value<int>(&seeds), "noise seeds (3)")
        ("noise", po::value<double>(&noise_px), "corner noise, px (0.05)")
        ("grid", po::value<std::string>(&grid), "OxI poses per camera on the first placement (the paper's 4x4)")
        ("near-grid", po::value<std::string>(&near_grid), "OxI poses per camera on the near placement (2x2)")
        ("near", po::value<std::string>(&near_name), "the near placement's name (near_charuco)")
        ("help,h", "this help");
    po::positional_options_description pos;
    pos.add("world", 1);
    tc::parseCommandLine("target_coverage_study", opts, argc, argv, &pos);
    if ((!grid.empty() && std::sscanf(grid.c_str(), "%dx%d", &n_outer, &n_inner) != 2) ||
        (!near_grid.empty() && std::sscanf(near_grid.c_str(), "%dx%d", &m_outer, &m_inner) != 2)) {
      std::cerr << "--grid / --near-grid OxI, e.g. 4x4\n";
      return 2;
    }
  }
  const rig_sim::SimWorld w = rig_sim::SimWorld::loadFile(world_path);
  const auto& cams = w.cameras();
  const int near = w.placementIndex(near_name);
  if (near < 0) {
    std::cerr << world_path << ": no placement '" << near_name << "'\n";
    return 2;
  }
  std::printf("world %s; %dx%d poses per camera at 3 deg on %s (%s); near: %dx%d per camera on %s (%s); corner noise "
              "%.3f px; encoder noise %.2f arcsec; %d seeds\n",
              world_path.c_str(), n_outer, n_inner, w.placements()[0].name.c_str(), w.placements()[0].board.describe().c_str(),
              m_outer, m_inner, near_name.c_str(), w.placements()[near].board.describe().c_str(), noise_px,
              w.turntable().encoder_noise * kArcsecPerRad, seeds);
  for (const bool with_near : {false, true}) {
    std::vector<int> pidx{0};
    if (with_near) pidx.push_back(near);
    std::printf("\n== %s ==\n", with_near ? "paper grid + near ChArUco" : "paper grid alone");
    for (int seed = 1; seed <= seeds; ++seed) {
      std::vector<tc::PlacementSetup> setups;
      for (int p : pidx) {
        tc::PlacementSetup s;
        s.name = w.placements()[p].name;
        s.board = w.placements()[p].board.core();
        setups.push_back(s);
      }
      std::vector<tc::Observation> obs;
      double time_s = 0.0, at_o = 0.0, at_i = 0.0;  // turntable time: 10 deg/s moves, 1 s per pose
      for (size_t k = 0; k < pidx.size(); ++k)
        for (size_t ci = 0; ci < cams.size(); ++ci) {
          const auto centre = rig_sim::centredLatticeIndices(w, static_cast<int>(ci), pidx[k], 3.0 * kDeg);
          const int no = k == 0 ? n_outer : m_outer, ni = k == 0 ? n_inner : m_inner;
          const bool full = !setups[k].board.partialViews();
          for (int a = 0; a < no; ++a)
            for (int b = 0; b < ni; ++b) {
              const double outer = (centre.first + a - (no - 1) / 2) * 3.0 * kDeg;
              const double inner = (centre.second + b - (ni - 1) / 2) * 3.0 * kDeg;
              tc::Observation o = rig_sim::exactSimObservation(w, static_cast<int>(ci), pidx[k], outer, inner);
              if (full && static_cast<int>(o.corners.size()) != setups[k].board.numCorners()) continue;
              if (o.corners.size() < 8) continue;
              o.placement = static_cast<int>(k);
              o.image_id = setups[k].name + "/" + cams[ci].name + "/" + std::to_string(obs.size());
              obs.push_back(o);
              time_s += std::max(std::abs(outer - at_o), std::abs(inner - at_i)) / (10.0 * kDeg) + 1.0;
              at_o = outer;
              at_i = inner;
            }
        }
      time_s += std::max(std::abs(at_o), std::abs(at_i)) / (10.0 * kDeg);
      rig_sim::ObservationNoise noise;
      noise.corner_px = noise_px;
      noise.encoder_rad = w.turntable().encoder_noise;
      obs = rig_sim::NoisyObservations(noise, 1000u * seed + 17u)(obs);
      std::vector<tc::CameraSetup> cs;
      for (const auto& cam : cams) {
        tc::CameraSetup s;
        s.name = cam.name;
        s.initial = tc::CameraIntrinsics::fromDataSheet(cam.intrinsics.width, cam.intrinsics.height, 3.6e-3, 3e-6);
        cs.push_back(s);
      }
      tc::CalibrationResult r;
      const auto t0 = std::chrono::steady_clock::now();
      try {
        r = tc::calibrate(cs, setups, obs);
      } catch (const std::exception& e) {
        std::printf("seed %d: %s\n", seed, e.what());
        continue;
      }
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::printf("seed %d: %zu images, turntable time %.0f s (estimate), solve %.1f s%s\n", seed, obs.size(), time_s, secs,
                  r.usable() ? "" : ", NOT USABLE");
      for (size_t ci = 0; ci < cams.size() && ci < r.cameras.size(); ++ci) {
        const auto& cr = r.cameras[ci];
        bool k3_held = false;
        for (const auto& p : cr.intrinsic_parameters)
          if (p.name.size() >= 3 && p.name.substr(p.name.size() - 3) == ".k3") k3_held = p.fixed;
        const LensError le = lensError(cams[ci].intrinsics, cr.intrinsics);
        std::printf("  %s: lens model error over the frame RMS %.3f px, at the image corners max %.3f px; k3 %s; %s\n",
                    cr.name.c_str(), le.rms, le.corners_max, k3_held ? "HELD at 0" : "free",
                    cr.distortion_monotonic ? "no fold-back" : "FOLDS BACK");
      }
      for (size_t c = 1; c < cams.size() && c - 1 < r.camera_to_camera.size(); ++c) {
        const auto& rp = r.camera_to_camera[c - 1];
        const Eigen::Isometry3d truth = cams[0].T_platform_camera.inverse() * cams[c].T_platform_camera;
        const Eigen::Vector3d er = tc::rotationVector(rp.T_from_to.linear() * truth.linear().transpose());
        const Eigen::Vector3d et = rp.T_from_to.translation() - truth.translation();
        double worst = 0.0;
        for (int k = 0; k < 3; ++k)
          worst = std::max({worst, std::abs(er[k]) / rp.rotation_sigma[k], std::abs(et[k]) / rp.translation_sigma[k]});
        std::printf("  %s -> %s: rotation error %.1f\" (1-sigma %.1f\"), translation error %.3f mm (1-sigma %.3f mm); "
                    "largest |error| / sigma of the six %.2f (%s 3 sigma)\n",
                    rp.from.c_str(), rp.to.c_str(), er.norm() * kArcsecPerRad, rp.rotation_sigma.norm() * kArcsecPerRad,
                    et.norm() * 1e3, rp.translation_sigma.norm() * 1e3, worst, worst <= 3.0 ? "within" : "OUTSIDE");
      }
      std::fflush(stdout);
    }
  }
  return 0;
}
