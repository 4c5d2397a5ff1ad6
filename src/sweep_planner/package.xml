<?xml version="1.0"?>
<package format="3">
  <name>sweep_planner</name>
  <version>0.1.0</version>
  <description>The turntable sweep's grids and their predicted uncertainty before the first capture:
    the Python package sweep_planner plans the grid (the paper's, a coverage plan, or the fewest
    poses that reach a requested accuracy: plan_sweep) from a nominal rig description;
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
  <!-- The Python package runs on the core's binding turntable_calibration_py, which is not declared
       here: the binding build-depends on this package's predictor library and colcon refuses the
       cycle. Its user capture_sequencer exec_depends on both. -->
  <exec_depend>turntable_calibration_files</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>gtest</test_depend>
  <test_depend>python3-pytest</test_depend>
</package>
