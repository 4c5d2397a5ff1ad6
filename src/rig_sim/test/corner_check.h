// Shared by the renderer test and the benchmark: detect the board in a rendered frame and compare
// the detected corners with the true projections.
#pragma once

#include "rig_sim/sim_world.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace rig_sim {
namespace test {

enum class Detector { kSectorBased, kClassicSubPix };

/// RMS (px) between detected and true corners; NaN when the board is not found. The detector's
/// ordering may start from either end of the board, so both orders are tried.
inline double cornerRms(const cv::Mat& image, const std::vector<CornerProjection>& truth,
                        const BoardSpec& board, Detector detector, double* max_error = nullptr) {
  const cv::Size pattern(board.cols, board.rows);
  std::vector<cv::Point2f> found;
  bool ok = false;
  if (detector == Detector::kSectorBased) {
    ok = cv::findChessboardCornersSB(image, pattern, found,
                                     cv::CALIB_CB_ACCURACY);
  } else {
    ok = cv::findChessboardCorners(image, pattern, found,
                                   cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    if (ok)
      cv::cornerSubPix(image, found, cv::Size(5, 5), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
  }
  if (!ok || found.size() != truth.size()) return std::numeric_limits<double>::quiet_NaN();
  double best = std::numeric_limits<double>::infinity(), best_max = 0.0;
  for (int reversed = 0; reversed < 2; ++reversed) {
    double sum = 0.0, mx = 0.0;
    for (std::size_t i = 0; i < truth.size(); ++i) {
      const cv::Point2f& f = found[reversed ? truth.size() - 1 - i : i];
      const double e = std::hypot(f.x - truth[i].uv.x(), f.y - truth[i].uv.y());
      sum += e * e;
      mx = std::max(mx, e);
    }
    const double rms = std::sqrt(sum / truth.size());
    if (rms < best) {
      best = rms;
      best_max = mx;
    }
  }
  if (max_error) *max_error = best_max;
  return best;
}

/// The sim world file `path` with every camera's image.supersampling set to `samples`.
inline SimWorld worldWithSupersampling(const std::string& path, int samples) {
  YAML::Node root = YAML::LoadFile(path);
  for (YAML::Node camera : root["cameras"]) camera["image"]["supersampling"] = samples;
  std::stringstream text;
  text << root;
  return SimWorld::loadString(text.str(), path + " (supersampling " + std::to_string(samples) + ")");
}

struct TestPose {
  const char* camera;
  double outer_deg, inner_deg;
};

/// Poses of the paper's kind of grid (3° steps) at which each camera faces the board.
inline std::vector<TestPose> testPoses() {
  return {{"cam0", 0.0, 0.0},   {"cam0", 4.5, -3.0},  {"cam0", -4.5, 4.5}, {"cam0", 3.0, 6.0},
          {"cam1", -31.0, 0.0}, {"cam1", -27.0, -3.0}, {"cam1", -34.0, 4.5}};
}

}  // namespace test
}  // namespace rig_sim
