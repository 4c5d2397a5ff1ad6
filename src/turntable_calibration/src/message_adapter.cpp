#include "turntable_calibration/message_adapter.h"

#include <turntable_calibration_core/detection.h>

#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgcodecs.hpp>
#include <sensor_msgs/image_encodings.h>

namespace turntable_calibration {

namespace enc = sensor_msgs::image_encodings;

DecodedImage decodeImage(const sensor_msgs::Image& msg) {
  DecodedImage d;
  d.stamp = msg.header.stamp.toSec();
  d.encoding = msg.encoding;
  const std::string& e = msg.encoding;
  try {
    boost::shared_ptr<const sensor_msgs::Image> shared(&msg, [](const sensor_msgs::Image*) {});
    if (e == enc::MONO8 || e == enc::TYPE_8UC1) {
      d.gray = cv_bridge::toCvCopy(shared)->image;
    } else if (e == enc::MONO16 || e == enc::TYPE_16UC1) {
      d.gray = toGray8(cv_bridge::toCvShare(shared)->image);  // scaled by the image's maximum
    } else if (enc::isBayer(e) || enc::isColor(e)) {
      d.gray = cv_bridge::toCvCopy(shared, enc::MONO8)->image;
    } else {
      d.gray = toGray8(cv_bridge::toCvShare(shared)->image);  // other depths: normalised to 0..255
      if (d.gray.empty())
        d.error = "image encoding '" + e + "' has " + std::to_string(enc::numChannels(e)) +
                  " channels: not an image the detector can read (mono, colour or bayer)";
    }
  } catch (const std::exception& ex) {
    d.gray.release();
    d.error = "image with encoding '" + e + "' cannot be converted: " + ex.what();
  }
  if (d.gray.empty() && d.error.empty()) d.error = "empty image (encoding '" + e + "')";
  return d;
}

DecodedImage decodeImage(const sensor_msgs::CompressedImage& msg) {
  DecodedImage d;
  d.stamp = msg.header.stamp.toSec();
  d.encoding = msg.format;
  try {
    if (!msg.data.empty()) d.gray = cv::imdecode(msg.data, cv::IMREAD_GRAYSCALE);
  } catch (const std::exception& ex) {
    d.gray.release();
    d.error = std::string("compressed image could not be decoded (format '") + msg.format + "'): " + ex.what();
  }
  if (d.gray.empty() && d.error.empty())
    d.error = "compressed image could not be decoded (format '" + msg.format + "')";
  return d;
}

bool isImageType(const std::string& datatype) {
  return datatype == ros::message_traits::datatype<sensor_msgs::Image>() ||
         datatype == ros::message_traits::datatype<sensor_msgs::CompressedImage>();
}

std::optional<JointSample> decodeJointState(const sensor_msgs::JointState& msg, const std::string& outer_joint,
                                            const std::string& inner_joint, std::string* problem) {
  int io = -1, ii = -1;
  for (size_t k = 0; k < msg.name.size(); ++k) {
    if (msg.name[k] == outer_joint) io = static_cast<int>(k);
    if (msg.name[k] == inner_joint) ii = static_cast<int>(k);
  }
  if (io < 0 || ii < 0 || msg.position.size() < msg.name.size()) {
    if (problem) {
      *problem = "joint states without '" + outer_joint + "' and '" + inner_joint + "' (names:";
      for (const auto& n : msg.name) *problem += " " + n;
      *problem += ")";
      if (io >= 0 && ii >= 0) *problem += ", or with fewer positions than names";
    }
    return std::nullopt;
  }
  JointSample s;
  s.stamp = msg.header.stamp.toSec();
  s.outer = msg.position[io];
  s.inner = msg.position[ii];
  s.outer_velocity = msg.velocity.size() > static_cast<size_t>(io) ? msg.velocity[io] : 0.0;
  s.inner_velocity = msg.velocity.size() > static_cast<size_t>(ii) ? msg.velocity[ii] : 0.0;
  return s;
}

std::optional<CaptureEntry> decodeCaptureRecord(const turntable_calibration_msgs::CaptureRecord& msg) {
  return CaptureEntry{msg.header.stamp.toSec(), msg.camera, msg.segment};
}

std::optional<CaptureEntry> decodeCaptureRecord(const turntable_calibration_msgs::SequencerProgress& msg) {
  if (msg.state != "captured") return std::nullopt;
  return CaptureEntry{msg.header.stamp.toSec(), msg.camera, msg.segment};
}

std::optional<SweepEntry> decodeSweepRecord(const turntable_calibration_msgs::SweepRecord& msg, std::string* problem) {
  SweepEntry e;
  e.state = msg.state;
  e.key = msg.key;
  e.segment = msg.segment;
  e.cameras = msg.cameras;
  e.start = msg.start.toSec();
  e.end = msg.end.toSec();
  auto refuse = [&](const std::string& why) -> std::optional<SweepEntry> {
    if (problem) *problem = "sweep record of row '" + msg.key + "' (" + std::to_string(msg.row_index) + "/" +
                            std::to_string(msg.row_count) + "): " + why;
    return std::nullopt;
  };
  if (e.state != "start" && e.state != "end" && e.state != "aborted")
    return refuse("state '" + e.state + "' is not start, end or aborted");
  if (e.state == "start" && !(e.start > 0.0)) return refuse("a start record without its start time");
  if (e.state != "start" && !(e.end > 0.0)) return refuse("an " + e.state + " record without its end time");
  if (e.state != "start" && e.start > 0.0 && e.end < e.start) return refuse("end before start");
  return e;
}

}  // namespace turntable_calibration
