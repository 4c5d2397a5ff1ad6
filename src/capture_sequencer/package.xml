<?xml version="1.0"?>
<package format="3">
  <name>capture_sequencer</name>
  <version>0.1.0</version>
  <description>Capture sequencer of the turntable multi-camera calibration: plans the turntable grid
    (the paper's 4x4 per camera, or a coverage plan) from a nominal rig description, drives the
    turntable action and the camera triggers, and records the whole run to a bag as it goes.</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <exec_depend>turntable_calibration_files</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>actionlib</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>roslib</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>turntable_calibration_msgs</exec_depend>
  <exec_depend>turntable_calibration_py</exec_depend>
  <exec_depend>turntable_calibration</exec_depend>  <!-- reindex_bag -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
</package>
