<?xml version="1.0"?>
<package format="3">
  <name>sweep_planner</name>
  <version>0.1.0</version>
  <description>Predicted uncertainty of a planned turntable sweep before the first capture:
    predict_uncertainty runs the calibration core's own covariance on the exact corners a grid
    would produce from the rig's nominal description, selects the grid that reaches a requested
    accuracy with the fewest poses, and simulates noisy sweeps against a truth.</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <depend>turntable_calibration_core</depend>
  <depend>rig_sim</depend>
  <depend>eigen</depend>
  <depend>libceres-dev</depend>
  <depend>yaml-cpp</depend>
  <depend>boost</depend>
  <test_depend>gtest</test_depend>
</package>
