<?xml version="1.0"?>
<package format="3">
  <name>rig_preflight</name>
  <version>0.1.0</version>
  <description>The first hour on a real rig (issue 31): before any sweep, a few short moves and a few
    exposures measure what the configuration assumes (encoder noise, ringing after a move, settle time,
    each camera's latency, clock, board view and corner noise), judge each against the configuration
    and the plan, and propose the values a sweep should run with (preflight.yaml).</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <exec_depend>capture_sequencer</exec_depend>  <!-- the move action client, the bag recorder, the plan options -->
  <exec_depend>sweep_planner</exec_depend>      <!-- the plan, its prediction with the measured noise -->
  <exec_depend>turntable_driver</exec_depend>   <!-- config/turntable.yaml's schema -->
  <exec_depend>turntable_calibration</exec_depend>  <!-- preflight_bag: the measurements -->
  <exec_depend>rospy</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>turntable_calibration_msgs</exec_depend>
</package>
