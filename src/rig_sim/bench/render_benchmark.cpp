// Prints the render time of sim frames and the accuracy of corners detected on them.
//   render_benchmark [sim_world.yaml] [--frames N] [--png DIR]
// Timing is on one core (cv::setNumThreads(1)); the ray precomputation is timed separately.
#include "../test/corner_check.h"
#include "rig_sim/renderer.h"

#include <turntable_calibration_core/command_line.h>

#include <boost/program_options.hpp>
#include <iostream>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include "build_paths.h"

using Clock = std::chrono::steady_clock;

static double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

int main(int argc, char** argv) {
  std::string world_path = rig_sim::build_paths::installedConfig("sim_world.yaml"), png_dir;
  int frames = 10;
  {
    namespace po = boost::program_options;
    po::options_description opts("usage: render_benchmark [sim_world.yaml] [--frames N] [--png DIR]\n\noptions");
    opts.add_options()
        ("world", po::value<std::string>(&world_path), "the sim world (also the positional argument)")
        ("frames", po::value<int>(&frames), "frames per pose (10)")
        ("png", po::value<std::string>(&png_dir), "write the frames as PNG into DIR")
        ("help,h", "this help");
    po::positional_options_description pos;
    pos.add("world", 1);
    turntable_calibration::parseCommandLine("render_benchmark", opts, argc, argv, &pos);
  }
  cv::setNumThreads(1);
  try {
    const rig_sim::SimWorld world = rig_sim::SimWorld::loadFile(world_path);
    std::printf("sim world %s\n", world_path.c_str());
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
          img = renderer.renderMono8(outer, inner);
          const double ms = msSince(t0);
          best = std::min(best, ms);
          sum += ms;
        }
        const auto truth = world.projectCorners(cam, outer, inner);
        double max_sb = 0.0, max_cl = 0.0;
        const double sb = rig_sim::test::cornerRms(img, truth, world.board(),
                                                   rig_sim::test::Detector::kSectorBased, &max_sb);
        const double cl = rig_sim::test::cornerRms(img, truth, world.board(),
                                                   rig_sim::test::Detector::kClassicSubPix, &max_cl);
        std::printf("  pose (%6.1f, %5.1f) deg: render mean %.1f ms, min %.1f ms (%d frames); "
                    "corner RMS SB %.3f px (max %.3f), classic+subpix %.3f px (max %.3f)\n",
                    pose.outer_deg, pose.inner_deg, sum / frames, best, frames, sb, max_sb, cl,
                    max_cl);
        if (!png_dir.empty()) {
          char name[256];
          std::snprintf(name, sizeof(name), "%s/%s_%+.1f_%+.1f.png", png_dir.c_str(),
                        cam.name.c_str(), pose.outer_deg, pose.inner_deg);
          cv::imwrite(name, img);
        }
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "render_benchmark: %s\n", e.what());
    return 1;
  }
  return 0;
}
