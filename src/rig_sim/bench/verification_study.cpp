// The re-verification's false-alarm rate and detection rate over noise seeds (issue 17), on the sim
// world with synthetic observations (rig_sim/synthetic_observations.h): a study that prints
// figures, not a test.
//
//   rosrun rig_sim verification_study [sim_world.yaml] [--poses FILE] [--calibration FILE]
//       [--calibrate-grid OxI [--fixed-calibration] [--model-exact]] [--seeds N] [--noise PX] [--false-alarm-rate A]
//       [--detection-probability P] [--encoder-noise]
//
// The stored model is the sim truth, or --calibration FILE (a calibration.yaml), or
// --calibrate-grid OxI: the core's calibration from synthetic observations of OxI poses per camera
// at 3° around the pose centring the board (same noise), with its model covariance (the test counts
// the calibration's uncertainty; --model-exact leaves it out). Each seed has its own calibration
// (noise seed 50000 + seed), so that its errors are drawn anew as the test assumes;
// --fixed-calibration uses the one of seed 999 throughout (the rates are then those of one
// particular calibration). The MDC is predicted with the seed-999 calibration. The verification poses come from --poses
// (`camera outer_rad inner_rad [segment]` per line, as make_sim_bag reads them; e.g. the
// sequencer's `--plan verify` written by make_sim_bag.py --plan verify --dry-run), else 3x3 poses
// per camera at 3° around the pose that centres the board. Then:
//   1. nothing changed: the rate of "changed" verdicts over the seeds and cameras (the false
//      alarms; the configured rate is the target);
//   2. the predicted minimum detectable change (MDC) of each camera (core's predictVerification on
//      the exact corners at --noise);
//   3. each camera in turn rotated by its MDC about its worst axis, then shifted by its MDC along
//      its worst direction: the detection rate, the rate at which every component of the estimated
//      change lies within 3 sigma of the truth, and the other cameras' "unchanged" rate.
#include "rig_sim/sim_world.h"
#include "rig_sim/synthetic_observations.h"
#include "turntable_calibration_core/pose.h"
#include "turntable_calibration_core/verification.h"
#include "turntable_calibration_core/visibility.h"

#include <turntable_calibration_core/command_line.h>
#include <turntable_calibration_io/calibration_file.h>
#include <turntable_calibration_io/verification_file.h>

#include <Eigen/Eigenvalues>
#include <boost/program_options.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>
#include "build_paths.h"

namespace tc = turntable_calibration;

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kArcsecPerRad = 180.0 / M_PI * 3600.0;

struct Pose {
  int camera = 0, placement = 0;
  double outer = 0.0, inner = 0.0;
};

std::vector<Pose> readPoses(const std::string& path, const rig_sim::SimWorld& w) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot be read");
  std::vector<Pose> out;
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string cam, seg;
    Pose p;
    if (!(ss >> cam >> p.outer >> p.inner)) throw std::runtime_error(path + ":" + std::to_string(n) + ": expected `camera outer_rad inner_rad [segment]`");
    p.camera = w.cameraIndex(cam);
    if (p.camera < 0) throw std::runtime_error(path + ":" + std::to_string(n) + ": unknown camera " + cam);
    if (ss >> seg) {
      p.placement = w.placementIndex(seg);
      if (p.placement < 0) throw std::runtime_error(path + ":" + std::to_string(n) + ": unknown placement " + seg);
    } else {
      p.placement = w.upPlacements().front();
    }
    out.push_back(p);
  }
  return out;
}

// 3x3 poses at 3° around the lattice pose nearest the one centring the board in each camera.
std::vector<Pose> defaultPoses(const rig_sim::SimWorld& w) {
  std::vector<Pose> out;
  const int pl = w.upPlacements().front();
  for (size_t c = 0; c < w.cameras().size(); ++c) {
    const auto l = rig_sim::centredLatticeIndices(w, static_cast<int>(c), pl, 3.0 * kDeg);
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j)
        out.push_back({static_cast<int>(c), pl, (l.first + i) * 3.0 * kDeg, (l.second + j) * 3.0 * kDeg});
  }
  return out;
}

std::vector<tc::Observation> exactObservations(const rig_sim::SimWorld& w, const std::vector<Pose>& poses,
                                               const std::vector<int>& to_stored) {
  std::vector<tc::Observation> out;
  for (const auto& p : poses) {
    tc::Observation o = rig_sim::exactSimObservation(w, p.camera, p.placement, p.outer, p.inner);
    if (o.corners.size() < 4) continue;
    o.camera = to_stored[p.camera];
    o.image_id = w.cameras()[p.camera].name + "@" + std::to_string(out.size());
    o.stamp = static_cast<double>(out.size());
    out.push_back(o);
  }
  return out;
}

struct Tally {
  int runs = 0, flagged = 0, within3 = 0, others_unchanged = 0, others = 0;
};

}  // namespace

int main(int argc, char** argv) {
  std::string world_path = rig_sim::build_paths::installedConfig("sim_world.yaml"), poses_path, calibration_path, calibrate_grid;
  int seeds = 100;
  bool fixed_calibration = false, model_exact = false;
  double noise = 0.05, alpha = 0.01, power = 0.95;
  namespace po = boost::program_options;
  po::options_description opts(
      "usage: verification_study [sim_world.yaml] [--poses FILE] [--calibration FILE] [--seeds N] [--noise PX]\n"
      "Prints the re-verification's false-alarm rate and its detection rate at the minimum detectable change.\n\noptions");
  opts.add_options()
      ("world", po::value<std::string>(&world_path), "sim world (default: the installed config/sim_world.yaml)")
      ("poses", po::value<std::string>(&poses_path), "verification poses (`camera outer_rad inner_rad [segment]`)")
      ("calibration", po::value<std::string>(&calibration_path), "the stored calibration.yaml (default: the sim truth)")
      ("calibrate-grid", po::value<std::string>(&calibrate_grid), "stored model: a calibration on OxI poses per camera")
      ("fixed-calibration", po::bool_switch(&fixed_calibration),
       "--calibrate-grid: one calibration (seed 999) for every seed, not one per seed")
      ("model-exact", po::bool_switch(&model_exact),
       "--calibrate-grid: leave out the calibration's covariance (the stored model taken as exact)")
      ("seeds", po::value<int>(&seeds), "noise seeds (100)")
      ("noise", po::value<double>(&noise), "corner noise, px per coordinate (0.05)")
      ("false-alarm-rate", po::value<double>(&alpha), "the test's false-alarm rate (0.01)")
      ("detection-probability", po::value<double>(&power), "of the minimum detectable change (0.95)")
      ("encoder-noise", "add the sim world's encoder noise to the reported angles")
      ("help,h", "this help");
  po::positional_options_description pos;
  pos.add("world", 1);
  po::variables_map vm;
  try {
    po::store(po::command_line_parser(argc, argv).options(opts).positional(pos).run(), vm);
    po::notify(vm);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "verification_study: %s\n", e.what());
    return 2;
  }
  if (vm.count("help")) {
    std::cout << opts << "\n";
    return 0;
  }
  if (seeds < 1 || !(noise > 0)) {
    std::fprintf(stderr, "verification_study: --seeds must be >= 1 and --noise > 0\n");
    return 2;
  }
  try {
    const rig_sim::SimWorld world = rig_sim::SimWorld::loadFile(world_path);
    const int nc = static_cast<int>(world.cameras().size());
    // The stored model.
    tc::StoredCalibration stored;
    if (calibration_path.empty()) {
      for (const auto& c : world.cameras()) {
        tc::CameraSetup s;
        s.name = c.name;
        s.initial = c.intrinsics;
        s.T_platform_camera = c.T_platform_camera;
        stored.cameras.push_back(s);
      }
      stored.turntable = world.turntable().error_model;
    } else {
      stored = tc::toStoredCalibration(tc::readCalibrationFile(calibration_path));
    }
    stored.sigma0_px = noise;
    // --calibrate-grid: the stored model calibrated on noisy synthetic corners (noise seed cal_seed).
    auto calibrated = [&](unsigned cal_seed, bool print) {
      int no = 0, ni = 0;
      if (std::sscanf(calibrate_grid.c_str(), "%dx%d", &no, &ni) != 2 || no < 2 || ni < 2)
        throw std::runtime_error("--calibrate-grid: expected OxI, e.g. 7x5");
      std::vector<tc::Observation> cal_obs;
      const int pl = world.upPlacements().front();
      const auto& b = world.placements()[pl].board;
      const Eigen::Vector3d centre_W = tc::boardCentre(b.core());
      for (int c = 0; c < nc; ++c) {
        const auto& cam = world.cameras()[c];
        const tc::TurntableAngles ctr =
            tc::centredPose(cam.T_platform_camera, b.T_base_board, centre_W, world.turntable().error_model);
        for (int i = 0; i < no; ++i)
          for (int j = 0; j < ni; ++j) {
            auto o = rig_sim::exactSimObservation(world, c, pl, ctr.outer + (i - 0.5 * (no - 1)) * 3.0 * kDeg,
                                                  ctr.inner + (j - 0.5 * (ni - 1)) * 3.0 * kDeg);
            if (static_cast<int>(o.corners.size()) < b.core().numCorners()) continue;
            o.image_id = "cal" + std::to_string(cal_obs.size());
            o.stamp = static_cast<double>(cal_obs.size());
            cal_obs.push_back(o);
          }
      }
      rig_sim::ObservationNoise cn;
      cn.corner_px = noise;
      rig_sim::NoisyObservations noisy(cn, cal_seed);
      std::vector<tc::CameraSetup> setups;
      for (const auto& c : world.cameras()) {
        tc::CameraSetup s;
        s.name = c.name;
        s.initial = c.intrinsics;
        setups.push_back(s);
      }
      tc::PlacementSetup ps;
      ps.name = world.placements()[pl].name;
      ps.board = b.core();
      std::vector<tc::PlacementSetup> cal_pl(world.placements().size(), ps);
      const tc::CalibrationResult cr = tc::calibrate(setups, cal_pl, noisy(cal_obs));
      if (!cr.usable()) throw std::runtime_error("--calibrate-grid: the calibration is not usable: " + cr.errors.front());
      tc::StoredCalibration stored;
      for (const auto& c : cr.cameras) {
        tc::CameraSetup s;
        s.name = c.name;
        s.model = c.model;
        s.initial = c.intrinsics;
        s.T_platform_camera = c.T_platform_camera;
        stored.cameras.push_back(s);
      }
      stored.turntable = cr.turntable;
      stored.sigma0_px = cr.covariance_sigma_px;  // what its covariance counts (the angles' share out)
      if (!model_exact) {
        stored.covariance_parameters = cr.model_covariance_parameters;
        stored.covariance = cr.model_covariance;
      }
      if (print)
        std::printf("stored model: calibrated on %zu synthetic images (%s per camera), RMS %.3f px; cam0->cam1 "
                    "1-sigma %.1f\" / %.4f mm (max axis); %s\n",
                    cal_obs.size(), calibrate_grid.c_str(), cr.rms_px,
                    cr.camera_to_camera.empty() ? 0.0 : cr.camera_to_camera[0].rotation_sigma.maxCoeff() * kArcsecPerRad,
                    cr.camera_to_camera.empty() ? 0.0 : cr.camera_to_camera[0].translation_sigma.maxCoeff() * 1e3,
                    model_exact ? "taken as exact (--model-exact)" : "with its model covariance");
      return stored;
    };
    // Per seed its own calibration (its errors drawn anew, as the test's covariance assumes), or
    // with --fixed-calibration the one of seed 999 for every seed.
    std::vector<tc::StoredCalibration> stored_of_seed;
    if (!calibrate_grid.empty()) {
      stored = calibrated(999u, true);
      if (!fixed_calibration)
        for (int s = 1; s <= seeds; ++s) stored_of_seed.push_back(calibrated(static_cast<unsigned>(50000 + s), false));
    }
    auto storedFor = [&](int s) -> const tc::StoredCalibration& {
      return stored_of_seed.empty() ? stored : stored_of_seed.at(s - 1);
    };
    std::vector<int> to_stored(nc, -1);
    for (int c = 0; c < nc; ++c)
      for (size_t s = 0; s < stored.cameras.size(); ++s)
        if (stored.cameras[s].name == world.cameras()[c].name) to_stored[c] = static_cast<int>(s);
    for (int c = 0; c < nc; ++c)
      if (to_stored[c] < 0) throw std::runtime_error("the calibration has no camera " + world.cameras()[c].name);
    std::vector<tc::PlacementSetup> placements;
    std::vector<Eigen::Isometry3d> T_B_W;
    for (const auto& p : world.placements()) {
      tc::PlacementSetup s;
      s.name = p.name;
      s.board = p.board.core();
      placements.push_back(s);
      T_B_W.push_back(p.board.T_base_board);
    }
    const std::vector<Pose> poses = poses_path.empty() ? defaultPoses(world) : readPoses(poses_path, world);
    rig_sim::ObservationNoise on;
    on.corner_px = noise;
    on.encoder_rad = vm.count("encoder-noise") ? world.turntable().encoder_noise : 0.0;
    tc::VerificationOptions opt;
    opt.false_alarm_rate = alpha;
    opt.detection_probability = power;
    opt.estimate_intrinsics_change = false;  // the verdict does not use it; the study stays fast

    const auto exact = exactObservations(world, poses, to_stored);
    std::printf("sim world %s, %zu verification images, corner noise %.3g px%s, %d seeds, false-alarm rate %.3g, "
                "MDC at detection probability %.2f\n",
                world_path.c_str(), exact.size(), noise, on.encoder_rad > 0 ? " + encoder noise" : "", seeds, alpha,
                power);
    if (calibrate_grid.empty())
      std::printf("stored model: %s\n", calibration_path.empty() ? "the sim truth" : calibration_path.c_str());
    const auto t0 = std::chrono::steady_clock::now();

    // 1. Nothing changed.
    std::vector<int> false_alarms(nc, 0);
    int total_fa = 0, total = 0;
    double sum_statistic = 0.0, sum_sigma2 = 0.0;
    for (int s = 1; s <= seeds; ++s) {
      rig_sim::NoisyObservations noisy(on, static_cast<unsigned>(s));
      const auto R = tc::verifyCalibration(storedFor(s), placements, noisy(exact), opt);
      sum_sigma2 += R.sigma_posterior_px * R.sigma_posterior_px;
      for (int c = 0; c < nc; ++c) {
        const auto& v = R.cameras[to_stored[c]];
        if (!v.verified) continue;
        ++total;
        sum_statistic += v.statistic;
        if (v.changed) {
          ++false_alarms[c];
          ++total_fa;
        }
      }
    }
    std::printf("\n1. nothing changed: %d false alarms in %d verdicts = %.2f %% (configured %.2f %%)\n", total_fa, total,
                100.0 * total_fa / std::max(1, total), 100.0 * alpha);
    std::printf("   mean statistic %.2f (chi-square(6): 6); a-posteriori corner noise %.4f px RMS over the seeds\n",
                sum_statistic / std::max(1, total), std::sqrt(sum_sigma2 / seeds));
    for (int c = 0; c < nc; ++c)
      std::printf("   %-8s %3d / %d\n", world.cameras()[c].name.c_str(), false_alarms[c], seeds);

    // 2. The predicted minimum detectable change.
    // The exact corners with the angles' sigma the noisy ones carry (the encoder noise's term).
    auto planned = exact;
    for (auto& o : planned) o.outer_sigma = o.inner_sigma = on.encoder_rad;
    const auto P = tc::predictVerification(stored, placements, T_B_W, planned, noise, opt);
    std::printf("\n2. predicted minimum detectable change (any axis):\n");
    for (int c = 0; c < nc; ++c)
      std::printf("   %-8s %7.2f arcsec  %8.4f mm  (%d images)\n", world.cameras()[c].name.c_str(),
                  P.mdc_rotation[to_stored[c]] * kArcsecPerRad, P.mdc_translation[to_stored[c]] * 1e3,
                  P.num_images[to_stored[c]]);

    // 3. Each camera moved by its MDC along its worst direction.
    std::printf("\n3. one camera moved by its MDC along its worst direction (%d seeds each):\n", seeds);
    std::printf("   %-8s %-12s %10s %10s %16s %18s\n", "camera", "change", "size", "flagged", "estimate in 3sd",
                "others unchanged");
    for (int c = 0; c < nc; ++c) {
      const int sc = to_stored[c];
      if (!P.covariance[sc].allFinite()) continue;
      const Eigen::Matrix<double, 6, 6> I = P.covariance[sc].inverse();
      for (int kind = 0; kind < 2; ++kind) {
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(kind == 0 ? Eigen::Matrix3d(I.topLeftCorner<3, 3>())
                                                                    : Eigen::Matrix3d(I.bottomRightCorner<3, 3>()));
        const Eigen::Vector3d u = es.eigenvectors().col(0);
        const double size = kind == 0 ? P.mdc_rotation[sc] : P.mdc_translation[sc];
        rig_sim::SimWorld moved = world;
        Eigen::Matrix<double, 6, 1> truth = Eigen::Matrix<double, 6, 1>::Zero();
        if (kind == 0) {
          moved.changeCamera(world.cameras()[c].name, size * u, Eigen::Vector3d::Zero());
          truth.head<3>() = size * u;
        } else {
          moved.changeCamera(world.cameras()[c].name, Eigen::Vector3d::Zero(), size * u);
          truth.tail<3>() = size * u;
        }
        const auto exact_moved = exactObservations(moved, poses, to_stored);
        Tally t;
        for (int s = 1; s <= seeds; ++s) {
          rig_sim::NoisyObservations noisy(on, static_cast<unsigned>(1000 + s));
          const auto R = tc::verifyCalibration(storedFor(s), placements, noisy(exact_moved), opt);
          const auto& v = R.cameras[sc];
          ++t.runs;
          t.flagged += v.verified && v.changed;
          bool in3 = v.verified;
          for (int i = 0; i < 6 && in3; ++i)
            in3 = std::abs(v.pose_change[i] - truth[i]) <= 3.0 * std::sqrt(v.pose_change_covariance(i, i));
          t.within3 += in3;
          for (int k = 0; k < nc; ++k) {
            if (k == c || !R.cameras[to_stored[k]].verified) continue;
            ++t.others;
            t.others_unchanged += !R.cameras[to_stored[k]].changed;
          }
        }
        char sz[32];
        if (kind == 0)
          std::snprintf(sz, sizeof(sz), "%.2f\"", size * kArcsecPerRad);
        else
          std::snprintf(sz, sizeof(sz), "%.4f mm", size * 1e3);
        std::printf("   %-8s %-12s %10s %9.0f%% %15.0f%% %17.0f%%\n", world.cameras()[c].name.c_str(),
                    kind == 0 ? "rotation" : "shift", sz, 100.0 * t.flagged / t.runs, 100.0 * t.within3 / t.runs,
                    t.others ? 100.0 * t.others_unchanged / t.others : 100.0);
      }
    }
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("\n%.1f s\n", secs);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "verification_study: %s\n", e.what());
    return 1;
  }
  return 0;
}
