// Benchmark of the core (a program that prints figures, not a test):
//   corner accuracy against the exact projections and time per frame on one core, per board and
//   near/far/blurred/vignetted/tilted renders (bench/corner_accuracy.h's own renderer), for
//   today's refinement, SB with accuracy (full frame, and on a crop), and the edge-model fit;
//   detection time per 1920x1080 image (one core), and of frames without the board searched for
//   (no board, a board of another size), joint-solve time for the paper rig and for
//   8 cameras x 100 images, as medians over repeated runs.
//
//   rosrun turntable_calibration_core benchmark_core [--runs N] [--section all|corners|markers|detection|solve]
//                                                    [--corner-frames N] [--search-dimension N] [--edge-only]
#include "../test/synthetic_rig.h"
#include "corner_accuracy.h"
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
#include <string>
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

// Corner error against the truth per board, render variant and refinement (one core).
// search_dimension: DetectionOptions::max_search_dimension of the edge-model pipeline (0: its
// default); edge_only: only that pipeline (the comparators take seconds a frame).
void cornerAccuracy(int frames_per_case, int search_dimension, bool edge_only) {
  using namespace turntable_calibration::bench;
  const OracleCamera cam;
  OracleRenderer renderer(cam);
  std::printf("corner accuracy: 1920x1080 frames of the benchmark's own renderer (lens inversion round trip %.1e px), "
              "%d frames per case, one core; error = |found - true| per corner\n",
              renderer.roundTripPx(), frames_per_case);
  std::vector<RenderVariant> variants;
  {
    RenderVariant v;
    v.name = "default";  // the sim's defaults: 0.9 m, blur 0.6 px
    variants.push_back(v);
    v = RenderVariant();
    v.name = "near";
    v.distance = 0.5;
    variants.push_back(v);
    v = RenderVariant();
    v.name = "far";
    v.distance = 2.0;
    variants.push_back(v);
    v = RenderVariant();
    v.name = "blurred";  // defocus: pillbox of 2 px radius on top of the optics' 0.6 px
    v.defocus_radius = 2.0;
    variants.push_back(v);
    v = RenderVariant();
    v.name = "vignetted";  // strong cos^4 fall-off, board towards the image corners
    v.vignetting = 1.5;
    v.offset_frac = 0.55;
    v.distance = 1.2;
    variants.push_back(v);
    v = RenderVariant();
    v.name = "tilted";  // up to 50 deg of tilt: strong perspective
    v.tilt_deg = 50.0;
    variants.push_back(v);
  }
  std::vector<std::pair<std::string, BoardSpec>> boards;
  {
    BoardSpec b;  // the sim's board: 9x6 inner corners, 50 mm
    boards.emplace_back("9x6/50mm", b);
    b.cols = 11;  // a finer board: 11x8 inner corners, 30 mm
    b.rows = 8;
    b.square_size = 0.03;
    boards.emplace_back("11x8/30mm", b);
  }
  const char* names[4] = {"SB + cornerSubPix (before)", "SB+accuracy full frame", "SB+accuracy on crop", "edge-model fit"};
  std::printf("%-10s %-10s %-26s %6s %8s %9s %9s %9s %9s %11s\n", "board", "render", "refinement", "found", "corners",
              "RMS px", "p99 px", "max px", "ms/frame", "err/sigma");
  for (const auto& [bname, board] : boards)
    for (const auto& v : variants) {
      std::mt19937 rng(1234);
      ErrorStats st[4];
      for (int f = 0; f < frames_per_case; ++f) {
        cv::Vec3d rvec, tvec;
        std::vector<Eigen::Vector2d> truth;
        renderer.randomPose(board, v, rng, &rvec, &tvec);
        const cv::Mat img = renderer.render(board, rvec, tvec, v, rng, &truth);
        bool inside = true;
        for (const auto& t : truth) inside &= t.x() > 20 && t.y() > 20 && t.x() < cam.width - 20 && t.y() < cam.height - 20;
        if (!inside) { --f; continue; }
        for (int m = 0; m < 4; ++m) {
          if (edge_only && m != 3) continue;
          std::vector<Eigen::Vector2d> uv;
          std::vector<double> sig;
          const double c0 = cpuSeconds();
          if (m == 0 || m == 3) {
            DetectionOptions o;
            o.refinement = m == 0 ? CornerRefinement::kCornerSubPix : CornerRefinement::kEdgeModel;
            o.classic_first = m == 3;  // before: SB first, as detection was
            if (m == 0) o.max_search_dimension = 480;  // before: SB first on a 480-px copy, as detection was
            if (m == 3 && search_dimension > 0) o.max_search_dimension = search_dimension;
            const Detection d = detectCheckerboard(img, board, o);
            if (d.found) { uv = d.corners; sig = d.corner_sigmas; }
          } else if (m == 1) {
            std::vector<cv::Point2f> c;
            if (cv::findChessboardCornersSB(img, cv::Size(board.cols, board.rows), c,
                                            cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY))
              for (const auto& p : c) uv.emplace_back(p.x, p.y);
          } else {
            // The search at low resolution (detectCheckerboard), then SB with accuracy on a crop
            // around the board (1.5 squares of margin).
            DetectionOptions o;
            o.refinement = CornerRefinement::kCornerSubPix;
            const Detection d = detectCheckerboard(img, board, o);
            if (d.found) {
              double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9, sp = 0;
              for (size_t i = 0; i < d.corners.size(); ++i) {
                x0 = std::min(x0, d.corners[i].x()); x1 = std::max(x1, d.corners[i].x());
                y0 = std::min(y0, d.corners[i].y()); y1 = std::max(y1, d.corners[i].y());
                if (i + 1 < d.corners.size()) sp = std::max(sp, (d.corners[i + 1] - d.corners[i]).norm());
              }
              sp = std::min(sp, 0.3 * std::max(x1 - x0, y1 - y0));
              const cv::Rect roi = cv::Rect(cv::Point(int(x0 - 1.5 * sp), int(y0 - 1.5 * sp)),
                                            cv::Point(int(x1 + 1.5 * sp), int(y1 + 1.5 * sp))) &
                                   cv::Rect(0, 0, img.cols, img.rows);
              std::vector<cv::Point2f> c;
              if (cv::findChessboardCornersSB(img(roi), cv::Size(board.cols, board.rows), c,
                                              cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY))
                for (const auto& p : c) uv.emplace_back(p.x + roi.x, p.y + roi.y);
            }
          }
          st[m].cpu += cpuSeconds() - c0;
          ++st[m].frames;
          if (!uv.empty()) {
            ++st[m].found;
            st[m].add(uv, sig, truth);
          }
        }
      }
      for (int m = 0; m < 4; ++m) {
        if (edge_only && m != 3) continue;
        char z[32] = "-";
        if (!st[m].z.empty()) std::snprintf(z, sizeof(z), "%.2f", st[m].zRms());
        char corners[32];  // corners returned / all corners of the frames
        std::snprintf(corners, sizeof corners, "%zu/%d", st[m].err.size(), st[m].frames * board.numCorners());
        std::printf("%-10s %-10s %-26s %3d/%-2d %8s %9.4f %9.4f %9.4f %9.1f %11s\n", bname.c_str(), v.name.c_str(), names[m],
                    st[m].found, st[m].frames, corners, st[m].rms(), st[m].percentile(0.99),
                    st[m].err.empty() ? NAN : *std::max_element(st[m].err.begin(), st[m].err.end()),
                    1e3 * st[m].cpu / std::max(1, st[m].frames), z);
      }
      std::fflush(stdout);
    }
  std::printf("(err/sigma: RMS over both coordinates of the error divided by the corner's reported 1-sigma; 1 = honest)\n");
}

// ChArUco and AprilGrid (issue 15): the same oracle renders, corners matched by id to the truth;
// every corner whose true projection is at least 20 px inside the image counts as expected.
void markerBoardAccuracy(int frames_per_case) {
  using namespace bench;
  const OracleCamera cam;
  const OracleRenderer renderer(cam);
  std::vector<RenderVariant> variants;
  RenderVariant v;
  v.name = "default";
  variants.push_back(v);
  v.name = "near";  // 0.5 m: the board overfills the view (a partial view up to the image corners)
  v.distance = 0.5;
  variants.push_back(v);
  v = RenderVariant();
  v.name = "far";
  v.distance = 1.6;
  variants.push_back(v);
  v = RenderVariant();
  v.name = "tilted";
  v.tilt_deg = 50.0;
  variants.push_back(v);
  const std::vector<std::pair<std::string, BoardSpec>> boards = {
      {"charuco 12x9/50mm 5x5", BoardSpec::charuco(12, 9, 0.05, 0.0375, "DICT_5X5_1000")},
      {"aprilgrid 6x6/60mm", BoardSpec::aprilgrid(6, 6, 0.06, 0.3)}};
  std::printf("\n%-22s %-8s %7s %9s %9s %9s %9s %9s %11s\n", "board", "render", "found", "corners", "RMS px", "p99 px",
              "max px", "ms/frame", "err/sigma");
  for (const auto& [bname, board] : boards)
    for (const auto& var : variants) {
      std::mt19937 rng(4321);
      ErrorStats st;
      long expected = 0, got = 0;
      for (int f = 0; f < frames_per_case; ++f) {
        cv::Vec3d rvec, tvec;
        std::vector<Eigen::Vector2d> truth;
        renderer.randomPose(board, var, rng, &rvec, &tvec);
        const cv::Mat img = renderer.render(board, rvec, tvec, var, rng, &truth);
        for (const auto& t : truth) expected += t.x() > 20 && t.y() > 20 && t.x() < cam.width - 20 && t.y() < cam.height - 20;
        const double c0 = cpuSeconds();
        const Detection d = detectBoard(img, board);
        st.cpu += cpuSeconds() - c0;
        ++st.frames;
        if (!d.found) {
          std::printf("  (%s %s frame %d: %s)\n", bname.c_str(), var.name.c_str(), f, d.reason.c_str());
          continue;
        }
        ++st.found;
        got += static_cast<long>(d.ids.size());
        for (size_t i = 0; i < d.ids.size(); ++i) {
          const Eigen::Vector2d e = d.corners[i] - truth.at(d.ids[i]);
          st.err.push_back(e.norm());
          if (i < d.corner_sigmas.size() && d.corner_sigmas[i] > 0) {
            st.z.push_back(e.x() / d.corner_sigmas[i]);
            st.z.push_back(e.y() / d.corner_sigmas[i]);
          }
        }
      }
      char corners[32];
      std::snprintf(corners, sizeof corners, "%ld/%ld", got, expected);
      std::printf("%-22s %-8s %3d/%-3d %9s %9.4f %9.4f %9.4f %9.1f %11.2f\n", bname.c_str(), var.name.c_str(), st.found,
                  st.frames, corners, st.rms(), st.percentile(0.99),
                  st.err.empty() ? NAN : *std::max_element(st.err.begin(), st.err.end()),
                  1e3 * st.cpu / std::max(1, st.frames), st.zRms());
      std::fflush(stdout);
    }
  std::printf("(corners: found / true corners 20 px inside the image; ms/frame: CPU of one core)\n");
}

// Frames without the board searched for (one core, the least of `runs`): a frame without any
// board (the renderer's board behind the camera: background, vignetting and noise only), a 9x6
// board searched for as an 11x8 (more corners than in view) and as an 8x5 (fewer), and the empty
// frame searched for as a ChArUco board and an AprilGrid.
void framesWithoutTheBoard(int runs) {
  using namespace bench;
  const OracleCamera cam;
  const OracleRenderer renderer(cam);
  std::mt19937 rng(77);
  RenderVariant v;
  BoardSpec b96, b118, b85;
  b118.cols = 11;
  b118.rows = 8;
  b118.square_size = 0.03;
  b85.cols = 8;
  b85.rows = 5;
  std::vector<Eigen::Vector2d> truth;
  const cv::Mat empty = renderer.render(b96, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, -1.0), v, rng, &truth);
  cv::Vec3d rvec, tvec;
  renderer.randomPose(b96, v, rng, &rvec, &tvec);
  const cv::Mat nine_six = renderer.render(b96, rvec, tvec, v, rng, &truth);
  const BoardSpec charuco = BoardSpec::charuco(12, 9, 0.05, 0.0375, "DICT_5X5_1000");
  const BoardSpec april = BoardSpec::aprilgrid(6, 6, 0.06, 0.3);
  struct Case {
    const char* name;
    const cv::Mat* img;
    const BoardSpec* board;
  };
  const Case cases[] = {{"no board, searched for as 9x6", &empty, &b96},
                        {"no board, as 11x8", &empty, &b118},
                        {"9x6 board, as 11x8 (more corners)", &nine_six, &b118},
                        {"9x6 board, as 8x5 (fewer corners)", &nine_six, &b85},
                        {"9x6 board, as 9x6 (found)", &nine_six, &b96},
                        {"no board, as ChArUco 12x9", &empty, &charuco},
                        {"no board, as AprilGrid 6x6", &empty, &april}};
  std::printf("\nframes without the board searched for (1920x1080, one core, least of %d runs):\n", runs);
  for (const Case& c : cases) {
    double best = 1e9;
    Detection d;
    for (int r = 0; r < runs; ++r) {
      const double c0 = cpuSeconds();
      d = detectBoard(*c.img, *c.board);
      best = std::min(best, cpuSeconds() - c0);
    }
    std::printf("  %-36s %7.1f ms  %s\n", c.name, 1e3 * best, d.found ? "found" : d.reason.c_str());
  }
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 7, corner_frames = 6, search_dimension = 0;
  bool edge_only = false;
  std::string section = "all";
  {
    namespace po = boost::program_options;
    po::options_description opts(
        "usage: benchmark_core [--runs N] [--section all|corners|markers|detection|solve] [--corner-frames N]\n"
        "Prints the core's corner accuracy and timings.\n\noptions");
    opts.add_options()("runs", po::value<int>(&runs), "solve runs per case (7)")(
        "section", po::value<std::string>(&section), "all, corners, markers, detection or solve (all)")(
        "corner-frames", po::value<int>(&corner_frames), "frames per board and render in the corner section (6)")(
        "search-dimension", po::value<int>(&search_dimension),
        "corner section: the edge-model pipeline's max_search_dimension (default: DetectionOptions')")(
        "edge-only", "corner section: the edge-model pipeline only (the comparators take seconds a frame)")(
        "help,h", "this help");
    const auto vm = turntable_calibration::parseCommandLine("benchmark_core", opts, argc, argv);
    edge_only = vm.count("edge-only") > 0;
    if (section != "all" && section != "corners" && section != "markers" && section != "detection" && section != "solve") {
      std::fprintf(stderr, "benchmark_core: --section must be all, corners, markers, detection or solve (got '%s')\n", section.c_str());
      return 2;
    }
  }
  cv::setNumThreads(1);
  if (section == "all" || section == "corners") cornerAccuracy(corner_frames, search_dimension, edge_only);
  if (section == "corners") return 0;
  if (section == "all" || section == "markers") markerBoardAccuracy(corner_frames);
  if (section == "markers") return 0;

  // Detection, one core, at the default search size and two others.
  if (section == "all" || section == "detection") framesWithoutTheBoard(std::min(runs, 3));
  if (section == "all" || section == "detection") for (int search : {0, 480, 800}) {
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
  if (section == "detection") return 0;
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
