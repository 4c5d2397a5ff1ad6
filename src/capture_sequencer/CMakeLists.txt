cmake_minimum_required(VERSION 3.10)
project(capture_sequencer)

find_package(catkin REQUIRED)

# The Python package src/capture_sequencer: the rospy node (node.py) and its bag (bagio.py); the grids
# come from sweep_planner.
catkin_python_setup()

catkin_package()

catkin_install_python(PROGRAMS scripts/sequencer
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
