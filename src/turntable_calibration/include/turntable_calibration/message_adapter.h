// The one place where ROS messages become calibration input: images, joint states and the
// sequencer's capture log. The calibration node (live topics, through topic_tools::ShapeShifter)
// and calibrate_bag (rosbag::MessageInstance) call the same functions, so both accept the same
// messages:
//   images       sensor_msgs/Image in mono8 / 8UC1, mono16 / 16UC1 (scaled by the image's maximum,
//                as the detector's toGray8 does), bgr8, rgb8, bgra8, rgba8, bayer_*8/16, other
//                cv_bridge encodings (normalised to 8 bits); sensor_msgs/CompressedImage (PNG, JPEG:
//                whatever cv::imdecode reads), on any topic name
//   joint states sensor_msgs/JointState with the configured outer and inner joint names
//   capture log  turntable_calibration_msgs/CaptureRecord; the old form (SequencerProgress, state
//                "captured", JSON details in `message`) of bags recorded before it still reads
//   sweep log    turntable_calibration_msgs/SweepRecord (a continuous sweep's rows, issue 32)
#pragma once

#include <opencv2/core.hpp>
#include <ros/message_traits.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <turntable_calibration_msgs/CaptureRecord.h>
#include <turntable_calibration_msgs/SequencerProgress.h>
#include <turntable_calibration_msgs/SweepRecord.h>

#include <optional>
#include <string>
#include <vector>

namespace turntable_calibration {

/// One image as the detector takes it.
struct DecodedImage {
  cv::Mat gray;          // 8-bit, one channel; empty when the message cannot be decoded
  double stamp = 0.0;    // header stamp, s (0 when the message has none)
  std::string encoding;  // Image.encoding, or CompressedImage.format
  std::string error;     // why `gray` is empty, naming the encoding or format
};

DecodedImage decodeImage(const sensor_msgs::Image& msg);
DecodedImage decodeImage(const sensor_msgs::CompressedImage& msg);

/// True for the message types decodeMessageImage() reads.
bool isImageType(const std::string& datatype);

/// A message of either image type, held by a rosbag::MessageInstance or a
/// topic_tools::ShapeShifter (anything with getDataType(), getMD5Sum() and instantiate<T>()).
template <class Any>
DecodedImage decodeMessageImage(const Any& m);

/// The turntable angles of one joint-state message.
struct JointSample {
  double stamp = 0.0;  // header stamp, s (0 when the message has none)
  double outer = 0.0, inner = 0.0;
  double outer_velocity = 0.0, inner_velocity = 0.0;  // 0 when the message has no velocities
};

/// The sample, or nullopt with `problem` saying which joints the message names instead.
std::optional<JointSample> decodeJointState(const sensor_msgs::JointState& msg, const std::string& outer_joint,
                                            const std::string& inner_joint, std::string* problem);

/// What the calibration takes from one capture-log entry.
struct CaptureEntry {
  double image_stamp = 0.0;  // s: the captured image's header stamp
  std::string camera;
  std::string segment;       // board placement
};

std::optional<CaptureEntry> decodeCaptureRecord(const turntable_calibration_msgs::CaptureRecord& msg);
/// The old capture log: SequencerProgress with state "captured" (other states: nullopt).
std::optional<CaptureEntry> decodeCaptureRecord(const turntable_calibration_msgs::SequencerProgress& msg);
/// A capture-log message of either type (see decodeMessageImage).
template <class Any>
std::optional<CaptureEntry> decodeMessageCaptureRecord(const Any& m);

/// What the frame selection takes from one sweep-log record (frame_selection.h's RowSpan).
struct SweepEntry {
  std::string state;                 // "start", "end" or "aborted"
  std::string key, segment;
  std::vector<std::string> cameras;
  double start = 0.0, end = 0.0;     // s; end 0 in a "start" record (open)
};

/// The entry, or nullopt with `problem` saying what is wrong (an unknown state, no start).
std::optional<SweepEntry> decodeSweepRecord(const turntable_calibration_msgs::SweepRecord& msg, std::string* problem);

// ------------------------------------------------------------------------- implementation
namespace detail {
template <class T, class Any>
boost::shared_ptr<T> instantiateIf(const Any& m) {
  if (m.getDataType() != ros::message_traits::datatype<T>() || m.getMD5Sum() != ros::message_traits::md5sum<T>())
    return boost::shared_ptr<T>();
  return m.template instantiate<T>();
}
}  // namespace detail

template <class Any>
DecodedImage decodeMessageImage(const Any& m) {
  if (auto img = detail::instantiateIf<sensor_msgs::Image>(m)) return decodeImage(*img);
  if (auto ci = detail::instantiateIf<sensor_msgs::CompressedImage>(m)) return decodeImage(*ci);
  DecodedImage d;
  d.error = "unsupported message type " + m.getDataType() + " (expected sensor_msgs/Image or sensor_msgs/CompressedImage)";
  return d;
}

template <class Any>
std::optional<CaptureEntry> decodeMessageCaptureRecord(const Any& m) {
  if (auto r = detail::instantiateIf<turntable_calibration_msgs::CaptureRecord>(m)) return decodeCaptureRecord(*r);
  if (auto p = detail::instantiateIf<turntable_calibration_msgs::SequencerProgress>(m)) return decodeCaptureRecord(*p);
  return std::nullopt;
}

}  // namespace turntable_calibration
