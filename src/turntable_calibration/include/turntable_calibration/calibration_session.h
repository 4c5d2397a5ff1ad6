// What the calibration node and calibrate_bag share: detection in worker threads, pairing of
// detections with the settled turntable angles, the joint solve, and the per-camera bookkeeping.
#pragma once

#include "turntable_calibration/calibration_config.h"
#include "turntable_calibration/joint_state_buffer.h"

#include <turntable_calibration_core/calibration.h>
#include <turntable_calibration_io/observations_file.h>

#include <opencv2/core.hpp>

#include <array>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace turntable_calibration {

/// The corners found (or not) in one image; images themselves are not kept.
struct DetectionRecord {
  int camera = 0;
  double stamp = 0.0;
  std::string image_id;
  int width = 0, height = 0;
  bool found = false;
  std::string reason;
  std::vector<Eigen::Vector2d> corners;
  std::vector<int> ids;
  std::vector<double> sigmas;  // 1-sigma per corner (px, detection.h's corner_sigmas): the solve's weights
  // The placement this board is, when its size tells (several boards of different sizes);
  // -1: from the sequencer's capture log, else the first placement.
  int placement = -1;
};

/// Detects boards in worker threads. submit() blocks while the queue is full, so memory stays
/// bounded however fast images come; results are collected with takeResults().
class DetectionPool {
 public:
  DetectionPool(BoardSpec board, DetectionOptions options, int threads, size_t max_queue = 0);
  /// Several placements: boards of different sizes in one image are told apart by their size
  /// (detectBoards) and each becomes its own record; placements of one size share the search.
  DetectionPool(const std::vector<PlacementSetup>& placements, DetectionOptions options, int threads,
                size_t max_queue = 0);
  ~DetectionPool();
  DetectionPool(const DetectionPool&) = delete;
  DetectionPool& operator=(const DetectionPool&) = delete;

  void submit(int camera, double stamp, const std::string& image_id, cv::Mat image);
  /// Like submit() but never blocks: returns false when the queue is full.
  bool trySubmit(int camera, double stamp, const std::string& image_id, cv::Mat image);
  void waitIdle();
  std::vector<DetectionRecord> takeResults();
  size_t processed() const { return processed_; }
  int threads() const { return static_cast<int>(workers_.size()); }
  /// Called in the worker thread after each detection (e.g. to publish a debug image).
  std::function<void(const DetectionRecord&, const cv::Mat&)> on_detection;

 private:
  struct Job {
    int camera;
    double stamp;
    std::string image_id;
    cv::Mat image;
  };
  void run();
  void start(int threads, size_t max_queue);
  BoardSpec board_;
  std::vector<BoardSpec> sizes_;          // distinct board sizes (more than one: detectBoards)
  std::vector<int> placement_of_size_;    // the placement of each size, -1 if several share it
  DetectionOptions options_;
  size_t max_queue_;
  std::mutex mutex_;
  std::condition_variable cv_work_, cv_space_, cv_idle_;
  std::deque<Job> queue_;
  std::vector<DetectionRecord> results_;
  std::vector<std::thread> workers_;
  int busy_ = 0;
  bool stop_ = false;
  std::atomic<size_t> processed_{0};
};

/// Gives the observations of one standstill (every camera exposed at one turntable pose, paired
/// with the same encoder samples) one Observation::angle_group: stamps within the standstill
/// window of the group's first image and angles within its band. Their angle errors are one.
void assignAngleGroups(std::vector<Observation>* observations, const StandstillCriterion& standstill);

// CameraStats, Rejection and PreparedData (the content of observations.yaml) are defined by the
// result-file library: turntable_calibration_io/observations_file.h.

class CalibrationSession {
 public:
  explicit CalibrationSession(CalibrationConfig config);

  const CalibrationConfig& config() const { return config_; }
  JointStateBuffer& joints() { return joints_; }

  void addCameraInfo(int camera, int width, int height, const std::array<double, 9>& K,
                     const std::vector<double>& D);
  /// The board placement an image belongs to (from the sequencer's capture log).
  void setPlacement(int camera, double stamp, const std::string& placement);
  void addDetection(const DetectionRecord& d);
  /// Removes the stored detections of these frames (camera, stamp to the nanosecond; the
  /// detection budget's drops, frame_selection.h); returns the ones found.
  std::vector<std::pair<int, double>> removeDetections(const std::vector<std::pair<int, double>>& frames);
  void countImage(int camera) { ++images_[camera]; }

  const std::vector<DetectionRecord>& detections() const { return detections_; }
  /// Pairs the detections with the turntable angles.
  PreparedData prepare() const;

 private:
  CalibrationConfig config_;
  JointStateBuffer joints_;
  std::vector<DetectionRecord> detections_;
  std::vector<int> images_;
  struct Info {
    int width = 0, height = 0;
    std::array<double, 9> K{};
    std::vector<double> D;
  };
  std::vector<std::optional<Info>> infos_;
  std::map<std::pair<int, long long>, std::string> placement_of_;  // (camera, stamp in ns)
};

/// Initial intrinsics for a camera: a plausible camera_info K, else the data sheet, else the
/// image size and the configured default field of view. `source` says which.
CameraIntrinsics initialIntrinsics(const CameraConfig& cam, int width, int height, const std::array<double, 9>* K,
                                   const std::vector<double>* D, std::string* source);

}  // namespace turntable_calibration
