// The message adapter shared by the calibration node and calibrate_bag (no ROS master).
#include "turntable_calibration/calibration_config.h"
#include "turntable_calibration/calibration_session.h"
#include "turntable_calibration/message_adapter.h"

#include <cv_bridge/cv_bridge.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

using namespace turntable_calibration;

namespace {

cv::Mat gradient() {
  cv::Mat m(6, 8, CV_8U);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) m.at<uchar>(y, x) = static_cast<uchar>(20 * x + 10 * y);
  return m;
}

sensor_msgs::Image imageMsg(const cv::Mat& img, const std::string& encoding, double stamp = 12.5) {
  std_msgs::Header h;
  h.stamp = ros::Time(stamp);
  return *cv_bridge::CvImage(h, encoding, img).toImageMsg();
}

}  // namespace

TEST(MessageAdapter, EveryImageEncodingBecomesTheSameGray) {
  const cv::Mat g = gradient();
  cv::Mat bgr, rgb, g16;
  cv::cvtColor(g, bgr, cv::COLOR_GRAY2BGR);
  cv::cvtColor(g, rgb, cv::COLOR_GRAY2RGB);
  g.convertTo(g16, CV_16U, 16.0);
  for (const auto& [img, enc] : std::vector<std::pair<cv::Mat, std::string>>{
           {g, "mono8"}, {g, "8UC1"}, {bgr, "bgr8"}, {rgb, "rgb8"}, {g16, "mono16"}, {g16, "16UC1"}}) {
    const DecodedImage d = decodeImage(imageMsg(img, enc));
    ASSERT_TRUE(d.error.empty()) << enc << ": " << d.error;
    ASSERT_EQ(d.gray.type(), CV_8UC1) << enc;
    EXPECT_DOUBLE_EQ(d.stamp, 12.5);
    EXPECT_EQ(d.encoding, enc);
    // mono16 is scaled by the image's maximum (as the detector's toGray8 does)
    double g_max = 0.0;
    cv::minMaxLoc(g, nullptr, &g_max);
    const double scale = enc == "mono16" || enc == "16UC1" ? 255.0 / g_max : 1.0;
    for (int y = 0; y < g.rows; ++y)
      for (int x = 0; x < g.cols; ++x)
        EXPECT_NEAR(d.gray.at<uchar>(y, x), g.at<uchar>(y, x) * scale, 1.0) << enc << " at " << x << "," << y;
  }
  // bayer: one channel in, the detector's gray out
  const DecodedImage b = decodeImage(imageMsg(g, "bayer_rggb8"));
  EXPECT_TRUE(b.error.empty()) << b.error;
  EXPECT_EQ(b.gray.size(), g.size());
  // compressed PNG
  sensor_msgs::CompressedImage ci;
  ci.header.stamp = ros::Time(3.0);
  ci.format = "mono8; png compressed mono8";
  cv::imencode(".png", g, ci.data);
  const DecodedImage c = decodeImage(ci);
  ASSERT_TRUE(c.error.empty()) << c.error;
  EXPECT_EQ(cv::norm(c.gray, g, cv::NORM_INF), 0.0);
  EXPECT_DOUBLE_EQ(c.stamp, 3.0);
}

TEST(MessageAdapter, UndecodableImagesSayWhy) {
  sensor_msgs::Image yuv;
  yuv.encoding = "yuv422";
  yuv.width = 2;
  yuv.height = 2;
  yuv.step = 4;
  yuv.data.assign(8, 7);
  const DecodedImage d = decodeImage(yuv);
  EXPECT_TRUE(d.gray.empty());
  EXPECT_NE(d.error.find("'yuv422'"), std::string::npos) << d.error;
  sensor_msgs::Image unknown = yuv;
  unknown.encoding = "no_such_encoding";
  EXPECT_NE(decodeImage(unknown).error.find("'no_such_encoding'"), std::string::npos);
  sensor_msgs::CompressedImage junk;
  junk.format = "jpeg";
  junk.data = {1, 2, 3};
  const DecodedImage j = decodeImage(junk);
  EXPECT_TRUE(j.gray.empty());
  EXPECT_NE(j.error.find("format 'jpeg'"), std::string::npos) << j.error;
}

TEST(MessageAdapter, JointStatesAndCaptureLogOfBothForms) {
  sensor_msgs::JointState js;
  js.header.stamp = ros::Time(5.0);
  js.name = {"turntable_inner", "turntable_outer"};
  js.position = {0.2, 0.1};
  js.velocity = {0.0, 0.5};
  std::string problem;
  const auto s = decodeJointState(js, "turntable_outer", "turntable_inner", &problem);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->outer, 0.1);
  EXPECT_EQ(s->inner, 0.2);
  EXPECT_EQ(s->outer_velocity, 0.5);
  EXPECT_EQ(s->inner_velocity, 0.0);
  js.name = {"a", "b"};
  EXPECT_FALSE(decodeJointState(js, "turntable_outer", "turntable_inner", &problem));
  EXPECT_NE(problem.find("names: a b"), std::string::npos) << problem;

  turntable_calibration_msgs::CaptureRecord r;
  r.header.stamp = ros::Time(7.25);
  r.camera = "cam1";
  r.segment = "far";
  const auto e = decodeCaptureRecord(r);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->camera, "cam1");
  EXPECT_EQ(e->segment, "far");
  EXPECT_DOUBLE_EQ(e->image_stamp, 7.25);
  turntable_calibration_msgs::SequencerProgress old;
  old.header.stamp = ros::Time(7.25);
  old.camera = "cam1";
  old.segment = "far";
  old.state = "moving";
  EXPECT_FALSE(decodeCaptureRecord(old));
  old.state = "captured";
  old.message = "{\"format\": 1, \"key\": \"far/cam1/+0.0000/+0.0000\"}";
  const auto o = decodeCaptureRecord(old);
  ASSERT_TRUE(o);
  EXPECT_EQ(o->camera, e->camera);
  EXPECT_EQ(o->segment, e->segment);
  EXPECT_EQ(o->image_stamp, e->image_stamp);
}

// An image the adapter could not decode is counted with its reason; it does not become the
// camera's reference size (which rejected every later image as "differs from the first").
TEST(MessageAdapter, AnUndecodableFirstImageDoesNotRejectTheRest) {
  CalibrationConfig cfg = parseCalibrationConfig(R"(
board: {inner_corners: [9, 6], square_size: 0.05}
cameras:
  - {name: cam0, image_topic: /cam0/image_raw}
)", "test");
  CalibrationSession session(cfg);
  DetectionRecord bad;
  bad.camera = 0;
  bad.stamp = 1.0;
  bad.reason = "/cam0/image_raw: image encoding 'yuv422' has 2 channels";
  session.addDetection(bad);
  DetectionRecord later;
  later.camera = 0;
  later.stamp = 2.0;
  later.width = 1920;
  later.height = 1080;
  later.reason = "no 9x6 checkerboard found";
  session.addDetection(later);
  const auto data = session.prepare();
  ASSERT_EQ(data.rejections.size(), 2u);
  EXPECT_EQ(data.rejections[0].reason, bad.reason);
  EXPECT_EQ(data.rejections[1].reason, later.reason);
  EXPECT_EQ(data.stats[0].no_board, 2);
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
