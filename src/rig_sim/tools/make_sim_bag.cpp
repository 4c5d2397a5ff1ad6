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
// Bag (receive) time = stamp + a small transport latency, as `rosbag record` would store it.
// Faults (issue 29; rig_sim/faults.h): --move-board (the board bumped from an image of the bag on),
// --knock-camera (a camera's mount changed from one of its images on), --encoder-scale (an encoder
// reading off scale); the images are rendered with the world of their moment, the joint states and
// the noise are those of the clean bag, and the truth file (--truth) lists them under `injected:`.
// Frames are rendered in worker threads (one rig_sim::Renderer per thread); the output is the same
// whatever the number of threads (the image noise is seeded per image).
#include <rig_sim/faults.h>
#include <rig_sim/renderer.h>
#include <rig_sim/sim_world.h>
#include <turntable_calibration_io/sim_truth.h>

#include <turntable_calibration_msgs/CaptureRecord.h>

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
  std::string world, poses, output, truth;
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
  std::vector<std::string> moves, knocks, scales;
  po::options_description opts(
      "usage: make_sim_bag --world SIM_WORLD.yaml --poses FILE --output BAG [options]\n"
      "Poses file: `camera outer_rad inner_rad [segment] [moving]` per line, '#' comments.\n\noptions");
  opts.add_options()
      ("world", po::value<std::string>(&a.world), "the sim world YAML (required)")
      ("poses", po::value<std::string>(&a.poses), "the poses file (required)")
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
                         a.max_velocity_deg, a.acceleration_deg}) {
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
  if (a.world.empty() || a.poses.empty() || a.output.empty()) {
    std::fprintf(stderr, "make_sim_bag: --world, --poses and --output are required\n");
    std::cerr << opts << "\n";
    std::exit(2);
  }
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

// ------------------------------------------------------------------------- motion
// A move of both axes (the core's motion model, motion_profile.h: a trapezoidal profile per axis),
// with the damped ringing (in the direction of motion) once it ends.
struct Move {
  turntable_calibration::TrapezoidMove axis[2];
  double t_start = 0, t_end = 0;
  double ring_amp[2] = {0, 0};
};

class Trajectory {
 public:
  Trajectory(double ring_amplitude, double ring_frequency, double ring_tau)
      : ring_amp_(ring_amplitude), ring_frequency_(ring_frequency), tau_(ring_tau) {}

  // Appends a move from the current end position to (outer, inner) starting at t; returns the end time.
  double moveTo(double t, double outer, double inner, double vmax, double acc) {
    Move m;
    m.t_start = t;
    const double target[2] = {outer, inner};
    double longest = 0;
    for (int k = 0; k < 2; ++k) {
      m.axis[k] = turntable_calibration::TrapezoidMove(t, here_[k], target[k], vmax, acc);
      longest = std::max(longest, m.axis[k].duration);
      const double d = target[k] - here_[k];
      m.ring_amp[k] = std::abs(d) > 1e-9 ? (d > 0 ? ring_amp_ : -ring_amp_) : 0.0;
      here_[k] = target[k];
    }
    m.t_end = t + longest;
    moves_.push_back(m);
    return m.t_end;
  }

  // Controller-space (encoder-nominal, noise-free) angle and velocity of both axes at t.
  void state(double t, double q[2], double dq[2]) const {
    q[0] = q[1] = 0;
    dq[0] = dq[1] = 0;
    if (moves_.empty()) return;
    // The last move started at or before t.
    auto it = std::upper_bound(moves_.begin(), moves_.end(), t, [](double x, const Move& m) { return x < m.t_start; });
    if (it == moves_.begin()) {
      q[0] = moves_.front().axis[0].from;
      q[1] = moves_.front().axis[1].from;
      return;
    }
    const Move& m = *std::prev(it);
    for (int k = 0; k < 2; ++k) m.axis[k].state(t, &q[k], &dq[k]);
    // Ringing of this move's and the previous move's ends (older ones have died out).
    for (auto r = std::prev(it);; --r) {
      for (int k = 0; k < 2; ++k) {
        const double u = t - r->axis[k].end();
        if (r->ring_amp[k] == 0.0 || u <= 0 || u > 20 * tau_) continue;
        double offset, rate;
        turntable_calibration::Ringing{r->ring_amp[k], ring_frequency_, tau_}.at(u, &offset, &rate);
        q[k] += offset;
        dq[k] += rate;
      }
      if (r == moves_.begin() || std::prev(it) - r >= 1) break;
    }
  }

 private:
  double ring_amp_, ring_frequency_, tau_;
  double here_[2] = {0, 0};
  std::vector<Move> moves_;
};

// ------------------------------------------------------------------------- rendering
struct Frame {
  int index = 0;
  std::string camera;
  rig_sim::JointPath path;                // controller-space true angles from the exposure's start on
  std::string segment;                    // the pose's segment: the sim placement rendered, if it names one
  int world = 0;                          // index into FaultSchedule::worlds: the truth at this image
};

// Renders frames in worker threads, handed out in order, at most `window` ahead of the writer.
class RenderPool {
 public:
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
    std::unique_ptr<rig_sim::Renderer> renderer;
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
        // One renderer per thread, rebuilt when the camera changes (plans are grouped by camera)
        // or a fault changes the world (a moved board, a knocked camera).
        if (!renderer || renderer->camera().name != f.camera || renderer_world != f.world) {
          renderer.reset();
          renderer = std::make_unique<rig_sim::Renderer>(worlds_.at(f.world), f.camera);
          renderer_world = f.world;
        }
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
                const std::vector<rig_sim::AppliedFault>& faults) {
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

int run(const Args& args) {
  rig_sim::SimWorld loaded = rig_sim::SimWorld::loadFile(args.world);
  applyChanges(loaded, args.changes);
  const std::vector<PoseLine> poses = readPoses(args.poses, loaded);
  // The faults (issue 29): the world of every image (the encoder scale already in the first).
  std::vector<std::string> pose_cameras, pose_segments;
  for (const auto& p : poses) {
    pose_cameras.push_back(p.camera);
    pose_segments.push_back(p.segment);
  }
  rig_sim::FaultSchedule schedule;
  try {
    schedule = rig_sim::scheduleFaults(loaded, pose_cameras, pose_segments, args.board_moves, args.camera_knocks,
                                       args.encoder_scales);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "make_sim_bag: %s\n", e.what());
    return 2;
  }
  const rig_sim::SimWorld& world = schedule.worlds.front();
  if (!args.quiet)
    for (const auto& f : schedule.applied) std::fprintf(stderr, "make_sim_bag: fault: %s\n", f.description.c_str());
  if (!args.truth.empty()) writeTruth(args.truth, world, args.world, schedule.applied);

  const double vmax = args.max_velocity_deg * M_PI / 180.0, acc = args.acceleration_deg * M_PI / 180.0;
  Trajectory traj(args.ring_arcsec * kArcsec, 4.0, 0.08);
  const double dt_js = 1.0 / args.rate;
  // The timeline: exposure stamps and true angles.
  struct Capture {
    double stamp;
    double settle_stamp;
  };
  std::vector<Frame> frames;
  std::vector<Capture> caps;
  double t = args.start_time + 1.0;
  for (size_t i = 0; i < poses.size(); ++i) {
    const PoseLine& p = poses[i];
    const double t_move = t;
    const double t_end = traj.moveTo(t, p.outer, p.inner, vmax, acc);
    double stamp;
    if (p.moving && t_end > t_move) {
      stamp = 0.5 * (t_move + t_end);  // the camera exposes half-way through the move
    } else {
      stamp = t_end + args.settle + 0.02;  // settle, trigger, exposure latency
    }
    // Round to microseconds, as a camera driver's clock would.
    stamp = std::round(stamp * 1e6) / 1e6;
    Frame f;
    f.index = static_cast<int>(i);
    f.camera = p.camera;
    f.segment = p.segment;
    f.world = schedule.world_of_image[i];
    f.path = [&traj, stamp](double s) {  // rendered once the timeline is complete
      double q[2], dq[2];
      traj.state(stamp + s, q, dq);
      return rig_sim::JointAngles{q[0], q[1]};
    };
    frames.push_back(f);
    caps.push_back({stamp, t_end + args.settle});
    t = std::max(stamp, t_end) + args.hold;
  }
  const double t_last = t + 0.5;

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
    std::ostringstream js;
    js << "{\"format\": 1, \"source\": \"make_sim_bag\", \"world\": \"" << jsonEscape(args.world)
       << "\", \"plan\": {\"kind\": \"" << jsonEscape(args.plan_kind) << "\", \"poses\": [";
    for (size_t i = 0; i < poses.size(); ++i)
      js << (i ? ", " : "") << "{\"index\": " << i << ", \"segment\": \"" << jsonEscape(poses[i].segment)
         << "\", \"camera\": \"" << jsonEscape(poses[i].camera) << "\", \"outer\": " << fmt("%.12g", poses[i].outer)
         << ", \"inner\": " << fmt("%.12g", poses[i].inner) << "}";
    js << "]}}";
    std_msgs::String s;
    s.data = js.str();
    bag.write("/sequencer/plan", ros::Time(args.start_time), s);
  }

  double next_js = args.start_time;
  uint32_t js_seq = 0;
  auto writeJointStatesUntil = [&](double until) {
    while (next_js <= until) {
      double q[2], dq[2];
      traj.state(next_js, q, dq);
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

  RenderPool pool(schedule.worlds, frames, args, threads);
  std::map<std::string, uint32_t> image_seq;
  std::unique_ptr<turntable_calibration::ProgressBar> bar;
  if (!args.quiet) bar = std::make_unique<turntable_calibration::ProgressBar>("make_sim_bag: rendering", frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    const Frame& f = frames[i];
    const double stamp = caps[i].stamp;
    const double receive = stamp + 0.015 + 0.02 * jitter(rng);
    writeJointStatesUntil(receive);
    std::string error;
    cv::Mat mono = pool.take(i, &error);
    if (mono.empty()) throw std::runtime_error(error.empty() ? "rendering failed" : error);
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
    if (args.capture_log) {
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
      traj.state(caps[i].settle_stamp, q, dq);
      log.measured_outer = q[0];
      log.measured_inner = q[1];
      log.settle_stamp = ros::Time(caps[i].settle_stamp);
      log.image_seq = h.seq;
      log.triggered = true;
      log.attempts = 1;
      log.elapsed = stamp - args.start_time;
      log.remaining = (caps.back().stamp - stamp);
      bag.write("/sequencer/capture_log", ros::Time(receive + 0.002), log);
    }
    if (bar) bar->update(i + 1);
  }
  if (bar) bar->finish("images");
  writeJointStatesUntil(t_last);
  bag.close();
  if (!args.quiet)
    std::fprintf(stderr, "make_sim_bag: wrote %s: %zu images, %u joint states, %.1f s of data\n", args.output.c_str(),
                 frames.size(), js_seq, t_last - args.start_time);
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
