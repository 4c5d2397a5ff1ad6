<?xml version="1.0"?>
<package format="3">
  <name>capture_sequencer</name>
  <version>0.1.0</version>
  <description>Capture sequencer of the turntable multi-camera calibration: drives the turntable
    action and the camera triggers over the grid that sweep_planner plans from a nominal rig
    description (the paper's 4x4 per camera, a coverage plan, a plan for accuracy), and records the
    whole run to a bag as it goes.</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <exec_depend>sweep_planner</exec_depend>  <!-- planning, accuracy, rig; plan_sweep -->
  <exec_depend>rospy</exec_depend>
  <exec_depend>actionlib</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>roslib</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>turntable_calibration_msgs</exec_depend>
  <exec_depend>turntable_calibration_py</exec_depend>  <!-- the binding: its own uses, and sweep_planner's predictor -->
  <exec_depend>turntable_calibration</exec_depend>  <!-- reindex_bag -->
</package>
