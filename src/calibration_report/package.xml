<?xml version="1.0"?>
<package format="3">
  <name>calibration_report</name>
  <version>0.1.0</version>
  <description>What the operator sees of a turntable calibration: the HTML report with figures
    (calibration_report), the OpenCV FileStorage export (export_opencv), and the rviz markers of the rig
    (rig_markers: camera frusta and the board, from calibration.yaml). Reads the result folder that
    turntable_calibration writes; no C++.</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>turntable_calibration_files</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>turntable_calibration_py</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>rviz</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>camera_calibration_parsers</test_depend>
  <test_depend>camera_info_manager</test_depend>
</package>
