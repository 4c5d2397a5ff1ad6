// calibrate_bag: the offline calibration from rosbags (no ROS master).
//
//   rosrun turntable_calibration calibrate_bag --bag FILE [--bag FILE ...] --config FILE --output DIR
//   rosrun turntable_calibration calibrate_bag --observations DIR/observations.yaml --config FILE --output DIR
//   rosrun turntable_calibration calibrate_bag --verify DIR/calibration.yaml (--bag FILE | --observations FILE) ...
//
// Then, unless --no-report, the report (calibration_report DIR: DIR/report/index.html, also for a
// refused calibration); the last line is the one-sentence verdict (calibration_report's).
//
// Exit codes: 0 calibrated (--verify: every camera unchanged); 1 cannot calibrate or verify
// (reason printed, no verdict); 2 bad arguments or configuration; 3 unreadable bag; 4 (--verify)
// a camera changed.
#include "turntable_calibration/bag_repair.h"
#include "turntable_calibration/calibration_config.h"
#include "turntable_calibration/calibration_session.h"
#include "turntable_calibration/clock_offset.h"
#include "turntable_calibration/frame_selection.h"
#include "turntable_calibration/console.h"
#include "turntable_calibration/message_adapter.h"
#include "turntable_calibration/results_io.h"
#include "turntable_calibration/verification_run.h"

#include <turntable_calibration_core/exceptions.h>

#include <turntable_calibration_core/command_line.h>

#include <boost/program_options.hpp>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

using namespace turntable_calibration;

namespace {

namespace po = boost::program_options;
namespace fs = std::filesystem;

struct Args {
  std::vector<std::string> bags;
  std::string config, output, observations;
  std::string verify;              // --verify: the calibration.yaml to verify against
  double false_alarm_rate = 0.01;  // --false-alarm-rate
  int threads = 0;
  bool report = true;
};

// Exits 0 after --help, 2 on an unknown option, a bad value or a missing one.
Args parseArgs(int argc, char** argv) {
  Args a;
  po::options_description opts(
      "usage: calibrate_bag --bag FILE [--bag FILE ...] --config FILE --output DIR [--threads N] [--no-report]\n"
      "       calibrate_bag --observations FILE --config FILE --output DIR [--no-report]\n"
      "       calibrate_bag --verify CALIBRATION.yaml (--bag FILE ... | --observations FILE) --config FILE --output DIR\n"
      "Calibrates the turntable rig offline from bags (sequencer bags or plain `rosbag record` of the\n"
      "joint states and the images); writes calibration.yaml, camera_info YAMLs, a Kalibr camchain and\n"
      "the observations into DIR, the sequencer's predicted.yaml when the bag carries it, then the\n"
      "report (DIR/report/index.html) and a one-sentence verdict. No ROS master is needed.\n\noptions");
  opts.add_options()
      ("bag", po::value<std::vector<std::string>>(&a.bags)->composing(), "a bag to read (repeat for several)")
      ("observations", po::value<std::string>(&a.observations), "solve again from a saved observations.yaml instead")
      ("config", po::value<std::string>(&a.config), "the calibration configuration YAML (required)")
      ("output", po::value<std::string>(&a.output), "the folder the results go to (required)")
      ("verify", po::value<std::string>(&a.verify),
       "verify this calibration.yaml with the data instead of calibrating: per camera 'unchanged' or 'changed' "
       "(a chi-square test of its pose change), written to DIR/verification.yaml; exit 4 when a camera changed")
      ("false-alarm-rate", po::value<double>(&a.false_alarm_rate),
       "with --verify: the probability of calling an unchanged camera changed (default 0.01)")
      ("threads", po::value<int>(&a.threads), "detection threads (default: the configuration's detection_threads)")
      ("no-report", "do not write the report (DIR/report/index.html, calibration_report's); the verdict is still printed")
      ("help,h", "this help");
  const po::variables_map vm = turntable_calibration::parseCommandLine("calibrate_bag", opts, argc, argv);
  a.report = !vm.count("no-report");
  if ((a.bags.empty() && a.observations.empty()) || a.config.empty() || a.output.empty()) {
    std::fprintf(stderr, "calibrate_bag: --config, --output and --bag or --observations are required\n");
    std::cerr << opts << "\n";
    std::exit(2);
  }
  if (!(a.false_alarm_rate > 0.0 && a.false_alarm_rate < 0.5)) {
    std::fprintf(stderr, "calibrate_bag: --false-alarm-rate must lie in (0, 0.5), e.g. 0.01\n");
    std::exit(2);
  }
  if (a.threads < 0) {
    std::fprintf(stderr, "calibrate_bag: --threads must not be negative (0: the configuration's)\n");
    std::exit(2);
  }
  return a;
}

// Opens a bag; an unindexed bag (the recorder was killed before closing it) or a truncated one
// (an interrupted copy) is reindexed into a temporary copy by reindex_bag, and what is readable
// is used.
std::unique_ptr<ReadableBag> openBag(const std::string& path) {
  auto bag = std::make_unique<ReadableBag>(path);
  if (!bag->problem().empty()) {
    std::fprintf(stderr, "%s: %s; reindexed a copy and using what is readable\n", path.c_str(), bag->problem().c_str());
    rosbag::View v(bag->bag());
    std::fprintf(stderr, "%s: %u messages readable after reindexing (%.1f s of data); the rest of the file is lost\n",
                 path.c_str(), v.size(), v.size() ? (v.getEndTime() - v.getBeginTime()).toSec() : 0.0);
  }
  return bag;
}

// A view of a bag's messages on `topics` (all when empty), from its index.
std::unique_ptr<rosbag::View> viewOf(ReadableBag& b, const std::vector<std::string>& topics = {}) {
  if (topics.empty()) return std::make_unique<rosbag::View>(b.bag());
  return std::make_unique<rosbag::View>(b.bag(), rosbag::TopicQuery(topics));
}

// One message of the bag other than an image, decoded by the thread that read it and applied to
// the session in bag-time order once the bag is read.
struct SmallMessage {
  enum Kind { kJoint, kPredicted, kCaptureLog, kCameraInfo, kSweepLog } kind;
  ros::Time time;          // bag time
  size_t chunk = 0, index = 0;  // ties broken by the bag's order
  sensor_msgs::JointState::ConstPtr joint;
  std::string predicted;
  std::optional<CaptureEntry> entry;
  std::optional<SweepEntry> sweep;
  sensor_msgs::CameraInfo::ConstPtr info;
  int camera = -1;
};

// An image of a free-running camera: used only when the capture log names it or a row of the
// sweep log wants it (frame_selection.h), which the logs can say after the image; read again (its
// chunk only) once the whole logs are known.
struct DeferredImage {
  int camera;
  double stamp;            // header stamp, else bag time
  ros::Time time;          // bag time
  size_t bag;              // of the bags read
};

std::string describeBag(const std::vector<std::unique_ptr<ReadableBag>>& bags) {
  std::map<std::string, std::pair<std::string, size_t>> topics;
  for (const auto& b : bags) {
    const auto v = viewOf(*b);
    for (const auto* c : v->getConnections()) topics[c->topic].first = c->datatype;
    for (const auto& m : *v) ++topics[m.getTopic()].second;
  }
  std::string s;
  for (const auto& [t, info] : topics) s += "    " + t + " (" + info.first + ", " + std::to_string(info.second) + " messages)\n";
  return s.empty() ? "    (nothing: the bag is empty)\n" : s;
}

// calibration_report's program: beside this install's lib folder (the workspace's merged
// install), else through rosrun.
std::vector<std::string> reportCommand(const std::string& dir, bool verdict_only) {
  std::vector<std::string> cmd{"rosrun", "calibration_report", "calibration_report"};
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path sibling = self.parent_path().parent_path() / "calibration_report" / "calibration_report";
    if (::access(sibling.c_str(), X_OK) == 0) cmd = {sibling.string()};
  }
  cmd.push_back(dir);
  if (verdict_only) cmd.push_back("--verdict-only");
  return cmd;
}

// The report of the result folder (or, with --no-report, only its verdict), by calibration_report:
// its progress lines and the verdict appear here. A report that cannot be written is a warning:
// the results themselves are complete.
void reportAndVerdict(const std::string& dir, bool report) {
  std::cout.flush();
  std::fflush(stdout);
  std::fflush(stderr);
  std::vector<std::string> cmd = reportCommand(dir, !report);
  std::vector<char*> argv;
  for (auto& a : cmd) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string again = "rosrun calibration_report calibration_report " + dir;
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, argv[0], nullptr, nullptr, argv.data(), environ);
  if (rc != 0) {
    std::fprintf(stderr, "calibrate_bag: warning: cannot run %s (%s), so no report and no verdict; the results are "
                 "complete: %s gives them\n", cmd[0].c_str(), std::strerror(rc), again.c_str());
    return;
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    std::fprintf(stderr, "calibrate_bag: warning: the %s could not be written (calibration_report %s); the results "
                 "are complete: %s tries again\n", report ? "report" : "verdict",
                 WIFEXITED(status) ? ("exit code " + std::to_string(WEXITSTATUS(status))).c_str() : "killed",
                 again.c_str());
}

// The sequencer's prediction beside the results: the bag's, or (solving again from a saved
// observations.yaml) the predicted.yaml beside it.
void writePredictedBeside(const std::string& output, const std::string& text) {
  if (text.empty()) return;
  try {
    std::fprintf(stderr, "the sequencer's predicted 1-sigma written to %s\n", writePredicted(output, text).c_str());
  } catch (const CalibrationError& e) {
    std::fprintf(stderr, "warning: predicted.yaml not written: %s\n", e.what());
  }
}

// --verify: the stored calibration held, the board pose estimated, a verdict per camera.
int verify(const Args& args, const PreparedData& data) {
  VerificationOptions opt;
  opt.false_alarm_rate = args.false_alarm_rate;
  VerificationRun run;
  try {
    run = runVerification(args.verify, data, opt, args.output);
  } catch (const CalibrationError& e) {
    std::fprintf(stderr, "calibrate_bag: cannot verify: %s\n", e.what());
    return 1;
  }
  std::cout << verificationTable(run.result);
  if (!run.kept.empty()) std::cout << "previous verification kept as " << run.kept << "\n";
  std::cout << "verification written to " << run.written << "\n";
  if (run.result.anyChanged()) {
    std::cout << "RESULT: a camera changed since " << args.verify << "; calibrate again before measuring\n";
    return 4;
  }
  std::cout << "RESULT: every verified camera is unchanged\n";
  return 0;
}

// What the calibration reads, from the bags or a saved observations.yaml.
struct Inputs {
  PreparedData data;
  std::vector<std::string> clock_warnings, clock_refusals;  // from the bag's header stamps and record times
  std::string predicted;  // the text of the sequencer's predicted.yaml, if any
};

// The calibration configuration into *config; the exit code when it cannot be read.
std::optional<int> loadConfig(const Args& args, CalibrationConfig* config) {
  try {
    *config = loadCalibrationConfig(args.config);
  } catch (const CalibrationError& e) {
    std::fprintf(stderr, "calibrate_bag: configuration error: %s\n", e.what());
    return 2;
  }
  return std::nullopt;
}

// The configuration's lens model (and held parameters) where it names one: the point of a
// solve from saved detections is often another model than the one they were saved with.
void useConfiguredLensModels(const CalibrationConfig& config, const std::string& config_path, PreparedData& data) {
  for (auto& s : data.cameras) {
    const int c = config.cameraIndex(s.name);
    if (c >= 0) {  // the camera's time (clock offset, line delay): the configuration's
      s.time_offset_s = config.cameras[c].time_offset_s;
      s.rolling_shutter_line_delay_us = config.cameras[c].rolling_shutter_line_delay_us;
    }
    if (c < 0 || !config.cameras[c].model_given) continue;
    const CameraConfig& cc = config.cameras[c];
    if (cc.model == s.model && cc.auto_model == s.choose_model && cc.fixed == s.fixed) continue;
    std::fprintf(stderr, "%s: model %s from %s (the observations were saved with %s)\n", s.name.c_str(),
                 cc.auto_model ? "auto" : toString(cc.model).c_str(), config_path.c_str(), toString(s.model).c_str());
    s.model = cc.model;
    s.choose_model = cc.auto_model;
    s.fixed = cc.fixed;
    // A start in another lens model's coefficients is no start for this one: the data sheet's
    // focal length and principal point stay, the distortion starts at zero.
    if (s.initial.distortion_model != distortionModelOf(s.model)) s.initial.dist.fill(0.0);
  }
}

// The predicted.yaml beside a saved observations.yaml (unless it is the output folder's own):
// its text, or empty.
std::string readPredictedBesideObservations(const Args& args) {
  std::string predicted;
  std::error_code ec;
  const fs::path beside = fs::path(args.observations).parent_path() / "predicted.yaml";
  if (fs::is_regular_file(beside, ec) &&
      !fs::equivalent(beside.parent_path().empty() ? "." : beside.parent_path(), args.output, ec))
    try {
      predicted = readFileText(beside.string());
    } catch (const CalibrationError& e) {
      std::fprintf(stderr, "warning: %s\n", e.what());
    }
  return predicted;
}

// --observations: the saved detections into *in, with the configuration's lens models; the exit
// code when they cannot be read.
std::optional<int> readSavedObservations(const Args& args, const CalibrationConfig& config, Inputs* in) {
  try {
    in->data = readObservations(args.observations);
  } catch (const CalibrationError& e) {
    std::fprintf(stderr, "calibrate_bag: %s\n", e.what());
    return 2;
  }
  std::fprintf(stderr, "%zu observations of %zu cameras read from %s\n", in->data.observations.size(),
               in->data.cameras.size(), args.observations.c_str());
  useConfiguredLensModels(config, args.config, in->data);
  in->predicted = readPredictedBesideObservations(args);
  return std::nullopt;
}

// Every bag opened into *bags; the exit code when one cannot be.
std::optional<int> openBags(const std::vector<std::string>& paths, std::vector<std::unique_ptr<ReadableBag>>* bags) {
  try {
    for (const auto& b : paths) bags->push_back(openBag(b));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate_bag: %s\n", e.what());
    return 3;
  }
  return std::nullopt;
}

// Which topics are there?
std::set<std::string> presentTopics(const std::vector<std::unique_ptr<ReadableBag>>& bags) {
  std::set<std::string> present;
  for (const auto& b : bags) {
    const auto v = viewOf(*b);
    for (const auto* c : v->getConnections()) present.insert(c->topic);
  }
  return present;
}

// A bag of `rosbag record /camN/image_raw/compressed` for a configured /camN/image_raw: use
// the compressed sub-topic and say so.
void useCompressedImageTopics(const std::set<std::string>& present, CalibrationConfig& config) {
  for (auto& c : config.cameras) {
    if (!present.count(c.image_topic) && present.count(c.image_topic + "/compressed")) {
      std::fprintf(stderr, "%s: %s is not in the bag; using %s/compressed (sensor_msgs/CompressedImage)\n",
                   c.name.c_str(), c.image_topic.c_str(), c.image_topic.c_str());
      c.image_topic += "/compressed";
    }
  }
}

// The topics the configuration names that the bags lack, and what they hold: exit code 1 when any.
std::optional<int> refuseMissingTopics(const CalibrationConfig& config, const std::set<std::string>& present,
                                       const std::vector<std::unique_ptr<ReadableBag>>& bags) {
  std::vector<std::string> missing;
  if (!present.count(config.joint_states_topic)) missing.push_back(config.joint_states_topic + " (turntable joint states)");
  for (const auto& c : config.cameras)
    if (!present.count(c.image_topic)) missing.push_back(c.image_topic + " (images of " + c.name + ")");
  if (missing.empty()) return std::nullopt;
  std::string m;
  for (const auto& s : missing) m += "    " + s + "\n";
  std::fprintf(stderr, "calibrate_bag: the bag(s) lack topics the configuration names:\n%sThe bag(s) hold:\n%s",
               m.c_str(), describeBag(bags).c_str());
  return 1;
}

// A bag of a continuous sweep (a sweep log) with pairing.mode standstill: every frame was taken
// at speed and would be refused as moving. Exit code 2 (the configuration).
std::optional<int> refuseStandstillSweep(const CalibrationConfig& config, const std::set<std::string>& present) {
  if (!present.count(config.sweep_log_topic) || config.pairing.mode == PairingMode::kMoving) return std::nullopt;
  std::fprintf(stderr, "calibrate_bag: configuration error: the bag(s) hold a continuous sweep's log (%s: the frames "
               "were taken while the turntable turned) but the solver configuration's pairing.mode is standstill, "
               "which refuses every such frame as moving: set pairing.mode: moving in the solver configuration\n",
               config.sweep_log_topic.c_str());
  return 2;
}

// The topics read from the bags, and which camera an image or camera_info topic is of.
struct BagTopics {
  std::map<std::string, int> info_camera, image_camera;
  std::vector<std::string> all;     // joint states, capture log, prediction, every camera's info and images
  std::vector<std::string> images;  // every camera's images
};

BagTopics bagTopics(const CalibrationConfig& config) {
  BagTopics t;
  for (size_t c = 0; c < config.cameras.size(); ++c) {
    t.info_camera[config.cameras[c].camera_info_topic] = static_cast<int>(c);
    t.image_camera[config.cameras[c].image_topic] = static_cast<int>(c);
  }
  t.all = {config.joint_states_topic, config.capture_log_topic, kPredictedTopic, config.sweep_log_topic};
  for (const auto& c : config.cameras) {
    t.all.push_back(c.camera_info_topic);
    t.all.push_back(c.image_topic);
    t.images.push_back(c.image_topic);
  }
  return t;
}

// The images on the configured topics of every bag.
size_t countImages(const std::vector<std::unique_ptr<ReadableBag>>& bags, const std::vector<std::string>& images) {
  size_t total = 0;
  for (const auto& b : bags) total += viewOf(*b, images)->size();
  return total;
}

// One read of the bags: the images are decoded by the thread that read them and queued for
// detection, so detection overlaps the decompression of the other chunks; the joint states,
// camera_info and the sequencer's capture log are decoded there too (small) and applied in
// bag-time order once the bag is read.
struct BagRead {
  BagRead(const CalibrationConfig& config_, CalibrationSession& session_, const BagTopics& topics_, size_t total,
          int threads)
      : config(config_), session(session_), topics(topics_), clocks(config_.clock),
        frames(offlineSelection(config_)), pool(config_.placements, config_.detection, threads),
        bar("detecting", total) {
    clocks.setHistory(std::numeric_limits<double>::infinity());  // a bag: the whole recording
  }
  // Offline: every row of the log kept, every candidate detected unless sweep.max_frames_per_second.
  static FrameSelectionOptions offlineSelection(const CalibrationConfig& config) {
    FrameSelectionOptions o = config.frames;
    o.max_rows = 0;
    o.load.adaptive = false;
    return o;
  }

  // An image read: counted, its clock sample taken; a free-running camera's deferred, a
  // duplicate skipped, else queued for detection (submit blocks while the queue is full).
  void onImage(const BagMessage& m, int c, bool second_read);
  // Any message read: an image (onImage), else a small message kept for applySmall.
  void onMessage(const BagMessage& m);
  // A small message applied to the session, the clocks and the capture log's choice.
  void applySmall(const SmallMessage& s);

  const CalibrationConfig& config;
  CalibrationSession& session;
  const BagTopics& topics;
  int bad_joint_msgs = 0, zero_stamps = 0;
  ClockOffsetMonitor clocks;
  FrameSelection frames;  // free-running cameras: the frames the capture log names or the sweep log's rows want
  std::set<std::pair<int, long long>> selected;  // (camera, stamp in ns) of the frames read again
  int sweep_records = 0, bad_sweep_records = 0;
  std::string sweep_problem;
  std::string joint_problem;
  DetectionPool pool;
  ProgressBar bar;
  std::mutex mutex;  // guards what follows, the session, the clocks and the bar
  size_t read = 0;
  std::map<std::pair<int, long long>, int> seen;
  int duplicate_images = 0;
  std::vector<SmallMessage> small;
  std::vector<DeferredImage> deferred;
  size_t current_bag = 0;  // the bag being read (of its deferred frames)
  std::string predicted;   // the sequencer's prediction: a resumed run's, the last
};

void BagRead::onImage(const BagMessage& m, int c, bool second_read) {
  DecodedImage decoded = decodeMessageImage(m);  // the adapter the node uses too
  double stamp = decoded.stamp;
  if (stamp == 0.0) stamp = m.getTime().toSec();
  std::unique_lock<std::mutex> lock(mutex);
  if (!second_read) {
    session.countImage(c);
    ++read;
    if (decoded.stamp != 0.0) clocks.addCamera(c, decoded.stamp, m.getTime().toSec());
    if (config.cameras[c].free_running) {
      deferred.push_back({c, stamp, m.getTime(), current_bag});
      bar.update(read);
      return;
    }
  } else if (!selected.count({c, std::llround(stamp * 1e9)})) {
    return;  // another frame of the same bag time
  }
  if (++seen[{c, std::llround(stamp * 1e9)}] > 1) {
    ++duplicate_images;
    bar.update(read);
    return;
  }
  if (decoded.gray.empty()) {
    DetectionRecord d;
    d.camera = c;
    d.stamp = stamp;
    d.reason = m.getTopic() + ": " + decoded.error;
    session.addDetection(d);
  } else {
    char id[128];
    std::snprintf(id, sizeof(id), "%s@%.6f", config.cameras[c].name.c_str(), stamp);
    lock.unlock();
    pool.submit(c, stamp, id, std::move(decoded.gray));
    lock.lock();
  }
  for (auto& d : pool.takeResults()) session.addDetection(d);
  bar.update(read, std::to_string(pool.processed()) + " detected");
}

void BagRead::onMessage(const BagMessage& m) {
  const std::string& topic = m.getTopic();
  if (const auto it = topics.image_camera.find(topic); it != topics.image_camera.end())
    return onImage(m, it->second, false);
  SmallMessage s;
  s.time = m.getTime();
  if (topic == config.joint_states_topic) {
    s.kind = SmallMessage::kJoint;
    if (!(s.joint = m.instantiate<sensor_msgs::JointState>())) return;
  } else if (topic == kPredictedTopic) {
    s.kind = SmallMessage::kPredicted;
    const auto text = m.instantiate<std_msgs::String>();
    if (!text) return;
    s.predicted = text->data;
  } else if (topic == config.capture_log_topic) {
    s.kind = SmallMessage::kCaptureLog;
    if (!(s.entry = decodeMessageCaptureRecord(m))) return;  // CaptureRecord, or the old SequencerProgress
  } else if (topic == config.sweep_log_topic) {
    s.kind = SmallMessage::kSweepLog;
    const auto rec = m.instantiate<turntable_calibration_msgs::SweepRecord>();
    std::string problem;
    if (!rec || !(s.sweep = decodeSweepRecord(*rec, &problem))) {
      std::lock_guard<std::mutex> lock(mutex);
      ++bad_sweep_records;
      if (sweep_problem.empty()) sweep_problem = rec ? problem : "not a turntable_calibration_msgs/SweepRecord";
      return;
    }
  } else if (const auto ci = topics.info_camera.find(topic); ci != topics.info_camera.end()) {
    s.kind = SmallMessage::kCameraInfo;
    s.camera = ci->second;
    if (!(s.info = m.instantiate<sensor_msgs::CameraInfo>())) return;
  } else {
    return;
  }
  s.chunk = m.chunk();
  s.index = m.index();
  std::lock_guard<std::mutex> lock(mutex);
  small.push_back(std::move(s));
}

void BagRead::applySmall(const SmallMessage& s) {
  switch (s.kind) {
    case SmallMessage::kJoint: {
      std::string problem;
      auto js = decodeJointState(*s.joint, config.outer_joint, config.inner_joint, &problem);
      if (!js) {
        ++bad_joint_msgs;
        if (joint_problem.empty()) joint_problem = problem;
        return;
      }
      if (js->stamp == 0.0) { ++zero_stamps; js->stamp = s.time.toSec(); }
      else clocks.addReference(js->stamp, s.time.toSec());  // bag time = arrival at the recorder
      session.joints().add(js->stamp, js->outer, js->inner, js->outer_velocity, js->inner_velocity);
      return;
    }
    case SmallMessage::kPredicted:
      predicted = s.predicted;  // a resumed run's: the last
      return;
    case SmallMessage::kCaptureLog: {
      const int c = config.cameraIndex(s.entry->camera);
      if (c >= 0 && !s.entry->segment.empty()) session.setPlacement(c, s.entry->image_stamp, s.entry->segment);
      if (c >= 0 && config.cameras[c].free_running) frames.name(c, s.entry->image_stamp);
      return;
    }
    case SmallMessage::kSweepLog: {
      ++sweep_records;
      RowSpan row;
      row.key = s.sweep->key;
      row.segment = s.sweep->segment;
      row.start = s.sweep->start;
      for (const auto& name : s.sweep->cameras) {
        const int c = config.cameraIndex(name);
        if (c >= 0 && config.cameras[c].free_running) row.cameras.push_back(c);
      }
      if (s.sweep->state == "start") frames.rowStarted(row);
      else frames.rowEnded(row.key, s.sweep->start, s.sweep->end, row.cameras, row.segment);
      return;
    }
    case SmallMessage::kCameraInfo: {
      std::array<double, 9> K;
      for (int k = 0; k < 9; ++k) K[k] = s.info->K[k];
      session.addCameraInfo(s.camera, s.info->width, s.info->height, K, s.info->D);
      return;
    }
  }
}

// One pass over each bag (ReadableBag::readInParallel: its chunks read and decompressed once,
// over the threads), its small messages applied in bag-time order after it. Returns the notes
// to print after the progress bar.
std::vector<std::string> readEveryBag(BagRead& r, const std::vector<std::unique_ptr<ReadableBag>>& bags,
                                      const std::vector<std::string>& paths, int read_threads) {
  std::vector<std::string> read_notes;  // printed after the progress bar
  for (size_t i = 0; i < bags.size(); ++i) {
    ReadableBag* b = bags[i].get();
    r.current_bag = i;
    r.small.clear();
    const ReadableBag::ReadReport rep =
        b->readInParallel(read_threads, r.topics.all, [&r](const BagMessage& m) { r.onMessage(m); });
    if (!rep.summary.empty()) read_notes.push_back(rep.summary + ", their images detected meanwhile");
    if (!rep.lost.empty())
      read_notes.push_back("WARNING: " + paths[i] +
                           ": chunks that cannot be decompressed were left out, the rest is used; lost" + rep.lost);
    std::sort(r.small.begin(), r.small.end(), [](const SmallMessage& x, const SmallMessage& y) {
      return x.time != y.time ? x.time < y.time : x.chunk != y.chunk ? x.chunk < y.chunk : x.index < y.index;
    });
    for (const auto& s : r.small) r.applySmall(s);
  }
  return read_notes;
}

// The free-running cameras' frames the capture log names or the sweep log's rows want (the logs
// of every bag: a split recording's record can be in the next bag; frame_selection.h), read again:
// their chunks only.
void readChosenFreeRunningFrames(BagRead& r, const std::vector<std::unique_ptr<ReadableBag>>& bags, int read_threads) {
  // The load rule takes each camera's frames in stamp order.
  std::stable_sort(r.deferred.begin(), r.deferred.end(), [](const DeferredImage& a, const DeferredImage& b) {
    return a.camera != b.camera ? a.camera < b.camera : a.stamp < b.stamp;
  });
  // Decided first, all bags (each camera in stamp order), so that the detection budget's drops
  // (frame_selection.h DetectionBudget) are known before any frame is read.
  for (const auto& d : r.deferred) {
    std::string segment;
    // Not chosen: taken while moving, or not the first after a settle; outside the sweep: in
    // no row; or skipped by sweep.max_frames_per_second or the budget (sweep.max_images).
    if (!r.frames.decide(d.camera, d.stamp, &segment)) continue;
    r.selected.insert({d.camera, stampKey(d.stamp)});
    if (!segment.empty()) r.session.setPlacement(d.camera, d.stamp, segment);
  }
  for (const auto& [c, t] : r.frames.takeDropped()) {
    r.selected.erase({c, stampKey(t)});
    r.frames.discard(c, t);
  }
  for (size_t i = 0; i < bags.size(); ++i) {
    std::vector<std::pair<ros::Time, ros::Time>> windows;
    std::vector<std::string> free_topics;
    for (const auto& d : r.deferred) {
      if (d.bag != i || !r.selected.count({d.camera, stampKey(d.stamp)})) continue;
      windows.push_back({d.time, d.time});
      free_topics.push_back(r.config.cameras[d.camera].image_topic);
    }
    if (windows.empty()) continue;
    std::sort(windows.begin(), windows.end());
    windows.erase(std::unique(windows.begin(), windows.end()), windows.end());
    std::sort(free_topics.begin(), free_topics.end());
    free_topics.erase(std::unique(free_topics.begin(), free_topics.end()), free_topics.end());
    bags[i]->readInParallel(read_threads, free_topics, [&](const BagMessage& m) {
      r.onImage(m, r.topics.image_camera.at(m.getTopic()), true);
    }, windows);
  }
}

// The read's warnings (joint states, duplicates, the read notes) and the last detections
// awaited; exit code 1 when there are no joint states or no images.
std::optional<int> finishDetection(BagRead& r, const std::vector<std::string>& read_notes) {
  const CalibrationConfig& config = r.config;
  if (r.session.joints().size() == 0) {
    std::fprintf(stderr, "calibrate_bag: no usable joint states on %s%s\n", config.joint_states_topic.c_str(),
                 r.joint_problem.empty() ? "" : (": " + r.joint_problem).c_str());
    return 1;
  }
  if (r.bad_sweep_records)
    std::fprintf(stderr, "warning: %d records on %s skipped: %s\n", r.bad_sweep_records,
                 config.sweep_log_topic.c_str(), r.sweep_problem.c_str());
  if (r.bad_joint_msgs)
    std::fprintf(stderr, "warning: %d joint-state messages skipped: %s\n", r.bad_joint_msgs, r.joint_problem.c_str());
  if (r.zero_stamps)
    std::fprintf(stderr, "warning: %d joint states had no header stamp; their bag time was used\n", r.zero_stamps);
  const auto& J = r.session.joints();
  if (J.duplicates() || J.out_of_order() || J.non_finite())
    std::fprintf(stderr, "warning: joint states: %d duplicate stamps dropped, %d out of order (sorted), %d NaN/inf refused\n",
                 J.duplicates(), J.out_of_order(), J.non_finite());
  r.pool.waitIdle();
  for (auto& d : r.pool.takeResults()) r.session.addDetection(d);
  r.bar.finish(std::to_string(r.pool.threads()) + " detection threads");
  for (const auto& n : read_notes) std::fprintf(stderr, "%s\n", n.c_str());
  if (r.duplicate_images)
    std::fprintf(stderr, "warning: %d images with a duplicate stamp were skipped\n", r.duplicate_images);
  if (r.read == 0) {
    std::fprintf(stderr, "calibrate_bag: the bag(s) hold no images on the configured topics\n");
    return 1;
  }
  return std::nullopt;
}

// Per camera: what a free-running camera's capture log chose, and its clock's verdict (printed,
// or kept in *in as a warning or a refusal).
void judgeCameras(BagRead& r, Inputs* in) {
  const CalibrationConfig& config = r.config;
  for (size_t c = 0; c < config.cameras.size(); ++c) {
    const std::string& name = config.cameras[c].name;
    if (config.cameras[c].free_running) {
      const int ci = static_cast<int>(c);
      const FrameCounts f = r.frames.counts(ci);
      if (f.detected() == 0)
        std::fprintf(stderr, "warning: %s is free-running (free_running: true) but no capture-log record on %s "
                     "names any of its frames%s: none of its %d frames is used (frames taken while the turntable "
                     "moved cannot be told apart without the sequencer's log)\n", name.c_str(),
                     config.capture_log_topic.c_str(),
                     r.frames.sweepSeen() ? (" and no row of " + config.sweep_log_topic + " wants them").c_str() : "",
                     f.total());
      else if (!r.frames.sweepSeen())
        std::fprintf(stderr, "%s (free-running): %d frames named by the capture log used, %d other frames not used\n",
                     name.c_str(), f.named, f.not_chosen);
      else {
        char budget[200] = "";
        if (f.budget)
          std::snprintf(budget, sizeof(budget), " (%d of them to keep sweep.max_images, %zu a camera: the rest one "
                        "per %.3f s, evenly over the sweep)", f.budget, r.frames.budget().perCamera(),
                        r.frames.budget().spacing(ci));
        std::fprintf(stderr, "%s (free-running, continuous sweep): %d frames in the rows detected, %d skipped by "
                     "sweep.max_frames_per_second%s, %d outside the rows; %d named by the capture log, %d not chosen\n",
                     name.c_str(), f.kept, f.skipped_load, budget, f.outside_sweep, f.named, f.not_chosen);
      }
      in->data.stats[c].skipped_load = f.skipped_load;
      in->data.stats[c].outside_sweep = f.outside_sweep;
      in->data.stats[c].not_chosen = f.not_chosen;
    }
    const ClockVerdict v = r.clocks.judge(static_cast<int>(c), name);
    if (v.refused) in->clock_refusals.push_back(v.message);
    else if (v.warn) in->clock_warnings.push_back(v.message);
    else if (!v.message.empty()) std::fprintf(stderr, "%s\n", v.message.c_str());
  }
}

// --bag: the bags read and their images detected into *in (config: the compressed image topics
// where the bags hold those); the exit code when they cannot be used.
std::optional<int> readBags(const Args& args, CalibrationConfig& config, Inputs* in) {
  // Reindexed copies of damaged bags are removed with the ReadableBag, on every way out.
  std::vector<std::unique_ptr<ReadableBag>> bags;
  const int threads = args.threads > 0 ? args.threads : config.detection_threads;
  const int read_threads = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (const auto rc = openBags(args.bags, &bags)) return rc;
  const std::set<std::string> present = presentTopics(bags);
  useCompressedImageTopics(present, config);
  CalibrationSession session(config);
  if (const auto rc = refuseMissingTopics(config, present, bags)) return rc;
  if (const auto rc = refuseStandstillSweep(config, present)) return rc;
  const BagTopics topics = bagTopics(config);
  BagRead r(config, session, topics, countImages(bags, topics.images), threads);
  const std::vector<std::string> read_notes = readEveryBag(r, bags, args.bags, read_threads);
  readChosenFreeRunningFrames(r, bags, read_threads);
  if (const auto rc = finishDetection(r, read_notes)) return rc;
  in->data = session.prepare();
  in->predicted = r.predicted;
  judgeCameras(r, in);
  return std::nullopt;
}

// Observations first: nothing detected is lost whatever happens next. Exit code 1 when they
// cannot be written.
std::optional<int> saveObservations(const Args& args, const CalibrationConfig& config, const PreparedData& data) {
  try {
    writeObservations(args.output, config, data);
  } catch (const CalibrationError& e) {
    std::fprintf(stderr, "calibrate_bag: %s\n", e.what());
    return 1;
  }
  return std::nullopt;
}

// Every camera's initial intrinsics, and where they come from: exit code 1 for a camera with no
// usable image.
std::optional<int> checkInitialIntrinsics(const PreparedData& data) {
  for (size_t c = 0; c < data.cameras.size(); ++c) {
    if (data.cameras[c].initial.width == 0) {
      std::fprintf(stderr, "calibrate_bag: camera '%s' has no usable image at all\n", data.cameras[c].name.c_str());
      return 1;
    }
    std::fprintf(stderr, "%s: initial intrinsics from %s\n", data.cameras[c].name.c_str(),
                 data.intrinsics_source[c].c_str());
  }
  return std::nullopt;
}

// The clocks' warnings printed; exit code 1 when a camera's clock is refused.
std::optional<int> refuseOnClocks(const Args& args, const Inputs& in) {
  for (const auto& w : in.clock_warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  if (in.clock_refusals.empty()) return std::nullopt;
  for (const auto& r : in.clock_refusals) std::fprintf(stderr, "calibrate_bag: refused: %s\n", r.c_str());
  std::fprintf(stderr, "calibrate_bag: the observations are saved in %s/observations.yaml\n", args.output.c_str());
  return 1;
}

// The solve, with its progress bar, into *result; exit code 1 when it cannot calibrate.
std::optional<int> solve(const CalibrationConfig& config, const PreparedData& data, CalibrationResult* result) {
  SolveOptions opt = config.solver;
  ProgressBar solve_bar("solving", static_cast<size_t>(opt.max_iterations));
  opt.progress = [&](int it, double cost) {
    char note[64];
    std::snprintf(note, sizeof(note), "cost %.6g", cost);
    solve_bar.update(static_cast<size_t>(it), note);
  };
  try {
    *result = calibrate(data.cameras, data.placements, data.observations, opt);
  } catch (const CalibrationError& e) {
    std::fprintf(stderr, "\ncalibrate_bag: cannot calibrate: %s\n", e.what());
    return 1;
  }
  solve_bar.finish(std::to_string(result->iterations) + " iterations");
  return std::nullopt;
}

// The summary, the results written, then the report and the verdict: the exit code.
int writeResultsAndReport(const Args& args, const CalibrationConfig& config, const PreparedData& data,
                          const CalibrationResult& result) {
  std::cout << summaryTable(data, result);
  try {
    const auto written = writeResults(args.output, config, data, result);
    for (const auto& w : written.warnings) std::cout << "WARNING: " << w << "\n";
    for (const auto& k : written.kept) std::cout << "previous result kept as " << k << "\n";
    std::cout << "results written to " << args.output << "/calibration.yaml\n";
  } catch (const CalibrationError& e) {
    std::fprintf(stderr, "calibrate_bag: %s\n", e.what());
    // A refused result (calibration_failed.yaml says why) gets its report and verdict too.
    if (!result.usable()) reportAndVerdict(args.output, args.report);
    return 1;
  }
  reportAndVerdict(args.output, args.report);
  return 0;
}

int run(const Args& args) {
  CalibrationConfig config;
  if (const auto rc = loadConfig(args, &config)) return *rc;
  Inputs in;
  if (const auto rc = args.observations.empty() ? readBags(args, config, &in) : readSavedObservations(args, config, &in))
    return *rc;
  if (!in.data.rejections.empty()) std::fprintf(stderr, "images not used:\n%s", rejectionReport(in.data).c_str());
  if (const auto rc = saveObservations(args, config, in.data)) return *rc;
  if (!args.verify.empty()) return verify(args, in.data);
  writePredictedBeside(args.output, in.predicted);
  if (const auto rc = checkInitialIntrinsics(in.data)) return *rc;
  if (const auto rc = refuseOnClocks(args, in)) return *rc;
  CalibrationResult result;
  if (const auto rc = solve(config, in.data, &result)) return *rc;
  for (const auto& w : in.clock_warnings) result.warnings.push_back(w);
  return writeResultsAndReport(args, config, in.data, result);
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parseArgs(argc, argv);
  try {
    return run(args);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate_bag: %s\n", e.what());
    return 1;
  }
}
