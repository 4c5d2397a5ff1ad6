<?xml version="1.0"?>
<package format="3">
  <name>rig_camera</name>
  <version>0.1.0</version>
  <description>The camera node of the turntable rig: /camN/image_raw and /camN/camera_info
    (image_transport, camera_info_manager), the /camN/capture trigger and a free-running mode, with
    two backends: sim (renders the rig_sim world at the true turntable angles) and opencv
    (cv::VideoCapture: device, file, URL or GStreamer pipeline).</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <depend>roscpp</depend>
  <depend>sensor_msgs</depend>
  <depend>image_transport</depend>
  <depend>camera_info_manager</depend>
  <depend>cv_bridge</depend>
  <depend>turntable_calibration_msgs</depend>
  <depend>rig_sim</depend>
  <depend>turntable_calibration_io</depend>
  <depend>rosbag</depend>
  <depend>std_msgs</depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <depend>libopencv-dev</depend>
  <test_depend>python3-camera-calibration-parsers</test_depend>
  <test_depend>python3-opencv</test_depend>
  <test_depend>python3-pytest</test_depend>
</package>
