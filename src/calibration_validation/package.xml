<?xml version="1.0"?>
<package format="3">
  <name>calibration_validation</name>
  <version>0.1.0</version>
  <description>The paper's validation (Xu et al. 2019, §4): the control-field calibration as the
    comparison method (each camera's pose by PnP in a field of known 3D points at several rig poses,
    the camera-to-camera extrinsics averaged), and the simulated re-run of the Tables 2 and 3 study
    (turntable calibration vs control field, positioning on a rail). ROS-free C++17 library and tool,
    built on multicam_positioning's multi-camera PnP and the rig_sim world. Its Python module
    calibration_validation.sim_truth compares a calibration with the sim truth (the main job, the
    studies in bench/ and the tests use it).</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <depend>turntable_calibration_core</depend>
  <depend>turntable_calibration_io</depend>
  <depend>multicam_positioning</depend>
  <depend>rig_sim</depend>
  <depend>eigen</depend>
  <depend>libceres-dev</depend>
  <depend>libopencv-dev</depend>
  <depend>yaml-cpp</depend>
  <depend>boost</depend>
  <exec_depend>turntable_calibration_py</exec_depend> <!-- sim_truth: camera models, poses -->
  <exec_depend>turntable_calibration_files</exec_depend> <!-- sim_truth: the result and truth files -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>gtest</test_depend>
</package>
