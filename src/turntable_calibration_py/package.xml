<?xml version="1.0"?>
<package format="3">
  <name>turntable_calibration_py</name>
  <version>0.1.0</version>
  <description>Python binding (pybind11) of turntable_calibration_core, as tf2_py is of tf2: the
    camera model (project, unproject, Jacobians, fold-back check), the turntable kinematics with its
    error model, poses and rotations, vectorised over numpy arrays; the visibility rule of a board
    and the centred pose; the uncertainty predictor (turntable_calibration_prediction) in-process. Python code calls the core
    through it instead of re-deriving the math.</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>pybind11-dev</build_depend>
  <depend>turntable_calibration_core</depend>
  <depend>turntable_calibration_prediction</depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-opencv</test_depend>
</package>
