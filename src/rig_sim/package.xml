<?xml version="1.0"?>
<package format="3">
  <name>rig_sim</name>
  <version>0.1.0</version>
  <description>The simulated world shared by the sim backends (turntable and cameras): the true
    turntable imperfections, board pose, camera intrinsics and mounts loaded from
    config/sim_world.yaml, and a renderer of what each true camera sees. ROS-free C++17 library.</description>
  <maintainer email="calibration@example.com">Turntable calibration team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <depend>turntable_calibration_core</depend>
  <depend>eigen</depend>
  <depend>libopencv-dev</depend>
  <depend>yaml-cpp</depend>
  <depend>boost</depend>
  <test_depend>gtest</test_depend>
</package>
