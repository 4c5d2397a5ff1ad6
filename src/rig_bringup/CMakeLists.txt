cmake_minimum_required(VERSION 3.10)
project(rig_bringup)

# Pure Python (src/rig_bringup/processes.py): installed by catkin_python_setup.
find_package(catkin REQUIRED)
catkin_python_setup()
catkin_package()
