<?xml version="1.0"?>
<package format="3">
  <name>multicam_positioning</name>
  <version>0.1.0</version>
  <description>Positioning of a calibrated multi-camera rig against known targets (a control field of
    3D points and/or checkerboards with known world poses): a ROS-free library (target description,
    generalised multi-camera PnP with one robust Ceres refinement and covariance, the control-field
    extrinsic calibration used as the paper's comparison method), the positioning node, and the
    simulated re-run of the paper's validation (Tables 2 and 3).</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <depend>turntable_calibration_core</depend>
  <depend>turntable_calibration_io</depend>
  <depend>turntable_calibration</depend>
  <depend>rig_sim</depend>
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
  <test_depend>gtest</test_depend>
</package>
