<?xml version="1.0"?>
<package format="3">
  <name>turntable_calibration_core</name>
  <version>0.1.0</version>
  <description>ROS-free core of the turntable multi-camera calibration: camera models, turntable
    kinematics, checkerboard detection, initialisation, the joint Ceres solve and its covariance.</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <depend>eigen</depend>
  <depend>libceres-dev</depend>
  <depend>libopencv-dev</depend>
  <depend>yaml-cpp</depend>
  <depend>boost</depend>  <!-- program_options: command_line.h, the tools' CLI -->
  <test_depend>gtest</test_depend>
</package>
