cmake_minimum_required(VERSION 3.10)
project(capture_sequencer)

find_package(catkin REQUIRED)

# The Python package src/capture_sequencer (planning is ROS-free; node.py is the rospy node).
catkin_python_setup()

catkin_package()

catkin_install_python(PROGRAMS scripts/sequencer scripts/plan_sweep
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
