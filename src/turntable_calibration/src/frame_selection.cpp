#include "turntable_calibration/frame_selection.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace turntable_calibration {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

// ------------------------------------------------------------------ SweepRows
bool RowSpan::wants(int camera) const { return std::find(cameras.begin(), cameras.end(), camera) != cameras.end(); }

void SweepRows::start(const RowSpan& row) {
  seen_ = true;
  for (const auto& r : rows_)
    if (r.key == row.key && r.start == row.start) return;  // a repeated record
  RowSpan r = row;
  r.end = kInf;
  // Rows come in the order of their starts; a late record is put in its place.
  auto it = rows_.end();
  while (it != rows_.begin() && std::prev(it)->start > r.start) --it;
  rows_.insert(it, r);
  latest_start_ = std::max(latest_start_, r.start);
  bound();
}

bool SweepRows::end(const std::string& key, double start, double end, const std::vector<int>& cameras,
                    const std::string& segment) {
  seen_ = true;
  RowSpan* open = nullptr;
  for (auto it = rows_.rbegin(); it != rows_.rend(); ++it)
    if (it->open() && (it->key == key || key.empty())) {
      open = &*it;
      break;
    }
  if (!open)
    for (auto it = rows_.rbegin(); it != rows_.rend(); ++it)
      if (it->open()) {
        open = &*it;
        break;
      }
  if (open) {
    open->end = std::max(end, open->start);
    return true;
  }
  if (!(start > 0.0) || !(end >= start)) return false;
  RowSpan r;
  r.key = key;
  r.segment = segment;
  r.start = start;
  r.cameras = cameras;
  this->start(r);
  for (auto& x : rows_)
    if (x.key == key && x.start == start) x.end = end;
  return true;
}

const RowSpan* SweepRows::at(int camera, double stamp) const {
  for (auto it = rows_.rbegin(); it != rows_.rend(); ++it)
    if (it->covers(camera, stamp)) return &*it;
  return nullptr;
}

std::set<int> SweepRows::openCameras() const {
  std::set<int> s;
  for (const auto& r : rows_)
    if (r.open()) s.insert(r.cameras.begin(), r.cameras.end());
  return s;
}

void SweepRows::forget(double newest_stamp) {
  rows_.erase(std::remove_if(rows_.begin(), rows_.end(),
                             [&](const RowSpan& r) { return !r.open() && r.end < newest_stamp - forget_after_; }),
              rows_.end());
}

void SweepRows::bound() {
  if (max_rows_ == 0) return;
  // The oldest closed rows first, then the oldest open ones (a lost "end" record).
  while (rows_.size() > max_rows_) {
    auto it = std::find_if(rows_.begin(), rows_.end(), [](const RowSpan& r) { return !r.open(); });
    rows_.erase(it != rows_.end() ? it : rows_.begin());
  }
}

// ------------------------------------------------------------------ LoadRule
LoadRule::LoadRule(LoadRuleOptions options)
    : options_(options), total_rate_(options.adaptive ? options.initial_rate : kInf) {}

double LoadRule::totalRate() const { return total_rate_; }

double LoadRule::rate(int sharing) const {
  double r = total_rate_ / std::max(1, sharing);
  if (options_.adaptive) r = std::max(r, options_.min_rate_per_camera);
  if (options_.max_frames_per_second > 0.0) r = std::min(r, options_.max_frames_per_second);
  return r;
}

bool LoadRule::keep(int camera, double stamp, int sharing) {
  const double r = rate(sharing);
  CameraState& st = cameras_[camera];
  if (!st.started) {
    st.started = true;
    st.last = stamp;
    st.credit = 0.0;
    return true;
  }
  const double dt = std::max(0.0, stamp - st.last);
  st.last = std::max(st.last, stamp);
  if (r == kInf) return true;
  // One gap between frames earns at most one frame: no burst after a pause.
  st.credit += std::min(r * dt, 1.0);
  if (st.credit >= 1.0 - 1e-6) {  // (stamps of whole nanoseconds: 6 x 5 x 1/30 s is 1 - 1e-8)
    st.credit = std::max(0.0, st.credit - 1.0);
    return true;
  }
  return false;
}

void LoadRule::observe(double now, size_t completed, size_t in_flight, bool active) {
  if (!options_.adaptive) return;
  if (!active) {
    // Between rows the detector drains its queue and idles: what it completes then says nothing
    // of its capacity, and a rate grown from the empty queue would crowd the next row's start.
    measuring_ = false;
    return;
  }
  if (!measuring_) {
    measuring_ = true;
    last_time_ = now;
    last_completed_ = completed;
    return;
  }
  const double dt = now - last_time_;
  if (dt < options_.measure_period) return;
  const double t = static_cast<double>(completed - std::min(completed, last_completed_)) / dt;
  throughput_ = throughput_ > 0.0 ? 0.5 * throughput_ + 0.5 * t : t;
  last_time_ = now;
  last_completed_ = completed;
  // What detection completes, plus what fills (or drains) its queue to half in about 2 s: when
  // the queue stays busy the completions are the detector's capacity; when it runs empty they
  // are only what it was given, and the rate grows.
  const double target = 0.5 * static_cast<double>(options_.queue_capacity);
  const double r = throughput_ + (target - static_cast<double>(in_flight)) / 2.0;
  total_rate_ = std::max(r, 1.0);
}

// ------------------------------------------------------------------ DetectionBudget
bool DetectionBudget::admit(int camera, double stamp) {
  if (per_camera_ == 0) return true;
  Camera& c = cameras_[camera];
  const long long k = stampKey(stamp);
  if (c.kept.count(k)) return false;  // the same frame twice
  if (c.spacing > 0.0 && !c.slots.insert(static_cast<long long>(std::floor(stamp / c.spacing))).second) return false;
  c.kept.emplace(k, stamp);
  if (c.kept.size() > per_camera_) thin(camera, c);
  return c.kept.count(k) > 0;
}

void DetectionBudget::thin(int camera, Camera& c) {
  while (c.kept.size() > per_camera_) {
    // The first grid: about twice the mean gap of the kept frames (half of them left); then doubled.
    const double span = c.kept.rbegin()->second - c.kept.begin()->second;
    const double first = 2.0 * span / std::max<double>(1.0, static_cast<double>(per_camera_));
    c.spacing = c.spacing > 0.0 ? 2.0 * c.spacing : std::max(first, 1e-6);
    c.slots.clear();
    for (auto it = c.kept.begin(); it != c.kept.end();) {
      if (c.slots.insert(static_cast<long long>(std::floor(it->second / c.spacing))).second) {
        ++it;
      } else {
        dropped_.push_back({camera, it->second});
        it = c.kept.erase(it);
      }
    }
  }
}

void DetectionBudget::forget(int camera, double stamp) {
  auto it = cameras_.find(camera);
  if (it == cameras_.end()) return;
  Camera& c = it->second;
  if (!c.kept.erase(stampKey(stamp))) return;
  if (c.spacing > 0.0) c.slots.erase(static_cast<long long>(std::floor(stamp / c.spacing)));
}

std::vector<std::pair<int, double>> DetectionBudget::takeDropped() {
  std::vector<std::pair<int, double>> out;
  out.swap(dropped_);
  return out;
}

double DetectionBudget::spacing(int camera) const {
  auto it = cameras_.find(camera);
  return it == cameras_.end() ? 0.0 : it->second.spacing;
}

size_t DetectionBudget::kept(int camera) const {
  auto it = cameras_.find(camera);
  return it == cameras_.end() ? 0 : it->second.kept.size();
}

// ------------------------------------------------------------------ FrameSelection
FrameSelection::FrameSelection(FrameSelectionOptions options)
    : options_(options),
      rows_(options.max_rows, options.forget_rows_after),
      load_(options.load),
      budget_(options.max_images_per_camera) {}

bool FrameSelection::admitted(int camera, double stamp) {
  const bool ok = budget_.admit(camera, stamp);
  for (const auto& [cam, t] : budget_.takeDropped()) {
    if (cam == camera && stampKey(t) == stampKey(stamp)) continue;  // this candidate itself: skipped below
    FrameCounts& c = counts_[cam];
    --c.kept;
    ++c.skipped_load;
    ++c.budget;
    dropped_.insert({cam, stampKey(t)});
    to_remove_.push_back({cam, t});
  }
  if (!ok) {
    FrameCounts& c = counts_[camera];
    ++c.skipped_load;
    ++c.budget;
  }
  return ok;
}

std::vector<std::pair<int, double>> FrameSelection::takeDropped() {
  std::vector<std::pair<int, double>> out;
  out.swap(to_remove_);
  return out;
}

bool FrameSelection::discard(int camera, double stamp) { return dropped_.erase({camera, stampKey(stamp)}) > 0; }

long long FrameSelection::key(double stamp) { return stampKey(stamp); }

int FrameSelection::sharing() const { return static_cast<int>(rows_.openCameras().size()); }

void FrameSelection::candidate(int camera, PendingFrame frame, const RowSpan& row, std::vector<SelectedFrame>* out) {
  // The cameras in open rows share detection; a frame of a row already closed: its row's.
  int n = sharing();
  if (n == 0) n = std::max(1, static_cast<int>(row.cameras.size()));
  FrameCounts& c = counts_[camera];
  if (!load_.keep(camera, frame.stamp, n)) {
    ++c.skipped_load;
  } else if (admitted(camera, frame.stamp)) {
    ++counts_[camera].kept;
    out->push_back({camera, std::move(frame), row.segment, false});
  }
}

void FrameSelection::dropWaiting(int camera, std::deque<PendingFrame>::iterator it) {
  auto& w = waiting_[camera];
  waiting_bytes_ -= std::min(waiting_bytes_, bytesOf(*it));
  FrameCounts& c = counts_[camera];
  --c.waiting;
  ++(rows_.seen() ? c.outside_sweep : c.not_chosen);
  w.erase(it);
}

void FrameSelection::evict(double) {
  const double wait = rows_.seen() ? std::min(options_.sweep_wait, options_.max_wait) : options_.max_wait;
  for (auto& [camera, w] : waiting_) {
    if (w.empty()) continue;
    const double newest = w.back().stamp;
    while (!w.empty() && (w.size() > options_.max_frames || w.front().stamp < newest - wait))
      dropWaiting(camera, w.begin());
  }
  while (waiting_bytes_ > options_.max_bytes) {
    int oldest_camera = -1;
    double oldest = kInf;
    for (auto& [camera, w] : waiting_)
      if (!w.empty() && w.front().stamp < oldest) {
        oldest = w.front().stamp;
        oldest_camera = camera;
      }
    if (oldest_camera < 0) break;
    dropWaiting(oldest_camera, waiting_[oldest_camera].begin());
  }
}

std::vector<SelectedFrame> FrameSelection::offer(int camera, PendingFrame frame) {
  std::vector<SelectedFrame> out;
  newest_ = std::max(newest_, frame.stamp);
  rows_.forget(newest_);
  FrameCounts& c = counts_[camera];
  const long long k = key(frame.stamp);
  if (named_[camera].count(k)) {
    if (delivered_[camera].insert(k).second) {
      ++c.named;
      out.push_back({camera, std::move(frame), std::string(), true});
    } else {
      ++c.not_chosen;  // the same frame twice
    }
  } else if (const RowSpan* row = rows_.at(camera, frame.stamp)) {
    const RowSpan r = *row;
    candidate(camera, std::move(frame), r, &out);
  } else {
    waiting_bytes_ += bytesOf(frame);
    waiting_[camera].push_back(std::move(frame));
    ++c.waiting;
  }
  evict(newest_);
  return out;
}

std::vector<SelectedFrame> FrameSelection::name(int camera, double stamp) {
  std::vector<SelectedFrame> out;
  const long long k = key(stamp);
  if (!named_[camera].insert(k).second) return out;  // named twice (a repeated record)
  auto& w = waiting_[camera];
  for (auto it = w.begin(); it != w.end(); ++it) {
    if (key(it->stamp) != k) continue;
    PendingFrame f = std::move(*it);
    waiting_bytes_ -= std::min(waiting_bytes_, bytesOf(f));
    w.erase(it);
    FrameCounts& c = counts_[camera];
    --c.waiting;
    ++c.named;
    delivered_[camera].insert(k);
    out.push_back({camera, std::move(f), std::string(), true});
    break;
  }
  return out;
}

std::vector<SelectedFrame> FrameSelection::rowStarted(const RowSpan& row) {
  std::vector<SelectedFrame> out;
  rows_.start(row);
  RowSpan r = row;
  r.end = kInf;
  for (int camera : row.cameras) {
    auto& w = waiting_[camera];
    for (auto it = w.begin(); it != w.end();) {
      if (it->stamp >= r.start) {
        PendingFrame f = std::move(*it);
        waiting_bytes_ -= std::min(waiting_bytes_, bytesOf(f));
        it = w.erase(it);
        --counts_[camera].waiting;
        candidate(camera, std::move(f), r, &out);
      } else if (named_[camera].empty() && !rows_.at(camera, it->stamp)) {
        // Before this row and in none: between rows (no capture log names this camera's frames).
        const auto off = it - w.begin();
        dropWaiting(camera, it);
        it = w.begin() + off;
      } else {
        ++it;
      }
    }
  }
  return out;
}

void FrameSelection::rowEnded(const std::string& key, double start, double end, const std::vector<int>& cameras,
                              const std::string& segment) {
  rows_.end(key, start, end, cameras, segment);
}

void FrameSelection::queueFull(const SelectedFrame& f) {
  FrameCounts& c = counts_[f.camera];
  if (f.needed) {
    --c.named;
  } else {
    // dropped by the budget between its selection and its submission (another camera's frame
    // thinned it): counted skipped then already
    if (dropped_.erase({f.camera, key(f.frame.stamp)})) return;
    --c.kept;
    budget_.forget(f.camera, f.frame.stamp);
  }
  ++c.skipped_load;
}

void FrameSelection::flush() {
  for (auto& [camera, w] : waiting_)
    while (!w.empty()) dropWaiting(camera, w.begin());
}

bool FrameSelection::decide(int camera, double stamp, std::string* segment) {
  FrameCounts& c = counts_[camera];
  const long long k = key(stamp);
  if (named_[camera].count(k)) {
    if (delivered_[camera].insert(k).second) {
      ++c.named;
      return true;
    }
    ++c.not_chosen;
    return false;
  }
  if (const RowSpan* row = rows_.at(camera, stamp)) {
    if (!load_.keep(camera, stamp, static_cast<int>(row->cameras.size()))) {
      ++c.skipped_load;
      return false;
    }
    if (!admitted(camera, stamp)) return false;
    ++counts_[camera].kept;
    if (segment) *segment = row->segment;
    return true;
  }
  ++(rows_.seen() ? c.outside_sweep : c.not_chosen);
  return false;
}

bool FrameSelection::isNamed(int camera, double stamp) const {
  auto it = named_.find(camera);
  return it != named_.end() && it->second.count(key(stamp)) > 0;
}

FrameCounts FrameSelection::counts(int camera) const {
  auto it = counts_.find(camera);
  return it == counts_.end() ? FrameCounts() : it->second;
}

std::string frameAccountingTable(const std::vector<std::string>& names, const std::vector<FrameCounts>& counts,
                                 const std::vector<int>& received, const std::vector<int>& undecodable) {
  std::string s;
  char line[256];
  std::snprintf(line, sizeof(line), "%-8s %9s %9s %9s %9s %9s %9s %9s  %s\n", "camera", "received", "detected",
                "skip_load", "outside", "unchosen", "undecod", "waiting", "accounted");
  s += line;
  for (size_t c = 0; c < names.size(); ++c) {
    const FrameCounts& f = counts[c];
    const int u = c < undecodable.size() ? undecodable[c] : 0;
    const int r = c < received.size() ? received[c] : 0;
    const bool ok = f.total() + u == r;
    std::snprintf(line, sizeof(line), "%-8s %9d %9d %9d %9d %9d %9d %9d  %s\n", names[c].c_str(), r, f.detected(),
                  f.skipped_load, f.outside_sweep, f.not_chosen, u, f.waiting,
                  ok ? "yes" : ("NO: " + std::to_string(r - f.total() - u) + " unaccounted").c_str());
    s += line;
  }
  for (size_t c = 0; c < names.size(); ++c)
    if (counts[c].budget) {
      std::snprintf(line, sizeof(line), "%s: %d of skip_load dropped or skipped to keep sweep.max_images\n",
                    names[c].c_str(), counts[c].budget);
      s += line;
    }
  return s;
}

}  // namespace turntable_calibration
