<?xml version="1.0"?>
<package format="3">
  <name>sweep_planner</name>
  <version>0.1.0</version>
  <description>The turntable sweep's grids from a nominal rig description, pure Python: the paper's
    grid, a coverage plan, the fewest poses that reach a requested accuracy (plan_sweep), the best
    plan within a time budget, the re-verification plan; their predicted uncertainty comes from
    turntable_calibration_prediction through the core's binding turntable_calibration_py.</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>turntable_calibration_py</exec_depend>
  <exec_depend>turntable_calibration_files</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
</package>
