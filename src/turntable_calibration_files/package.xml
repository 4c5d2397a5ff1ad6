<?xml version="1.0"?>
<package format="3">
  <name>turntable_calibration_files</name>
  <version>0.1.0</version>
  <description>The one Python reader of the calibration result files (calibration.yaml, observations.yaml,
    residuals.yaml, calibration_failed.yaml, the sim truth of make_sim_bag) and the one Python YAML
    key-path validator. Plain numpy and PyYAML, no ROS; the C++ twin is turntable_calibration_io.</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
</package>
