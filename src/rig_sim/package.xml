<?xml version="1.0"?>
<package format="3">
  <name>rig_sim</name>
  <version>0.1.0</version>
  <description>The simulated world shared by the sim backends (turntable and cameras): the true
    turntable imperfections, board pose, camera intrinsics and mounts loaded from
    config/sim_world.yaml, and a renderer of what each true camera sees. ROS-free C++17 library;
    the tool make_sim_bag writes the bag of a simulated sequencer run (rosbag).</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <depend>turntable_calibration_core</depend>
  <depend>eigen</depend>
  <depend>libopencv-dev</depend>
  <depend>yaml-cpp</depend>
  <!-- make_sim_bag only (a tool; the library stays ROS-free and exports none of these) -->
  <build_depend>rosbag</build_depend>
  <exec_depend>rosbag</exec_depend>
  <build_depend>cv_bridge</build_depend>
  <exec_depend>cv_bridge</exec_depend>
  <build_depend>sensor_msgs</build_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <build_depend>std_msgs</build_depend>
  <exec_depend>std_msgs</exec_depend>
  <build_depend>turntable_calibration_msgs</build_depend>
  <build_depend>turntable_calibration_io</build_depend>
  <exec_depend>turntable_calibration_io</exec_depend>
  <exec_depend>turntable_calibration_msgs</exec_depend>
  <depend>boost</depend>
  <test_depend>gtest</test_depend>
</package>
