// Free-running cameras: which of their frames are used (one implementation for the calibration
// node and calibrate_bag; ROS-free).
//
// A free-running camera (`free_running: true` in the solver configuration: its driver publishes
// continuously, with no capture service) sends frames while the turntable moves, settles and
// stands. Two records of the sequencer say which frames the plan wants:
//
//  - stop-and-go, the capture log (/sequencer/capture_log): at each settled pose the sequencer
//    takes the first frame of that camera stamped (exposed) after the settle and names it
//    (capture_sequencer's Sequencer.capture). That frame is detected and never skipped; another
//    frame of the camera is not used ("not chosen"). Stamps are keyed to the nanosecond, as the
//    log records them.
//  - continuous sweep, the sweep log (/sequencer/sweep_log, turntable_calibration_msgs/SweepRecord):
//    a row's "start" record opens the span [start, ...) of the cameras it wants, its "end" (or
//    "aborted") record closes it at `end`. A frame of a wanted camera stamped in an open or closed
//    span is a candidate; a frame in no span is "outside the sweep".
//
// The load rule (LoadRule): detection cannot keep up with every camera at its full rate (8 x
// 30 Hz on 2 cores), so the candidates of each camera are thinned to r_c frames per second,
// spread evenly over the row: a camera's credit grows by r_c x (time between its frames, of
// their stamps) up to one frame, and a frame is kept when a whole frame of credit is there (the
// kept frames' gaps are 1/r_c rounded to whole frame periods, their mean exactly 1/r_c; never
// "first come until the queue is full"). Live, r_c is the measured detection throughput shared
// equally among the cameras in open rows, steered to keep the detection queue half full; an
// optional fixed cap (sweep.max_frames_per_second) bounds it. Offline every candidate is kept
// unless the cap is given. A frame the capture log names is never subject to it.
//
// Live, records and frames cross: a frame can arrive before the record that wants it. Frames in
// no known span wait here, bounded in count (per camera), in bytes (all cameras) and in age (of
// their stamps); a frame pushed out is counted not chosen (no sweep log seen) or outside the
// sweep (a sweep log seen). Row spans closed more than `forget_rows_after` s (of frame stamps)
// ago are forgotten, at most `max_rows` are kept: memory stays bounded however long the sweep.
//
// The detection budget (DetectionBudget, sweep.max_images): the load rule bounds the rate, not
// the count, and a detection costs memory until the solve (10-25 KB, and the solve ~50 KB an
// image): where detection keeps up with every frame (8 cameras x 30 Hz at 640x360), ten minutes
// kept 84 000 detections and the solve needed 1.7 GB. So each camera keeps at most its share of
// sweep.max_images of the row frames, spread evenly over the whole sweep (not the first ones):
// when a camera's kept frames exceed its share, a grid of slots over the stamps is laid (its
// spacing about twice the mean gap of the kept frames, then doubled as often as needed), each
// slot keeps its earliest frame, the others are dropped (their detections removed, or never made
// when still in the queue), and from then on a candidate whose slot is taken is skipped. The kept
// frames' spacing grows with the sweep's length, memory does not. Frames the capture log names
// are never subject to it. Dropped and skipped frames count as skipped by the load (FrameCounts::
// budget says how many of those were for the budget).
//
// Every frame offered ends in exactly one count: named (detected), kept by the load rule
// (detected), skipped by the load rule, outside the sweep, not chosen, or still waiting
// (FrameCounts::total() is the number offered).
#pragma once

#include <opencv2/core.hpp>

#include <cmath>
#include <cstddef>
#include <deque>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace turntable_calibration {

/// A stamp as the frame logs key it: whole nanoseconds (the capture log, the detection budget).
inline long long stampKey(double stamp) { return std::llround(stamp * 1e9); }

struct PendingFrame {
  double stamp = 0.0;
  std::string image_id;
  cv::Mat image;
};

/// One row of a continuous sweep (a SweepRecord's span), cameras as indices of the configuration.
struct RowSpan {
  std::string key;                 // the row's key in the plan (SweepRecord.key)
  std::string segment;             // board placement
  double start = 0.0;              // s (frame stamps in [start, end] are wanted)
  double end = std::numeric_limits<double>::infinity();  // open until the "end" record
  std::vector<int> cameras;
  bool open() const { return end == std::numeric_limits<double>::infinity(); }
  bool wants(int camera) const;
  bool covers(int camera, double stamp) const { return wants(camera) && stamp >= start && stamp <= end; }
};

/// The row spans of a sweep log, bounded (live) or all of them (offline: max_rows 0).
class SweepRows {
 public:
  explicit SweepRows(size_t max_rows = 32, double forget_after = 10.0)
      : max_rows_(max_rows), forget_after_(forget_after) {}
  /// A "start" record (a repeated one, same key and start, is ignored).
  void start(const RowSpan& row);
  /// An "end" / "aborted" record: closes the open row of that key (else the latest open row).
  /// A row whose start was never seen becomes the closed span [start, end] when start > 0.
  /// Returns false when there is nothing to close.
  bool end(const std::string& key, double start, double end, const std::vector<int>& cameras,
           const std::string& segment);
  /// The row wanting `camera` at `stamp`, or nullptr.
  const RowSpan* at(int camera, double stamp) const;
  /// Cameras wanted by open rows.
  std::set<int> openCameras() const;
  /// The latest start of any row (-inf: none).
  double latestStart() const { return latest_start_; }
  /// Rows closed before `newest_stamp - forget_after` are dropped (live).
  void forget(double newest_stamp);
  bool seen() const { return seen_; }
  size_t size() const { return rows_.size(); }

 private:
  void bound();
  size_t max_rows_;
  double forget_after_;
  std::deque<RowSpan> rows_;  // in order of their start
  double latest_start_ = -std::numeric_limits<double>::infinity();
  bool seen_ = false;
};

struct LoadRuleOptions {
  /// Per camera, at most this many frames per second of a row (0: no cap).
  double max_frames_per_second = 0.0;
  /// Adaptive (live): r_c follows the measured detection throughput. Off (offline): every
  /// candidate is kept unless the cap above is given.
  bool adaptive = false;
  /// The detection queue's capacity; the rate is steered to keep it half full.
  size_t queue_capacity = 32;
  /// Total frames per second before the first measurement.
  double initial_rate = 4.0;
  /// Each camera in an open row gets at least this (frames/s).
  double min_rate_per_camera = 0.2;
  /// Seconds (wall) between two measurements.
  double measure_period = 0.5;
};

/// The even skip rule (see the file comment).
class LoadRule {
 public:
  explicit LoadRule(LoadRuleOptions options = {});
  /// Keep this candidate of `camera` (stamps of that camera, in order), the frames of
  /// `sharing` cameras (those in open rows, >= 1) competing for detection?
  bool keep(int camera, double stamp, int sharing);
  /// The detector's progress at wall time `now`: frames completed so far, frames queued or
  /// being detected. Adapts the total rate (adaptive only) while `active` (candidates are coming:
  /// a row is open); between rows the rate is held and the measurement starts afresh.
  void observe(double now, size_t completed, size_t in_flight, bool active = true);
  /// Frames per second of one camera when `sharing` cameras compete (inf: every frame).
  double rate(int sharing) const;
  /// Total frames per second detection is given (inf: unlimited).
  double totalRate() const;
  /// The measured detection throughput (frames/s; 0 until measured).
  double throughput() const { return throughput_; }

 private:
  struct CameraState {
    bool started = false;
    double last = 0.0;
    double credit = 0.0;
  };
  LoadRuleOptions options_;
  std::map<int, CameraState> cameras_;
  double total_rate_;
  double throughput_ = 0.0;
  bool measuring_ = false;
  double last_time_ = 0.0;
  size_t last_completed_ = 0;
};

/// Each camera's row frames kept within a count, evenly over the sweep (see the file comment).
class DetectionBudget {
 public:
  /// At most `per_camera` kept frames per camera (0: no budget).
  explicit DetectionBudget(size_t per_camera = 0) : per_camera_(per_camera) {}
  /// A candidate the load rule kept: false when its slot holds a frame already (skip it), or
  /// when the thinning it caused dropped it. Frames admitted before and dropped now are in
  /// takeDropped().
  bool admit(int camera, double stamp);
  /// A frame admitted but not detected after all (the detection queue was full): forgotten.
  void forget(int camera, double stamp);
  /// The frames dropped since the last call: (camera, stamp).
  std::vector<std::pair<int, double>> takeDropped();
  /// s: a camera's slot spacing (0: no thinning yet).
  double spacing(int camera) const;
  size_t perCamera() const { return per_camera_; }
  size_t kept(int camera) const;

 private:
  struct Camera {
    double spacing = 0.0;
    std::map<long long, double> kept;  // ns key -> stamp, in order
    std::set<long long> slots;
  };
  void thin(int camera, Camera& c);
  size_t per_camera_;
  std::map<int, Camera> cameras_;
  std::vector<std::pair<int, double>> dropped_;
};

/// What became of a free-running camera's frames (per camera).
struct FrameCounts {
  int named = 0;           // named by the capture log: detected
  int kept = 0;            // in a row span, kept by the load rule: detected
  int skipped_load = 0;    // in a row span, skipped by the load rule (or the detection queue was full,
                           // or dropped or skipped to keep the detection budget)
  int budget = 0;          // of skipped_load: dropped or skipped to keep the budget (sweep.max_images)
  int outside_sweep = 0;   // in no row span (a sweep log was seen)
  int not_chosen = 0;      // named by no capture-log record (no sweep log seen)
  int waiting = 0;         // still waiting for a record
  int detected() const { return named + kept; }
  int total() const { return named + kept + skipped_load + outside_sweep + not_chosen + waiting; }
};

struct FrameSelectionOptions {
  LoadRuleOptions load;
  /// The wait for a record: a frame waits at most this long (s, of the stamps) ...
  double max_wait = 2.0;
  /// ... at most this many per camera ...
  size_t max_frames = 64;
  /// ... and the waiting frames of all cameras hold at most this many bytes of pixels.
  size_t max_bytes = size_t(256) << 20;
  /// Once a sweep log is seen, a frame in no span waits at most this long (s).
  double sweep_wait = 0.5;
  /// Row spans kept (0: all, offline) and forgotten this long (s) after their end.
  size_t max_rows = 32;
  double forget_rows_after = 10.0;
  /// The detection budget: row frames kept per camera (0: none; the configuration gives each
  /// free-running camera its share of sweep.max_images).
  size_t max_images_per_camera = 0;
};

/// A frame to detect, with the placement its record gives (empty: none).
struct SelectedFrame {
  int camera = 0;
  PendingFrame frame;
  std::string segment;
  bool needed = false;  // named by the capture log: never skipped (submit it blocking)
};

class FrameSelection {
 public:
  explicit FrameSelection(FrameSelectionOptions options = {});

  /// A frame of a free-running camera: the frames now to detect (this one, or none while it
  /// waits or when it is skipped; frames it pushed out of the wait are counted).
  std::vector<SelectedFrame> offer(int camera, PendingFrame frame);
  /// The capture log names (camera, stamp): the frame when it is already waiting.
  std::vector<SelectedFrame> name(int camera, double stamp);
  /// A sweep log's "start": the waiting frames it wants, through the load rule.
  std::vector<SelectedFrame> rowStarted(const RowSpan& row);
  /// A sweep log's "end" / "aborted" (see SweepRows::end).
  void rowEnded(const std::string& key, double start, double end, const std::vector<int>& cameras,
                const std::string& segment);
  /// A selected frame the detection queue had no room for: counted skipped by the load.
  void queueFull(const SelectedFrame& f);
  /// The budget's drops (camera, stamp) since the last call: the caller removes their stored
  /// detections (CalibrationSession::removeDetection) and calls discard() for each it removed.
  std::vector<std::pair<int, double>> takeDropped();
  /// A detection result of (camera, stamp): true when the budget dropped that frame (do not
  /// store it); the frame is forgotten then.
  bool discard(int camera, double stamp);
  const DetectionBudget& budget() const { return budget_; }
  /// The detector's progress (LoadRule::observe).
  void observeDetection(double now, size_t completed, size_t in_flight) {
    load_.observe(now, completed, in_flight, !rows_.openCameras().empty());
  }
  /// Every waiting frame decided (the end of the data): outside the sweep / not chosen.
  void flush();

  /// Offline (the whole log known first): what becomes of the frame (camera, stamp), offered in
  /// stamp order per camera. Counted like offer(). Returns true to detect it; *segment: its row's.
  bool decide(int camera, double stamp, std::string* segment = nullptr);

  bool isNamed(int camera, double stamp) const;
  FrameCounts counts(int camera) const;
  bool sweepSeen() const { return rows_.seen(); }
  const LoadRule& load() const { return load_; }
  const SweepRows& rows() const { return rows_; }
  /// Bytes of pixels waiting (all cameras).
  size_t waitingBytes() const { return waiting_bytes_; }

 private:
  static long long key(double stamp);
  static size_t bytesOf(const PendingFrame& f) { return f.image.total() * f.image.elemSize(); }
  // A candidate in `row`: kept (into *out) or skipped.
  void candidate(int camera, PendingFrame frame, const RowSpan& row, std::vector<SelectedFrame>* out);
  int sharing() const;
  void dropWaiting(int camera, std::deque<PendingFrame>::iterator it);
  void evict(double newest);

  // The load rule kept a candidate: through the budget (counts the drops it causes).
  bool admitted(int camera, double stamp);

  FrameSelectionOptions options_;
  SweepRows rows_;
  LoadRule load_;
  DetectionBudget budget_;
  std::set<std::pair<int, long long>> dropped_;        // dropped by the budget, not yet discarded
  std::vector<std::pair<int, double>> to_remove_;       // dropped, for the caller to remove
  std::map<int, std::set<long long>> named_;      // stamps the capture log named
  std::map<int, std::set<long long>> delivered_;  // named stamps whose frame was handed out
  std::map<int, std::deque<PendingFrame>> waiting_;
  size_t waiting_bytes_ = 0;
  std::map<int, FrameCounts> counts_;
  double newest_ = -std::numeric_limits<double>::infinity();
};

/// The frame accounting of each camera as a table (the node's and calibrate_bag's summary):
/// received = detected + skipped by load + outside the sweep + not chosen + not decodable.
std::string frameAccountingTable(const std::vector<std::string>& names, const std::vector<FrameCounts>& counts,
                                 const std::vector<int>& received, const std::vector<int>& undecodable);

}  // namespace turntable_calibration
