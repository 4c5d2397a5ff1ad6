cmake_minimum_required(VERSION 3.10)
project(rig_camera)

find_package(catkin REQUIRED COMPONENTS
  roscpp sensor_msgs image_transport camera_info_manager cv_bridge turntable_calibration_msgs rig_sim
  std_msgs)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(Threads REQUIRED)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

catkin_package(
  CATKIN_DEPENDS roscpp sensor_msgs image_transport camera_info_manager cv_bridge
                 turntable_calibration_msgs rig_sim
)

add_executable(camera_node
  src/camera_node_main.cpp
  src/camera_node.cpp
  src/sim_backend.cpp
  src/opencv_backend.cpp
)
target_include_directories(camera_node PRIVATE include ${catkin_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(camera_node ${catkin_LIBRARIES} ${OpenCV_LIBS})
target_compile_options(camera_node PRIVATE -Wall -Wextra)
add_dependencies(camera_node ${catkin_EXPORTED_TARGETS})

install(TARGETS camera_node RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})

# The sim operator of multi-placement sweeps: moves the sim board when the sequencer pauses.
catkin_install_python(PROGRAMS scripts/sim_board_operator DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
