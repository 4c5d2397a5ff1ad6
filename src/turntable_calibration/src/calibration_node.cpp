#include "turntable_calibration/calibration_node.h"

#include "turntable_calibration/calibration_tf.h"
#include "turntable_calibration/console.h"
#include "turntable_calibration/message_adapter.h"
#include "turntable_calibration/results_io.h"
#include "turntable_calibration/verification_run.h"

#include <turntable_calibration_core/detection.h>
#include <turntable_calibration_core/exceptions.h>

#include <cv_bridge/cv_bridge.h>
#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/TransformStamped.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sensor_msgs/image_encodings.h>
#include <tf2_eigen/tf2_eigen.h>
#include <yaml-cpp/yaml.h>

#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <set>

namespace turntable_calibration {

namespace {

bool fileExists(const std::string& p) {
  struct stat st;
  return stat(p.c_str(), &st) == 0;
}

// Observations of a previous run, re-indexed to this configuration's cameras and placements.
void mergeLoaded(const PreparedData& loaded, const CalibrationConfig& config, PreparedData* into) {
  std::set<std::pair<int, long long>> have;
  for (const auto& o : into->observations) have.insert({o.camera, std::llround(o.stamp * 1e9)});
  for (const auto& o : loaded.observations) {
    const int c = config.cameraIndex(loaded.cameras[o.camera].name);
    const int p = config.placementIndex(loaded.placements[o.placement].name);
    if (c < 0 || p < 0) continue;
    if (!have.insert({c, std::llround(o.stamp * 1e9)}).second) continue;
    Observation m = o;
    m.camera = c;
    m.placement = p;
    into->observations.push_back(m);
    ++into->stats[c].used;
    if (into->cameras[c].initial.width == 0) into->cameras[c].initial = loaded.cameras[o.camera].initial;
  }
}

}  // namespace

CalibrationNode::CalibrationNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) : nh_(nh), pnh_(pnh), it_(nh) {
  readParameters();
  session_ = std::make_unique<CalibrationSession>(config_);
  clocks_ = std::make_unique<ClockOffsetMonitor>(config_.clock);
  undecodable_.assign(config_.cameras.size(), 0);
  submitted_.assign(config_.cameras.size(), 0);
  received_.assign(config_.cameras.size(), 0);
  raw_seen_.reset(new std::atomic<bool>[config_.cameras.size()]);
  compressed_announced_.reset(new std::atomic<bool>[config_.cameras.size()]);
  for (size_t c = 0; c < config_.cameras.size(); ++c) raw_seen_[c] = compressed_announced_[c] = false;
  constexpr size_t kDetectionQueue = 32;
  pool_ = std::make_unique<DetectionPool>(config_.placements, config_.detection, threads_, kDetectionQueue);
  {
    FrameSelectionOptions fo = config_.frames;
    fo.load.adaptive = true;  // live: the load rule follows the detection throughput
    fo.load.queue_capacity = kDetectionQueue;
    frames_ = std::make_unique<FrameSelection>(fo);
  }
  if (publish_debug_) {
    debug_pub_ = it_.advertise("calibration/debug_image", 1);
    pool_->on_detection = [this](const DetectionRecord& d, const cv::Mat& img) { debugImage(d, img); };
  }
  if (resume_ && fileExists(output_dir_ + "/observations.yaml")) {
    try {
      loaded_ = readObservations(output_dir_ + "/observations.yaml");
      ROS_INFO("reloaded %zu observations saved by a previous run from %s/observations.yaml", loaded_.observations.size(),
               output_dir_.c_str());
    } catch (const CalibrationError& e) {
      ROS_WARN("could not reload %s/observations.yaml (%s); starting empty", output_dir_.c_str(), e.what());
    }
  }
  if (fileExists(output_dir_ + "/calibration.yaml")) broadcastExisting(output_dir_ + "/calibration.yaml");

  joint_sub_ = nh_.subscribe(config_.joint_states_topic, 1000, &CalibrationNode::jointStateCallback, this);
  subscribeImages();
  for (size_t c = 0; c < config_.cameras.size(); ++c) {
    const int ci = static_cast<int>(c);
    info_subs_.push_back(nh_.subscribe<sensor_msgs::CameraInfo>(
        config_.cameras[c].camera_info_topic, 2,
        [this, ci](const sensor_msgs::CameraInfo::ConstPtr& m) { cameraInfoCallback(ci, m); }));
  }
  progress_sub_ = nh_.subscribe("/sequencer/progress", 10, &CalibrationNode::progressCallback, this);
  // CaptureRecord, or the SequencerProgress of an older sequencer / bag: the adapter reads both.
  log_sub_ = nh_.subscribe<topic_tools::ShapeShifter>(config_.capture_log_topic, 100,
                                                      &CalibrationNode::captureLogCallback, this);
  predicted_sub_ = nh_.subscribe(kPredictedTopic, 1, &CalibrationNode::predictedCallback, this);
  sweep_sub_ = nh_.subscribe(config_.sweep_log_topic, 100, &CalibrationNode::sweepLogCallback, this);
  status_pub_ = nh_.advertise<turntable_calibration_msgs::CalibrationStatus>("calibration/status", 1, true);
  solve_srv_ = nh_.advertiseService("calibration/solve", &CalibrationNode::solveService, this);
  verify_srv_ = nh_.advertiseService("calibration/verify", &CalibrationNode::verifyService, this);
  diagnostics_pub_ = nh_.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10);
  status_timer_ = nh_.createTimer(ros::Duration(1.0), &CalibrationNode::statusTimer, this);
  publishStatus();
  ROS_INFO("calibration node: %zu camera(s), board %dx%d of %.4f m, %d detection thread(s), results in %s",
           config_.cameras.size(), config_.placements[0].board.cols, config_.placements[0].board.rows,
           config_.placements[0].board.square_size, pool_->threads(), output_dir_.c_str());
}

CalibrationNode::~CalibrationNode() {
  if (auto_solve_thread_.joinable()) auto_solve_thread_.join();
}

void CalibrationNode::readParameters() {
  if (!pnh_.getParam("config", config_path_)) {
    ROS_FATAL("parameter ~config (the solver configuration YAML, e.g. config/solver.yaml) is required");
    throw std::runtime_error("missing parameter ~config");
  }
  try {
    config_ = loadCalibrationConfig(config_path_);
  } catch (const CalibrationError& e) {
    ROS_FATAL("~config: %s", e.what());
    throw;
  }
  std::string home = std::getenv("ROS_HOME") ? std::getenv("ROS_HOME") : std::string(std::getenv("HOME") ? std::getenv("HOME") : "/tmp") + "/.ros";
  pnh_.param<std::string>("output_dir", output_dir_, home + "/turntable_calibration");
  pnh_.param("auto_solve", auto_solve_, true);
  pnh_.param("resume", resume_, true);
  pnh_.param("publish_debug_image", publish_debug_, true);
  pnh_.param("detection_threads", threads_, config_.detection_threads);
  pnh_.param<std::string>("verify_calibration", verify_calibration_, output_dir_ + "/calibration.yaml");
  pnh_.param("verify_false_alarm_rate", verify_false_alarm_rate_, 0.01);
  pnh_.param("auto_verify", auto_verify_, false);
  if (!(verify_false_alarm_rate_ > 0.0 && verify_false_alarm_rate_ < 0.5)) {
    ROS_FATAL("parameter ~verify_false_alarm_rate: %g is not in (0, 0.5); e.g. 0.01", verify_false_alarm_rate_);
    throw std::runtime_error("bad ~verify_false_alarm_rate");
  }
  // image_transport's parameter name. Debian packages no compressed image_transport plugin, so the
  // node does not go through image_transport: it reads sensor_msgs/CompressedImage itself.
  pnh_.param<std::string>("image_transport", image_transport_, "auto");
  if (image_transport_ != "auto" && image_transport_ != "raw" && image_transport_ != "compressed") {
    ROS_FATAL("parameter ~image_transport: '%s' is not supported: use raw (the configured image topics), "
              "compressed (<image_topic>/compressed, sensor_msgs/CompressedImage) or auto (the default: raw, and "
              "<image_topic>/compressed while the raw topic has no publisher)",
              image_transport_.c_str());
    throw std::runtime_error("unsupported ~image_transport '" + image_transport_ + "'");
  }
  if (output_dir_.empty()) {
    ROS_FATAL("parameter ~output_dir must not be empty");
    throw std::runtime_error("empty ~output_dir");
  }
}

void CalibrationNode::jointStateCallback(const sensor_msgs::JointState::ConstPtr& msg) {
  std::string problem;
  const auto js = decodeJointState(*msg, config_.outer_joint, config_.inner_joint, &problem);
  if (!js) {
    ROS_WARN_THROTTLE(10.0, "%s: %s; ignored", config_.joint_states_topic.c_str(), problem.c_str());
    return;
  }
  std::lock_guard<std::mutex> lk(mutex_);
  clocks_->addReference(js->stamp, ros::Time::now().toSec());
  if (!session_->joints().add(js->stamp, js->outer, js->inner, js->outer_velocity, js->inner_velocity))
    ROS_WARN_THROTTLE(10.0, "%s: joint state with a duplicate stamp or NaN/inf angles ignored", config_.joint_states_topic.c_str());
}

void CalibrationNode::subscribeImages() {
  for (size_t c = 0; c < config_.cameras.size(); ++c) {
    const int ci = static_cast<int>(c);
    const std::string& topic = config_.cameras[c].image_topic;
    if (image_transport_ != "compressed")
      image_subs_.push_back(nh_.subscribe<topic_tools::ShapeShifter>(
          topic, 10, [this, ci](const topic_tools::ShapeShifter::ConstPtr& m) { imageCallback(ci, false, m); }));
    if (image_transport_ != "raw")
      compressed_subs_.push_back(nh_.subscribe<topic_tools::ShapeShifter>(
          topic + "/compressed", 10,
          [this, ci](const topic_tools::ShapeShifter::ConstPtr& m) { imageCallback(ci, true, m); }));
  }
  ROS_INFO("images: %s", image_transport_ == "raw"          ? "the configured topics"
                         : image_transport_ == "compressed" ? "<image_topic>/compressed (sensor_msgs/CompressedImage)"
                                                            : "the configured topics, or <image_topic>/compressed "
                                                              "while the topic has no publisher");
}

void CalibrationNode::imageCallback(int camera, bool compressed_topic, const topic_tools::ShapeShifter::ConstPtr& msg) {
  const std::string& name = config_.cameras[camera].name;
  const std::string topic = config_.cameras[camera].image_topic + (compressed_topic ? "/compressed" : "");
  if (image_transport_ == "auto") {
    if (!compressed_topic) {
      raw_seen_[camera] = true;
    } else {
      // The raw topic wins when it is there (a camera publishing both sends each frame twice).
      if (raw_seen_[camera] || image_subs_[camera].getNumPublishers() > 0) return;
      if (!compressed_announced_[camera].exchange(true))
        ROS_INFO("%s: %s has no publisher; using %s (%s)", name.c_str(), config_.cameras[camera].image_topic.c_str(),
                 topic.c_str(), msg->getDataType().c_str());
    }
  }
  const double arrival = ros::Time::now().toSec();
  const DecodedImage d = decodeMessageImage(*msg);
  if (d.stamp > 0.0) {
    std::lock_guard<std::mutex> lk(mutex_);
    clocks_->addCamera(camera, d.stamp, arrival);
  }
  if (d.gray.empty()) {
    int n;
    {
      std::lock_guard<std::mutex> lk(mutex_);
      session_->countImage(camera);
      ++received_[camera];
      DetectionRecord r;
      r.camera = camera;
      r.stamp = d.stamp;
      r.reason = topic + ": " + d.error;
      session_->addDetection(r);
      n = ++undecodable_[camera];
    }
    ROS_WARN_THROTTLE(5.0, "%s: %s; image at %.3f not used (%d such image(s) of %s so far)", topic.c_str(),
                      d.error.c_str(), d.stamp, n, name.c_str());
    return;
  }
  {
    std::lock_guard<std::mutex> lk(mutex_);
    session_->countImage(camera);
    ++received_[camera];
  }
  char id[128];
  std::snprintf(id, sizeof(id), "%s@%.6f", name.c_str(), d.stamp);
  PendingFrame frame{d.stamp, id, d.gray};
  if (config_.cameras[camera].free_running) {
    // Only the frames the sequencer's capture log names, or its sweep log's rows want under the
    // load rule, are detected (frame_selection.h).
    std::vector<SelectedFrame> selected;
    {
      std::lock_guard<std::mutex> lk(mutex_);
      frames_->observeDetection(ros::WallTime::now().toSec(), pool_->processed(),
                                submitted_total_ - std::min(submitted_total_, pool_->processed()));
      selected = frames_->offer(camera, std::move(frame));
    }
    submitFrames(std::move(selected));
    return;
  }
  std::vector<SelectedFrame> one;
  one.push_back({camera, std::move(frame), std::string(), true});
  submitFrames(std::move(one));
}

void CalibrationNode::submitFrames(std::vector<SelectedFrame> frames) {
  for (auto& f : frames) {
    if (!f.segment.empty()) {
      std::lock_guard<std::mutex> lk(mutex_);
      session_->setPlacement(f.camera, f.frame.stamp, f.segment);
    }
    bool queued = true;
    if (f.needed)
      pool_->submit(f.camera, f.frame.stamp, f.frame.image_id, f.frame.image);  // what the plan needs: never skipped
    else
      queued = pool_->trySubmit(f.camera, f.frame.stamp, f.frame.image_id, f.frame.image);
    std::lock_guard<std::mutex> lk(mutex_);
    if (queued) {
      ++submitted_[f.camera];
      ++submitted_total_;
    } else {
      frames_->queueFull(f);  // the load rule's rate overshot: counted skipped by the load
    }
  }
}

std::string CalibrationNode::frameAccounting() {
  std::vector<std::string> names;
  std::vector<FrameCounts> counts;
  std::vector<int> received;
  const PreparedData data = prepared();
  std::lock_guard<std::mutex> lk(mutex_);
  for (size_t c = 0; c < config_.cameras.size(); ++c) {
    names.push_back(config_.cameras[c].name);
    FrameCounts f = frames_->counts(static_cast<int>(c));
    if (!config_.cameras[c].free_running) f.named = submitted_[c];
    counts.push_back(f);
    received.push_back(data.stats[c].images);
  }
  return frameAccountingTable(names, counts, received, undecodable_);
}

std::vector<std::string> CalibrationNode::judgeClocks(std::vector<std::string>* warnings) {
  std::vector<std::string> refused;
  std::lock_guard<std::mutex> lk(mutex_);
  for (size_t c = 0; c < config_.cameras.size(); ++c) {
    const ClockVerdict v = clocks_->judge(static_cast<int>(c), config_.cameras[c].name);
    // Joint states arriving more than an hour after their own stamps are a recording played on
    // wall time (rosbag play without --clock, at any rate), not a live turntable: the arrival
    // times say nothing about the hosts' clocks then, as on sim time.
    const bool replayed = clocks_->offset(static_cast<int>(c)).reference_latency > 3600.0;
    if (v.refused && (ros::Time::isSimTime() || replayed)) {
      // On sim time (rosbag play --clock) the arrival times are the replay clock's, whose lag
      // behind the played messages varies; calibrate_bag judges a bag from its record times.
      if (warnings)
        warnings->push_back(v.message + " [" + (replayed ? "a recording played on wall time" : "on sim time, a replay") +
                            ": not refused here; calibrate_bag judges the bag's record times]");
    } else if (v.refused) {
      refused.push_back(v.message);
    } else if (v.warn && warnings) {
      warnings->push_back(v.message);
    }
  }
  return refused;
}

void CalibrationNode::cameraInfoCallback(int camera, const sensor_msgs::CameraInfo::ConstPtr& msg) {
  std::array<double, 9> K;
  for (int k = 0; k < 9; ++k) K[k] = msg->K[k];
  std::lock_guard<std::mutex> lk(mutex_);
  session_->addCameraInfo(camera, msg->width, msg->height, K, msg->D);
}

void CalibrationNode::captureLogCallback(const topic_tools::ShapeShifter::ConstPtr& msg) {
  const auto e = decodeMessageCaptureRecord(*msg);
  if (!e) return;
  const int c = config_.cameraIndex(e->camera);
  if (c < 0) return;
  std::vector<SelectedFrame> chosen;
  {
    std::lock_guard<std::mutex> lk(mutex_);
    if (!e->segment.empty()) session_->setPlacement(c, e->image_stamp, e->segment);
    if (config_.cameras[c].free_running) chosen = frames_->name(c, e->image_stamp);
  }
  submitFrames(std::move(chosen));
}

void CalibrationNode::sweepLogCallback(const turntable_calibration_msgs::SweepRecord::ConstPtr& msg) {
  std::string problem;
  const auto e = decodeSweepRecord(*msg, &problem);
  if (!e) {
    ROS_WARN_THROTTLE(10.0, "%s: %s; ignored", config_.sweep_log_topic.c_str(), problem.c_str());
    return;
  }
  RowSpan row;
  row.key = e->key;
  row.segment = e->segment;
  row.start = e->start;
  for (const auto& name : e->cameras) {
    const int c = config_.cameraIndex(name);
    if (c >= 0 && config_.cameras[c].free_running) row.cameras.push_back(c);
  }
  std::vector<SelectedFrame> selected;
  {
    std::lock_guard<std::mutex> lk(mutex_);
    if (config_.pairing.mode != PairingMode::kMoving && !warned_standstill_) {
      warned_standstill_ = true;
      message_ = "the sequencer sweeps continuously (" + config_.sweep_log_topic +
                 ") but the solver configuration's pairing.mode is standstill: the frames were taken at speed and "
                 "will be refused as moving; set pairing.mode: moving";
      ROS_ERROR("%s", message_.c_str());
    }
    if (e->state == "start")
      selected = frames_->rowStarted(row);
    else
      frames_->rowEnded(row.key, e->start, e->end, row.cameras, row.segment);
  }
  submitFrames(std::move(selected));
}

void CalibrationNode::predictedCallback(const std_msgs::String::ConstPtr& msg) {
  std::lock_guard<std::mutex> lk(mutex_);
  predicted_ = msg->data;
}

void CalibrationNode::progressCallback(const turntable_calibration_msgs::SequencerProgress::ConstPtr& msg) {
  if (msg->state != "done" || !(auto_solve_ || auto_verify_) || solved_for_done_) return;
  solved_for_done_ = true;
  if (auto_verify_) {
    ROS_INFO("the sequencer reports the sweep done: verifying %s", verify_calibration_.c_str());
    if (auto_solve_thread_.joinable()) auto_solve_thread_.join();
    auto_solve_thread_ = std::thread([this] {
      ros::WallDuration(1.0).sleep();
      turntable_calibration_msgs::Verify::Response res;
      verify(verify_calibration_, output_dir_, verify_false_alarm_rate_, &res);
    });
    return;
  }
  ROS_INFO("the sequencer reports the sweep done: solving");
  if (auto_solve_thread_.joinable()) auto_solve_thread_.join();
  auto_solve_thread_ = std::thread([this] {
    // Give the last images and joint states a moment to arrive.
    ros::WallDuration(1.0).sleep();
    std::string message;
    double rms = 0.0;
    solve(output_dir_, &message, &rms);
  });
}

bool CalibrationNode::solveService(turntable_calibration_msgs::Solve::Request& req,
                                   turntable_calibration_msgs::Solve::Response& res) {
  res.output_dir = req.output_dir.empty() ? output_dir_ : req.output_dir;
  res.success = solve(res.output_dir, &res.message, &res.rms_px);
  return true;
}

bool CalibrationNode::verifyService(turntable_calibration_msgs::Verify::Request& req,
                                    turntable_calibration_msgs::Verify::Response& res) {
  verify(req.calibration.empty() ? verify_calibration_ : req.calibration,
         req.output_dir.empty() ? output_dir_ : req.output_dir,
         req.false_alarm_rate > 0 ? req.false_alarm_rate : verify_false_alarm_rate_, &res);
  return true;
}

void CalibrationNode::verify(const std::string& calibration, const std::string& output_dir, double false_alarm_rate,
                             turntable_calibration_msgs::Verify::Response* res) {
  std::lock_guard<std::mutex> solving(solve_mutex_);
  pool_->waitIdle();
  collect();
  const PreparedData data = prepared();
  {
    std::lock_guard<std::mutex> lk(mutex_);
    state_ = "verifying";
  }
  publishStatus(data);
  std::string state = "verify_failed";
  try {
    if (!(false_alarm_rate > 0.0 && false_alarm_rate < 0.5))
      throw InvalidInput("false_alarm_rate " + std::to_string(false_alarm_rate) + " is not in (0, 0.5)");
    VerificationOptions opt;
    opt.false_alarm_rate = false_alarm_rate;
    const VerificationRun run = runVerification(calibration, data, opt, output_dir);
    ROS_INFO_STREAM(verificationTable(run.result));
    res->success = true;
    res->changed = run.result.anyChanged();
    res->verification_file = run.written;
    std::string words;
    for (const auto& c : run.result.cameras) {
      constexpr double kArcsecPerRad = 180.0 / M_PI * 3600.0;
      const std::string verdict = !c.verified ? "no_verdict" : c.changed ? "changed" : "unchanged";
      res->cameras.push_back(c.name);
      res->verdicts.push_back(verdict);
      res->statistics.push_back(c.statistic);
      res->thresholds.push_back(c.threshold);
      res->rotation_change_arcsec.push_back(c.rotation_change * kArcsecPerRad);
      res->rotation_change_sigma_arcsec.push_back(c.rotation_change_sigma * kArcsecPerRad);
      res->translation_change_mm.push_back(c.translation_change * 1e3);
      res->translation_change_sigma_mm.push_back(c.translation_change_sigma * 1e3);
      words += (words.empty() ? "" : "; ") + c.name + " " + verdict;
    }
    res->message = words + " (false-alarm rate " + std::to_string(false_alarm_rate) + "); " + run.written;
    state = res->changed ? "verified_changed" : "verified_unchanged";
    std::lock_guard<std::mutex> lk(mutex_);
    last_verification_ = std::make_unique<VerificationResult>(run.result);
  } catch (const std::exception& e) {
    res->success = false;
    res->message = std::string("cannot verify (no verdict): ") + e.what();
    ROS_ERROR("%s", res->message.c_str());
  }
  {
    std::lock_guard<std::mutex> lk(mutex_);
    state_ = state;
    message_ = res->message;
  }
  publishStatus(data);
  publishDiagnostics();
}

// One status per camera of the last verification: OK unchanged, ERROR changed, WARN no verdict.
void CalibrationNode::publishDiagnostics() {
  std::lock_guard<std::mutex> lk(mutex_);
  if (!last_verification_) return;
  diagnostic_msgs::DiagnosticArray arr;
  arr.header.stamp = ros::Time::now();
  constexpr double kArcsecPerRad = 180.0 / M_PI * 3600.0;
  for (const auto& c : last_verification_->cameras) {
    diagnostic_msgs::DiagnosticStatus st;
    st.name = "calibration_node: verification " + c.name;
    st.hardware_id = c.name;
    char buf[256];
    if (!c.verified) {
      st.level = diagnostic_msgs::DiagnosticStatus::WARN;
      st.message = "no verdict: " + c.note;
    } else {
      st.level = c.changed ? diagnostic_msgs::DiagnosticStatus::ERROR : diagnostic_msgs::DiagnosticStatus::OK;
      std::snprintf(buf, sizeof(buf), "%s: rotation %.1f +- %.1f arcsec, shift %.4f +- %.4f mm",
                    c.changed ? "changed since the calibration" : "unchanged", c.rotation_change * kArcsecPerRad,
                    c.rotation_change_sigma * kArcsecPerRad, c.translation_change * 1e3,
                    c.translation_change_sigma * 1e3);
      st.message = buf;
    }
    auto kv = [&](const std::string& k, double v) {
      diagnostic_msgs::KeyValue p;
      p.key = k;
      std::snprintf(buf, sizeof(buf), "%.6g", v);
      p.value = buf;
      st.values.push_back(p);
    };
    kv("statistic", c.statistic);
    kv("threshold", c.threshold);
    kv("rotation_change_arcsec", c.rotation_change * kArcsecPerRad);
    kv("rotation_change_sigma_arcsec", c.rotation_change_sigma * kArcsecPerRad);
    kv("translation_change_mm", c.translation_change * 1e3);
    kv("translation_change_sigma_mm", c.translation_change_sigma * 1e3);
    kv("num_images", c.num_images);
    arr.status.push_back(st);
  }
  diagnostics_pub_.publish(arr);
}

void CalibrationNode::collect() {
  auto results = pool_->takeResults();
  std::lock_guard<std::mutex> lk(mutex_);
  // The detection budget's drops (frame_selection.h DetectionBudget): a result of a dropped frame
  // is not kept, a stored one is removed.
  for (auto& d : results)
    if (!frames_->discard(d.camera, d.stamp)) session_->addDetection(d);
  const auto drops = frames_->takeDropped();
  if (drops.empty()) return;
  for (const auto& [c, t] : session_->removeDetections(drops)) frames_->discard(c, t);
  if (!budget_announced_) {
    budget_announced_ = true;
    ROS_INFO("%s: the row frames kept reached sweep.max_images (%zu a camera): thinned evenly over the sweep "
             "from now on (slots of %.3f s; counted skipped by the load)",
             ros::this_node::getName().c_str(), frames_->budget().perCamera(), frames_->budget().spacing(drops[0].first));
  }
}

PreparedData CalibrationNode::prepared() {
  PreparedData data;
  {
    std::lock_guard<std::mutex> lk(mutex_);
    data = session_->prepare();
    for (size_t c = 0; c < data.stats.size() && c < config_.cameras.size(); ++c) {
      const FrameCounts f = frames_->counts(static_cast<int>(c));
      data.stats[c].skipped_load = f.skipped_load;
      data.stats[c].outside_sweep = f.outside_sweep;
      data.stats[c].not_chosen = f.not_chosen;
      data.stats[c].undecodable = undecodable_[c];
    }
  }
  mergeLoaded(loaded_, config_, &data);
  return data;
}

void CalibrationNode::saveObservations(const PreparedData& data) {
  if (data.observations.size() == saved_observations_) return;
  try {
    writeObservations(output_dir_, config_, data);
    saved_observations_ = data.observations.size();
  } catch (const CalibrationError& e) {
    ROS_ERROR_THROTTLE(30.0, "cannot save the observations: %s", e.what());
  }
}

void CalibrationNode::statusTimer(const ros::TimerEvent&) {
  collect();
  const double begin = ros::WallTime::now().toSec();
  if (begin < next_prepare_ && !last_stats_.empty()) {
    publishStatus(last_stats_);
    publishDiagnostics();
    return;
  }
  // One pairing pass serves both the saved observations and the status.
  const PreparedData data = prepared();
  if (state_ != "solving") saveObservations(data);
  publishStatus(data);
  publishDiagnostics();
  next_prepare_ = begin + 20.0 * (ros::WallTime::now().toSec() - begin);
}

void CalibrationNode::publishStatus() { publishStatus(prepared()); }

void CalibrationNode::publishStatus(const PreparedData& data) {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    last_stats_ = data.stats;
  }
  publishStatus(data.stats);
}

void CalibrationNode::publishStatus(const std::vector<CameraStats>& stats) {
  turntable_calibration_msgs::CalibrationStatus st;
  st.header.stamp = ros::Time::now();
  {
    std::lock_guard<std::mutex> lk(mutex_);
    st.state = state_;
    st.message = message_;
    st.rms_px = last_rms_;
  }
  for (size_t c = 0; c < config_.cameras.size(); ++c) {
    st.cameras.push_back(config_.cameras[c].name);
    st.images_detected.push_back(stats[c].detected);
    st.images_rejected_moving.push_back(stats[c].rejected_moving);
    st.images_no_board.push_back(stats[c].no_board);
  }
  {
    std::lock_guard<std::mutex> lk(mutex_);
    for (size_t c = 0; c < config_.cameras.size(); ++c) {
      const ClockOffset o = clocks_->offset(static_cast<int>(c));
      st.clock_offset_s.push_back(o.measured ? o.offset : std::numeric_limits<double>::quiet_NaN());
      const ClockVerdict v = clocks_->judge(static_cast<int>(c), config_.cameras[c].name);
      if (v.refused || v.warn) st.clock_warnings.push_back(v.message);
      st.images_received.push_back(received_[c]);
      const FrameCounts f = frames_->counts(static_cast<int>(c));
      st.frames_not_chosen.push_back(f.not_chosen);
      // a free-running camera's: named or kept (the detection budget's drops count as skipped by the load)
      st.frames_detected.push_back(config_.cameras[c].free_running ? f.detected() : submitted_[c]);
      st.frames_skipped_load.push_back(f.skipped_load);
      st.frames_outside_sweep.push_back(f.outside_sweep);
      st.frames_undecodable.push_back(undecodable_[c]);
      st.frames_pending.push_back(f.waiting);
      st.frames_per_second.push_back(config_.cameras[c].free_running
                                         ? frames_->load().rate(std::max<int>(1, frames_->rows().openCameras().size()))
                                         : std::numeric_limits<double>::infinity());
    }
    st.detection_rate = frames_->load().throughput();
  }
  status_pub_.publish(st);
}

bool CalibrationNode::solve(const std::string& output_dir, std::string* message, double* rms) {
  std::lock_guard<std::mutex> solving(solve_mutex_);
  {
    std::lock_guard<std::mutex> lk(mutex_);
    state_ = "solving";
    message_ = "";
  }
  publishStatus();
  pool_->waitIdle();
  collect();
  ROS_INFO_STREAM("frames per camera (received = detected + skipped by the load + outside the sweep + not chosen + "
                  "undecodable + waiting):\n" << frameAccounting());
  PreparedData data = prepared();
  bool ok = false;
  std::vector<std::string> clock_warnings;
  try {
    const std::vector<std::string> clock_refusals = judgeClocks(&clock_warnings);
    if (!clock_refusals.empty()) {
      writeObservations(output_dir, config_, data);  // nothing captured is lost
      std::string m = "refused: the cameras' and the turntable's clocks disagree (observations saved in " +
                      output_dir + ")";
      for (const auto& r : clock_refusals) m += "; " + r;
      throw InsufficientData(m);
    }
    for (size_t c = 0; c < data.cameras.size(); ++c)
      if (data.cameras[c].initial.width == 0)
        throw InsufficientData("camera '" + data.cameras[c].name + "' has sent no usable image");
    writeObservations(output_dir, config_, data);
    for (const auto& w : clock_warnings) ROS_WARN("%s", w.c_str());
    std::string predicted;
    {
      std::lock_guard<std::mutex> lk(mutex_);
      predicted = predicted_;
    }
    if (!predicted.empty()) {
      try {
        ROS_INFO("the sequencer's predicted 1-sigma written to %s", writePredicted(output_dir, predicted).c_str());
      } catch (const CalibrationError& e) {
        ROS_WARN("predicted.yaml not written: %s", e.what());
      }
    }
    SolveOptions opt = config_.solver;
    opt.progress = [](int it, double cost) {
      if (it % 10 == 0) ROS_INFO("solve: iteration %d, cost %.6g", it, cost);
    };
    CalibrationResult result = calibrate(data.cameras, data.placements, data.observations, opt);
    for (const auto& w : clock_warnings) result.warnings.push_back(w);
    ROS_INFO_STREAM(summaryTable(data, result));
    if (!data.rejections.empty()) ROS_INFO_STREAM("images not used:\n" << rejectionReport(data));
    const auto written = writeResults(output_dir, config_, data, result);
    for (const auto& w : written.warnings) ROS_WARN("%s", w.c_str());
    for (const auto& k : written.kept) ROS_INFO("previous result kept as %s", k.c_str());
    broadcast(result);
    *rms = result.rms_px;
    *message = "calibrated " + std::to_string(result.cameras.size()) + " camera(s) from " +
               std::to_string(data.observations.size()) + " images, RMS " + std::to_string(result.rms_px) +
               " px; results in " + output_dir;
    for (const auto& w : result.warnings) *message += "; warning: " + w;
    ok = true;
  } catch (const std::exception& e) {
    *message = std::string("calibration failed: ") + e.what();
    ROS_ERROR("%s", message->c_str());
  }
  {
    std::lock_guard<std::mutex> lk(mutex_);
    state_ = ok ? "solved" : "failed";
    message_ = *message;
    if (ok) last_rms_ = *rms;
  }
  publishStatus();
  return ok;
}

void CalibrationNode::broadcast(const CalibrationResult& result) {
  CalibrationTfOptions options;
  options.parent_frame = config_.turntable_frame;
  ResultFileContext context;
  context.turntable_frame = config_.turntable_frame;
  const auto tfs = calibrationTransforms(toCalibrationFile(result, context), options, ros::Time::now());
  static_broadcaster_.sendTransform(tfs);
  ROS_INFO("broadcast %zu camera transform(s) %s -> camN on /tf_static", tfs.size(), config_.turntable_frame.c_str());
}

void CalibrationNode::broadcastExisting(const std::string& path) {
  // The whole file or nothing: a camera that cannot be read is named with its key, never dropped.
  try {
    const CalibrationFile file = publishCalibrationFile(static_broadcaster_, path);
    ROS_INFO("broadcast the existing calibration %s (%zu camera(s)) on /tf_static", path.c_str(), file.cameras.size());
  } catch (const std::exception& e) {
    ROS_ERROR("refusing to broadcast the existing calibration (no camera of it is on /tf_static): %s", e.what());
  }
}

void CalibrationNode::debugImage(const DetectionRecord& d, const cv::Mat& image) {
  if (debug_pub_.getNumSubscribers() == 0) return;
  cv::Mat small, color;
  const double s = image.cols > 1280 ? 0.5 : 1.0;
  cv::resize(image, small, cv::Size(), s, s, cv::INTER_AREA);
  cv::cvtColor(small, color, cv::COLOR_GRAY2BGR);
  if (d.found) {
    std::vector<cv::Point2f> pts;
    for (const auto& p : d.corners) pts.emplace_back(static_cast<float>(p.x() * s), static_cast<float>(p.y() * s));
    cv::drawChessboardCorners(color, cv::Size(config_.placements[0].board.cols, config_.placements[0].board.rows), pts, true);
  }
  cv::putText(color, config_.cameras[d.camera].name + (d.found ? ": board found" : ": " + d.reason), cv::Point(10, 30),
              cv::FONT_HERSHEY_SIMPLEX, 0.8, d.found ? cv::Scalar(0, 200, 0) : cv::Scalar(0, 0, 255), 2);
  std_msgs::Header h;
  h.stamp = ros::Time(d.stamp);
  h.frame_id = config_.cameras[d.camera].name;
  debug_pub_.publish(cv_bridge::CvImage(h, sensor_msgs::image_encodings::BGR8, color).toImageMsg());
}

}  // namespace turntable_calibration

namespace {
// `calibration_node --help`: the parameters and services, answered without a ROS master.
const char* const kUsage =
    "usage: rosrun turntable_calibration calibration_node _config:=FILE [_output_dir:=DIR] [_param:=value ...]\n"
    "The live calibration: pairs each image with the settled turntable angles, detects the board, solves\n"
    "at the sequencer's done (or on /calibration/solve) and publishes turntable_platform -> camN on /tf_static.\n"
    "parameters: ~config (required: the solver configuration, config/solver.yaml), ~output_dir\n"
    "  ($ROS_HOME/turntable_calibration), ~auto_solve (true), ~resume (true), ~publish_debug_image (true),\n"
    "  ~detection_threads, ~verify_calibration (~output_dir/calibration.yaml), ~verify_false_alarm_rate (0.01),\n"
    "  ~auto_verify (false: true verifies ~verify_calibration at the sequencer's done instead of solving),\n"
    "  ~image_transport (auto | raw | compressed)\n"
    "services: /calibration/solve, /calibration/verify; status on /calibration/status\n";
}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "-h" || arg == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    }
  }
  ros::init(argc, argv, "calibration_node");
  ros::NodeHandle nh, pnh("~");
  try {
    turntable_calibration::CalibrationNode node(nh, pnh);
    ros::AsyncSpinner spinner(4);
    spinner.start();
    ros::waitForShutdown();
  } catch (const std::exception& e) {
    ROS_FATAL("calibration node: %s", e.what());
    return 1;
  }
  return 0;
}
