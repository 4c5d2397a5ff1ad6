// Prints the render time of one sim frame per board type at about the same size (an A0 print,
// 1.15 x 0.80 m; the AprilGrid 13 x 9 tags, 1.18 x 0.82 m), 0.5 m in front of cam0 of the default sim world, overfilling the view), and a checksum of
// each frame (the same seed every run: two builds render the same image iff their checksums agree).
//   board_render_benchmark [--frames N] [--png DIR]
// Timing is on one core (cv::setNumThreads(1)).
#include "rig_sim/renderer.h"

#include <turntable_calibration_core/command_line.h>

#include <boost/program_options.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>
#include "build_paths.h"

using Clock = std::chrono::steady_clock;

namespace {

// The default sim world with `board_yaml` as its board, `distance` m in front of the cameras.
rig_sim::SimWorld worldWith(const std::string& board_yaml, double distance, double width, double height) {
  return rig_sim::SimWorld::withBoard(rig_sim::build_paths::installedConfig("sim_world.yaml"), board_yaml, distance,
                                      width, height, "benchmark world");
}

std::uint64_t fnv1a(const cv::Mat& m) {
  std::uint64_t h = 1469598103934665603ULL;
  for (int y = 0; y < m.rows; ++y) {
    const uchar* p = m.ptr<uchar>(y);
    for (size_t i = 0; i < m.cols * m.elemSize(); ++i) h = (h ^ p[i]) * 1099511628211ULL;
  }
  return h;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 5;
  std::string png_dir;
  {
    namespace po = boost::program_options;
    po::options_description opts("usage: board_render_benchmark [--frames N] [--png DIR]\n\noptions");
    opts.add_options()
        ("frames", po::value<int>(&frames), "frames per board (5)")
        ("png", po::value<std::string>(&png_dir), "write each board's last frame as PNG into DIR")
        ("help,h", "this help");
    turntable_calibration::parseCommandLine("board_render_benchmark", opts, argc, argv);
  }
  cv::setNumThreads(1);
  struct Case {
    const char* name;
    const char* yaml;
    double width, height;  // the print, m (AprilGrid: y up the print, negative)
  };
  const std::vector<Case> cases = {
      {"checkerboard", "{type: checkerboard, inner_corners: [22, 15], square_size: 0.05}", 1.15, 0.8},
      {"charuco", "{type: charuco, squares: [23, 16], square_size: 0.05, marker_size: 0.0375, dictionary: DICT_5X5_1000}", 1.15, 0.8},
      {"aprilgrid", "{type: aprilgrid, tags: [13, 9], tag_size: 0.07, tag_spacing: 0.3}", 13 * 1.3 * 0.07, -9 * 1.3 * 0.07},
  };
  try {
    for (const auto& c : cases) {
      const rig_sim::SimWorld w = worldWith(c.yaml, 0.5, c.width, c.height);
      rig_sim::Renderer r(w, "cam0");
      std::vector<double> ms;
      cv::Mat img, irr;
      for (int f = 0; f < frames; ++f) {
        r.setNoiseSeed(12345);
        const auto t0 = Clock::now();
        img = r.renderMono8(0.0, 0.0);
        ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      }
      irr = r.renderIrradiance(0.0, 0.0);
      std::sort(ms.begin(), ms.end());
      std::printf("%-12s %s: render min %.0f ms, median %.0f ms (%d frames); mono8 checksum %016llx, "
                  "irradiance checksum %016llx\n", c.name, w.board().describe().c_str(), ms.front(),
                  ms[ms.size() / 2], frames, static_cast<unsigned long long>(fnv1a(img)),
                  static_cast<unsigned long long>(fnv1a(irr)));
      if (!png_dir.empty()) cv::imwrite(png_dir + "/" + c.name + ".png", img);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "board_render_benchmark: %s\n", e.what());
    return 1;
  }
  return 0;
}
