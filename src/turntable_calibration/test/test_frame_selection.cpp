// Which frames of the free-running cameras are detected (frame_selection.h, ROS-free): the
// capture log's named frames (stop-and-go), the sweep log's row spans, the even load rule under a
// simulated detector, the bounded wait, and every frame counted once.
#include "turntable_calibration/calibration_config.h"
#include "turntable_calibration/frame_selection.h"

#include <turntable_calibration_core/exceptions.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <numeric>
#include <set>

using namespace turntable_calibration;

namespace {

PendingFrame frame(double s, cv::Mat image = cv::Mat()) { return PendingFrame{s, "id", image}; }

RowSpan row(const std::string& key, double start, std::vector<int> cameras, const std::string& segment = "") {
  RowSpan r;
  r.key = key;
  r.start = start;
  r.cameras = std::move(cameras);
  r.segment = segment;
  return r;
}

void expectAccounted(const FrameSelection& f, int camera, int offered) {
  const FrameCounts c = f.counts(camera);
  EXPECT_EQ(c.total(), offered) << "camera " << camera << ": named " << c.named << " kept " << c.kept << " skipped "
                                << c.skipped_load << " outside " << c.outside_sweep << " not chosen " << c.not_chosen
                                << " waiting " << c.waiting;
}

RowSpan row_span_for_test(const std::string& key, double start, std::vector<int> cameras) {
  return row(key, start, std::move(cameras));
}

}  // namespace

// Stop-and-go: only the frames the capture log names come out, whichever arrives first (the
// selection of before issue 32, unchanged).
TEST(FrameSelection, CaptureLogNamedFramesComeOutWhicheverArrivesFirst) {
  FrameSelectionOptions o;
  o.max_wait = 1.0;
  o.max_frames = 10;
  FrameSelection f(o);
  EXPECT_TRUE(f.offer(0, frame(10.000)).empty());
  EXPECT_TRUE(f.offer(0, frame(10.033)).empty());
  auto got = f.name(0, 10.033);  // the log after the frame
  ASSERT_EQ(got.size(), 1u);
  EXPECT_DOUBLE_EQ(got[0].frame.stamp, 10.033);
  EXPECT_TRUE(got[0].needed);                    // never skipped
  EXPECT_TRUE(f.name(0, 10.033).empty());        // a repeated record: nothing twice
  EXPECT_TRUE(f.name(0, 11.0).empty());          // the log before the frame
  got = f.offer(0, frame(11.0));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(f.offer(0, frame(11.0)).empty());  // the same frame again (counted not chosen)
  EXPECT_TRUE(f.offer(1, frame(11.0)).empty());  // another camera's frame of that stamp waits
  for (int k = 1; k <= 40; ++k) f.offer(0, frame(11.0 + k / 30.0));
  const FrameCounts c = f.counts(0);
  EXPECT_EQ(c.not_chosen, 1 + 1 + 40 - 10);      // 10.000, the repeat, all but the 10 newest
  EXPECT_EQ(c.named, 2);
  EXPECT_EQ(c.waiting, 10);
  expectAccounted(f, 0, 2 + 1 + 1 + 40);
  EXPECT_TRUE(f.isNamed(0, 10.033));
  EXPECT_FALSE(f.isNamed(0, 10.000));
  EXPECT_FALSE(f.sweepSeen());
  f.flush();
  EXPECT_EQ(f.counts(0).waiting, 0);
  EXPECT_EQ(f.counts(0).not_chosen, 32 + 10);
  EXPECT_EQ(f.counts(1).not_chosen, 1);
}

TEST(SweepRows, OpenAndClosedSpansOfTheirCameras) {
  SweepRows rows(4, 10.0);
  rows.start(row("r1", 100.0, {0, 1}));
  EXPECT_TRUE(rows.seen());
  ASSERT_NE(rows.at(0, 100.0), nullptr);             // closed at its start
  EXPECT_NE(rows.at(1, 1e6), nullptr);               // open: everything after
  EXPECT_EQ(rows.at(2, 101.0), nullptr);             // a camera it does not want
  EXPECT_EQ(rows.at(0, 99.999), nullptr);            // before
  EXPECT_EQ(rows.openCameras(), (std::set<int>{0, 1}));
  EXPECT_TRUE(rows.end("r1", 100.0, 105.0, {0, 1}, ""));
  EXPECT_NE(rows.at(0, 105.0), nullptr);             // closed at its end
  EXPECT_EQ(rows.at(0, 105.001), nullptr);
  EXPECT_TRUE(rows.openCameras().empty());
  rows.start(row("r1", 100.0, {0, 1}));              // a repeated record changes nothing
  EXPECT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows.at(0, 106.0), nullptr);
  // An "end" whose start was lost: its span from the record's own start.
  EXPECT_TRUE(rows.end("r2", 110.0, 112.0, {2}, "board1"));
  ASSERT_NE(rows.at(2, 111.0), nullptr);
  EXPECT_EQ(rows.at(2, 111.0)->segment, "board1");
  EXPECT_FALSE(rows.end("r3", 0.0, 113.0, {2}, ""));  // nothing to close, no start: nothing
  // Forgotten once closed long enough ago (of the newest frame's stamp); at most 4 kept.
  rows.forget(115.5);
  EXPECT_EQ(rows.at(0, 101.0), nullptr);
  EXPECT_NE(rows.at(2, 111.0), nullptr);
  for (int k = 0; k < 10; ++k) {
    rows.start(row("s" + std::to_string(k), 200.0 + k, {0}));
    rows.end("s" + std::to_string(k), 0.0, 200.5 + k, {0}, "");
  }
  EXPECT_EQ(rows.size(), 4u);
  EXPECT_NE(rows.at(0, 209.2), nullptr);
  EXPECT_EQ(rows.at(0, 200.2), nullptr);
}

// Frames and records cross: a frame before its row's "start" record waits for it; a frame
// between rows, or after the last, is outside the sweep; the row gives its placement.
TEST(FrameSelection, RowSpansChooseCandidatesWhicheverArrivesFirst) {
  FrameSelection f;  // offline-like: no load rule (every candidate kept)
  int offered = 0;
  auto offer = [&](double s) {
    ++offered;
    return f.offer(0, frame(s));
  };
  EXPECT_TRUE(offer(9.9).empty());              // before any record: waits
  EXPECT_TRUE(offer(10.02).empty());            // its row's record is late: waits
  auto got = f.rowStarted(row("a", 10.0, {0}, "board0"));
  ASSERT_EQ(got.size(), 1u);                    // 10.02 now; 9.9 fell before the row
  EXPECT_DOUBLE_EQ(got[0].frame.stamp, 10.02);
  EXPECT_EQ(got[0].segment, "board0");
  EXPECT_FALSE(got[0].needed);
  EXPECT_EQ(f.counts(0).outside_sweep, 1);
  EXPECT_EQ(offer(10.05).size(), 1u);           // in the open row: at once
  f.rowEnded("a", 10.0, 10.1, {0}, "board0");
  EXPECT_TRUE(offer(10.15).empty());            // after the end: waits for a next row ...
  EXPECT_TRUE(f.rowStarted(row("b", 10.5, {1})).empty());  // ... a row of another camera: still waits
  EXPECT_EQ(f.rowStarted(row("c", 10.6, {0})).size(), 0u);  // a later row of its own: outside
  EXPECT_EQ(f.counts(0).outside_sweep, 2);
  EXPECT_EQ(offer(10.61).size(), 1u);
  EXPECT_EQ(f.counts(1).total(), 0);
  expectAccounted(f, 0, offered);
  EXPECT_EQ(f.counts(0).kept, 3);
}

// The wait is bounded in count, in bytes and in age; what it pushes out is counted.
TEST(FrameSelection, WaitBoundedInCountBytesAndAge) {
  FrameSelectionOptions o;
  o.max_frames = 8;
  o.max_bytes = 5 * 100 * 100;  // five 100x100 mono8 frames
  o.max_wait = 2.0;
  o.sweep_wait = 0.3;
  FrameSelection f(o);
  const cv::Mat img(100, 100, CV_8UC1, cv::Scalar(0));
  int offered = 0;
  for (int k = 0; k < 60; ++k) {
    for (int c = 0; c < 3; ++c) {
      f.offer(c, frame(k / 30.0, img.clone()));
      ++offered;
    }
    EXPECT_LE(f.waitingBytes(), o.max_bytes);
  }
  int waiting = 0;
  for (int c = 0; c < 3; ++c) waiting += f.counts(c).waiting;
  EXPECT_EQ(waiting, 5);
  // Count: without the byte bound at most 8 a camera.
  FrameSelectionOptions o2 = o;
  o2.max_bytes = size_t(1) << 30;
  FrameSelection g(o2);
  for (int k = 0; k < 60; ++k) g.offer(0, frame(k / 30.0, img.clone()));
  EXPECT_EQ(g.counts(0).waiting, 8);
  EXPECT_EQ(g.counts(0).not_chosen, 52);
  // Age: once a sweep log is seen, a frame in no row waits sweep_wait only.
  FrameSelection h(o2);
  h.rowStarted(row("r", 100.0, {1}));
  for (int k = 0; k < 60; ++k) h.offer(0, frame(k / 30.0, img.clone()));
  EXPECT_LE(h.counts(0).waiting, 10);          // 0.3 s of 30 Hz
  EXPECT_EQ(h.counts(0).outside_sweep + h.counts(0).waiting, 60);
  int total = 0;
  for (int c = 0; c < 3; ++c) total += f.counts(c).total();
  EXPECT_EQ(total, offered);
}

// The even skip rule: a fixed rate of r of a 30 Hz camera keeps frames whose gaps are 1/r
// rounded to whole frame periods, with the mean exactly 1/r; a frame after a pause is kept at
// once but earns no burst.
TEST(LoadRule, KeepsEvenlySpreadFramesAtTheRate) {
  LoadRuleOptions o;
  o.max_frames_per_second = 4.0;
  LoadRule rule(o);
  std::vector<double> kept;
  for (int k = 0; k < 30 * 60; ++k) {
    const double t = 100.0 + k / 30.0;
    if (rule.keep(0, t, 1)) kept.push_back(t);
  }
  EXPECT_NEAR(static_cast<double>(kept.size()) / 60.0, 4.0, 0.05);
  for (size_t i = 1; i < kept.size(); ++i) {
    const double gap = kept[i] - kept[i - 1];
    EXPECT_TRUE(std::abs(gap - 7 / 30.0) < 1e-6 || std::abs(gap - 8 / 30.0) < 1e-6) << gap;  // 7.5 frames
  }
  // A pause of 10 s: the next frame is kept, then the rate goes on (no catching up).
  std::vector<double> after;
  for (int k = 0; k < 30; ++k)
    if (rule.keep(0, 200.0 + k / 30.0, 1)) after.push_back(200.0 + k / 30.0);
  ASSERT_FALSE(after.empty());
  EXPECT_DOUBLE_EQ(after[0], 200.0);
  EXPECT_LE(after.size(), 5u);
  // Shared: the same rate over cameras... a cap above the frame rate keeps every frame.
  LoadRuleOptions all;
  LoadRule none(all);
  for (int k = 0; k < 100; ++k) EXPECT_TRUE(none.keep(3, k / 30.0, 8));
  EXPECT_EQ(none.rate(8), std::numeric_limits<double>::infinity());
}

// Live: 8 cameras at 30 Hz (240 frames/s) into a simulated detector of 20 frames/s with a
// queue of 32. The rule adapts to the throughput: the queue never overflows after the start,
// the kept frames share detection equally and are spread evenly over the row, and every frame
// is counted once.
TEST(FrameSelection, AdaptsToTheDetectionThroughputEvenlyOverTheSweep) {
  const int cameras = 8;
  const double capacity = 20.0, rate = 30.0, seconds = 60.0;
  FrameSelectionOptions o;
  o.load.adaptive = true;
  o.load.queue_capacity = 32;
  FrameSelection f(o);
  std::vector<int> all;
  for (int c = 0; c < cameras; ++c) all.push_back(c);
  f.rowStarted(row("r", 0.0, all));
  std::deque<double> queue;  // the detector's queue (its frames' stamps)
  size_t completed = 0, overflow = 0, overflow_late = 0;
  double credit = 0.0;
  std::vector<std::vector<double>> kept(cameras);
  const double dt = 1.0 / rate;
  for (int k = 0; k < static_cast<int>(seconds * rate); ++k) {
    const double t = k * dt;
    // The detector completes `capacity` frames a second while it has work.
    credit += capacity * dt;
    while (credit >= 1.0 && !queue.empty()) {
      queue.pop_front();
      ++completed;
      credit -= 1.0;
    }
    if (queue.empty()) credit = std::min(credit, 1.0);
    f.observeDetection(t, completed, queue.size());
    for (int c = 0; c < cameras; ++c) {
      for (auto& s : f.offer(c, frame(t + 0.001 * c))) {
        if (queue.size() >= o.load.queue_capacity) {
          f.queueFull(s);
          ++overflow;
          if (t > 5.0) ++overflow_late;
          continue;
        }
        queue.push_back(s.frame.stamp);
        kept[c].push_back(s.frame.stamp);
      }
    }
  }
  EXPECT_EQ(overflow_late, 0u) << overflow << " overflows in all";
  // Detection kept busy: the kept rate is the throughput (within 10 %) after the first seconds.
  size_t late = 0;
  for (int c = 0; c < cameras; ++c)
    late += std::count_if(kept[c].begin(), kept[c].end(), [](double s) { return s > 10.0; });
  EXPECT_NEAR(late / (seconds - 10.0), capacity, 0.1 * capacity);
  EXPECT_NEAR(f.load().throughput(), capacity, 0.15 * capacity);
  for (int c = 0; c < cameras; ++c) {
    // shared equally ...
    const auto n = std::count_if(kept[c].begin(), kept[c].end(), [](double s) { return s > 10.0; });
    EXPECT_NEAR(n / (seconds - 10.0), capacity / cameras, 0.15 * capacity / cameras) << "camera " << c;
    // ... and spread evenly: after the start every gap is within a frame period or two of the mean
    std::vector<double> gaps;
    for (size_t i = 1; i < kept[c].size(); ++i)
      if (kept[c][i - 1] > 10.0) gaps.push_back(kept[c][i] - kept[c][i - 1]);
    ASSERT_GT(gaps.size(), 20u);
    const double mean = std::accumulate(gaps.begin(), gaps.end(), 0.0) / gaps.size();
    for (double g : gaps) EXPECT_LT(std::abs(g - mean), 2.0 * dt + 1e-9) << "camera " << c << " gap " << g;
    // every frame counted once
    expectAccounted(f, c, static_cast<int>(seconds * rate));
    EXPECT_EQ(f.counts(c).kept, static_cast<int>(kept[c].size()));
    EXPECT_GT(f.counts(c).skipped_load, 0);
  }
}

// Rows of 1.2 s with 0.8 s between them (a serpentine's turns): the rate is held between rows,
// so each row's frames are spread over the whole row, not crowded at its start.
TEST(FrameSelection, RowsWithTurnsBetweenThemAreEachCoveredEvenly) {
  const int cameras = 8;
  const double capacity = 20.0, rate = 30.0, dt = 1.0 / rate;
  FrameSelectionOptions o;
  o.load.adaptive = true;
  o.load.queue_capacity = 32;
  FrameSelection f(o);
  std::vector<int> all;
  for (int c = 0; c < cameras; ++c) all.push_back(c);
  std::deque<double> queue;
  size_t completed = 0;
  double credit = 0.0;
  int first_half = 0, second_half = 0, offered = 0;
  for (int k = 0; k < static_cast<int>(120 * rate); ++k) {
    const double t = k * dt;
    const double u = std::fmod(t, 2.0);
    const int row = static_cast<int>(t / 2.0);
    if (k == static_cast<int>(std::round(row * 2.0 * rate)))  // the row's start record, just before it
      for (auto& s : f.rowStarted(row_span_for_test("r" + std::to_string(row), row * 2.0, all))) queue.push_back(s.frame.stamp);
    if (k == static_cast<int>(std::round((row * 2.0 + 1.25) * rate)))
      f.rowEnded("r" + std::to_string(row), row * 2.0, row * 2.0 + 1.2, all, "");
    credit += capacity * dt;
    while (credit >= 1.0 && !queue.empty()) {
      queue.pop_front();
      ++completed;
      credit -= 1.0;
    }
    if (queue.empty()) credit = std::min(credit, 1.0);
    f.observeDetection(t, completed, queue.size());
    for (int c = 0; c < cameras; ++c) {
      ++offered;
      for (auto& s : f.offer(c, frame(t + 0.001 * c))) {
        if (queue.size() >= o.load.queue_capacity) {
          f.queueFull(s);
          continue;
        }
        queue.push_back(s.frame.stamp);
        if (t > 20.0) ++(u < 0.6 ? first_half : second_half);
      }
    }
  }
  ASSERT_GT(first_half + second_half, 500);
  EXPECT_LT(std::abs(first_half - second_half), 0.15 * (first_half + second_half))
      << first_half << " in the rows' first halves, " << second_half << " in their second";
  int total = 0;
  for (int c = 0; c < cameras; ++c) total += f.counts(c).total();
  EXPECT_EQ(total, offered);
}

// A frame the capture log names is never subject to the load rule, even inside a row.
TEST(FrameSelection, NamedFramesAreNeverSkipped) {
  FrameSelectionOptions o;
  o.load.max_frames_per_second = 1.0;
  FrameSelection f(o);
  f.rowStarted(row("r", 0.0, {0}));
  int detected = 0, needed = 0;
  for (int k = 0; k < 30; ++k) {
    const double t = k / 30.0;
    if (k % 5 == 0) f.name(0, t);
    for (const auto& s : f.offer(0, frame(t))) {
      ++detected;
      needed += s.needed;
    }
  }
  EXPECT_EQ(needed, 6);
  EXPECT_EQ(f.counts(0).named, 6);
  EXPECT_EQ(detected, 6 + f.counts(0).kept);
  EXPECT_LE(f.counts(0).kept, 2);
  expectAccounted(f, 0, 30);
}

// Offline (calibrate_bag): the whole log first, then each frame decided; every frame of a row
// by default, sweep.max_frames_per_second when given.
TEST(FrameSelection, OfflineDecidesEveryFrameOfTheRowsOrTheCap) {
  for (const double cap : {0.0, 5.0}) {
    FrameSelectionOptions o;
    o.max_rows = 0;
    o.load.max_frames_per_second = cap;
    FrameSelection f(o);
    for (int r = 0; r < 50; ++r) {  // 50 rows of 2 s, 1 s apart: more than a live node keeps
      f.rowStarted(row("r" + std::to_string(r), 3.0 * r, {0, 1}, r % 2 ? "board1" : "board0"));
      f.rowEnded("r" + std::to_string(r), 3.0 * r, 3.0 * r + 2.0, {0, 1}, "");
    }
    f.name(1, 0.5);
    int in_rows = 0, detected = 0;
    std::string segment;
    for (int k = 0; k < 150 * 30; ++k) {
      const double t = k / 30.0;
      if (std::fmod(t, 3.0) <= 2.0) ++in_rows;
      detected += f.decide(0, t, &segment);
    }
    EXPECT_EQ(segment, "board1");
    if (cap == 0.0) {
      EXPECT_EQ(detected, in_rows);
      EXPECT_EQ(f.counts(0).skipped_load, 0);
    } else {
      EXPECT_NEAR(detected, 50 * 2 * cap, 50 * 1.0);  // at most one extra per row (the first)
      EXPECT_EQ(f.counts(0).skipped_load, in_rows - detected);
    }
    EXPECT_EQ(f.counts(0).outside_sweep, 150 * 30 - in_rows);
    expectAccounted(f, 0, 150 * 30);
    EXPECT_TRUE(f.decide(1, 0.5));  // named
    EXPECT_EQ(f.counts(1).named, 1);
  }
}

// The detection budget: a long sweep keeps at most its share a camera, spread evenly over the
// whole sweep (not the first frames), named frames untouched, every frame accounted; live, the
// drops reach the caller (stored ones removed, results of queued ones discarded).
TEST(DetectionBudget, KeepsAtMostItsShareEvenlyOverTheWholeSweep) {
  DetectionBudget b(100);
  int admitted = 0;
  std::set<long long> kept;
  for (int k = 0; k < 30 * 600; ++k) {  // 10 minutes at 30 Hz
    const double t = k / 30.0;
    if (b.admit(0, t)) {
      ++admitted;
      kept.insert(std::llround(t * 1e9));
    }
    for (const auto& [c, d] : b.takeDropped()) {
      EXPECT_EQ(c, 0);
      EXPECT_EQ(kept.erase(std::llround(d * 1e9)), 1u) << "dropped " << d << " s, never kept";
    }
    ASSERT_LE(b.kept(0), 100u);
  }
  EXPECT_EQ(kept.size(), b.kept(0));
  EXPECT_GE(kept.size(), 50u);  // at least half the budget left after a thinning
  // Evenly: every 60 s of the sweep holds its share (10 % of the kept), within a frame or two.
  std::vector<int> per_minute(10, 0);
  for (long long k : kept) ++per_minute[std::min<long long>(9, k / 60000000000LL)];
  for (int m = 0; m < 10; ++m)
    EXPECT_NEAR(per_minute[m], kept.size() / 10.0, 2.0) << "minute " << m;
  EXPECT_GT(b.spacing(0), 5.0);  // 600 s over 50-100 frames
  // A camera of its own, and no budget at all.
  EXPECT_TRUE(b.admit(1, 3.0));
  DetectionBudget none(0);
  for (int k = 0; k < 1000; ++k) EXPECT_TRUE(none.admit(0, k * 0.01));
}

TEST(FrameSelection, TheBudgetDropsStoredAndQueuedDetectionsAndCountsThem) {
  FrameSelectionOptions o;
  o.max_images_per_camera = 200;
  FrameSelection f(o);
  f.rowStarted(row("r0", 0.0, {0}));
  const double named = 370 / 30.0 + 0.001;
  f.name(0, named);  // the capture log names one frame: never dropped
  std::set<long long> stored, queued;  // what a node holds: detected, and still in detection
  int offered = 0;
  for (int k = 0; k < 30 * 120; ++k) {  // two minutes at 30 Hz: 3600 candidates
    const double t = k / 30.0 + 0.001;
    ++offered;
    for (auto& s : f.offer(0, frame(t))) queued.insert(std::llround(s.frame.stamp * 1e9));
    if (k % 7 == 6) {  // detection completes in batches: results of dropped frames are discarded
      for (long long q : queued)
        if (!f.discard(0, q * 1e-9)) stored.insert(q);
      queued.clear();
    }
    for (const auto& [c, t0] : f.takeDropped()) {
      const long long key = std::llround(t0 * 1e9);
      if (stored.erase(key)) EXPECT_TRUE(f.discard(c, t0));  // removed from the store
    }
  }
  for (long long q : queued)
    if (!f.discard(0, q * 1e-9)) stored.insert(q);
  const FrameCounts c = f.counts(0);
  EXPECT_LE(stored.size(), 201u);
  EXPECT_GE(stored.size(), 101u);
  EXPECT_EQ(static_cast<int>(stored.size()), c.kept + c.named);
  EXPECT_EQ(c.named, 1);
  EXPECT_EQ(stored.count(std::llround(named * 1e9)), 1u);
  EXPECT_GT(c.budget, 3000);
  EXPECT_EQ(c.skipped_load, c.budget);  // no load cap offline-like here: every skip is the budget's
  expectAccounted(f, 0, offered);
  const std::string table = frameAccountingTable({"cam0"}, {c}, {offered}, {0});
  EXPECT_NE(table.find("to keep sweep.max_images"), std::string::npos) << table;
  // The configuration shares sweep.max_images among the free-running cameras.
  const std::string cfg =
      "board: {inner_corners: [9, 6], square_size: 0.05}\n"
      "cameras:\n  - {name: cam0, image_topic: /cam0/image_raw, free_running: true}\n"
      "  - {name: cam1, image_topic: /cam1/image_raw, free_running: true}\n"
      "  - {name: cam2, image_topic: /cam2/image_raw}\n";
  EXPECT_EQ(parseCalibrationConfig(cfg, "t").frames.max_images_per_camera, 10000u);
  EXPECT_EQ(parseCalibrationConfig(cfg + "sweep: {max_images: 3000}\n", "t").frames.max_images_per_camera, 1500u);
  EXPECT_EQ(parseCalibrationConfig(cfg + "sweep: {max_images: 0}\n", "t").frames.max_images_per_camera, 0u);
  try {
    parseCalibrationConfig(cfg + "sweep: {max_images: -5}\n", "t.yaml");
    FAIL() << "max_images -5 accepted";
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("sweep.max_images"), std::string::npos) << e.what();
  }
}

// Live, a frame is selected under the lock and submitted after it: another camera's frame can thin
// it away in between; when the queue then has no room for it, it is not counted twice.
TEST(FrameSelection, AFrameDroppedBeforeItsSubmissionIsCountedOnce) {
  FrameSelectionOptions o;
  o.max_images_per_camera = 4;
  FrameSelection f(o);
  f.rowStarted(row("r0", 0.0, {0}));
  std::vector<SelectedFrame> held;
  int offered = 0;
  for (int k = 0; k < 5; ++k) {  // the fifth thins the first four: two of them are dropped
    ++offered;
    for (auto& s : f.offer(0, frame(0.1 + k / 30.0))) held.push_back(std::move(s));
  }
  const auto drops = f.takeDropped();
  ASSERT_FALSE(drops.empty());
  for (const auto& s : held) f.queueFull(s);  // none of them found room
  const FrameCounts c = f.counts(0);
  EXPECT_EQ(c.kept, 0) << "kept " << c.kept << " skipped " << c.skipped_load;
  EXPECT_EQ(c.skipped_load, offered);
  expectAccounted(f, 0, offered);
}

TEST(FrameSelection, AccountingTableAddsUp) {
  FrameCounts a;
  a.kept = 10;
  a.skipped_load = 5;
  a.outside_sweep = 2;
  const std::string t = frameAccountingTable({"cam0", "cam1"}, {a, FrameCounts()}, {18, 3}, {1, 0});
  EXPECT_NE(t.find("cam0"), std::string::npos);
  EXPECT_NE(t.find("yes"), std::string::npos);
  EXPECT_NE(t.find("NO: 3 unaccounted"), std::string::npos) << t;
}

TEST(SolverConfig, SweepKeys) {
  const std::string base =
      "board: {inner_corners: [9, 6], square_size: 0.05}\n"
      "cameras:\n  - {name: cam0, image_topic: /cam0/image_raw, free_running: true}\n";
  auto c = parseCalibrationConfig(base, "t");
  EXPECT_EQ(c.sweep_log_topic, "/sequencer/sweep_log");
  EXPECT_EQ(c.frames.load.max_frames_per_second, 0.0);
  c = parseCalibrationConfig(base + "sweep: {log_topic: /s, max_frames_per_second: 6, wait_s: 0.2, wait_buffer_mb: 64}\n", "t");
  EXPECT_EQ(c.sweep_log_topic, "/s");
  EXPECT_DOUBLE_EQ(c.frames.load.max_frames_per_second, 6.0);
  EXPECT_DOUBLE_EQ(c.frames.sweep_wait, 0.2);
  EXPECT_EQ(c.frames.max_bytes, size_t(64) << 20);
  for (const auto& [bad, key] : std::vector<std::pair<std::string, std::string>>{
           {"sweep: {max_frames_per_second: -1}\n", "sweep.max_frames_per_second"},
           {"sweep: {wait_s: 0}\n", "sweep.wait_s"},
           {"sweep: {max_fps: 3}\n", "sweep.max_fps"}}) {
    try {
      parseCalibrationConfig(base + bad, "t.yaml");
      FAIL() << bad << " accepted";
    } catch (const FileFormatError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
