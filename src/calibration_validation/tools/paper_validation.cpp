// The paper's validation (Xu et al. 2019, §4: Tables 2 and 3) re-run in simulation (issue 6).
//
//   rosrun calibration_validation paper_validation [--sim-world config/sim_world.yaml]
//       [--config config/validation_sim.yaml] [--grid coverage|paper] [--out DIR]
//
// 1. Turntable calibration: the core's calibrate() on simulated corner observations of the sim
//    world (rig_sim's TRUE projections + Gaussian corner noise, encoder noise on the reported
//    angles, the true turntable imperfections), over the grid of the config.
// 2. Control-field calibration (the comparison method): a field of control points in a
//    5 x 5 x 3 m volume whose catalogue carries 0.1 mm errors; at several rig poses each camera's
//    pose by PnP, the camera-to-camera extrinsics averaged. It uses the intrinsics of the
//    turntable calibration, so only the extrinsics differ between the two calibrations.
// 3. Positioning: the rig on a linear rail, moved 5 times by 200 mm; at every position the
//    multi-camera PnP against the (erroneous) catalogue with each calibration. Table 3: the
//    displacement of the rig origin (cam0) from the first position and its error. Then the full
//    pose error at every position, and a second run in which the rig also turns.
// Prints the tables; writes the calibrations and the catalogue when --out is given.
#include "calibration_validation/control_field_calibration.h"

#include "multicam_positioning/multi_camera_pnp.h"
#include "multicam_positioning/targets.h"

#include <boost/program_options.hpp>
#include <rig_sim/sim_world.h>
#include <rig_sim/synthetic_observations.h>
#include <turntable_calibration_core/calibration.h>
#include <turntable_calibration_core/command_line.h>
#include <turntable_calibration_core/pose.h>
#include <turntable_calibration_core/visibility.h>
#include <turntable_calibration_core/yaml_keys.h>
#include <turntable_calibration_io/calibration_file.h>

#include <yaml-cpp/yaml.h>

#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <optional>
#include <random>
#include <string>
#include <vector>

using namespace multicam_positioning;
using namespace calibration_validation;
namespace tc = turntable_calibration;

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kArcsec = kDeg / 3600.0;

struct Config {
  unsigned seed = 6;
  std::string grid = "coverage";
  bool init_with_calibrate_camera = true;
  double step_deg = 3.0, half_outer_deg = 24.0, half_inner_deg = 12.0, margin_px = 10.0, corner_noise_px = 0.07;
  std::string frame_id = "world";
  Eigen::Vector3d vmin{-2.5, 0, 0}, vmax{2.5, 5, 3};
  int num_points = 400;
  double catalogue_sigma = 1e-4, centre_noise_px = 0.08, min_depth = 1.0, image_margin_px = 5.0;
  int calibration_poses = 8;
  double spread_x = 0.6, spread_yaw_deg = 10.0;
  Eigen::Vector3d rail_origin{-0.5, -0.4, 1.5}, rail_dir{1, 0, 0}, rig_rpy_deg{-90, 0, 0};
  double step_m = 0.2;
  int moves = 5;
  std::vector<double> turn_yaw_deg{0, 4, -3, 6, -5, 8};
  int trials = 50;
  int frames = 1;
};

// Read through the core's key-path validator: "<file>: <key.path>: <what>".
Config loadConfig(const std::string& path) {
  namespace yk = turntable_calibration::yaml_keys;
  const auto raise = &yk::raiseAs<std::runtime_error>;
  const yk::Key r = yk::parse(yk::readText(path, "the validation config", raise), path, raise);
  using yk::child;
  auto v3 = [](const yk::Key& k) {
    const auto v = yk::numbers(k, 3);
    return Eigen::Vector3d(v[0], v[1], v[2]);
  };
  Config c;
  {
    const yk::Key seed = child(r, "seed");
    const int s = yk::integer(seed);
    if (s < 0) seed.fail("must not be negative");
    c.seed = static_cast<unsigned>(s);
  }
  const yk::Key t = child(r, "turntable_calibration");
  c.grid = yk::text(child(t, "grid"));
  c.step_deg = yk::number(child(t, "step_deg"));
  const auto hr = yk::numbers(child(t, "half_range_deg"), 2);
  c.half_outer_deg = hr[0];
  c.half_inner_deg = hr[1];
  c.margin_px = yk::number(child(t, "margin_px"));
  c.corner_noise_px = yk::number(child(t, "corner_noise_px"));
  c.init_with_calibrate_camera = yk::boolean(child(t, "init_with_calibrate_camera"));
  const yk::Key f = child(r, "control_field");
  c.frame_id = yk::text(child(f, "frame_id"));
  c.vmin = v3(child(f, "volume_min"));
  c.vmax = v3(child(f, "volume_max"));
  c.num_points = yk::integer(child(f, "num_points"));
  c.catalogue_sigma = yk::number(child(f, "catalogue_sigma_m"));
  c.centre_noise_px = yk::number(child(f, "centre_noise_px"));
  c.min_depth = yk::number(child(f, "min_depth_m"));
  c.image_margin_px = yk::number(child(f, "image_margin_px"));
  c.calibration_poses = yk::integer(child(f, "calibration_poses"));
  const auto sp = yk::numbers(child(f, "calibration_spread"), 2);
  c.spread_x = sp[0];
  c.spread_yaw_deg = sp[1];
  const yk::Key rl = child(r, "rail");
  c.rail_origin = v3(child(rl, "origin"));
  c.rail_dir = v3(child(rl, "direction")).normalized();
  c.step_m = yk::number(child(rl, "step_m"));
  c.moves = yk::integer(child(rl, "moves"));
  c.rig_rpy_deg = v3(child(rl, "rig_rpy_deg"));
  c.turn_yaw_deg = yk::numbers(child(rl, "turn_yaw_deg"), static_cast<std::size_t>(c.moves + 1));
  c.trials = yk::integer(child(rl, "monte_carlo_trials"));
  const yk::Key fr = child(rl, "frames_per_position");
  c.frames = yk::integer(fr);
  if (c.frames < 1) fr.fail("must be at least 1");
  return c;
}

// ---------------------------------------------------------------------------------------------
// 1. The turntable calibration on simulated corners.

// The outer angle (inner 0) that brings the board centre onto the principal point's column in the
// TRUE world (the core's centred pose), on a 0.25° lattice (the angles the grid is laid around).
double centredOuter(const rig_sim::SimWorld& w, const rig_sim::CameraSpec& cam) {
  const tc::BoardSpec b = w.board().core();
  const double o = tc::centredOuter(cam.T_platform_camera, w.board().T_base_board, tc::boardCentre(b), 0.0,
                                    w.turntable().error_model);
  const double lattice_deg = 0.25;
  return std::round(o / kDeg / lattice_deg) * lattice_deg * kDeg;
}

struct TurntableRun {
  tc::CalibrationResult result;
  std::vector<int> images;  // per camera
  std::string grid_text;
};

TurntableRun turntableCalibration(const rig_sim::SimWorld& w, const Config& cfg, std::mt19937& rng) {
  TurntableRun run;
  std::vector<tc::Observation> obs;
  // The suite's one generator of noisy observations (rig_sim), seeded from this run's stream.
  rig_sim::ObservationNoise noise;
  noise.corner_px = cfg.corner_noise_px;
  noise.encoder_rad = w.turntable().encoder_noise;
  rig_sim::NoisyObservations noisy(noise, static_cast<unsigned>(rng()));
  for (std::size_t c = 0; c < w.cameras().size(); ++c) {
    const auto& cam = w.cameras()[c];
    const double oc = centredOuter(w, cam);
    std::vector<std::pair<double, double>> poses;
    if (cfg.grid == "paper") {
      for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) poses.emplace_back(oc + (a - 1.5) * cfg.step_deg * kDeg, (b - 1.5) * cfg.step_deg * kDeg);
    } else if (cfg.grid == "coverage") {
      const int na = static_cast<int>(std::floor(cfg.half_outer_deg / cfg.step_deg + 1e-9));
      const int nb = static_cast<int>(std::floor(cfg.half_inner_deg / cfg.step_deg + 1e-9));
      for (int a = -na; a <= na; ++a)
        for (int b = -nb; b <= nb; ++b) poses.emplace_back(oc + a * cfg.step_deg * kDeg, b * cfg.step_deg * kDeg);
    } else {
      throw std::runtime_error("turntable_calibration.grid must be coverage or paper, got " + cfg.grid);
    }
    int used = 0;
    for (const auto& [outer, inner] : poses) {
      // The one visibility rule (the core's), on the true world: the whole board by the margin.
      tc::VisibilityOptions vo;
      vo.margin_px = cfg.margin_px;
      const tc::BoardView v =
          tc::boardView(cam.intrinsics, w.board().core(), w.T_camera_board(cam, outer, inner), vo);
      if (!v.visible) continue;
      tc::Observation o;  // exact: the visible corners at the true angles
      o.camera = static_cast<int>(c);
      o.placement = 0;
      o.outer = outer;
      o.inner = inner;
      o.image_id = cam.name + "_" + std::to_string(used);
      o.stamp = static_cast<double>(obs.size());
      o.corners = v.pixels;
      o.corner_ids = v.corner_ids;
      obs.push_back(noisy(o));  // corner noise, then the reported encoder angles
      ++used;
    }
    run.images.push_back(used);
    char buf[200];
    std::snprintf(buf, sizeof(buf), "%s: %d of %zu poses (centre outer %.2f deg)", cam.name.c_str(), used, poses.size(),
                  oc / kDeg);
    run.grid_text += std::string(run.grid_text.empty() ? "" : "; ") + buf;
  }
  std::vector<tc::CameraSetup> setups;
  for (const auto& cam : w.cameras()) {
    tc::CameraSetup s;
    s.name = cam.name;
    s.initial = tc::CameraIntrinsics::fromDataSheet(cam.intrinsics.width, cam.intrinsics.height, 3.6e-3, 3e-6);
    setups.push_back(s);
  }
  tc::PlacementSetup pl;
  pl.board = w.board().core();
  tc::SolveOptions so;
  so.init_with_calibrate_camera = cfg.init_with_calibrate_camera;
  run.result = tc::calibrate(setups, {pl}, obs, so);
  if (!run.result.usable()) {
    std::string m = "the turntable calibration is not usable:";
    for (const auto& e : run.result.errors) m += "\n  " + e;
    throw std::runtime_error(m);
  }
  return run;
}

// ---------------------------------------------------------------------------------------------
// 2./3. The control field and the observations of the rig in it.

struct Field {
  std::vector<Eigen::Vector3d> truth;      // true point positions
  std::vector<Eigen::Vector3d> catalogue;  // as measured (what the positioning knows)
};

Field makeField(const Config& cfg, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  Field f;
  for (int i = 0; i < cfg.num_points; ++i) {
    Eigen::Vector3d p;
    for (int k = 0; k < 3; ++k) p[k] = cfg.vmin[k] + u(rng) * (cfg.vmax[k] - cfg.vmin[k]);
    f.truth.push_back(p);
    f.catalogue.push_back(p + cfg.catalogue_sigma * Eigen::Vector3d(g(rng), g(rng), g(rng)));
  }
  return f;
}

// The true rig: cam0 is the rig frame; T_R_Cn from the true mounts.
struct TrueRig {
  std::vector<tc::CameraIntrinsics> K;
  std::vector<Eigen::Isometry3d> T_R_C;
  std::vector<std::string> names;
};

TrueRig trueRig(const rig_sim::SimWorld& w) {
  TrueRig r;
  for (const auto& c : w.cameras()) {
    r.K.push_back(c.intrinsics);
    r.T_R_C.push_back(w.cameras()[0].T_platform_camera.inverse() * c.T_platform_camera);
    r.names.push_back(c.name);
  }
  return r;
}

// What each true camera of the rig at the true pose T_W_R sees: the true points through the true
// lens, target-centre noise, paired with the CATALOGUE coordinates. Intrinsics and extrinsics of
// the returned observations are those of `cal` (the calibration under test).
std::vector<CameraObservations> observe(const TrueRig& rig, const Field& f, const Eigen::Isometry3d& T_W_R,
                                        const Config& cfg, const std::vector<tc::CameraIntrinsics>& cal_K,
                                        const std::vector<Eigen::Isometry3d>& cal_T_R_C, std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<CameraObservations> out;
  for (std::size_t c = 0; c < rig.K.size(); ++c) {
    CameraObservations o;
    o.name = rig.names[c];
    o.intrinsics = cal_K[c];
    o.T_rig_camera = cal_T_R_C[c];
    const auto& K = rig.K[c];
    const double rmax = 0.95 * std::min(K.monotonicRadius(), 10.0);
    const Eigen::Isometry3d T_C_W = (T_W_R * rig.T_R_C[c]).inverse();
    for (std::size_t i = 0; i < f.truth.size(); ++i) {
      const Eigen::Vector3d X = T_C_W * f.truth[i];
      if (X.z() < cfg.min_depth || std::hypot(X.x() / X.z(), X.y() / X.z()) > rmax) continue;
      Eigen::Vector2d uv;
      if (!K.project(X, &uv)) continue;
      const double m = cfg.image_margin_px;
      if (uv.x() < m || uv.y() < m || uv.x() > K.width - 1 - m || uv.y() > K.height - 1 - m) continue;
      o.world_points.push_back(f.catalogue[i]);
      o.pixels.push_back(uv + cfg.centre_noise_px * Eigen::Vector2d(g(rng), g(rng)));
    }
    out.push_back(o);
  }
  return out;
}

Eigen::Isometry3d rigPose(const Config& cfg, double along_m, double yaw_deg) {
  const auto& r = cfg.rig_rpy_deg;
  Eigen::Isometry3d T = tc::poseFromRpy(cfg.rail_origin + along_m * cfg.rail_dir, r[0] * kDeg, r[1] * kDeg, r[2] * kDeg);
  T.linear() = Eigen::AngleAxisd(yaw_deg * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix() * T.linear();
  return T;
}

// Roll, pitch, yaw (deg) of R = Rz(γ)·Ry(β)·Rx(α) (sim_world.yaml's convention), as (α, β, γ).
Eigen::Vector3d rpyDeg(const Eigen::Matrix3d& R) {
  const double beta = std::asin(-std::max(-1.0, std::min(1.0, R(2, 0))));
  const double alpha = std::atan2(R(2, 1), R(2, 2));
  const double gamma = std::atan2(R(1, 0), R(0, 0));
  return Eigen::Vector3d(alpha, beta, gamma) / kDeg;
}

void makeDir(const std::string& d) {
  std::string cur;
  for (std::size_t i = 0; i <= d.size(); ++i) {
    if (i == d.size() || d[i] == '/') {
      if (!cur.empty()) mkdir(cur.c_str(), 0755);
    }
    if (i < d.size()) cur += d[i];
  }
}

struct CalibrationUnderTest {
  std::string name;
  std::vector<tc::CameraIntrinsics> K;
  std::vector<Eigen::Isometry3d> T_R_C;
};

struct RunResult {
  // per calibration, per position
  std::vector<std::vector<Eigen::Isometry3d>> est;
  std::vector<Eigen::Isometry3d> truth;
  std::vector<std::vector<int>> points;  // per position, per camera
};

RunResult runRail(const TrueRig& rig, const Field& field, const Config& cfg,
                  const std::vector<CalibrationUnderTest>& cals, bool turn, std::mt19937& rng, const PnpOptions& po) {
  RunResult rr;
  rr.est.resize(cals.size());
  for (int k = 0; k <= cfg.moves; ++k) {
    const Eigen::Isometry3d T = rigPose(cfg, k * cfg.step_m, turn ? cfg.turn_yaw_deg[k] : 0.0);
    rr.truth.push_back(T);
    // The same images (same noise draws) for every calibration; the pose of a position is the
    // mean of its frames' poses.
    const std::mt19937 state = rng;
    for (std::size_t c = 0; c < cals.size(); ++c) {
      std::mt19937 r = state;
      std::vector<Eigen::Isometry3d> poses;
      for (int f = 0; f < cfg.frames; ++f) {
        const auto obs = observe(rig, field, T, cfg, cals[c].K, cals[c].T_R_C, r);
        if (c == 0 && f == 0) {
          std::vector<int> n;
          for (const auto& o : obs) n.push_back(static_cast<int>(o.pixels.size()));
          rr.points.push_back(n);
        }
        poses.push_back(solveRigPose(obs, po).T_world_rig);
      }
      rr.est[c].push_back(tc::averagePoses(poses));
      if (c + 1 == cals.size()) rng = r;
    }
  }
  return rr;
}

double displacementError(const RunResult& rr, std::size_t c, int k, double* measured) {
  const double d = (rr.est[c][k].translation() - rr.est[c][0].translation()).norm();
  const double t = (rr.truth[k].translation() - rr.truth[0].translation()).norm();
  if (measured) *measured = d;
  return d - t;
}

void printDisplacementTable(const RunResult& rr, const std::vector<CalibrationUnderTest>& cals) {
  std::printf("  %-4s %-14s", "No.", "true / mm");
  for (std::size_t c = 1; c < cals.size(); ++c) std::printf(" %16s %10s", (cals[c].name + " / mm").c_str(), "error / mm");
  std::printf(" %16s\n", (cals[0].name + " err / mm").c_str());
  for (std::size_t k = 1; k < rr.truth.size(); ++k) {
    const double t = (rr.truth[k].translation() - rr.truth[0].translation()).norm();
    std::printf("  %-4zu %-14.4f", k, 1e3 * t);
    for (std::size_t c = 1; c < cals.size(); ++c) {
      double d;
      const double e = displacementError(rr, c, static_cast<int>(k), &d);
      std::printf(" %16.4f %10.4f", 1e3 * d, 1e3 * e);
    }
    std::printf(" %16.4f\n", 1e3 * displacementError(rr, 0, static_cast<int>(k), nullptr));
  }
}

void printPoseErrors(const RunResult& rr, const std::vector<CalibrationUnderTest>& cals) {
  std::printf("  %-4s %-12s", "pos", "points c0/c1");
  for (const auto& c : cals) std::printf(" | %-26s", (c.name + ": dp / mm, dR / arcsec").c_str());
  std::printf("\n");
  for (std::size_t k = 0; k < rr.truth.size(); ++k) {
    std::printf("  %-4zu %5d/%-6d", k, rr.points[k][0], rr.points[k].size() > 1 ? rr.points[k][1] : 0);
    for (std::size_t c = 0; c < cals.size(); ++c) {
      const Eigen::Isometry3d& E = rr.est[c][k];
      const double dp = (E.translation() - rr.truth[k].translation()).norm();
      const double dr = Eigen::AngleAxisd(E.linear() * rr.truth[k].linear().transpose()).angle();
      std::printf(" | %12.4f %13.2f", 1e3 * dp, dr / kArcsec);
    }
    std::printf("\n");
  }
}

// The command line: the input files, the output folder and the configuration's overrides.
struct Options {
  std::string world_path = MP_DEFAULT_SIM_WORLD, cfg_path = MP_DEFAULT_VALIDATION, out_dir, grid, tt_file, half_range,
              trials;
};

// The command line into *o; the exit code of a bad --trials (the parser exits itself on the others).
std::optional<int> parseOptions(int argc, char** argv, Options* o) {
  namespace po = boost::program_options;
  po::options_description opts(
      "usage: paper_validation [--sim-world FILE] [--config FILE] [--grid coverage|paper] [--out DIR]\n"
      "                        [--turntable-calibration calibration.yaml] [--half-range-deg OUTER,INNER] [--trials N]\n"
      "The paper's Tables 2 and 3 in simulation.\n\noptions");
  opts.add_options()
      ("sim-world", po::value<std::string>(&o->world_path), "the sim world YAML")
      ("config", po::value<std::string>(&o->cfg_path), "the validation configuration YAML")
      ("out", po::value<std::string>(&o->out_dir), "folder for the result files")
      ("grid", po::value<std::string>(&o->grid), "coverage or paper (default: the configuration's)")
      ("turntable-calibration", po::value<std::string>(&o->tt_file), "a calibration.yaml to use instead of solving")
      ("half-range-deg", po::value<std::string>(&o->half_range), "OUTER,INNER half ranges of the coverage grid, deg")
      ("trials", po::value<std::string>(&o->trials), "Monte Carlo trials")
      ("help,h", "this help");
  tc::parseCommandLine("paper_validation", opts, argc, argv);
  const std::string& trials = o->trials;
  try {
    if (!trials.empty()) {
      std::size_t used = 0;
      const int n = std::stoi(trials, &used);
      if (used != trials.size() || n < 0) throw std::invalid_argument("");
    }
  } catch (const std::logic_error&) {
    std::fprintf(stderr, "paper_validation: --trials: '%s' is not a number of trials\n", trials.c_str());
    return 2;
  }
  return std::nullopt;
}

// The validation configuration with the command line's --grid, --half-range-deg and --trials.
Config configWithOverrides(const Options& o) {
  Config cfg = loadConfig(o.cfg_path);
  if (!o.grid.empty()) cfg.grid = o.grid;
  if (!o.half_range.empty() && std::sscanf(o.half_range.c_str(), "%lf,%lf", &cfg.half_outer_deg, &cfg.half_inner_deg) != 2)
    throw std::runtime_error("--half-range-deg expects OUTER,INNER in degrees, got " + o.half_range);
  if (!o.trials.empty()) cfg.trials = std::stoi(o.trials);
  return cfg;
}

// What the turntable calibration solved here reports: its grid, noise, times and 1-sigmas.
void printTurntableRun(const rig_sim::SimWorld& world, const Config& cfg, const TurntableRun& tt, double secs) {
  std::printf("Turntable calibration (core calibrate(), joint solve, shared board pose, axis error model):\n");
  if (cfg.grid == "coverage")
    std::printf("  grid: coverage, %.0f deg lattice, outer +-%.0f deg x inner +-%.0f deg around each camera's centred pose,\n",
                cfg.step_deg, cfg.half_outer_deg, cfg.half_inner_deg);
  else
    std::printf("  grid: paper, 4x4 poses per camera at %.0f deg,\n", cfg.step_deg);
  std::printf("        poses with the whole board %.0f px inside the image: %s\n", cfg.margin_px, tt.grid_text.c_str());
  std::printf("  corners: rig_sim true projections + %.2f px noise; encoder noise %.2f arcsec; rms %.4f px; %.0f s\n"
              "  (initial values %.0f s, solve %.0f s, covariance %.0f s)\n",
              cfg.corner_noise_px, world.turntable().encoder_noise / kArcsec, tt.result.rms_px, secs,
              tt.result.init_seconds, tt.result.solve_seconds, tt.result.covariance_seconds);
  for (const auto& rp : tt.result.camera_to_camera)
    std::printf("  reported 1-sigma of T_%s_%s: rotation %.2f %.2f %.2f arcsec, translation %.4f %.4f %.4f mm\n",
                rp.from.c_str(), rp.to.c_str(), rp.rotation_sigma[0] / kArcsec, rp.rotation_sigma[1] / kArcsec,
                rp.rotation_sigma[2] / kArcsec, 1e3 * rp.translation_sigma[0], 1e3 * rp.translation_sigma[1],
                1e3 * rp.translation_sigma[2]);
  std::printf("\n");
}

// Step 1: the turntable calibration, solved here (and printed), or read from tt_file.
tc::CalibrationFile turntableCalibrationFile(const rig_sim::SimWorld& world, const Config& cfg,
                                             const std::string& tt_file, std::mt19937& rng) {
  tc::CalibrationFile ttc;
  ttc.platform_frame = "turntable_platform";
  ttc.method = "turntable";
  if (tt_file.empty()) {
    const auto t0 = std::chrono::steady_clock::now();
    const TurntableRun tt = turntableCalibration(world, cfg, rng);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    printTurntableRun(world, cfg, tt, secs);
    for (const auto& c : tt.result.cameras) {
      tc::CalibrationFileCamera cc;
      cc.name = c.name;
      cc.intrinsics = c.intrinsics;
      cc.T_platform_camera = c.T_platform_camera;
      ttc.cameras.push_back(cc);
    }
  } else {
    ttc = tc::readCalibrationFile(tt_file);
    std::printf("Turntable calibration read from %s (not solved again)\n\n", tt_file.c_str());
  }
  return ttc;
}

// The turntable calibration's intrinsics and camera -> cam0 extrinsics, in the rig's camera order.
CalibrationUnderTest turntableUnderTest(const tc::CalibrationFile& ttc, const TrueRig& rig) {
  CalibrationUnderTest tt{"Turntable", {}, {}};
  for (const auto& name : rig.names) {
    const auto* c = ttc.camera(name);
    if (!c) throw std::runtime_error("the turntable calibration has no camera " + name);
    tt.K.push_back(c->intrinsics);
    tt.T_R_C.push_back(ttc.cameraToCamera(rig.names[0], name));
  }
  return tt;
}

// Step 2: the control field seen from the calibration poses along the rail (intrinsics K_tt).
std::vector<ControlFieldView> controlFieldViews(const TrueRig& rig, const Field& field, const Config& cfg,
                                                const std::vector<tc::CameraIntrinsics>& K_tt, std::mt19937& rng) {
  std::vector<ControlFieldView> views;
  for (int v = 0; v < cfg.calibration_poses; ++v) {
    const double s = cfg.calibration_poses > 1 ? (2.0 * v / (cfg.calibration_poses - 1) - 1.0) : 0.0;
    const double yaw = cfg.spread_yaw_deg * ((v % 2) ? 1.0 : -1.0) * std::abs(s);
    const Eigen::Isometry3d T = rigPose(cfg, 0.5 * cfg.moves * cfg.step_m + s * cfg.spread_x, yaw);
    views.push_back({observe(rig, field, T, cfg, K_tt, std::vector<Eigen::Isometry3d>(rig.K.size(), Eigen::Isometry3d::Identity()), rng)});
  }
  return views;
}

// The multi-camera PnP's options (robust, at the target centres' noise).
PnpOptions positioningOptions(const Config& cfg) {
  PnpOptions po;
  po.robust_loss = "huber";
  po.robust_scale_px = 1.0;
  po.pixel_sigma = cfg.centre_noise_px;
  return po;
}

// The control field and what its calibration found.
void printControlField(const Config& cfg, const tc::CalibrationFile& cf) {
  std::printf("Control field: %d points in [%.1f, %.1f] x [%.1f, %.1f] x [%.1f, %.1f] m, catalogue sigma %.2f mm,\n",
              cfg.num_points, cfg.vmin.x(), cfg.vmax.x(), cfg.vmin.y(), cfg.vmax.y(), cfg.vmin.z(), cfg.vmax.z(),
              1e3 * cfg.catalogue_sigma);
  std::printf("  target centres %.2f px noise; control-field calibration from %d rig poses (x +-%.1f m, yaw +-%.0f deg)\n",
              cfg.centre_noise_px, cf.cameras[1].num_views, cfg.spread_x, cfg.spread_yaw_deg);
  std::printf("  spread of T_cam0_cam1 over the poses: rotation %.1f arcsec, translation %.3f mm (1-sigma, norm)\n\n",
              cf.cameras[1].rotation_spread_rad.norm() / kArcsec, 1e3 * cf.cameras[1].translation_spread_m.norm());
}

// Table 2: T_cam0_cam1 of the control field and the turntable calibrations against the truth.
void printTable2(const Eigen::Isometry3d& T_true, const Eigen::Isometry3d& T_cf, const Eigen::Isometry3d& T_tt) {
  const Eigen::Vector3d a_true = rpyDeg(T_true.linear()), a_cf = rpyDeg(T_cf.linear()), a_tt = rpyDeg(T_tt.linear());
  std::printf("Table 2. Extrinsics RT, camera 2 (cam1) -> camera 1 (cam0): T_cam0_cam1, R = Rz(gamma) Ry(beta) Rx(alpha)\n");
  std::printf("  %-9s %14s %14s %14s %12s %12s\n", "", "Control field", "Turntable", "Sim truth", "CF error", "TT error");
  const char* an[3] = {"alpha/deg", "beta/deg", "gamma/deg"};
  for (int i = 0; i < 3; ++i)
    std::printf("  %-9s %14.5f %14.5f %14.5f %12.5f %12.5f\n", an[i], a_cf[i], a_tt[i], a_true[i], a_cf[i] - a_true[i],
                a_tt[i] - a_true[i]);
  const char* tn[3] = {"Tx/mm", "Ty/mm", "Tz/mm"};
  for (int i = 0; i < 3; ++i) {
    const double c = 1e3 * T_cf.translation()[i], t = 1e3 * T_tt.translation()[i], s = 1e3 * T_true.translation()[i];
    std::printf("  %-9s %14.4f %14.4f %14.4f %12.4f %12.4f\n", tn[i], c, t, s, c - s, t - s);
  }
  const double rot_cf = Eigen::AngleAxisd(T_cf.linear() * T_true.linear().transpose()).angle() / kArcsec;
  const double rot_tt = Eigen::AngleAxisd(T_tt.linear() * T_true.linear().transpose()).angle() / kArcsec;
  std::printf("  %-9s %14s %14s %14s %12.2f %12.2f\n", "|dR|/\"", "", "", "", rot_cf, rot_tt);
  std::printf("  %-9s %14s %14s %14s %12.4f %12.4f\n\n", "|dT|/mm", "", "", "",
              1e3 * (T_cf.translation() - T_true.translation()).norm(), 1e3 * (T_tt.translation() - T_true.translation()).norm());
}

// What the rail runs share: the true rig, the field, the configuration, the calibrations under
// test and the PnP's options.
struct RailSetup {
  const TrueRig& rig;
  const Field& field;
  const Config& cfg;
  const std::vector<CalibrationUnderTest>& cals;
  const PnpOptions& po;
};

// Step 3, run 1: the rig moved along the rail without turning; Table 3 and the pose errors.
RunResult straightRun(const RailSetup& s, std::mt19937& rng) {
  const Config& cfg = s.cfg;
  const RunResult run1 = runRail(s.rig, s.field, cfg, s.cals, false, rng, s.po);
  std::printf("Table 3. Positioning accuracy: the rig moved %d times by %.0f mm along the rail; displacement of the\n",
              cfg.moves, 1e3 * cfg.step_m);
  std::printf("  rig origin (cam0) from the first position, measured with each calibration (mean of %d image set(s) per position;\n", cfg.frames);
  std::printf("  last column: with the true calibration, the noise floor of the positioning itself)\n");
  printDisplacementTable(run1, s.cals);
  std::printf("\nFull pose error against the sim truth at every rail position (run 1, rig not turning):\n");
  printPoseErrors(run1, s.cals);
  return run1;
}

// Step 3, run 2: the rig also turns between positions; its displacements and pose errors.
RunResult turningRun(const RailSetup& s, std::mt19937& rng) {
  const RunResult run2 = runRail(s.rig, s.field, s.cfg, s.cals, true, rng, s.po);
  std::printf("\nRun 2: the rig also turns between positions (yaw about world z, deg:");
  for (double y : s.cfg.turn_yaw_deg) std::printf(" %+.0f", y);
  std::printf("); origin displacement:\n");
  printDisplacementTable(run2, s.cals);
  std::printf("\nFull pose error, run 2:\n");
  printPoseErrors(run2, s.cals);
  return run2;
}

// Monte Carlo over the positioning noise (the calibrations fixed): the displacement errors'
// max and rms per calibration, straight and turning.
void printMonteCarlo(const RailSetup& s, std::mt19937& rng) {
  const Config& cfg = s.cfg;
  std::printf("\nMonte Carlo: %d repetitions of the positioning image noise (calibrations fixed): |displacement error| max / rms, mm\n",
              cfg.trials);
  std::printf("  %-8s %22s %22s %22s\n", "run", "Control field max/rms", "Turntable max/rms", "True calib max/rms");
  for (int turn = 0; turn < 2; ++turn) {
    double mx[3] = {0, 0, 0}, ss[3] = {0, 0, 0};
    int n = 0;
    for (int t = 0; t < cfg.trials; ++t) {
      const RunResult rr = runRail(s.rig, s.field, cfg, s.cals, turn == 1, rng, s.po);
      for (int k = 1; k <= cfg.moves; ++k, ++n)
        for (std::size_t c = 0; c < 3; ++c) {
          const double e = displacementError(rr, c, k, nullptr);
          mx[c] = std::max(mx[c], std::abs(e));
          ss[c] += e * e;
        }
    }
    std::printf("  %-8s", turn ? "turning" : "straight");
    for (int c : {1, 2, 0}) std::printf(" %13.4f / %6.4f", 1e3 * mx[c], 1e3 * std::sqrt(ss[c] / std::max(1, n)));
    std::printf("\n");
  }
}

// The target of issue 6 judged on both runs and printed: whether it is met.
bool judgeTarget(const Config& cfg, const RunResult& run1, const RunResult& run2) {
  double worst_tt = 0.0, worst_cf = 0.0;
  int smaller[2] = {0, 0};
  const RunResult* runs[2] = {&run1, &run2};
  for (int r = 0; r < 2; ++r)
    for (int k = 1; k <= cfg.moves; ++k) {
      const double ecf = std::abs(displacementError(*runs[r], 1, k, nullptr));
      const double ett = std::abs(displacementError(*runs[r], 2, k, nullptr));
      worst_cf = std::max(worst_cf, ecf);
      worst_tt = std::max(worst_tt, ett);
      if (ett < ecf) ++smaller[r];
    }
  const bool pass = worst_tt <= 2e-4 && worst_tt < worst_cf;
  std::printf("\nTarget (issue 6): every turntable displacement error <= 0.2 mm, and smaller than the control field's:\n");
  std::printf("  worst |error| over both runs: turntable %.4f mm (%s 0.2 mm), control field %.4f mm\n", 1e3 * worst_tt,
              worst_tt <= 2e-4 ? "<=" : ">", 1e3 * worst_cf);
  std::printf("  rows where the turntable error is the smaller: straight run %d of %d, turning run %d of %d\n",
              smaller[0], cfg.moves, smaller[1], cfg.moves);
  std::printf("  -> %s (criterion: <= 0.2 mm and a smaller worst case than the control field)\n",
              pass ? "MET" : "NOT MET");
  return pass;
}

// --out: the two calibrations and the control field's catalogue written into out_dir.
void writeResultFiles(const std::string& out_dir, const Config& cfg, const tc::CalibrationFile& cf,
                      const tc::CalibrationFile& ttc, const Field& field) {
  makeDir(out_dir + "/control_field");
  makeDir(out_dir + "/turntable");
  tc::writeCalibrationFile(out_dir + "/control_field/calibration.yaml", cf,
                       "# Control-field calibration (simulated, paper_validation). The platform frame is cam0:\n"
                       "# T_platform_camera = T_cam0_camN (camera -> cam0, row-major 4x4, metres).\n");
  tc::writeCalibrationFile(out_dir + "/turntable/calibration.yaml", ttc,
                       "# Turntable calibration (simulated, paper_validation): the contract keys of calibration.yaml.\n");
  TargetDescription td;
  td.frame_id = cfg.frame_id;
  td.point_sigma = cfg.catalogue_sigma;
  for (std::size_t i = 0; i < field.catalogue.size(); ++i) td.points.push_back({static_cast<int>(i + 1), field.catalogue[i]});
  std::FILE* f = std::fopen((out_dir + "/control_field_targets.yaml").c_str(), "w");
  if (f) {
    const std::string y = targetsToYaml(td, "# Simulated control field (catalogue, as measured): [id, x, y, z] in metres.\n");
    std::fwrite(y.data(), 1, y.size(), f);
    std::fclose(f);
  }
  std::printf("\nwrote %s/{turntable,control_field}/calibration.yaml and control_field_targets.yaml\n", out_dir.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (const auto rc = parseOptions(argc, argv, &o)) return *rc;
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  try {
    const rig_sim::SimWorld world = rig_sim::SimWorld::loadFile(o.world_path);
    const Config cfg = configWithOverrides(o);
    if (world.cameras().size() < 2) throw std::runtime_error(o.world_path + ": the validation needs two cameras");
    std::mt19937 rng(cfg.seed);
    std::printf("Paper validation in simulation (Xu et al. 2019, Tables 2 and 3)\n");
    std::printf("  sim world: %s\n  config:    %s\n\n", o.world_path.c_str(), o.cfg_path.c_str());

    const TrueRig rig = trueRig(world);
    const tc::CalibrationFile ttc = turntableCalibrationFile(world, cfg, o.tt_file, rng);
    const CalibrationUnderTest tt = turntableUnderTest(ttc, rig);
    const Field field = makeField(cfg, rng);
    const std::vector<ControlFieldView> views = controlFieldViews(rig, field, cfg, tt.K, rng);
    const PnpOptions po = positioningOptions(cfg);
    const tc::CalibrationFile cf = calibrateFromControlField(views, po, 2);
    std::vector<Eigen::Isometry3d> T_R_C_cf;
    for (const auto& c : cf.cameras) T_R_C_cf.push_back(c.T_platform_camera);
    printControlField(cfg, cf);
    printTable2(rig.T_R_C[1], T_R_C_cf[1], tt.T_R_C[1]);

    // Calibration 0 is the truth (noise floor), then control field, turntable.
    const std::vector<CalibrationUnderTest> cals{{"True calib", rig.K, rig.T_R_C},
                                                 {"Control field", tt.K, T_R_C_cf},
                                                 {"Turntable", tt.K, tt.T_R_C}};
    const RailSetup rail{rig, field, cfg, cals, po};
    const RunResult run1 = straightRun(rail, rng);
    const RunResult run2 = turningRun(rail, rng);
    printMonteCarlo(rail, rng);
    const bool pass = judgeTarget(cfg, run1, run2);
    if (!o.out_dir.empty()) writeResultFiles(o.out_dir, cfg, cf, ttc, field);
    return pass ? 0 : 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "paper_validation: %s\n", e.what());
    return 1;
  }
}
