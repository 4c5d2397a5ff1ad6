<?xml version="1.0"?>
<package format="3">
  <name>turntable_calibration_io</name>
  <version>0.1.0</version>
  <description>The one reader and writer of the calibration result files (ROS-free): calibration.yaml (the
    contract), observations.yaml, camchain.yaml (Kalibr), residuals.yaml and the sim truth; every file
    written atomically (temporary file, fsync, rename), validated on write and on read.</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <depend>turntable_calibration_core</depend>
  <depend>yaml-cpp</depend>
  <test_depend>gtest</test_depend>
</package>
