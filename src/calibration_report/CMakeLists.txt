cmake_minimum_required(VERSION 3.10)
project(calibration_report)

find_package(catkin REQUIRED)
catkin_python_setup()
catkin_package()

catkin_install_python(PROGRAMS scripts/calibration_report scripts/export_opencv scripts/rig_markers
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
