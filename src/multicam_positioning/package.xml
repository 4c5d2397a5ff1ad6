<?xml version="1.0"?>
<package format="3">
  <name>multicam_positioning</name>
  <version>0.1.0</version>
  <description>Positioning of a calibrated multi-camera rig against known targets (a control field of
    3D points and/or checkerboards with known world poses): a ROS-free library (target description,
    generalised multi-camera PnP with one robust Ceres refinement and covariance, calibration.yaml)
    and the positioning node. The control-field calibration and the paper's validation are in
    calibration_validation.</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <depend>turntable_calibration_core</depend>
  <depend>turntable_calibration_io</depend>
  <depend>turntable_calibration</depend>  <!-- the positioning node's image decoding, the tf publisher of a result file -->
  <depend>roscpp</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_eigen</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>std_msgs</depend>
  <depend>cv_bridge</depend>
  <depend>eigen</depend>
  <depend>libceres-dev</depend>
  <depend>libopencv-dev</depend>
  <depend>yaml-cpp</depend>
  <exec_depend>rosbash</exec_depend>  <!-- rosrun, for the forwarding scripts/paper_validation -->
  <test_depend>gtest</test_depend>
</package>
