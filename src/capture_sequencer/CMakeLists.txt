cmake_minimum_required(VERSION 3.10)
project(capture_sequencer)

find_package(catkin REQUIRED)

# The Python package src/capture_sequencer: the rospy node (node.py) and its bag (bagio.py); the grids
# come from sweep_planner. scripts/plan_sweep is the old name of sweep_planner's plan_sweep.
catkin_python_setup()

catkin_package()

catkin_install_python(PROGRAMS scripts/sequencer scripts/plan_sweep
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
