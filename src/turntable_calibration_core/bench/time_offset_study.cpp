// Study (prints figures; not a test): a camera's clock offset and rolling-shutter line delay
// estimated in the joint solve, over seeds, on the synthetic serpentine sweep of the paper's rig
// (test/synthetic_sweep.h: 2 cameras, rows swept both ways on both axes at 2 deg/s, 5 images a
// second, 0.1 px corner noise, 1 arcsec angle noise per image). cam1's clock 20 ms ahead, both
// cameras a 15 us/row rolling shutter. Per seed the errors in their own 1-sigma (z); then the RMS of
// z over the seeds (about 1 when the sigmas are right) and the largest |z|.
//   rosrun turntable_calibration_core time_offset_study [--seeds 10]
#include "../test/synthetic_sweep.h"

#include <turntable_calibration_core/command_line.h>

#include <boost/program_options.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>

using namespace turntable_calibration;
using namespace turntable_calibration::testing;

int main(int argc, char** argv) {
  namespace po = boost::program_options;
  int seeds = 10;
  po::options_description desc("time_offset_study: clock offset and line delay estimated over seeds");
  desc.add_options()("help,h", "this help")("seeds", po::value<int>(&seeds)->default_value(10), "number of seeds");
  po::variables_map vm;
  try {
    po::store(po::parse_command_line(argc, argv, desc), vm);
    po::notify(vm);
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n" << desc;
    return 2;
  }
  if (vm.count("help")) {
    std::cout << desc;
    return 0;
  }
  const SyntheticRig rig = paperRig();
  SweepOptions s;
  s.time_offset_s = {0.0, 0.020};
  s.line_delay_us = {15.0, 15.0};
  PlacementSetup p;
  p.board = rig.board;
  SolveOptions o;
  o.num_threads = 2;
  o.estimate_time_offset = true;
  o.estimate_rolling_shutter = true;
  o.projection_uncertainty_limit_px = 0.0;
  std::printf("seed  d0 err [ms]  sigma  z     d1 err [ms]  sigma  z     l0 err [us]  sigma  z     l1 err [us]  sigma  z     c2c worst z\n");
  double sz[4] = {0, 0, 0, 0}, zmax[4] = {0, 0, 0, 0};
  int n = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    const auto obs = sweepObservations(rig, s, static_cast<unsigned>(seed));
    CalibrationResult r;
    try {
      r = calibrate(dataSheetSetups(rig), {p}, obs, o);
    } catch (const std::exception& e) {
      std::printf("%4d  failed: %s\n", seed, e.what());
      continue;
    }
    if (!r.usable()) {
      std::printf("%4d  not usable: %s\n", seed, r.errors.empty() ? "" : r.errors[0].c_str());
      continue;
    }
    double z[4];
    std::printf("%4d", seed);
    for (int c = 0; c < 2; ++c) {
      const auto& d = r.cameras[c].time_offset;
      z[c] = (d.value - s.time_offset_s[c]) / d.sigma;
      std::printf("  %+10.4f  %6.4f %+5.2f", (d.value - s.time_offset_s[c]) * 1e3, d.sigma * 1e3, z[c]);
    }
    for (int c = 0; c < 2; ++c) {
      const auto& l = r.cameras[c].line_delay;
      z[2 + c] = (l.value - s.line_delay_us[c]) / l.sigma;
      std::printf("  %+10.4f  %6.4f %+5.2f", l.value - s.line_delay_us[c], l.sigma, z[2 + c]);
    }
    const auto e = relativeError(r.camera_to_camera[0], rig, 1);
    double cz = 0.0;
    for (int i = 0; i < 3; ++i)
      cz = std::max({cz, std::abs(e[i]) / r.camera_to_camera[0].rotation_sigma[i],
                     std::abs(e[3 + i]) / r.camera_to_camera[0].translation_sigma[i]});
    std::printf("  %5.2f\n", cz);
    for (int k = 0; k < 4; ++k) {
      sz[k] += z[k] * z[k];
      zmax[k] = std::max(zmax[k], std::abs(z[k]));
    }
    ++n;
  }
  if (n == 0) return 1;
  const char* names[4] = {"cam0 clock offset", "cam1 clock offset", "cam0 line delay", "cam1 line delay"};
  for (int k = 0; k < 4; ++k)
    std::printf("%-18s RMS of error/sigma over %d seeds: %.2f (largest |z| %.2f)\n", names[k], n,
                std::sqrt(sz[k] / n), zmax[k]);
  return 0;
}
