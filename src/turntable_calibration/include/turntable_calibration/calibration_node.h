// The live calibration node: detections as images arrive (worker threads), pairing with the
// settled turntable angles, the joint solve on a service call or when the sequencer reports the
// sweep done, results on disk and each turntable_platform → camN on /tf_static.
#pragma once

#include "turntable_calibration/calibration_config.h"
#include "turntable_calibration/calibration_session.h"
#include "turntable_calibration/clock_offset.h"
#include "turntable_calibration/frame_selection.h"

#include <turntable_calibration_core/calibration.h>
#include <turntable_calibration_msgs/CalibrationStatus.h>
#include <turntable_calibration_msgs/SequencerProgress.h>
#include <turntable_calibration_msgs/SweepRecord.h>
#include <turntable_calibration_msgs/Solve.h>
#include <turntable_calibration_msgs/Verify.h>
#include <turntable_calibration_core/verification.h>

#include <image_transport/image_transport.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <topic_tools/shape_shifter.h>

#include <atomic>

#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace turntable_calibration {

class CalibrationNode {
 public:
  explicit CalibrationNode(ros::NodeHandle& nh, ros::NodeHandle& pnh);
  ~CalibrationNode();

 private:
  void readParameters();
  void jointStateCallback(const sensor_msgs::JointState::ConstPtr& msg);
  /// Images of either type (the message adapter decodes them), from the configured topic or,
  /// when that has no publisher, from <topic>/compressed.
  void imageCallback(int camera, bool compressed_topic, const topic_tools::ShapeShifter::ConstPtr& msg);
  void subscribeImages();
  void cameraInfoCallback(int camera, const sensor_msgs::CameraInfo::ConstPtr& msg);
  void progressCallback(const turntable_calibration_msgs::SequencerProgress::ConstPtr& msg);
  void captureLogCallback(const topic_tools::ShapeShifter::ConstPtr& msg);
  /// The sequencer's sweep log (SweepRecord): the rows whose frames are candidates.
  void sweepLogCallback(const turntable_calibration_msgs::SweepRecord::ConstPtr& msg);
  /// The sequencer's predicted.yaml text (kPredictedTopic): written beside the results.
  void predictedCallback(const std_msgs::String::ConstPtr& msg);
  bool solveService(turntable_calibration_msgs::Solve::Request& req, turntable_calibration_msgs::Solve::Response& res);
  bool verifyService(turntable_calibration_msgs::Verify::Request& req,
                     turntable_calibration_msgs::Verify::Response& res);
  /// Verifies `calibration` with the data collected so far (thread-safe, one at a time with the
  /// solve); fills the response, publishes the verdicts on /diagnostics.
  void verify(const std::string& calibration, const std::string& output_dir, double false_alarm_rate,
              turntable_calibration_msgs::Verify::Response* res);
  void publishDiagnostics();
  void statusTimer(const ros::TimerEvent&);
  void debugImage(const DetectionRecord& d, const cv::Mat& image);

  /// Runs the solve (thread-safe; one at a time); returns a message for the service / status.
  bool solve(const std::string& output_dir, std::string* message, double* rms);
  void broadcast(const CalibrationResult& result);
  void broadcastExisting(const std::string& calibration_yaml);
  void collect();
  /// The detections paired with the angles, with the reloaded observations merged in.
  PreparedData prepared();
  void saveObservations(const PreparedData& data);
  void publishStatus();
  void publishStatus(const PreparedData& data);
  /// With the per-camera counts of the last pairing pass (`stats`) and the live frame counts.
  void publishStatus(const std::vector<CameraStats>& stats);

  ros::NodeHandle nh_, pnh_;
  std::string config_path_, output_dir_;
  std::string image_transport_ = "auto";  // ~image_transport: auto, raw or compressed
  bool auto_solve_ = true, resume_ = true, publish_debug_ = true;
  // Re-verification: ~verify_calibration, ~verify_false_alarm_rate, ~auto_verify (at the
  // sequencer's "done": verify instead of solving).
  std::string verify_calibration_;
  double verify_false_alarm_rate_ = 0.01;
  bool auto_verify_ = false;
  std::unique_ptr<VerificationResult> last_verification_;  // guarded by mutex_
  int threads_ = 0;
  CalibrationConfig config_;
  std::unique_ptr<CalibrationSession> session_;
  std::unique_ptr<DetectionPool> pool_;
  PreparedData loaded_;  // observations reloaded from a previous run of the node
  std::mutex mutex_;     // guards session_ and the counters
  std::mutex solve_mutex_;
  std::vector<int> undecodable_;              // per camera: images the adapter could not decode
  std::vector<int> submitted_;                // per camera: frames given to detection
  size_t submitted_total_ = 0;
  // Free-running cameras: the frames the capture log names, or the sweep log's rows want under
  // the load rule (frame_selection.h); guarded by mutex_.
  std::unique_ptr<FrameSelection> frames_;
  bool budget_announced_ = false;             // the detection budget's thinning said once
  bool warned_standstill_ = false;
  std::unique_ptr<ClockOffsetMonitor> clocks_;  // each camera's clock against the turntable's
  /// Gives the selected frames to detection: needed ones (a triggered camera's, a frame the
  /// capture log names) blocking, a sweep's candidates only when the queue has room (else
  /// counted skipped by the load).
  void submitFrames(std::vector<SelectedFrame> frames);
  /// The frame accounting table of every camera (the final summary).
  std::string frameAccounting();
  /// The clock judgement of every camera; returns the refusals (empty: none).
  std::vector<std::string> judgeClocks(std::vector<std::string>* warnings);
  std::unique_ptr<std::atomic<bool>[]> raw_seen_, compressed_announced_;
  std::string state_ = "collecting", message_;
  double last_rms_ = 0.0;
  bool solved_for_done_ = false;
  size_t saved_observations_ = 0;
  // The status timer's pairing pass and observations.yaml grow with the detections (a long
  // sweep: thousands): they run at most every 20 times their own duration (5 % of the time),
  // the status in between with the last pass's counts.
  double next_prepare_ = 0.0;
  std::vector<CameraStats> last_stats_;
  std::vector<int> received_;  // per camera: images received (the status's images_received, live)
  std::string predicted_;  // the latest prediction of the sequencer's plan (guarded by mutex_)

  image_transport::ImageTransport it_;
  ros::Subscriber joint_sub_, progress_sub_, log_sub_, predicted_sub_, sweep_sub_;
  std::vector<ros::Subscriber> image_subs_, compressed_subs_;
  std::vector<ros::Subscriber> info_subs_;
  ros::Publisher status_pub_, diagnostics_pub_;
  image_transport::Publisher debug_pub_;
  ros::ServiceServer solve_srv_, verify_srv_;
  ros::Timer status_timer_;
  tf2_ros::StaticTransformBroadcaster static_broadcaster_;
  std::thread auto_solve_thread_;
};

}  // namespace turntable_calibration
