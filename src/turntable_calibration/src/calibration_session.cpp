#include "turntable_calibration/calibration_session.h"

#include <turntable_calibration_core/detection.h>
#include <turntable_calibration_core/exceptions.h>
#include <turntable_calibration_core/parameter_layout.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

namespace turntable_calibration {

// The solve's view of a configured camera (its initial intrinsics are the caller's).
static CameraSetup cameraSetup(const CameraConfig& c) {
  CameraSetup s;
  s.name = c.name;
  s.model = c.model;
  s.choose_model = c.auto_model;
  s.fixed = c.fixed;
  s.time_offset_s = c.time_offset_s;
  s.rolling_shutter_line_delay_us = c.rolling_shutter_line_delay_us;
  return s;
}

// ------------------------------------------------------------------ DetectionPool
DetectionPool::DetectionPool(BoardSpec board, DetectionOptions options, int threads, size_t max_queue)
    : board_(board), options_(options) {
  start(threads, max_queue);
}

DetectionPool::DetectionPool(const std::vector<PlacementSetup>& placements, DetectionOptions options, int threads,
                             size_t max_queue)
    : board_(placements.at(0).board), options_(options) {
  for (size_t p = 0; p < placements.size(); ++p) {
    const BoardSpec& b = placements[p].board;
    size_t k = 0;
    while (k < sizes_.size() && !sizes_[k].sameBoard(b)) ++k;
    if (k == sizes_.size()) {
      sizes_.push_back(b);
      placement_of_size_.push_back(static_cast<int>(p));
    } else {
      placement_of_size_[k] = -1;  // several placements of this size: the capture log tells
    }
  }
  if (sizes_.size() < 2) sizes_.clear();
  start(threads, max_queue);
}

void DetectionPool::start(int threads, size_t max_queue) {
  if (threads <= 0) threads = std::max(1u, std::thread::hardware_concurrency());
  max_queue_ = max_queue > 0 ? max_queue : static_cast<size_t>(2 * threads);
  for (int i = 0; i < threads; ++i) workers_.emplace_back([this] { run(); });
}

DetectionPool::~DetectionPool() {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    stop_ = true;
  }
  cv_work_.notify_all();
  cv_space_.notify_all();
  for (auto& w : workers_) w.join();
}

void DetectionPool::submit(int camera, double stamp, const std::string& image_id, cv::Mat image) {
  std::unique_lock<std::mutex> lk(mutex_);
  cv_space_.wait(lk, [this] { return queue_.size() < max_queue_ || stop_; });
  queue_.push_back({camera, stamp, image_id, std::move(image)});
  lk.unlock();
  cv_work_.notify_one();
}

bool DetectionPool::trySubmit(int camera, double stamp, const std::string& image_id, cv::Mat image) {
  std::unique_lock<std::mutex> lk(mutex_);
  if (queue_.size() >= max_queue_) return false;
  queue_.push_back({camera, stamp, image_id, std::move(image)});
  lk.unlock();
  cv_work_.notify_one();
  return true;
}

void DetectionPool::waitIdle() {
  std::unique_lock<std::mutex> lk(mutex_);
  cv_idle_.wait(lk, [this] { return queue_.empty() && busy_ == 0; });
}

std::vector<DetectionRecord> DetectionPool::takeResults() {
  std::lock_guard<std::mutex> lk(mutex_);
  std::vector<DetectionRecord> out;
  out.swap(results_);
  return out;
}

void DetectionPool::run() {
  while (true) {
    Job job;
    {
      std::unique_lock<std::mutex> lk(mutex_);
      cv_work_.wait(lk, [this] { return !queue_.empty() || stop_; });
      if (stop_ && queue_.empty()) return;
      job = std::move(queue_.front());
      queue_.pop_front();
      ++busy_;
    }
    cv_space_.notify_one();
    DetectionRecord rec;
    rec.camera = job.camera;
    rec.stamp = job.stamp;
    rec.image_id = job.image_id;
    rec.width = job.image.cols;
    rec.height = job.image.rows;
    std::vector<DetectionRecord> recs;
    try {
      if (sizes_.empty()) {
        const Detection d = detectBoard(job.image, board_, options_);
        rec.found = d.found;
        rec.reason = d.reason;
        rec.corners = d.corners;
        rec.ids = d.ids;
        rec.sigmas = d.corner_sigmas;
        recs.push_back(rec);
      } else {
        for (const auto& bd : detectBoards(job.image, sizes_, options_)) {
          DetectionRecord r = rec;
          r.found = true;
          r.corners = bd.detection.corners;
          r.ids = bd.detection.ids;
          r.sigmas = bd.detection.corner_sigmas;
          r.placement = placement_of_size_[bd.board];
          const BoardSpec& b = sizes_[bd.board];
          r.image_id += "/" + (b.type == BoardType::kCheckerboard ? std::string() : boardTypeName(b.type)) +
                        std::to_string(b.cols) + "x" + std::to_string(b.rows);
          recs.push_back(r);
        }
        if (recs.empty()) {
          rec.reason = "none of the configured boards found";
          recs.push_back(rec);
        }
      }
    } catch (const std::exception& e) {
      rec.found = false;
      rec.reason = std::string("detection failed: ") + e.what();
      recs.assign(1, rec);
    }
    if (on_detection)
      for (const auto& r : recs) on_detection(r, job.image);
    job.image.release();  // images are dropped after detection
    {
      std::lock_guard<std::mutex> lk(mutex_);
      for (auto& r : recs) results_.push_back(std::move(r));
      --busy_;
      ++processed_;
    }
    cv_idle_.notify_all();
  }
}

// ------------------------------------------------------------------ intrinsics
CameraIntrinsics initialIntrinsics(const CameraConfig& cam, int width, int height, const std::array<double, 9>* K,
                                   const std::vector<double>* D, std::string* source) {
  if (K) {
    const double fx = (*K)[0], fy = (*K)[4], cx = (*K)[2], cy = (*K)[5];
    const bool plausible = std::isfinite(fx) && std::isfinite(fy) && fx > 0.1 * width && fx < 20.0 * width &&
                           fy > 0.1 * width && fy < 20.0 * width && std::abs(fx / fy - 1.0) < 0.2 && cx > 0 &&
                           cx < width && cy > 0 && cy < height;
    if (plausible) {
      CameraIntrinsics c;
      c.width = width;
      c.height = height;
      c.fx = fx; c.fy = fy; c.cx = cx; c.cy = cy;
      // camera_info's D is read as the configured model's coefficients when its length fits
      // (plumb_bob: the first 5 of 5 or more, as before); otherwise the start has no distortion.
      const DistortionModel lens = distortionModelOf(cam.model);
      const size_t nd = numDistortionCoefficients(lens);
      const bool fits = D && (D->size() == nd || (lens == DistortionModel::kPlumbBob && D->size() >= nd));
      if (fits && std::all_of(D->begin(), D->end(), [](double v) { return std::isfinite(v); }))
        c.setDistortion(lens, std::vector<double>(D->begin(), D->begin() + nd));
      if (!c.isDistortionMonotonicInImage()) c.dist.fill(0.0);
      if (source) *source = "camera_info";
      return c;
    }
  }
  if (cam.focal_length_mm > 0 && cam.pixel_size_um > 0) {
    if (source) *source = "data sheet";
    return CameraIntrinsics::fromDataSheet(width, height, cam.focal_length_mm * 1e-3, cam.pixel_size_um * 1e-6);
  }
  if (source) {
    std::ostringstream s;
    s << "image size and a " << cam.default_fov_deg << "° default field of view";
    *source = s.str();
  }
  return CameraIntrinsics::fromFieldOfView(width, height, cam.default_fov_deg * M_PI / 180.0);
}

// ------------------------------------------------------------------ session
CalibrationSession::CalibrationSession(CalibrationConfig config)
    : config_(std::move(config)), joints_(config_.pairing), images_(config_.cameras.size(), 0),
      infos_(config_.cameras.size()) {}

void CalibrationSession::addCameraInfo(int camera, int width, int height, const std::array<double, 9>& K,
                                       const std::vector<double>& D) {
  if (camera < 0 || camera >= static_cast<int>(infos_.size())) return;
  if (infos_[camera]) return;  // the first one counts
  Info i;
  i.width = width;
  i.height = height;
  i.K = K;
  i.D = D;
  infos_[camera] = i;
}

void CalibrationSession::setPlacement(int camera, double stamp, const std::string& placement) {
  placement_of_[{camera, std::llround(stamp * 1e9)}] = placement;
}

void CalibrationSession::addDetection(const DetectionRecord& d) { detections_.push_back(d); }

std::vector<std::pair<int, double>> CalibrationSession::removeDetections(
    const std::vector<std::pair<int, double>>& frames) {
  std::vector<std::pair<int, double>> found;
  if (frames.empty()) return found;
  std::set<std::pair<int, long long>> keys;
  for (const auto& [c, t] : frames) keys.insert({c, stampKey(t)});
  auto gone = std::remove_if(detections_.begin(), detections_.end(), [&](const DetectionRecord& d) {
    if (!keys.count({d.camera, stampKey(d.stamp)})) return false;
    found.push_back({d.camera, d.stamp});
    return true;
  });
  detections_.erase(gone, detections_.end());  // its capacity stays: the budget bounds it
  return found;
}

void assignAngleGroups(std::vector<Observation>* observations, const StandstillCriterion& standstill) {
  // The images of one standstill were paired with (nearly) the same encoder samples, so their
  // angle errors are one: stamps within one window length of the group's first image, angles
  // within the standstill band of its angles.
  std::vector<size_t> order(observations->size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto& obs = *observations;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return obs[a].stamp < obs[b].stamp; });
  const double band = standstill.threshold(standstill.before);
  int group = -1;
  size_t first = 0;
  for (size_t k = 0; k < order.size(); ++k) {
    Observation& o = obs[order[k]];
    const Observation* f = group >= 0 ? &obs[order[first]] : nullptr;
    if (!f || o.stamp - f->stamp > standstill.before || std::abs(o.outer - f->outer) > band ||
        std::abs(o.inner - f->inner) > band) {
      ++group;
      first = k;
    }
    o.angle_group = group;
  }
}

PreparedData CalibrationSession::prepare() const {
  PreparedData P;
  const int nc = static_cast<int>(config_.cameras.size());
  P.stats.assign(nc, CameraStats());
  P.placements = config_.placements;
  for (int c = 0; c < nc; ++c) P.stats[c].images = images_[c];
  std::vector<DetectionRecord> sorted = detections_;
  std::sort(sorted.begin(), sorted.end(), [](const DetectionRecord& a, const DetectionRecord& b) {
    return a.camera != b.camera ? a.camera < b.camera : a.stamp < b.stamp;
  });
  std::vector<int> width(nc, 0), height(nc, 0);
  // A camera whose time is modelled pairs at one constant speed only (JointStateBuffer::pair).
  std::vector<char> timed(nc);
  for (int c = 0; c < nc; ++c) timed[c] = timeModelled(cameraSetup(config_.cameras[c]), config_.solver);
  for (const auto& d : sorted) {
    auto& st = P.stats[d.camera];
    const std::string& cam = config_.cameras[d.camera].name;
    if (!d.found && d.width == 0) {  // never decoded (the message adapter says why): no size to compare
      ++st.no_board;
      P.rejections.push_back({cam, d.stamp, d.reason});
      continue;
    }
    if (width[d.camera] == 0) { width[d.camera] = d.width; height[d.camera] = d.height; }
    if (d.width != width[d.camera] || d.height != height[d.camera]) {
      P.rejections.push_back({cam, d.stamp, "image size " + std::to_string(d.width) + "x" + std::to_string(d.height) +
                                                " differs from the camera's first image"});
      continue;
    }
    if (!d.found) {
      ++st.no_board;
      P.rejections.push_back({cam, d.stamp, d.reason});
      continue;
    }
    ++st.detected;
    const PairingResult pr = joints_.pair(d.stamp, config_.cameras[d.camera].exposure, timed[d.camera]);
    if (!pr.ok) {
      (pr.moving ? st.rejected_moving : st.unpaired)++;
      P.rejections.push_back({cam, d.stamp, pr.reason});
      continue;
    }
    int placement = d.placement >= 0 ? d.placement : 0;
    auto it = placement_of_.find({d.camera, std::llround(d.stamp * 1e9)});
    if (d.placement < 0 && it != placement_of_.end()) {
      placement = config_.placementIndex(it->second);
      if (placement < 0) {
        P.rejections.push_back({cam, d.stamp, "board placement '" + it->second + "' is not in the configuration"});
        continue;
      }
    }
    Observation o;
    o.image_id = d.image_id.empty() ? cam + "@" + std::to_string(d.stamp) : d.image_id;
    o.stamp = d.stamp;
    o.camera = d.camera;
    o.placement = placement;
    o.outer = pr.outer;
    o.inner = pr.inner;
    o.outer_sigma = pr.outer_sigma;
    o.inner_sigma = pr.inner_sigma;
    o.outer_rate = pr.outer_rate;
    o.inner_rate = pr.inner_rate;
    // Paired at speed: the joint-state samples of its fit and their weights (their noise shared
    // with the images whose fits used them; core covariance.h AngleNoise).
    o.angle_sample_stamps = pr.interpolated.sample_times;
    o.angle_sample_weights = pr.interpolated.sample_weights;
    if (!o.angle_sample_stamps.empty()) o.angle_sample_sigma = config_.pairing.interpolation().encoder_noise;
    o.corners = d.corners;
    o.corner_ids = d.ids;
    o.corner_sigmas = d.sigmas;
    P.observations.push_back(o);
    ++st.used;
  }
  assignAngleGroups(&P.observations, config_.pairing.standstill);
  for (int c = 0; c < nc; ++c) {
    if (images_[c] == 0) P.stats[c].images = P.stats[c].detected + P.stats[c].no_board;
    CameraSetup s = cameraSetup(config_.cameras[c]);
    int w = width[c], h = height[c];
    const std::array<double, 9>* K = nullptr;
    const std::vector<double>* D = nullptr;
    if (infos_[c]) {
      if (w == 0) { w = infos_[c]->width; h = infos_[c]->height; }
      if (infos_[c]->width == w && infos_[c]->height == h) { K = &infos_[c]->K; D = &infos_[c]->D; }
    }
    std::string source;
    if (w > 0 && h > 0) s.initial = initialIntrinsics(config_.cameras[c], w, h, K, D, &source);
    P.intrinsics_source.push_back(source);
    P.cameras.push_back(s);
  }
  return P;
}

}  // namespace turntable_calibration
