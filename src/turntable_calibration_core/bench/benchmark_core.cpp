// Benchmark of the core (a program that prints figures, not a test):
//   detection time per 1920x1080 image (one core), joint-solve time for the paper rig and for
//   8 cameras x 100 images, as medians over repeated runs.
//
//   rosrun turntable_calibration_core benchmark_core [--runs N]
#include "../test/synthetic_rig.h"
#include "turntable_calibration_core/detection.h"

#include <turntable_calibration_core/command_line.h>

#include <boost/program_options.hpp>
#include <iostream>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <random>

#include <time.h>

using namespace turntable_calibration;
using namespace turntable_calibration::testing;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
// CPU time of this process: unlike wall time, not inflated when other programs share the cores.
double cpu() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// A 1920x1080 frame of the 9x6 board through a homography, anti-aliased (drawn at 4x, reduced),
// with blur and noise: about what the sim camera renders at the paper's distance.
cv::Mat boardImage(double angle_deg, double tx, double ty, unsigned seed) {
  const int S = 4, W = 1920, H = 1080;
  const double sq = 70.0 * S;  // square size in the 4x canvas
  cv::Mat big(H * S, W * S, CV_8U, cv::Scalar(110));
  const double a = angle_deg * M_PI / 180.0;
  const cv::Point2d c(W * S / 2.0 + tx * S, H * S / 2.0 + ty * S);
  auto map = [&](double bx, double by) {
    const double x = (bx - 4.0) * sq, y = (by - 2.5) * sq;
    return cv::Point(static_cast<int>(c.x + std::cos(a) * x - std::sin(a) * y),
                     static_cast<int>(c.y + std::sin(a) * x + std::cos(a) * y));
  };
  std::vector<cv::Point> margin{map(-1.6, -1.6), map(8.6, -1.6), map(8.6, 6.6), map(-1.6, 6.6)};
  cv::fillConvexPoly(big, margin, cv::Scalar(230), cv::LINE_AA);
  for (int r = -1; r < 6; ++r)
    for (int q = -1; q < 9; ++q) {
      if (!BoardSpec::isBlackSquare(r, q)) continue;
      std::vector<cv::Point> sqp{map(q, r), map(q + 1, r), map(q + 1, r + 1), map(q, r + 1)};
      cv::fillConvexPoly(big, sqp, cv::Scalar(25), cv::LINE_AA);
    }
  cv::Mat img;
  cv::resize(big, img, cv::Size(W, H), 0, 0, cv::INTER_AREA);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.6);
  cv::Mat noise(img.size(), CV_16S);
  cv::theRNG().state = seed;
  cv::randn(noise, 0, 1.5);
  img.convertTo(img, CV_16S);
  img += noise;
  img.convertTo(img, CV_8U);
  return img;
}

// n_cams cameras on a ring of yaw angles, each with a grid of poses around its view of the board.
std::vector<Observation> ringRig(int n_cams, int per_cam, SyntheticRig* rig, unsigned seed) {
  *rig = paperRig();
  const auto base = *rig;
  rig->intrinsics.clear();
  rig->T_P_C.clear();
  rig->centres.clear();
  for (int c = 0; c < n_cams; ++c) {
    rig->intrinsics.push_back(base.intrinsics[c % 2]);
    const double yaw = 40.0 * kDeg * c;
    rig->T_P_C.push_back(base.T_P_C[0] * poseFromRpy(Eigen::Vector3d(0.01 * c, -0.002 * c, 0.004 * c), 0.0, yaw, 0.0));
    rig->centres.push_back({-yaw, 0.0});
  }
  const int side = static_cast<int>(std::round(std::sqrt(per_cam)));
  auto obs = testOnlyObservations(*rig, 0.1, seed, side, per_cam / side);
  return obs;
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 7;
  {
    namespace po = boost::program_options;
    po::options_description opts("usage: benchmark_core [--runs N]\nPrints the core's timings.\n\noptions");
    opts.add_options()("runs", po::value<int>(&runs), "solve runs per case (7)")("help,h", "this help");
    turntable_calibration::parseCommandLine("benchmark_core", opts, argc, argv);
  }
  cv::setNumThreads(1);

  // Detection, one core, at the default search size and two others.
  for (int search : {0, 480, 800}) {
    BoardSpec board;
    DetectionOptions dopt;
    if (search > 0) dopt.max_search_dimension = search;
    std::vector<double> t, tc;
    int found = 0;
    for (int r = 0; r < runs * 3; ++r) {
      const cv::Mat img = boardImage(-8.0 + 5.0 * r, -200.0 + 40.0 * r, -80.0 + 20.0 * r, 1 + r);
      const double t0 = now(), c0 = cpu();
      const auto det = detectCheckerboard(img, board, dopt);
      t.push_back(now() - t0);
      tc.push_back(cpu() - c0);
      found += det.found;
    }
    std::printf("detection, 1920x1080, one core, search at %d px: median %.1f ms wall, %.1f ms CPU (wall min %.1f, max %.1f) over %zu images, %d found\n",
                dopt.max_search_dimension, 1e3 * median(t), 1e3 * median(tc), 1e3 * *std::min_element(t.begin(), t.end()),
                1e3 * *std::max_element(t.begin(), t.end()), t.size(), found);
  }
  auto bench = [&](const char* label, const SyntheticRig& rig, const std::vector<Observation>& obs, SolveOptions opt) {
    std::vector<double> total, init, cov, cpus;
    CalibrationResult res;
    std::vector<CameraSetup> setups;
    for (size_t c = 0; c < rig.intrinsics.size(); ++c) {
      CameraSetup cs;
      cs.name = "cam" + std::to_string(c);
      cs.initial = CameraIntrinsics::fromDataSheet(1920, 1080, 3.6e-3, 3e-6);
      setups.push_back(cs);
    }
    PlacementSetup p;
    for (int r = 0; r < runs; ++r) {
      const double t0 = now(), c0 = cpu();
      res = calibrate(setups, {p}, obs, opt);
      total.push_back(now() - t0);
      cpus.push_back(cpu() - c0);
      init.push_back(res.init_seconds);
      cov.push_back(res.covariance_seconds);
    }
    std::printf("%s: %zu images, %d residuals, %d parameters: median %.1f ms wall, %.1f ms CPU (wall: initialisation %.1f ms, covariance %.1f ms), RMS %.3f px\n",
                label, obs.size(), res.num_residuals, res.num_parameters, 1e3 * median(total), 1e3 * median(cpus),
                1e3 * median(init), 1e3 * median(cov), res.rms_px);
  };
  SolveOptions one;
  one.num_threads = 1;
  SolveOptions two;
  two.num_threads = 2;
  {
    const auto rig = paperRig();
    const auto obs = testOnlyObservations(rig, 0.1, 11);
    bench("paper rig solve (1 thread)", rig, obs, one);
    bench("paper rig solve (2 threads)", rig, obs, two);
  }
  {
    SyntheticRig rig;
    const auto obs = ringRig(8, 100, &rig, 12);
    bench("8 cameras x 100 images solve (2 threads)", rig, obs, two);
  }
  return 0;
}
