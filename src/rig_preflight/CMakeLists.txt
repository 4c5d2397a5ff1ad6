cmake_minimum_required(VERSION 3.10)
project(rig_preflight)

find_package(catkin REQUIRED)

# The Python package src/rig_preflight: the recording run (drive.py), the judgement (judge.py), the
# preflight.yaml file and its use (files.py), the command (cli.py).
catkin_python_setup()

catkin_package()

catkin_install_python(PROGRAMS scripts/preflight
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
