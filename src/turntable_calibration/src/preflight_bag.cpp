// preflight_bag: what a preflight's bag says of the rig (issue 31), written to preflight_measured.yaml
// (turntable_calibration_io/preflight_file.h). The bag is recorded by rig_preflight's drive
// (`rosrun rig_preflight preflight`): the joint states, the images, and on /preflight/record one
// JSON event per step:
//   {"event": "move", "purpose": "step"|"pose", "axis": "outer"|"inner"|"", "target": [o, i] (rad),
//    "from": [o, i], "sent": t, "success": b, "message": s, "settle_stamp": t, "settle_time": s}
//   {"event": "hold", "start": t, "end": t}                       a quiet standstill
//   {"event": "capture", "camera": c, "sent": t|null, "answered": t|null, "stamp": s|null,
//    "success": b, "message": s, "pose": [o, i]}                  one exposure at a camera's first pose
//   {"event": "first_pose", "camera": c, "pose": [o, i]}
// Times are seconds of the recording host's ROS time (the turntable host's). Everything decoded
// here goes through the calibration's own code: message_adapter.h, the detector, clock_offset.h.
//
//   rosrun turntable_calibration preflight_bag --bag preflight.bag --config solver.yaml --output DIR/preflight_measured.yaml
#include "turntable_calibration/bag_repair.h"
#include "turntable_calibration/calibration_config.h"
#include "turntable_calibration/clock_offset.h"
#include "turntable_calibration/message_adapter.h"

#include <turntable_calibration_core/command_line.h>
#include <turntable_calibration_core/detection.h>
#include <turntable_calibration_core/exceptions.h>
#include <turntable_calibration_core/rig_preflight.h>
#include <turntable_calibration_io/preflight_file.h>

#include <boost/program_options.hpp>
#include <rosbag/view.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace tc = turntable_calibration;

namespace {

constexpr const char* kRecordTopic = "/preflight/record";
constexpr double kArcsec = 3.14159265358979323846 / (180.0 * 3600.0);
constexpr double kDegPerRad = 180.0 / 3.14159265358979323846;

struct Joint {
  double t, outer, inner;
};

struct Image {
  double stamp, arrival;
  cv::Mat gray;
  std::string error;
};

double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double num(const YAML::Node& n, const char* key) {
  const YAML::Node v = n[key];
  if (!v || v.IsNull()) return NAN;
  return v.as<double>();
}

std::pair<double, double> pair(const YAML::Node& n, const char* key) {
  const YAML::Node v = n[key];
  if (!v || !v.IsSequence() || v.size() != 2) return {NAN, NAN};
  return {v[0].as<double>(), v[1].as<double>()};
}

// The bag's content this tool reads.
struct Recording {
  std::vector<YAML::Node> events;
  std::vector<Joint> joints;
  std::map<int, std::vector<Image>> images;  // per camera: stamps and arrivals; pixels of the captured ones
  tc::ClockOffsetMonitor clocks;
};

Recording read(tc::ReadableBag& bag, const tc::CalibrationConfig& config) {
  Recording r;
  r.clocks.setHistory(std::numeric_limits<double>::infinity());
  std::map<std::string, int> cam_of_topic;
  std::vector<std::string> topics = {config.joint_states_topic};
  for (size_t c = 0; c < config.cameras.size(); ++c) {
    cam_of_topic[config.cameras[c].image_topic] = static_cast<int>(c);
    topics.push_back(config.cameras[c].image_topic);
  }
  // The events first: they name the images measured, the only ones whose pixels are kept (a
  // streaming camera records far more frames than the preflight exposes).
  std::map<std::string, std::vector<double>> wanted;  // camera name -> stamps of its captures
  {
    rosbag::View events(bag.bag(), rosbag::TopicQuery(std::vector<std::string>{kRecordTopic}));
    for (const rosbag::MessageInstance& m : events) {
      const auto s = m.instantiate<std_msgs::String>();
      if (!s) continue;
      try {
        r.events.push_back(YAML::Load(s->data));  // JSON is YAML
      } catch (const YAML::Exception& e) {
        throw tc::FileFormatError(std::string(kRecordTopic) + " at " + std::to_string(m.getTime().toSec()) +
                                  ": not a JSON event: " + e.what());
      }
      const YAML::Node& e = r.events.back();
      if (e["event"].as<std::string>() == "capture" && e["success"].as<bool>() && e["stamp"] && !e["stamp"].IsNull())
        wanted[e["camera"].as<std::string>()].push_back(e["stamp"].as<double>());
    }
  }
  rosbag::View view(bag.bag(), rosbag::TopicQuery(topics));
  for (const rosbag::MessageInstance& m : view) {
    const double arrival = m.getTime().toSec();
    if (m.getTopic() == config.joint_states_topic) {
      const auto js = m.instantiate<sensor_msgs::JointState>();
      std::string problem;
      if (!js) continue;
      const auto s = tc::decodeJointState(*js, config.outer_joint, config.inner_joint, &problem);
      if (!s) throw tc::FileFormatError(config.joint_states_topic + ": " + problem);
      r.joints.push_back({s->stamp, s->outer, s->inner});
      r.clocks.addReference(s->stamp, arrival);
    } else {
      const int c = cam_of_topic.at(m.getTopic());
      tc::DecodedImage d = tc::decodeMessageImage(m);
      r.clocks.addCamera(c, d.stamp, arrival);
      const auto& w = wanted[config.cameras[c].name];
      const bool keep = std::any_of(w.begin(), w.end(), [&](double st) { return std::abs(st - d.stamp) < 1e-6; });
      r.images[c].push_back({d.stamp, arrival, keep ? d.gray : cv::Mat(), d.error});
    }
  }
  std::sort(r.joints.begin(), r.joints.end(), [](const Joint& a, const Joint& b) { return a.t < b.t; });
  return r;
}

double axisOf(const Joint& j, int axis) { return axis == 0 ? j.outer : j.inner; }

// The samples of one axis with t0 <= t <= t1.
void samples(const std::vector<Joint>& js, int axis, double t0, double t1, std::vector<double>* t,
             std::vector<double>* x) {
  for (const auto& j : js)
    if (j.t >= t0 && j.t <= t1) t->push_back(j.t), x->push_back(axisOf(j, axis));
}

void measureAxes(const Recording& r, double window, tc::PreflightMeasurement* out) {
  const char* names[2] = {"outer", "inner"};
  out->axes.resize(2);
  for (int a = 0; a < 2; ++a) {
    tc::PreflightAxis& ax = out->axes[a];
    ax.name = names[a];
    std::vector<std::vector<std::pair<double, double>>> segments;
    for (const auto& e : r.events) {
      if (e["event"].as<std::string>() != "hold") continue;
      std::vector<double> t, x;
      samples(r.joints, a, num(e, "start"), num(e, "end"), &t, &x);
      std::vector<std::pair<double, double>> seg;
      for (size_t i = 0; i < t.size(); ++i) seg.push_back({t[i], x[i]});
      segments.push_back(seg);
    }
    try {
      ax.noise = tc::measureStandstillNoise(segments, window);
      ax.noise_measured = true;
    } catch (const tc::InvalidInput& e) {
      ax.noise_note = e.what();
      out->problems.push_back(std::string(names[a]) + " axis: encoder noise not measured: " + e.what());
    }
  }
  // The step moves: the ringing from the end of the commanded motion to the next move, fitted
  // together per axis (one mount, one frequency and time constant: fitRingingJoint).
  std::vector<tc::RingingTrace> traces[2];
  std::vector<size_t> trace_move[2];
  for (size_t k = 0; k < r.events.size(); ++k) {
    const YAML::Node& e = r.events[k];
    if (e["event"].as<std::string>() != "move") continue;
    if (!e["purpose"] || e["purpose"].as<std::string>() != "step") {
      if (!e["success"].as<bool>()) {
        const auto t = pair(e, "target");
        char buf[128];
        std::snprintf(buf, sizeof(buf), "the move to outer %.3f deg inner %.3f deg failed: ", t.first * kDegPerRad,
                      t.second * kDegPerRad);
        out->failed_moves.push_back(buf + (e["message"] ? e["message"].as<std::string>() : std::string("?")));
      }
      continue;
    }
    const std::string axis = e["axis"].as<std::string>();
    const int a = axis == "outer" ? 0 : 1;
    tc::PreflightMove mv;
    const auto target = pair(e, "target"), from = pair(e, "from");
    mv.target = a == 0 ? target.first : target.second;
    mv.step = mv.target - (a == 0 ? from.first : from.second);
    mv.success = e["success"].as<bool>();
    mv.message = e["message"] ? e["message"].as<std::string>() : "";
    mv.settle_time = num(e, "settle_time");
    if (mv.success && std::isfinite(mv.settle_time)) {
      const double settle = num(e, "settle_stamp"), motion_end = settle - mv.settle_time;
      double until = r.joints.empty() ? settle : r.joints.back().t;
      for (size_t j = k + 1; j < r.events.size(); ++j)
        if (r.events[j]["event"].as<std::string>() == "move") {
          until = num(r.events[j], "sent");
          break;
        }
      tc::RingingTrace tr;
      tr.motion_end = motion_end;
      samples(r.joints, a, motion_end, until, &tr.t, &tr.angle);
      // the standstill's mean: the last half second before the next move
      double s = 0.0;
      int n = 0;
      for (size_t i = 0; i < tr.t.size(); ++i)
        if (tr.t[i] >= until - 0.5) s += tr.angle[i], ++n;
      mv.reached_error = n ? s / n - mv.target : NAN;
      traces[a].push_back(tr);
      trace_move[a].push_back(out->axes[a].moves.size());
    }
    out->axes[a].moves.push_back(mv);
  }
  for (int a = 0; a < 2; ++a) {
    if (traces[a].empty()) continue;
    const double noise = out->axes[a].noise_measured && out->axes[a].noise.sample_sigma > 0.0
                             ? out->axes[a].noise.sample_sigma : 1.0 * kArcsec;
    const std::vector<tc::RingingFit> fits = tc::fitRingingJoint(traces[a], noise);
    for (size_t i = 0; i < fits.size(); ++i) {
      tc::PreflightMove& mv = out->axes[a].moves[trace_move[a][i]];
      mv.ringing = fits[i];
      mv.left_at_settle = mv.ringing.envelope(mv.settle_time);
    }
  }
}

void measureCameras(Recording& r, const tc::CalibrationConfig& config, tc::PreflightMeasurement* out) {
  const tc::BoardSpec& board = config.placements.at(0).board;
  std::vector<std::string> driven;  // the cameras the preflight exposed (its start event); all when not said
  for (const auto& e : r.events)
    if (e["event"].as<std::string>() == "start" && e["cameras"])
      for (const auto& c : e["cameras"]) driven.push_back(c.as<std::string>());
  for (size_t ci = 0; ci < config.cameras.size(); ++ci) {
    const int c = static_cast<int>(ci);
    if (!driven.empty() && std::find(driven.begin(), driven.end(), config.cameras[ci].name) == driven.end()) continue;
    tc::PreflightCamera cam;
    cam.name = config.cameras[ci].name;
    cam.corners_total = static_cast<int>(board.numCorners());
    auto& imgs = r.images[c];
    cam.images = static_cast<int>(imgs.size());
    std::vector<double> round_trip, delivery, sharpness, det_sigma;
    std::vector<tc::Observation> found;
    bool first = true;
    for (const auto& e : r.events) {
      const std::string ev = e["event"].as<std::string>();
      if (!e["camera"] || e["camera"].as<std::string>() != cam.name) continue;
      if (ev == "first_pose") {
        const auto p = pair(e, "pose");
        cam.first_outer = p.first, cam.first_inner = p.second;
        continue;
      }
      if (ev != "capture") continue;
      ++cam.captures;
      if (!e["success"].as<bool>()) {
        ++cam.failed;
        cam.failures.push_back(e["message"] ? e["message"].as<std::string>() : "capture failed");
        continue;
      }
      const double sent = num(e, "sent"), answered = num(e, "answered"), stamp = num(e, "stamp");
      if (std::isfinite(sent) && std::isfinite(answered)) {
        round_trip.push_back(answered - sent);
        r.clocks.addTrigger(c, sent, stamp, answered);
      }
      auto it = std::find_if(imgs.begin(), imgs.end(), [&](const Image& im) { return std::abs(im.stamp - stamp) < 1e-6; });
      if (it == imgs.end()) {
        ++cam.failed;
        cam.failures.push_back("the image stamped " + std::to_string(stamp) + " is not in the bag");
        continue;
      }
      delivery.push_back(it->arrival - it->stamp);
      if (it->gray.empty()) {
        ++cam.failed;
        cam.failures.push_back("the image stamped " + std::to_string(stamp) + " cannot be decoded: " + it->error);
        continue;
      }
      const tc::Detection d = tc::detectBoard(it->gray, board, config.detection);
      if (first) {  // what the camera sees at its first pose
        first = false;
        cam.board_seen = d.found;
        cam.corners = static_cast<int>(d.corners.size());
        cam.board_reason = d.reason;
        if (d.found && !d.corners.empty()) {
          Eigen::Vector2d lo = d.corners[0], hi = d.corners[0];
          for (const auto& p : d.corners) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
          cam.coverage = (hi - lo).prod() / (double(it->gray.cols) * it->gray.rows);
        }
      }
      if (!d.found) continue;
      sharpness.push_back(d.sharpness);
      for (double s : d.corner_sigmas) det_sigma.push_back(s);
      tc::Observation o;
      o.image_id = cam.name + "@" + std::to_string(stamp);
      o.corners = d.corners;
      o.corner_ids = d.ids;
      found.push_back(o);
    }
    cam.trigger_round_trip = median(round_trip);
    cam.delivery = median(delivery);
    cam.sharpness = median(sharpness);
    cam.detector_sigma = median(det_sigma);
    if (found.size() >= 2) {
      try {
        cam.spread = tc::measureCornerSpread(found);
        cam.spread_measured = true;
      } catch (const tc::InvalidInput& e) {
        cam.spread_note = e.what();
      }
    } else {
      cam.spread_note = "the board was found in " + std::to_string(found.size()) + " of its exposures (2 needed)";
    }
    const tc::ClockOffset o = r.clocks.offset(c);
    cam.clock.measured = o.measured;
    cam.clock.one_way_offset = o.offset;
    cam.clock.bracketed = o.bracketed;
    cam.clock.lower = o.lower;
    cam.clock.upper = o.upper;
    cam.clock.triggers = o.triggers;
    out->cameras.push_back(cam);
  }
}

}  // namespace

int main(int argc, char** argv) {
  namespace po = boost::program_options;
  std::string bag_path, config_path, output;
  po::options_description opts(
      "preflight_bag: what a preflight's bag (rosrun rig_preflight preflight) says of the rig: the encoder noise, "
      "the ringing after the moves, each camera's latency, clock, board view and corner noise; written to --output "
      "(preflight_measured.yaml)");
  opts.add_options()("bag", po::value(&bag_path), "the preflight's bag")(
      "config", po::value(&config_path), "the solver configuration (board, cameras and their topics, pairing)")(
      "output", po::value(&output), "the file to write (preflight_measured.yaml)")("help,h", "this help");
  const po::variables_map vm = tc::parseCommandLine("preflight_bag", opts, argc, argv);
  if (bag_path.empty() || config_path.empty() || output.empty()) {
    std::fprintf(stderr, "preflight_bag: --bag, --config and --output are required\n");
    std::cerr << opts << "\n";
    return 2;
  }
  try {
    const tc::CalibrationConfig config = tc::loadCalibrationConfig(config_path);
    std::unique_ptr<tc::ReadableBag> bag;
    try {
      bag = std::make_unique<tc::ReadableBag>(bag_path);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "preflight_bag: %s: %s\n", bag_path.c_str(), e.what());
      return 2;
    }
    if (!bag->problem().empty())
      std::fprintf(stderr, "preflight_bag: %s: %s; reindexed a copy and using what is readable\n", bag_path.c_str(),
                   bag->problem().c_str());
    Recording rec = read(*bag, config);
    tc::PreflightMeasurement m;
    m.bag = bag_path;
    m.window_s = config.pairing.standstill.before;
    m.assumed.encoder_noise = config.pairing.standstill.encoder_noise;
    m.assumed.angle_accuracy = config.pairing.angle_accuracy;
    m.assumed.warn_offset = config.clock.warn_offset;
    m.assumed.max_offset = config.clock.max_offset;
    m.assumed.max_latency = config.clock.max_latency;
    m.assumed.min_sharpness = config.detection.min_sharpness;
    if (rec.events.empty()) {
      std::fprintf(stderr, "preflight_bag: %s has no %s events: not a preflight's bag\n", bag_path.c_str(), kRecordTopic);
      return 2;
    }
    if (rec.joints.size() < 2) {
      std::fprintf(stderr, "preflight_bag: %s: %zu joint states on %s\n", bag_path.c_str(), rec.joints.size(),
                   config.joint_states_topic.c_str());
      return 2;
    }
    std::vector<double> dt;
    for (size_t i = 1; i < rec.joints.size(); ++i) dt.push_back(rec.joints[i].t - rec.joints[i - 1].t);
    m.joint_state_rate_hz = 1.0 / median(dt);
    measureAxes(rec, m.window_s, &m);
    measureCameras(rec, config, &m);
    tc::writePreflightMeasured(output, m);
    std::printf("preflight_bag: %s -> %s\n", bag_path.c_str(), output.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "preflight_bag: %s\n", e.what());
    return 1;
  }
}
