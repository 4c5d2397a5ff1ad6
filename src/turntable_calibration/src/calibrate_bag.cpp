// calibrate_bag: the offline calibration from rosbags (no ROS master).
//
//   rosrun turntable_calibration calibrate_bag --bag FILE [--bag FILE ...] --config FILE --output DIR
//   rosrun turntable_calibration calibrate_bag --observations DIR/observations.yaml --config FILE --output DIR
//
// Exit codes: 0 calibrated; 1 cannot calibrate (reason printed); 2 bad arguments or configuration;
// 3 unreadable bag.
#include "turntable_calibration/calibration_config.h"
#include "turntable_calibration/calibration_session.h"
#include "turntable_calibration/console.h"
#include "turntable_calibration/results_io.h"

#include <turntable_calibration_core/exceptions.h>
#include <turntable_calibration_msgs/SequencerProgress.h>

#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgcodecs.hpp>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/image_encodings.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

using namespace turntable_calibration;

namespace {

struct Args {
  std::vector<std::string> bags;
  std::string config, output, observations;
  int threads = 0;
};

void usage(FILE* f) {
  std::fprintf(f,
               "usage: calibrate_bag --bag FILE [--bag FILE ...] --config FILE --output DIR [--threads N]\n"
               "       calibrate_bag --observations FILE --config FILE --output DIR\n"
               "Calibrates the turntable rig offline from bags (sequencer bags or plain `rosbag record` of the\n"
               "joint states and the images); writes calibration.yaml, camera_info YAMLs, a Kalibr camchain and\n"
               "the observations into DIR. No ROS master is needed.\n");
}

Args parseArgs(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "calibrate_bag: %s needs a value\n", k.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (k == "--bag") a.bags.push_back(value());
    else if (k == "--config") a.config = value();
    else if (k == "--output") a.output = value();
    else if (k == "--observations") a.observations = value();
    else if (k == "--threads") a.threads = std::atoi(value().c_str());
    else if (k == "-h" || k == "--help") { usage(stdout); std::exit(0); }
    else {
      std::fprintf(stderr, "calibrate_bag: unknown argument '%s'\n", k.c_str());
      usage(stderr);
      std::exit(2);
    }
  }
  if ((a.bags.empty() && a.observations.empty()) || a.config.empty() || a.output.empty()) {
    usage(stderr);
    std::exit(2);
  }
  return a;
}

// Opens a bag; an unindexed bag (the recorder was killed before closing it) or a truncated one
// (an interrupted copy) is reindexed into a temporary copy with `rosbag reindex`, and what is
// readable is used.
std::unique_ptr<rosbag::Bag> openBag(const std::string& path, std::vector<std::string>* temp_files) {
  struct stat st;
  if (stat(path.c_str(), &st) != 0) throw std::runtime_error(path + ": no such file");
  if (st.st_size == 0) throw std::runtime_error(path + ": the file is empty (0 bytes), not a bag");
  {
    char head[13] = {0};
    FILE* f = std::fopen(path.c_str(), "rb");
    const size_t n = f ? std::fread(head, 1, sizeof(head), f) : 0;
    if (f) std::fclose(f);
    if (n < sizeof(head) || std::string(head, sizeof(head)) != "#ROSBAG V2.0\n")
      throw std::runtime_error(path + ": not a ROS bag (format 2.0): its first line is not '#ROSBAG V2.0'");
  }
  auto bag = std::make_unique<rosbag::Bag>();
  std::string problem;
  try {
    bag->open(path, rosbag::bagmode::Read);
    return bag;
  } catch (const rosbag::BagUnindexedException&) {
    problem = "the bag is not indexed (the recorder was stopped before closing it)";
  } catch (const rosbag::BagException& e) {
    problem = std::string("the bag is truncated or damaged (") + e.what() + ")";
  }
  std::fprintf(stderr, "%s: %s; reindexing a copy and using what is readable\n", path.c_str(), problem.c_str());
  char dir_tmpl[] = "/tmp/calibrate_bag_XXXXXX";
  if (!mkdtemp(dir_tmpl)) throw std::runtime_error("cannot create a temporary folder");
  temp_files->push_back(dir_tmpl);
  const std::string dir = dir_tmpl;
  const std::string copy = dir + "/reindexed.bag";
  const std::string cmd = "cp '" + path + "' '" + copy + "' && mkdir -p '" + dir + "/out' && rosbag reindex --output-dir '" +
                          dir + "/out' '" + copy + "' >/dev/null 2>&1";
  if (std::system(cmd.c_str()) != 0)
    throw std::runtime_error(path + ": " + problem + ", and rosbag reindex could not repair it");
  bag = std::make_unique<rosbag::Bag>();
  try {
    bag->open(dir + "/out/reindexed.bag", rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error(path + ": unreadable even after reindexing: " + e.what());
  }
  rosbag::View v(*bag);
  std::fprintf(stderr, "%s: %u messages readable after reindexing (%.1f s of data); the rest of the file is lost\n",
               path.c_str(), v.size(), v.size() ? (v.getEndTime() - v.getBeginTime()).toSec() : 0.0);
  return bag;
}

cv::Mat decodeImage(const rosbag::MessageInstance& m, double* stamp, std::string* error) {
  try {
    if (auto img = m.instantiate<sensor_msgs::Image>()) {
      *stamp = img->header.stamp.toSec();
      const std::string& enc = img->encoding;
      if (enc == sensor_msgs::image_encodings::MONO16 || enc == sensor_msgs::image_encodings::TYPE_16UC1)
        return cv_bridge::toCvCopy(img)->image;  // toGray8 scales 16-bit
      if (sensor_msgs::image_encodings::isBayer(enc) || sensor_msgs::image_encodings::isColor(enc) ||
          enc == sensor_msgs::image_encodings::MONO8 || enc == sensor_msgs::image_encodings::TYPE_8UC1)
        return cv_bridge::toCvCopy(img, sensor_msgs::image_encodings::MONO8)->image;
      return cv_bridge::toCvCopy(img)->image;
    }
    if (auto ci = m.instantiate<sensor_msgs::CompressedImage>()) {
      *stamp = ci->header.stamp.toSec();
      cv::Mat img = cv::imdecode(ci->data, cv::IMREAD_GRAYSCALE);
      if (img.empty()) *error = "compressed image could not be decoded (format '" + ci->format + "')";
      return img;
    }
    *error = "unsupported message type " + m.getDataType();
  } catch (const std::exception& e) {
    *error = std::string("image could not be converted: ") + e.what();
  }
  return cv::Mat();
}

std::string describeBag(const std::vector<std::unique_ptr<rosbag::Bag>>& bags) {
  std::map<std::string, std::pair<std::string, size_t>> topics;
  for (const auto& b : bags) {
    rosbag::View v(*b);
    for (const auto* c : v.getConnections()) topics[c->topic].first = c->datatype;
    for (const auto& m : v) ++topics[m.getTopic()].second;
  }
  std::string s;
  for (const auto& [t, info] : topics) s += "    " + t + " (" + info.first + ", " + std::to_string(info.second) + " messages)\n";
  return s.empty() ? "    (nothing: the bag is empty)\n" : s;
}

int run(const Args& args) {
  CalibrationConfig config;
  try {
    config = loadCalibrationConfig(args.config);
  } catch (const CalibrationError& e) {
    std::fprintf(stderr, "calibrate_bag: configuration error: %s\n", e.what());
    return 2;
  }
  for (const auto& w : config.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  PreparedData data;
  if (!args.observations.empty()) {
    try {
      data = readObservations(args.observations);
    } catch (const CalibrationError& e) {
      std::fprintf(stderr, "calibrate_bag: %s\n", e.what());
      return 2;
    }
    std::fprintf(stderr, "%zu observations of %zu cameras read from %s\n", data.observations.size(), data.cameras.size(),
                 args.observations.c_str());
  } else {
    // Reindexed copies of truncated bags, removed on every way out.
    struct TempDirs : std::vector<std::string> {
      ~TempDirs() {
        for (const auto& t : *this) std::system(("rm -rf '" + t + "'").c_str());
      }
    } temps;
    std::vector<std::unique_ptr<rosbag::Bag>> bags;
    try {
      for (const auto& b : args.bags) bags.push_back(openBag(b, &temps));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "calibrate_bag: %s\n", e.what());
      return 3;
    }
    // Which topics are there?
    std::set<std::string> present;
    for (const auto& b : bags) {
      rosbag::View v(*b);
      for (const auto* c : v.getConnections()) present.insert(c->topic);
    }
    // A bag of `rosbag record /camN/image_raw/compressed` for a configured /camN/image_raw: use
    // the compressed sub-topic and say so.
    for (auto& c : config.cameras) {
      if (!present.count(c.image_topic) && present.count(c.image_topic + "/compressed")) {
        std::fprintf(stderr, "%s: %s is not in the bag; using %s/compressed (sensor_msgs/CompressedImage)\n",
                     c.name.c_str(), c.image_topic.c_str(), c.image_topic.c_str());
        c.image_topic += "/compressed";
      }
    }
    CalibrationSession session(config);
    std::vector<std::string> missing;
    if (!present.count(config.joint_states_topic)) missing.push_back(config.joint_states_topic + " (turntable joint states)");
    for (const auto& c : config.cameras)
      if (!present.count(c.image_topic)) missing.push_back(c.image_topic + " (images of " + c.name + ")");
    if (!missing.empty()) {
      std::string m;
      for (const auto& s : missing) m += "    " + s + "\n";
      std::fprintf(stderr, "calibrate_bag: the bag(s) lack topics the configuration names:\n%sThe bag(s) hold:\n%s",
                   m.c_str(), describeBag(bags).c_str());
      return 1;
    }
    // Pass 1: joint states, camera_info, the sequencer's capture log.
    std::map<std::string, int> info_topic, image_topic;
    for (size_t c = 0; c < config.cameras.size(); ++c) {
      info_topic[config.cameras[c].camera_info_topic] = static_cast<int>(c);
      image_topic[config.cameras[c].image_topic] = static_cast<int>(c);
    }
    int bad_joint_msgs = 0, zero_stamps = 0;
    std::string joint_problem;
    for (const auto& b : bags) {
      std::vector<std::string> topics{config.joint_states_topic, config.capture_log_topic};
      for (const auto& c : config.cameras) topics.push_back(c.camera_info_topic);
      rosbag::View v(*b, rosbag::TopicQuery(topics));
      for (const auto& m : v) {
        if (m.getTopic() == config.joint_states_topic) {
          auto js = m.instantiate<sensor_msgs::JointState>();
          if (!js) continue;
          int io = -1, ii = -1;
          for (size_t k = 0; k < js->name.size(); ++k) {
            if (js->name[k] == config.outer_joint) io = static_cast<int>(k);
            if (js->name[k] == config.inner_joint) ii = static_cast<int>(k);
          }
          if (io < 0 || ii < 0 || js->position.size() < js->name.size()) {
            ++bad_joint_msgs;
            if (joint_problem.empty()) {
              joint_problem = "joint states without '" + config.outer_joint + "' and '" + config.inner_joint + "' (names:";
              for (const auto& n : js->name) joint_problem += " " + n;
              joint_problem += ")";
            }
            continue;
          }
          double t = js->header.stamp.toSec();
          if (t == 0.0) { ++zero_stamps; t = m.getTime().toSec(); }
          const double vo = js->velocity.size() > static_cast<size_t>(io) ? js->velocity[io] : 0.0;
          const double vi = js->velocity.size() > static_cast<size_t>(ii) ? js->velocity[ii] : 0.0;
          session.joints().add(t, js->position[io], js->position[ii], vo, vi);
        } else if (m.getTopic() == config.capture_log_topic) {
          auto p = m.instantiate<turntable_calibration_msgs::SequencerProgress>();
          if (!p || p->state != "captured") continue;
          const int c = config.cameraIndex(p->camera);
          if (c >= 0 && !p->segment.empty()) session.setPlacement(c, p->header.stamp.toSec(), p->segment);
        } else {
          auto ci = m.instantiate<sensor_msgs::CameraInfo>();
          if (!ci) continue;
          const int c = info_topic[m.getTopic()];
          std::array<double, 9> K;
          for (int k = 0; k < 9; ++k) K[k] = ci->K[k];
          session.addCameraInfo(c, ci->width, ci->height, K, ci->D);
        }
      }
    }
    if (session.joints().size() == 0) {
      std::fprintf(stderr, "calibrate_bag: no usable joint states on %s%s\n", config.joint_states_topic.c_str(),
                   joint_problem.empty() ? "" : (": " + joint_problem).c_str());
      return 1;
    }
    if (bad_joint_msgs) std::fprintf(stderr, "warning: %d joint-state messages skipped: %s\n", bad_joint_msgs, joint_problem.c_str());
    if (zero_stamps) std::fprintf(stderr, "warning: %d joint states had no header stamp; their bag time was used\n", zero_stamps);
    const auto& J = session.joints();
    if (J.duplicates() || J.out_of_order() || J.non_finite())
      std::fprintf(stderr, "warning: joint states: %d duplicate stamps dropped, %d out of order (sorted), %d NaN/inf refused\n",
                   J.duplicates(), J.out_of_order(), J.non_finite());
    // Pass 2: images, detected in worker threads as they are read.
    std::vector<std::string> itopics;
    for (const auto& c : config.cameras) itopics.push_back(c.image_topic);
    size_t total = 0;
    for (const auto& b : bags) total += rosbag::View(*b, rosbag::TopicQuery(itopics)).size();
    const int threads = args.threads > 0 ? args.threads : config.detection_threads;
    DetectionPool pool(config.placements, config.detection, threads);
    ProgressBar bar("detecting", total);
    size_t read = 0;
    std::map<std::pair<int, long long>, int> seen;
    int duplicate_images = 0;
    for (const auto& b : bags) {
      rosbag::View v(*b, rosbag::TopicQuery(itopics));
      for (const auto& m : v) {
        const int c = image_topic[m.getTopic()];
        session.countImage(c);
        double stamp = 0.0;
        std::string error;
        cv::Mat img = decodeImage(m, &stamp, &error);
        if (stamp == 0.0) stamp = m.getTime().toSec();
        ++read;
        if (++seen[{c, std::llround(stamp * 1e9)}] > 1) {
          ++duplicate_images;
          bar.update(read);
          continue;
        }
        if (img.empty()) {
          DetectionRecord d;
          d.camera = c;
          d.stamp = stamp;
          d.reason = error.empty() ? "empty image" : error;
          session.addDetection(d);
        } else {
          char id[128];
          std::snprintf(id, sizeof(id), "%s@%.6f", config.cameras[c].name.c_str(), stamp);
          pool.submit(c, stamp, id, std::move(img));
        }
        for (auto& d : pool.takeResults()) session.addDetection(d);
        bar.update(read, std::to_string(pool.processed()) + " detected");
      }
    }
    pool.waitIdle();
    for (auto& d : pool.takeResults()) session.addDetection(d);
    bar.finish(std::to_string(pool.threads()) + " detection threads");
    if (duplicate_images) std::fprintf(stderr, "warning: %d images with a duplicate stamp were skipped\n", duplicate_images);
    if (read == 0) {
      std::fprintf(stderr, "calibrate_bag: the bag(s) hold no images on the configured topics\n");
      return 1;
    }
    data = session.prepare();
  }
  if (!data.rejections.empty()) std::fprintf(stderr, "images not used:\n%s", rejectionReport(data).c_str());
  // Observations first: nothing detected is lost whatever happens next.
  try {
    writeObservations(args.output, config, data);
  } catch (const CalibrationError& e) {
    std::fprintf(stderr, "calibrate_bag: %s\n", e.what());
    return 1;
  }
  for (size_t c = 0; c < data.cameras.size(); ++c) {
    if (data.cameras[c].initial.width == 0) {
      std::fprintf(stderr, "calibrate_bag: camera '%s' has no usable image at all\n", data.cameras[c].name.c_str());
      return 1;
    }
    std::fprintf(stderr, "%s: initial intrinsics from %s\n", data.cameras[c].name.c_str(),
                 data.intrinsics_source[c].c_str());
  }
  SolveOptions opt = config.solver;
  ProgressBar solve_bar("solving", static_cast<size_t>(opt.max_iterations));
  opt.progress = [&](int it, double cost) {
    char note[64];
    std::snprintf(note, sizeof(note), "cost %.6g", cost);
    solve_bar.update(static_cast<size_t>(it), note);
  };
  CalibrationResult result;
  try {
    result = calibrate(data.cameras, data.placements, data.observations, opt);
  } catch (const CalibrationError& e) {
    std::fprintf(stderr, "\ncalibrate_bag: cannot calibrate: %s\n", e.what());
    return 1;
  }
  solve_bar.finish(std::to_string(result.iterations) + " iterations");
  std::cout << summaryTable(data, result);
  try {
    const auto written = writeResults(args.output, config, data, result);
    for (const auto& w : written.warnings) std::cout << "WARNING: " << w << "\n";
    for (const auto& k : written.kept) std::cout << "previous result kept as " << k << "\n";
    std::cout << "results written to " << args.output << "/calibration.yaml\n";
  } catch (const CalibrationError& e) {
    std::fprintf(stderr, "calibrate_bag: %s\n", e.what());
    return 1;
  }
  return 0;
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
