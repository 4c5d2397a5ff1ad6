// make_sim_bag: writes the bag a sequencer run on the simulated rig would record, without a ROS
// master, nodes or real time (issue 5: test and benchmark input for calibrate_bag).
//
//   rosrun rig_sim make_sim_bag --world config/sim_world.yaml --poses FILE --output BAG
//       [--encoding mono8|mono16|bgr8|rgb8|bayer_rggb8|compressed] [--seed N] [--truth FILE] ...
//
// Poses file: one capture per line, `camera outer_rad inner_rad [segment] [moving]` ('#' starts a
// comment). `moving`: the image is taken half-way through the motion towards the pose (the
// turntable does not stop there), for tests of the "taken while moving" rejection.
//
// Timeline (all stamps from --start-time, nothing from the wall clock): the turntable rests at
// (0, 0) for a second, then for each pose moves there (per axis a trapezoidal velocity profile,
// then a small damped oscillation as it settles), waits --settle seconds, and the camera exposes;
// the turntable holds still --hold seconds before the next move. Written:
//   /turntable/joint_states  sensor_msgs/JointState at --rate Hz throughout: joints turntable_outer,
//                            turntable_inner; position = encoder reading (true controller angle +
//                            Gaussian noise of the sim world's encoder_noise_arcsec), velocity
//   /camN/image_raw          the frame rendered by rig_sim at the TRUE angles at the exposure stamp
//                            (a sim world camera with image.exposure_s / a rolling shutter: over the
//                            motion of [stamp, stamp + exposure + readout], the stamp its start)
//                            (or /camN/image_raw/compressed, sensor_msgs/CompressedImage, PNG/JPEG)
//   /camN/camera_info        same stamp; K from the data sheet (--focal-length-mm / --pixel-size-um),
//                            all zeros (--camera-info zeros) or not written (none)
//   /sequencer/plan          std_msgs/String JSON, once (omitted with --no-capture-log)
//   /sequencer/capture_log   turntable_calibration_msgs/CaptureRecord, header.stamp = the image
//                            stamp, segment = placement (see the capture_sequencer README);
//                            omitted with --no-capture-log
// Bag (receive) time = the true exposure start + a small transport latency, as `rosbag record`
// (on the turntable host's clock) would store it.
//
// A continuous sweep (issue 32), `--sweep FILE` instead of --poses (rig_sim/sweep_timeline.h has
// the timeline): per row of the file (sweep_planner.planning.SweepRow.to_line: `segment camera
// outer|inner start_outer start_inner end_outer end_inner speed run_up cams`) the turntable moves at
// full speed to the row's approach, settles (--settle), then moves to its depart with the swept
// axis limited to the row's speed, while every camera of `cams` streams frames at --frame-rate Hz
// from the move's start to its end (each camera on its own fixed grid of exposure starts), each
// rendered over its exposure's motion. Written instead of the capture log:
//   /sequencer/plan          the plan JSON with kind "continuous" (unless --plan-kind) and its
//                            `rows` (SweepRow.to_dict); omitted with --no-capture-log
//   /sequencer/sweep_log     turntable_calibration_msgs/SweepRecord: per row "start" (header.stamp
//                            = start = the row's move commanded) and "end" (at the move's end,
//                            `end` set), as the sequencer publishes them; omitted with
//                            --no-capture-log
// --camera-clock-offset CAM:S (both modes): CAM's image stamps are the true exposure start + S
// (camera clock minus turntable clock, the sign of the sim camera node's ~clock_offset_s); what is
// rendered, the bag time and the joint states are unchanged. The truth file's camera_timing
// records every camera's clock offset, rolling-shutter line delay and exposure time.
// Faults (issue 29; rig_sim/faults.h): --move-board (the board bumped from an image of the bag on),
// --knock-camera (a camera's mount changed from one of its images on), --encoder-scale (an encoder
// reading off scale); the images are rendered with the world of their moment, the joint states and
// the noise are those of the clean bag, and the truth file (--truth) lists them under `injected:`.
// Frames are rendered in worker threads (one rig_sim::Renderer per thread); the output is the same
// whatever the number of threads (the image noise is seeded per image).
#include <rig_sim/faults.h>
#include <rig_sim/renderer.h>
#include <rig_sim/sim_world.h>
#include <rig_sim/sweep_timeline.h>
#include <rig_sim/turntable_motion.h>
#include <turntable_calibration_io/sim_truth.h>

#include <turntable_calibration_msgs/CaptureRecord.h>
#include <turntable_calibration_msgs/SweepRecord.h>

#include <turntable_calibration_core/command_line.h>
#include <turntable_calibration_core/motion_profile.h>
#include <turntable_calibration_core/progress.h>

#include <boost/program_options.hpp>

#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

constexpr double kArcsec = M_PI / (180.0 * 3600.0);

struct Args {
  std::string world, poses, sweep, output, truth;
  std::map<std::string, double> clock_offsets;  // --camera-clock-offset CAM:S
  std::vector<std::string> changes;  // --change-camera CAM:RX,RY,RZ,TX,TY,TZ[,DF]
  std::vector<rig_sim::BoardMove> board_moves;      // --move-board AFTER:RX,RY,RZ,TX,TY,TZ
  std::vector<rig_sim::CameraKnock> camera_knocks;  // --knock-camera CAM:AFTER:RX,RY,RZ,TX,TY,TZ
  std::vector<rig_sim::EncoderScale> encoder_scales;  // --encoder-scale outer:S
  std::string encoding = "mono8";
  std::string compressed_format = "png";
  std::string camera_info = "nominal";  // nominal | zeros | none
  std::string compression = "none";     // the bag's chunk compression: none | bz2 | lz4
  std::string plan_kind = "custom";
  bool capture_log = true;
  std::uint64_t seed = 0;  // 0: the sim world's seed
  double rate = 100.0;
  double frame_rate = 30.0;  // --sweep: every streaming camera's frames per second
  double start_time = 1700000000.0;
  double settle = 0.5;
  double hold = 0.1;
  double max_velocity_deg = 10.0;
  double acceleration_deg = 20.0;
  double ring_arcsec = 15.0;
  double focal_length_mm = 3.6;
  double pixel_size_um = 3.0;
  int threads = 0;
  int jpeg_quality = 95;
  bool quiet = false;
};

namespace po = boost::program_options;

// Exits 0 after --help, 2 on an unknown option, a bad value or a missing one.
Args parseArgs(int argc, char** argv) {
  Args a;
  double seed = 0;
  std::vector<std::string> moves, knocks, scales, offsets;
  po::options_description opts(
      "usage: make_sim_bag --world SIM_WORLD.yaml (--poses FILE | --sweep FILE) --output BAG [options]\n"
      "Poses file (stop-and-go): `camera outer_rad inner_rad [segment] [moving]` per line, '#' comments.\n"
      "Sweep file (continuous, issue 32): `segment camera outer|inner start_outer start_inner end_outer end_inner\n"
      "speed run_up cams` per line (rad, rad/s; sweep_planner.planning.SweepRow.to_line), '#' comments.\n\noptions");
  opts.add_options()
      ("world", po::value<std::string>(&a.world), "the sim world YAML (required)")
      ("poses", po::value<std::string>(&a.poses), "the poses file: a stop-and-go run (this or --sweep)")
      ("sweep", po::value<std::string>(&a.sweep),
       "the sweep file: a continuous run (each row swept at its speed while its cams stream at --frame-rate; "
       "/sequencer/sweep_log records, no capture log)")
      ("frame-rate", po::value<double>(&a.frame_rate), "--sweep: frames per second of every streaming camera (30)")
      ("camera-clock-offset", po::value<std::vector<std::string>>(&offsets)->composing(),
       "CAM:S: CAM's clock is S seconds ahead of the turntable's (its image stamps = true exposure start + S; "
       "what is rendered is unchanged), e.g. cam1:0.02; repeatable; the truth file records it")
      ("output", po::value<std::string>(&a.output), "the bag to write (required)")
      ("encoding", po::value<std::string>(&a.encoding), "mono8 (default), mono16, bgr8, rgb8, bayer_rggb8, compressed")
      ("compressed-format", po::value<std::string>(&a.compressed_format), "png (default) or jpeg (with --encoding compressed)")
      ("jpeg-quality", po::value<int>(&a.jpeg_quality), "JPEG quality (95)")
      ("compression", po::value<std::string>(&a.compression),
       "the bag's chunk compression: none (default), bz2 (what `rosbag record --bz2` writes) or lz4")
      ("camera-info", po::value<std::string>(&a.camera_info), "nominal (data-sheet K, default), zeros, none")
      ("focal-length-mm", po::value<double>(&a.focal_length_mm), "data-sheet focal length for the nominal K (3.6)")
      ("pixel-size-um", po::value<double>(&a.pixel_size_um), "data-sheet pixel pitch for the nominal K (3.0)")
      ("seed", po::value<double>(&seed), "noise seed (default: the sim world's seed)")
      ("truth", po::value<std::string>(&a.truth), "also write the true intrinsics and mounts (YAML)")
      ("no-capture-log", "no /sequencer/plan or /sequencer/capture_log (a plain `rosbag record`)")
      ("plan-kind", po::value<std::string>(&a.plan_kind), "plan kind recorded in /sequencer/plan (custom)")
      ("rate", po::value<double>(&a.rate), "joint state rate, Hz (100)")
      ("start-time", po::value<double>(&a.start_time), "first stamp, seconds since the epoch (1700000000)")
      ("settle", po::value<double>(&a.settle), "wait after a move before the exposure, s (0.5)")
      ("hold", po::value<double>(&a.hold), "still time after the exposure, s (0.1)")
      ("max-velocity-deg", po::value<double>(&a.max_velocity_deg), "per-axis velocity limit, deg/s (10)")
      ("acceleration-deg", po::value<double>(&a.acceleration_deg), "per-axis acceleration, deg/s^2 (20)")
      ("threads", po::value<int>(&a.threads), "render threads (0 = all cores)")
      ("change-camera", po::value<std::vector<std::string>>(&a.changes)->composing(),
       "CAM:RX,RY,RZ,TX,TY,TZ[,DF]: the camera knocked before this bag (e.g. after the calibration): rotated by "
       "(RX, RY, RZ) arcsec about its own axes, shifted by (TX, TY, TZ) mm along them, focal lengths + DF px; "
       "repeat for several cameras (the truth file has the changed camera)")
      ("move-board", po::value<std::vector<std::string>>(&moves)->composing(),
       "AFTER:RX,RY,RZ,TX,TY,TZ: a fault (issue 29): from the AFTER-th image of the bag on (0-based, every camera's "
       "images counted in the poses file's order) the board standing in that image is bumped, rotated by (RX, RY, RZ) "
       "arcsec about the BOARD's own axes and shifted by (TX, TY, TZ) mm along them (board frame: x along its rows, "
       "y down, z away from the cameras), e.g. 8:0,0,0,5,0,0; repeatable")
      ("knock-camera", po::value<std::vector<std::string>>(&knocks)->composing(),
       "CAM:AFTER:RX,RY,RZ,TX,TY,TZ: a fault: from CAM's AFTER-th image on (0-based, CAM's images counted) its mount "
       "is rotated by (RX, RY, RZ) arcsec about the camera's own axes and shifted by (TX, TY, TZ) mm along them (as "
       "--change-camera), e.g. cam0:8:360,0,0,0,0,0 (0.1 deg from cam0's 9th image on); repeatable")
      ("encoder-scale", po::value<std::vector<std::string>>(&scales)->composing(),
       "outer:S or inner:S: a fault for the whole bag: that encoder reads (1 + S) times the true angle (S = 0.01: "
       "1 % large). The turntable servos on its reading, so the images show the true angle q / (1 + S) of a planned "
       "and reported q; the truth file's <axis>_scale is the core's (true = reading x (1 + scale)). A sim world's "
       "own outer_scale: s is the same fault the other way round (reading = true / (1 + s))")
      ("quiet", "no progress output")
      ("help,h", "this help");
  const po::variables_map vm = turntable_calibration::parseCommandLine("make_sim_bag", opts, argc, argv);
  a.capture_log = !vm.count("no-capture-log");
  a.quiet = vm.count("quiet") > 0;
  for (const double v : {a.focal_length_mm, a.pixel_size_um, seed, a.rate, a.start_time, a.settle, a.hold,
                         a.max_velocity_deg, a.acceleration_deg, a.frame_rate}) {
    if (!std::isfinite(v)) {
      std::fprintf(stderr, "make_sim_bag: a numeric option is not finite\n");
      std::exit(2);
    }
  }
  if (seed < 0) {
    std::fprintf(stderr, "make_sim_bag: --seed must not be negative\n");
    std::exit(2);
  }
  a.seed = static_cast<std::uint64_t>(seed);
  try {
    for (const auto& m : moves) a.board_moves.push_back(rig_sim::parseBoardMove(m));
    for (const auto& k : knocks) a.camera_knocks.push_back(rig_sim::parseCameraKnock(k));
    for (const auto& e : scales) a.encoder_scales.push_back(rig_sim::parseEncoderScale(e));
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "make_sim_bag: %s\n", e.what());
    std::exit(2);
  }
  for (const auto& spec : offsets) {
    const auto colon = spec.rfind(':');
    char* end = nullptr;
    const double s = colon == std::string::npos ? NAN : std::strtod(spec.c_str() + colon + 1, &end);
    if (colon == std::string::npos || colon == 0 || colon + 1 == spec.size() || *end != '\0' || !std::isfinite(s) ||
        std::abs(s) > 3600.0) {
      std::fprintf(stderr, "make_sim_bag: --camera-clock-offset '%s': expected CAM:S (seconds, |S| <= 3600), "
                   "e.g. cam1:0.02\n", spec.c_str());
      std::exit(2);
    }
    if (!a.clock_offsets.emplace(spec.substr(0, colon), s).second) {
      std::fprintf(stderr, "make_sim_bag: --camera-clock-offset: camera '%s' given twice\n", spec.substr(0, colon).c_str());
      std::exit(2);
    }
  }
  if (a.world.empty() || (a.poses.empty() == a.sweep.empty()) || a.output.empty()) {
    std::fprintf(stderr, "make_sim_bag: --world, --output and one of --poses or --sweep are required\n");
    std::cerr << opts << "\n";
    std::exit(2);
  }
  if (!(a.frame_rate > 0) || a.frame_rate > 1000) {
    std::fprintf(stderr, "make_sim_bag: --frame-rate must be in (0, 1000] Hz\n");
    std::exit(2);
  }
  if (!a.sweep.empty() && !vm.count("plan-kind")) a.plan_kind = "continuous";
  const std::vector<std::string> encodings{"mono8", "mono16", "bgr8", "rgb8", "bayer_rggb8", "compressed"};
  if (std::find(encodings.begin(), encodings.end(), a.encoding) == encodings.end()) {
    std::fprintf(stderr, "make_sim_bag: --encoding: '%s' is not one of mono8, mono16, bgr8, rgb8, bayer_rggb8, compressed\n",
                 a.encoding.c_str());
    std::exit(2);
  }
  if (a.compression != "none" && a.compression != "bz2" && a.compression != "lz4") {
    std::fprintf(stderr, "make_sim_bag: --compression: '%s' is not one of none, bz2, lz4\n", a.compression.c_str());
    std::exit(2);
  }
  if (a.compressed_format != "png" && a.compressed_format != "jpeg") {
    std::fprintf(stderr, "make_sim_bag: --compressed-format must be png or jpeg\n");
    std::exit(2);
  }
  if (a.camera_info != "nominal" && a.camera_info != "zeros" && a.camera_info != "none") {
    std::fprintf(stderr, "make_sim_bag: --camera-info must be nominal, zeros or none\n");
    std::exit(2);
  }
  if (!(a.rate > 0) || !(a.max_velocity_deg > 0) || !(a.acceleration_deg > 0) || a.settle < 0 || a.hold < 0) {
    std::fprintf(stderr, "make_sim_bag: --rate, --max-velocity-deg, --acceleration-deg must be positive; --settle, --hold not negative\n");
    std::exit(2);
  }
  return a;
}

struct PoseLine {
  std::string camera, segment = "board0";
  double outer = 0.0, inner = 0.0;
  bool moving = false;
  int line = 0;
};

std::vector<PoseLine> readPoses(const std::string& path, const rig_sim::SimWorld& world) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot be read");
  std::vector<PoseLine> out;
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    ++n;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line = line.substr(0, hash);
    std::istringstream ss(line);
    PoseLine p;
    p.line = n;
    if (!(ss >> p.camera)) continue;  // blank line
    if (!(ss >> p.outer >> p.inner) || !std::isfinite(p.outer) || !std::isfinite(p.inner))
      throw std::runtime_error(path + ":" + std::to_string(n) + ": expected `camera outer_rad inner_rad [segment] [moving]`");
    if (std::abs(p.outer) > 2 * M_PI || std::abs(p.inner) > 2 * M_PI)
      throw std::runtime_error(path + ":" + std::to_string(n) + ": angle beyond ±2π: the file is in radians");
    std::string word;
    while (ss >> word) {
      if (word == "moving") p.moving = true;
      else p.segment = word;
    }
    world.camera(p.camera);  // throws UnknownCameraError listing the names
    out.push_back(p);
  }
  if (out.empty()) throw std::runtime_error(path + ": no poses");
  return out;
}

// ------------------------------------------------------------------------- rendering
struct Frame {
  int index = 0;
  std::string camera;
  double exposure_start = 0;              // true (turntable) time of the exposure's start, s
  double stamp = 0;                       // the image stamp: exposure_start on the camera's clock
  rig_sim::JointPath path;                // controller-space true angles from the exposure's start on
  std::string segment;                    // the pose's segment: the sim placement rendered, if it names one
  int world = 0;                          // index into FaultSchedule::worlds: the truth at this image
};

// Renders frames in worker threads, handed out in order, at most `window` ahead of the writer.
class RenderPool {
 public:
  static constexpr std::size_t kRenderersPerThread = 4;
  RenderPool(const std::vector<rig_sim::SimWorld>& worlds, const std::vector<Frame>& frames, const Args& args,
             int threads)
      : worlds_(worlds), frames_(frames), args_(args), window_(static_cast<size_t>(2 * threads + 2)) {
    for (int i = 0; i < threads; ++i) workers_.emplace_back([this] { run(); });
  }
  ~RenderPool() {
    {
      std::lock_guard<std::mutex> lk(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    for (auto& w : workers_) w.join();
  }
  // Blocks until frame i is rendered; returns it (for --encoding compressed: the PNG/JPEG bytes as
  // a 1 x N matrix) and frees its slot.
  cv::Mat take(size_t i, std::string* error) {
    std::unique_lock<std::mutex> lk(mutex_);
    cv_.wait(lk, [&] { return done_.count(i) || !error_.empty(); });
    if (!error_.empty()) {
      *error = error_;
      return cv::Mat();
    }
    cv::Mat m = std::move(done_[i]);
    done_.erase(i);
    consumed_ = i + 1;
    lk.unlock();
    cv_.notify_all();
    return m;
  }

 private:
  void run() {
    // This thread's renderers, one per camera of the current world (a sweep's cameras alternate
    // frame by frame; a stop-and-go plan is grouped by camera), the most recently used first and at
    // most kRenderersPerThread of them (each holds tens of MB), all rebuilt when a fault changes
    // the world (a moved board, a knocked camera).
    std::vector<std::unique_ptr<rig_sim::Renderer>> renderers;
    int renderer_world = -1;
    while (true) {
      size_t i;
      {
        std::unique_lock<std::mutex> lk(mutex_);
        cv_.wait(lk, [&] { return stop_ || (next_ < frames_.size() && next_ < consumed_ + window_); });
        if (stop_ || next_ >= frames_.size()) return;
        i = next_++;
      }
      const Frame& f = frames_[i];
      cv::Mat img;
      try {
        if (renderer_world != f.world) {
          renderers.clear();
          renderer_world = f.world;
        }
        auto it = std::find_if(renderers.begin(), renderers.end(),
                               [&f](const std::unique_ptr<rig_sim::Renderer>& r) { return r->camera().name == f.camera; });
        if (it == renderers.end()) {
          if (renderers.size() >= kRenderersPerThread) renderers.pop_back();
          renderers.insert(renderers.begin(), std::make_unique<rig_sim::Renderer>(worlds_.at(f.world), f.camera));
        } else {
          std::rotate(renderers.begin(), it, it + 1);
        }
        rig_sim::Renderer* renderer = renderers.front().get();
        const rig_sim::SimWorld& w = worlds_[f.world];
        // A segment that names a placement of the sim world: that board stands (the operator
        // moved it there); otherwise the world file's placements_up stand.
        if (w.placementIndex(f.segment) >= 0 && renderer->world().upPlacementNames() != f.segment)
          renderer->setUpPlacements({f.segment});
        const std::uint64_t base = args_.seed ? args_.seed : w.seed();
        renderer->setNoiseSeed(base * 1000003ULL + 7919ULL * static_cast<std::uint64_t>(i) + 1);
        img = renderer->renderMono8(f.path);  // over the camera's exposure (an instant: at the stamp)
        if (args_.encoding == "compressed") {  // encoded here, in parallel; a 1 x N byte matrix
          std::vector<uchar> buf;
          std::vector<int> params;
          if (args_.compressed_format == "jpeg") params = {cv::IMWRITE_JPEG_QUALITY, args_.jpeg_quality};
          else params = {cv::IMWRITE_PNG_COMPRESSION, 1};
          cv::imencode(args_.compressed_format == "jpeg" ? ".jpg" : ".png", img, buf, params);
          img = cv::Mat(buf, true).reshape(1, 1);
        }
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lk(mutex_);
        error_ = std::string("rendering ") + f.camera + " failed: " + e.what();
        cv_.notify_all();
        return;
      }
      {
        std::lock_guard<std::mutex> lk(mutex_);
        done_[i] = std::move(img);
      }
      cv_.notify_all();
    }
  }

  const std::vector<rig_sim::SimWorld>& worlds_;
  const std::vector<Frame>& frames_;
  const Args& args_;
  size_t window_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<size_t, cv::Mat> done_;
  size_t next_ = 0, consumed_ = 0;
  bool stop_ = false;
  std::string error_;
  std::vector<std::thread> workers_;
};

// A grey scene seen through an RGGB colour filter array with unequal channel sensitivities.
cv::Mat toBayerRggb(const cv::Mat& mono) {
  cv::Mat out(mono.size(), CV_8UC1);
  const double gain_r = 0.82, gain_g = 1.0, gain_b = 0.68;
  for (int y = 0; y < mono.rows; ++y) {
    const uchar* s = mono.ptr<uchar>(y);
    uchar* d = out.ptr<uchar>(y);
    for (int x = 0; x < mono.cols; ++x) {
      const double g = (y % 2 == 0) ? (x % 2 == 0 ? gain_r : gain_g) : (x % 2 == 0 ? gain_g : gain_b);
      d[x] = cv::saturate_cast<uchar>(s[x] * g);
    }
  }
  return out;
}

std::string jsonEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o;
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), f, v);
  return buf;
}

void writeTruth(const std::string& path, const rig_sim::SimWorld& world, const std::string& world_path,
                const std::vector<rig_sim::AppliedFault>& faults, const std::map<std::string, double>& clock_offsets) {
  // Written by the result-file library: the cameras with calibration.yaml's contract keys.
  namespace tc = turntable_calibration;
  tc::SimTruth t;
  t.source = world_path;
  t.turntable = world.turntable().error_model;
  t.encoder_noise_rad = world.turntable().encoder_noise;
  auto board = [](const std::string& name, const rig_sim::BoardSpec& b) {
    tc::SimTruthBoard out;
    out.name = name;
    out.board = b.core();
    out.T_base_board = b.T_base_board;
    return out;
  };
  t.board = board("", world.board());
  for (const auto& p : world.placements()) t.placements.push_back(board(p.name, p.board));
  for (const auto& c : world.cameras()) {
    tc::CalibrationFileCamera cc;
    cc.name = c.name;
    cc.intrinsics = c.intrinsics;
    cc.T_platform_camera = c.T_platform_camera;
    t.rig.cameras.push_back(cc);
    tc::SimTruthCameraTiming timing;  // issue 32: the camera's clock, rolling shutter and exposure
    timing.camera = c.name;
    const auto off = clock_offsets.find(c.name);
    timing.clock_offset_s = off == clock_offsets.end() ? 0.0 : off->second;
    timing.rolling_shutter_line_delay_us = c.image.rolling_shutter_line_delay_us;
    timing.exposure_s = c.image.exposure_s;
    t.camera_timing.push_back(timing);
  }
  for (const auto& f : faults) {
    tc::SimTruthFault o;
    o.kind = f.kind;
    o.description = f.description;
    o.from_image = f.from_image;
    o.placement = f.placement;
    o.camera = f.camera;
    o.from_camera_image = f.from_camera_image;
    o.frame = f.frame;
    o.rotation_arcsec = f.change.rotation_arcsec;
    o.translation_mm = f.change.translation_mm;
    o.pose_before = f.pose_before;
    o.pose_after = f.pose_after;
    o.axis = f.axis;
    o.reading_scale = f.reading_scale;
    o.true_per_reading = f.true_per_reading;
    t.injected.push_back(o);
  }
  tc::writeSimTruthFile(path, t);
}

// Applies --change-camera CAM:RX,RY,RZ,TX,TY,TZ[,DF] (arcsec, mm, px); exits 2 on a malformed value.
void applyChanges(rig_sim::SimWorld& world, const std::vector<std::string>& changes) {
  for (const auto& spec : changes) {
    const auto colon = spec.find(':');
    std::vector<double> v;
    if (colon != std::string::npos) {
      std::stringstream ss(spec.substr(colon + 1));
      std::string item;
      while (std::getline(ss, item, ',')) {
        char* end = nullptr;
        const double x = std::strtod(item.c_str(), &end);
        if (item.empty() || *end != '\0' || !std::isfinite(x)) {
          v.clear();
          break;
        }
        v.push_back(x);
      }
    }
    if (colon == std::string::npos || colon == 0 || (v.size() != 6 && v.size() != 7)) {
      std::fprintf(stderr, "make_sim_bag: --change-camera '%s': expected CAM:RX,RY,RZ,TX,TY,TZ[,DF] "
                   "(arcsec, mm, px), e.g. cam1:20,0,0,0,0,0\n", spec.c_str());
      std::exit(2);
    }
    const Eigen::Vector3d rot = Eigen::Vector3d(v[0], v[1], v[2]) * kArcsec;
    const Eigen::Vector3d shift = Eigen::Vector3d(v[3], v[4], v[5]) * 1e-3;
    world.changeCamera(spec.substr(0, colon), rot, shift, v.size() == 7 ? v[6] : 0.0);
  }
}

// The written sweep's records (/sequencer/sweep_log), as the sequencer publishes them.
turntable_calibration_msgs::SweepRecord sweepRecord(const rig_sim::SweepRow& r, const rig_sim::SweepRowTimes& times,
                                                     bool end, int row_count, double run_start, double run_end) {
  turntable_calibration_msgs::SweepRecord m;
  const double at = end ? times.move_end : times.move_start;
  m.header.stamp = ros::Time(at);
  m.state = end ? "end" : "start";
  m.segment = r.segment;
  m.cameras = r.cameras;
  m.row_index = r.index + 1;
  m.row_count = row_count;
  m.key = r.key();
  m.plan_digest = "sim";
  m.axis = r.axisName();
  m.from_outer = r.start.outer;
  m.from_inner = r.start.inner;
  m.to_outer = r.end.outer;
  m.to_inner = r.end.inner;
  m.speed = r.speed;
  m.start = ros::Time(times.move_start);
  if (end) m.end = ros::Time(times.move_end);
  m.elapsed = at - run_start;
  m.remaining = run_end - at;
  return m;
}

std::string planJson(const Args& args, const std::vector<PoseLine>& poses, const std::vector<rig_sim::SweepRow>& rows) {
  std::ostringstream js;
  js << "{\"format\": 1, \"source\": \"make_sim_bag\", \"world\": \"" << jsonEscape(args.world)
     << "\", \"plan\": {\"kind\": \"" << jsonEscape(args.plan_kind) << "\", ";
  if (rows.empty()) {
    js << "\"poses\": [";
    for (size_t i = 0; i < poses.size(); ++i)
      js << (i ? ", " : "") << "{\"index\": " << i << ", \"segment\": \"" << jsonEscape(poses[i].segment)
         << "\", \"camera\": \"" << jsonEscape(poses[i].camera) << "\", \"outer\": " << fmt("%.12g", poses[i].outer)
         << ", \"inner\": " << fmt("%.12g", poses[i].inner) << "}";
    js << "]}}";
    return js.str();
  }
  // A continuous plan: its rows as sweep_planner.planning.SweepRow.to_dict writes them.
  js << "\"digest\": \"sim\", \"segments\": [], \"rows\": [";
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    js << (i ? ", " : "") << "{\"index\": " << r.index << ", \"segment\": \"" << jsonEscape(r.segment)
       << "\", \"camera\": \"" << jsonEscape(r.camera) << "\", \"axis\": \"" << r.axisName() << "\", \"start\": ["
       << fmt("%.12g", r.start.outer) << ", " << fmt("%.12g", r.start.inner) << "], \"end\": ["
       << fmt("%.12g", r.end.outer) << ", " << fmt("%.12g", r.end.inner) << "], \"speed\": " << fmt("%.12g", r.speed)
       << ", \"run_up\": " << fmt("%.12g", r.run_up) << ", \"cameras\": [";
    for (size_t k = 0; k < r.cameras.size(); ++k) js << (k ? ", " : "") << "\"" << jsonEscape(r.cameras[k]) << "\"";
    js << "], \"key\": \"" << jsonEscape(r.key()) << "\"}";
  }
  js << "]}}";
  return js.str();
}

int run(const Args& args) {
  rig_sim::SimWorld loaded = rig_sim::SimWorld::loadFile(args.world);
  applyChanges(loaded, args.changes);
  for (const auto& [camera, offset] : args.clock_offsets) loaded.camera(camera);  // UnknownCameraError lists them
  const bool sweep = !args.sweep.empty();
  const double vmax = args.max_velocity_deg * M_PI / 180.0, acc = args.acceleration_deg * M_PI / 180.0;
  auto clockOffset = [&args](const std::string& camera) {
    const auto it = args.clock_offsets.find(camera);
    return it == args.clock_offsets.end() ? 0.0 : it->second;
  };

  // The timeline: each image's camera, segment, true exposure start and stamp; the motion.
  std::vector<PoseLine> poses;
  std::vector<rig_sim::SweepRow> rows;
  std::unique_ptr<rig_sim::SweepTimeline> timeline;  // --sweep
  std::unique_ptr<rig_sim::TurntableMotion> stop_and_go;  // --poses
  struct Capture {
    double settle_stamp;
  };
  std::vector<Frame> frames;
  std::vector<Capture> caps;
  double t_last;
  if (sweep) {
    rows = rig_sim::readSweepFile(args.sweep, loaded);
    rig_sim::SweepOptions o;
    o.start_time = args.start_time;
    o.settle = args.settle;
    o.hold = args.hold;
    o.max_velocity = vmax;
    o.acceleration = acc;
    o.frame_rate = args.frame_rate;
    o.clock_offsets = args.clock_offsets;
    o.ring_amplitude = args.ring_arcsec * kArcsec;
    try {
      timeline = std::make_unique<rig_sim::SweepTimeline>(rig_sim::planSweep(rows, loaded, o));
    } catch (const std::invalid_argument& e) {
      std::fprintf(stderr, "make_sim_bag: %s: %s\n", args.sweep.c_str(), e.what());
      return 2;
    }
    for (size_t i = 0; i < rows.size(); ++i)
      if (timeline->rows[i].run_up_too_short && !args.quiet)
        std::fprintf(stderr, "make_sim_bag: %s:%d: warning: the run-up %.4f deg is shorter than the %.4f deg the "
                     "axis needs to reach %.4f deg/s: part of the useful span is swept while accelerating\n",
                     args.sweep.c_str(), rows[i].line, rows[i].run_up * 180 / M_PI,
                     rows[i].speed * rows[i].speed / (2 * acc) * 180 / M_PI, rows[i].speed * 180 / M_PI);
    for (const auto& sf : timeline->frames) {
      Frame f;
      f.index = static_cast<int>(frames.size());
      f.camera = sf.camera;
      f.segment = sf.segment;
      f.exposure_start = sf.exposure_start;
      f.stamp = sf.stamp;
      frames.push_back(f);
    }
    if (frames.empty()) {
      std::fprintf(stderr, "make_sim_bag: %s: no frame falls within any row's move\n", args.sweep.c_str());
      return 2;
    }
    t_last = timeline->end_time + 0.5;
  } else {
    poses = readPoses(args.poses, loaded);
    stop_and_go = std::make_unique<rig_sim::TurntableMotion>(args.ring_arcsec * kArcsec, 4.0, 0.08);
    double t = args.start_time + 1.0;
    for (size_t i = 0; i < poses.size(); ++i) {
      const PoseLine& p = poses[i];
      const double t_move = t;
      const double t_end = stop_and_go->moveTo(t, p.outer, p.inner, vmax, acc);
      double start;
      if (p.moving && t_end > t_move) {
        start = 0.5 * (t_move + t_end);  // the camera exposes half-way through the move
      } else {
        start = t_end + args.settle + 0.02;  // settle, trigger, exposure latency
      }
      // Round to microseconds, as a camera driver's clock would.
      start = std::round(start * 1e6) / 1e6;
      Frame f;
      f.index = static_cast<int>(i);
      f.camera = p.camera;
      f.segment = p.segment;
      f.exposure_start = start;
      f.stamp = start + clockOffset(p.camera);
      frames.push_back(f);
      caps.push_back({t_end + args.settle});
      t = std::max(start, t_end) + args.hold;
    }
    t_last = t + 0.5;
  }
  const rig_sim::TurntableMotion& motion = sweep ? timeline->motion : *stop_and_go;
  for (auto& f : frames) f.path = motion.framePath(f.exposure_start);  // the motion is complete

  // The faults (issue 29): the world of every image (the encoder scale already in the first).
  std::vector<std::string> image_cameras, image_segments;
  for (const auto& f : frames) {
    image_cameras.push_back(f.camera);
    image_segments.push_back(f.segment);
  }
  rig_sim::FaultSchedule schedule;
  try {
    schedule = rig_sim::scheduleFaults(loaded, image_cameras, image_segments, args.board_moves, args.camera_knocks,
                                       args.encoder_scales);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "make_sim_bag: %s\n", e.what());
    return 2;
  }
  for (size_t i = 0; i < frames.size(); ++i) frames[i].world = schedule.world_of_image[i];
  const rig_sim::SimWorld& world = schedule.worlds.front();
  if (!args.quiet)
    for (const auto& f : schedule.applied) std::fprintf(stderr, "make_sim_bag: fault: %s\n", f.description.c_str());
  if (!args.truth.empty()) writeTruth(args.truth, world, args.world, schedule.applied, args.clock_offsets);

  const double dt_js = 1.0 / args.rate;
  const int threads = args.threads > 0 ? args.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  rosbag::Bag bag;
  bag.open(args.output, rosbag::bagmode::Write);
  bag.setCompression(args.compression == "bz2"   ? rosbag::compression::BZ2
                     : args.compression == "lz4" ? rosbag::compression::LZ4
                                                 : rosbag::compression::Uncompressed);
  bag.setChunkThreshold(768 * 1024);

  std::mt19937_64 rng(args.seed ? args.seed : world.seed());
  std::normal_distribution<double> enc_noise(0.0, 1.0);
  std::uniform_real_distribution<double> jitter(0.0, 1.0);
  const double noise = world.turntable().encoder_noise;

  if (args.capture_log) {
    std_msgs::String s;
    s.data = planJson(args, poses, rows);
    bag.write("/sequencer/plan", ros::Time(args.start_time), s);
  }

  double next_js = args.start_time;
  uint32_t js_seq = 0;
  auto writeJointStatesUntil = [&](double until) {
    while (next_js <= until) {
      double q[2], dq[2];
      motion.state(next_js, q, dq);
      sensor_msgs::JointState js;
      js.header.seq = js_seq++;
      js.header.stamp = ros::Time(next_js);
      js.name = {"turntable_outer", "turntable_inner"};
      js.position = {q[0] + noise * enc_noise(rng), q[1] + noise * enc_noise(rng)};
      js.velocity = {dq[0], dq[1]};
      js.effort = {};
      bag.write("/turntable/joint_states", ros::Time(next_js + 0.0005 + 0.001 * jitter(rng)), js);
      next_js += dt_js;
    }
  };
  // The sweep's records, in time order: row i's "start" is record 2i, its "end" 2i + 1.
  size_t next_record = 0, records_written = 0;
  auto writeRecordsUntil = [&](double until) {
    if (!sweep || !args.capture_log) return;
    while (next_record < 2 * rows.size()) {
      const size_t r = next_record / 2;
      const bool end = next_record % 2 == 1;
      const auto& times = timeline->rows[r];
      const double at = end ? times.move_end : times.move_start;
      if (at > until) return;
      writeJointStatesUntil(at);
      const auto m = sweepRecord(rows[r], times, end, static_cast<int>(rows.size()), args.start_time, timeline->end_time);
      bag.write("/sequencer/sweep_log", ros::Time(at + 0.001), m);
      ++next_record;
      ++records_written;
    }
  };

  RenderPool pool(schedule.worlds, frames, args, threads);
  std::map<std::string, uint32_t> image_seq;
  std::unique_ptr<turntable_calibration::ProgressBar> bar;
  if (!args.quiet) bar = std::make_unique<turntable_calibration::ProgressBar>("make_sim_bag: rendering", frames.size());
  const auto render_start = std::chrono::steady_clock::now();
  std::size_t bytes_images = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    const Frame& f = frames[i];
    const double stamp = f.stamp;
    // Received (bag time, the recorder's clock = the turntable's) after the exposure and transfer.
    const double receive = f.exposure_start + 0.015 + 0.02 * jitter(rng);
    writeRecordsUntil(receive);
    writeJointStatesUntil(receive);
    std::string error;
    cv::Mat mono = pool.take(i, &error);
    if (mono.empty()) throw std::runtime_error(error.empty() ? "rendering failed" : error);
    bytes_images += mono.total() * mono.elemSize();
    const auto& cam = world.camera(f.camera);
    std_msgs::Header h;
    h.seq = image_seq[f.camera]++;
    h.stamp = ros::Time(stamp);
    h.frame_id = f.camera;
    const std::string ns = "/" + f.camera;
    if (args.encoding == "compressed") {
      sensor_msgs::CompressedImage ci;
      ci.header = h;
      ci.data.assign(mono.ptr<uchar>(0), mono.ptr<uchar>(0) + mono.total());  // encoded by the pool
      ci.format = "mono8; " + args.compressed_format + " compressed mono8";
      bag.write(ns + "/image_raw/compressed", ros::Time(receive), ci);
    } else {
      cv::Mat img;
      std::string enc = args.encoding;
      if (enc == "mono8") img = mono;
      else if (enc == "mono16") mono.convertTo(img, CV_16U, 16.0);  // a 12-bit sensor in 16-bit words
      else if (enc == "bgr8") cv::cvtColor(mono, img, cv::COLOR_GRAY2BGR);
      else if (enc == "rgb8") cv::cvtColor(mono, img, cv::COLOR_GRAY2RGB);
      else if (enc == "bayer_rggb8") img = toBayerRggb(mono);
      sensor_msgs::ImagePtr msg = cv_bridge::CvImage(h, enc, img).toImageMsg();
      bag.write(ns + "/image_raw", ros::Time(receive), *msg);
    }
    if (args.camera_info != "none") {
      sensor_msgs::CameraInfo info;
      info.header = h;
      info.width = cam.intrinsics.width;
      info.height = cam.intrinsics.height;
      if (args.camera_info == "nominal") {
        const double fpx = args.focal_length_mm * 1e-3 / (args.pixel_size_um * 1e-6);
        const double cx = (cam.intrinsics.width - 1) / 2.0, cy = (cam.intrinsics.height - 1) / 2.0;
        info.distortion_model = "plumb_bob";
        info.D = {0, 0, 0, 0, 0};
        info.K = {fpx, 0, cx, 0, fpx, cy, 0, 0, 1};
        info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
        info.P = {fpx, 0, cx, 0, 0, fpx, cy, 0, 0, 0, 1, 0};
      }  // zeros: an uncalibrated camera_info_manager publishes K = 0
      bag.write(ns + "/camera_info", ros::Time(receive + 0.0001), info);
    }
    if (args.capture_log && !sweep) {
      const PoseLine& p = poses[i];
      turntable_calibration_msgs::CaptureRecord log;
      log.header.stamp = ros::Time(stamp);
      log.header.frame_id = p.camera;
      log.camera = p.camera;
      log.segment = p.segment;
      log.pose_index = static_cast<int>(i) + 1;
      log.pose_count = static_cast<int>(poses.size());
      char key[160];
      std::snprintf(key, sizeof(key), "%s/%s/%+.4f/%+.4f", p.segment.c_str(), p.camera.c_str(), p.outer * 180 / M_PI,
                    p.inner * 180 / M_PI);
      char pose_id[128];
      std::snprintf(pose_id, sizeof(pose_id), "%s/%s/%04d", p.segment.c_str(), p.camera.c_str(), static_cast<int>(i) + 1);
      log.key = key;
      log.pose_id = pose_id;
      log.plan_digest = "sim";
      log.outer = p.outer;
      log.inner = p.inner;
      double q[2], dq[2];
      motion.state(caps[i].settle_stamp, q, dq);
      log.measured_outer = q[0];
      log.measured_inner = q[1];
      log.settle_stamp = ros::Time(caps[i].settle_stamp);
      log.image_seq = h.seq;
      log.triggered = true;
      log.attempts = 1;
      log.elapsed = f.exposure_start - args.start_time;
      log.remaining = (frames.back().exposure_start - f.exposure_start);
      bag.write("/sequencer/capture_log", ros::Time(receive + 0.002), log);
    }
    if (bar) bar->update(i + 1);
  }
  if (bar) bar->finish("images");
  const double render_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count();
  writeRecordsUntil(t_last);
  writeJointStatesUntil(t_last);
  bag.close();
  if (!args.quiet) {
    std::fprintf(stderr, "make_sim_bag: wrote %s: %zu images", args.output.c_str(), frames.size());
    if (sweep) std::fprintf(stderr, " along %zu sweep rows (%zu sweep_log records)", rows.size(), records_written);
    std::fprintf(stderr, ", %u joint states, %.1f s of data; rendered and written in %.1f s (%.2f frames/s, %d threads, "
                 "%.1f MB of image data)\n", js_seq, t_last - args.start_time, render_s, frames.size() / render_s, threads,
                 bytes_images / 1e6);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parseArgs(argc, argv);
  try {
    return run(args);
  } catch (const rig_sim::SimWorldError& e) {
    std::fprintf(stderr, "make_sim_bag: sim world: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_sim_bag: %s\n", e.what());
    return 1;
  }
}
