cmake_minimum_required(VERSION 3.10)
project(sweep_planner)

# The sweep planner, pure Python and ROS-free: the package src/sweep_planner (the nominal rig, grid
# planning, planning for accuracy and within a time budget, the re-verification plan, plan_sweep).
# The predicted uncertainty comes from turntable_calibration_prediction through the core's binding
# turntable_calibration_py.
find_package(catkin REQUIRED)

catkin_python_setup()

catkin_package()

catkin_install_python(PROGRAMS scripts/plan_sweep DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
