// Prints the render time of sim frames and the accuracy of corners detected on them.
//   render_benchmark [sim_world.yaml] [--frames N] [--png DIR] [--size WxH]
//       [--exposure-ms E --speed-deg W [--line-delay-us D]]
// Timing is on one core (cv::setNumThreads(1)); the ray precomputation is timed separately.
// --size: every camera cut to a W x H window about its principal point (the same lens and mount).
// --exposure-ms / --speed-deg / --line-delay-us (issue 32): each frame exposed for E ms while the
// outer axis turns at W deg/s, with a rolling shutter of D us a row: what a sim camera node renders
// for a frame of a continuous sweep (frames per second = 1000 / mean ms; the truth of the corner
// RMS is then the pose at the exposure's midpoint, without the rolling shutter's row times).
#include "../test/corner_check.h"
#include "rig_sim/renderer.h"

#include <turntable_calibration_core/command_line.h>

#include <boost/program_options.hpp>
#include <yaml-cpp/yaml.h>
#include <iostream>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <ctime>
#include <sstream>
#include <string>
#include "build_paths.h"

using Clock = std::chrono::steady_clock;

// CPU time of this thread (ms): the render's cost on a machine that other work shares.
static double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

int main(int argc, char** argv) {
  std::string world_path = rig_sim::build_paths::installedConfig("sim_world.yaml"), png_dir;
  int frames = 10;
  std::string size;
  double exposure_ms = 0.0, speed_deg = 0.0, line_delay_us = 0.0;
  {
    namespace po = boost::program_options;
    po::options_description opts("usage: render_benchmark [sim_world.yaml] [--frames N] [--png DIR]\n\noptions");
    opts.add_options()
        ("world", po::value<std::string>(&world_path), "the sim world (also the positional argument)")
        ("frames", po::value<int>(&frames), "frames per pose (10)")
        ("png", po::value<std::string>(&png_dir), "write the frames as PNG into DIR")
        ("size", po::value<std::string>(&size), "WxH: every camera cut to this window about its principal point")
        ("exposure-ms", po::value<double>(&exposure_ms), "exposure time of each frame, ms (0: an instant)")
        ("speed-deg", po::value<double>(&speed_deg), "the outer axis turning at this speed, deg/s, during the exposure")
        ("line-delay-us", po::value<double>(&line_delay_us), "rolling shutter: us between rows' exposure starts")
        ("help,h", "this help");
    po::positional_options_description pos;
    pos.add("world", 1);
    turntable_calibration::parseCommandLine("render_benchmark", opts, argc, argv, &pos);
  }
  cv::setNumThreads(1);
  try {
    if (exposure_ms < 0 || line_delay_us < 0 || !std::isfinite(speed_deg))
      throw std::runtime_error("--exposure-ms and --line-delay-us must not be negative, --speed-deg finite");
    YAML::Node root = YAML::LoadFile(world_path);
    if (!size.empty()) {
      int w = 0, h = 0;
      char x = 0, rest = 0;
      if (std::sscanf(size.c_str(), "%d%c%d%c", &w, &x, &h, &rest) != 3 || x != 'x' || w < 16 || h < 16)
        throw std::runtime_error("--size: expected WxH (e.g. 1280x960), got '" + size + "'");
      for (YAML::Node cam : root["cameras"]) {
        cam["cx"] = cam["cx"].as<double>() - (cam["width"].as<int>() - w) / 2.0;
        cam["cy"] = cam["cy"].as<double>() - (cam["height"].as<int>() - h) / 2.0;
        cam["width"] = w;
        cam["height"] = h;
      }
    }
    std::stringstream text;
    text << root;
    const rig_sim::SimWorld world = rig_sim::SimWorld::loadString(text.str(), world_path);
    rig_sim::Exposure exposure;
    exposure.duration = exposure_ms * 1e-3;
    exposure.line_delay = line_delay_us * 1e-6;
    const double speed = speed_deg * M_PI / 180.0;
    std::printf("sim world %s%s; exposure %.3f ms, line delay %.2f us, outer axis at %.3f deg/s\n", world_path.c_str(),
                size.empty() ? "" : (" cut to " + size).c_str(), exposure_ms, line_delay_us, speed_deg);
    double all_ms = 0.0, all_cpu_ms = 0.0;
    int all_frames = 0;
    for (const auto& cam : world.cameras()) {
      auto t0 = Clock::now();
      rig_sim::Renderer renderer(world, cam.name);
      std::printf("%s: %dx%d, ray precomputation %.0f ms\n", cam.name.c_str(), cam.intrinsics.width,
                  cam.intrinsics.height, msSince(t0));
      for (const auto& pose : rig_sim::test::testPoses()) {
        if (cam.name != pose.camera) continue;
        const double outer = pose.outer_deg * M_PI / 180.0, inner = pose.inner_deg * M_PI / 180.0;
        double best = 1e9, sum = 0.0;
        cv::Mat img;
        for (int f = 0; f < frames; ++f) {
          t0 = Clock::now();
          const double cpu0 = threadCpuMs();
          if (exposure.instantaneous() && speed == 0.0)
            img = renderer.renderMono8(outer, inner);
          else  // the exposure's midpoint at the pose
            img = renderer.renderMono8(rig_sim::constantRatePath(outer - 0.5 * speed * exposure.duration, inner, speed, 0.0),
                                       exposure);
          const double ms = msSince(t0);
          all_cpu_ms += threadCpuMs() - cpu0;
          all_ms += ms;
          ++all_frames;
          best = std::min(best, ms);
          sum += ms;
        }
        const auto truth = world.projectCorners(cam, outer, inner);
        double max_sb = 0.0, max_cl = 0.0;
        const double sb = rig_sim::test::cornerRms(img, truth, world.board(),
                                                   rig_sim::test::Detector::kSectorBased, &max_sb);
        const double cl = rig_sim::test::cornerRms(img, truth, world.board(),
                                                   rig_sim::test::Detector::kClassicSubPix, &max_cl);
        std::printf("  pose (%6.1f, %5.1f) deg: render mean %.1f ms, min %.1f ms (%d frames, %d sub-frames each); "
                    "corner RMS SB %.3f px (max %.3f), classic+subpix %.3f px (max %.3f)\n",
                    pose.outer_deg, pose.inner_deg, sum / frames, best, frames, renderer.lastSubframes(), sb, max_sb,
                    cl, max_cl);
        if (!png_dir.empty()) {
          char name[256];
          std::snprintf(name, sizeof(name), "%s/%s_%+.1f_%+.1f.png", png_dir.c_str(),
                        cam.name.c_str(), pose.outer_deg, pose.inner_deg);
          cv::imwrite(name, img);
        }
      }
    }
    std::printf("all poses: %.1f ms a frame on one core (%.1f ms of CPU: %.1f frames/s a core not shared), %.1f "
                "frames/s\n", all_ms / std::max(1, all_frames), all_cpu_ms / std::max(1, all_frames),
                1000.0 * all_frames / std::max(all_cpu_ms, 1e-9), 1000.0 * all_frames / std::max(all_ms, 1e-9));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "render_benchmark: %s\n", e.what());
    return 1;
  }
  return 0;
}
