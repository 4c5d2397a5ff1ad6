<?xml version="1.0"?>
<package format="3">
  <name>rig_bringup</name>
  <version>0.1.0</version>
  <description>Launch-free bring-up: a roscore on a free port and the nodes as processes, each with its
    log file (no roslaunch XML). The one copy of these helpers, used by the entry points
    (scripts/sim_rig.py, scripts/real_rig.py) and the test harness (test/harness.py). Plain Python.</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>roslaunch</exec_depend> <!-- roscore -->
  <exec_depend>rosbash</exec_depend> <!-- rosrun -->
</package>
