<?xml version="1.0"?>
<package format="3">
  <name>turntable_calibration_prediction</name>
  <version>0.1.0</version>
  <description>The predicted uncertainty of a planned turntable sweep, ROS-free C++ over
    turntable_calibration_core: the calibration core's own covariance on the exact corners a grid
    would produce from the rig's nominal description, the Fisher information of candidate poses and
    the grid that reaches a requested accuracy with the fewest poses, the re-verification plan, and
    noisy sweeps against a truth (rig_sim's synthetic observations). The CLI predict_uncertainty and
    the binding turntable_calibration_py (predictUncertainty) run the same code; the planner
    sweep_planner (Python) uses it through the binding.</description>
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
