cmake_minimum_required(VERSION 3.10)
project(multicam_positioning)

find_package(catkin REQUIRED COMPONENTS
  turntable_calibration_core turntable_calibration_io turntable_calibration roscpp tf2 tf2_ros tf2_eigen geometry_msgs sensor_msgs std_msgs cv_bridge)
find_package(Eigen3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d)
find_package(yaml-cpp REQUIRED)
# The node only: the calibration's ROS message adapter (images in every encoding).
find_package(turntable_calibration REQUIRED)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES ${PROJECT_NAME}
  CATKIN_DEPENDS turntable_calibration_core turntable_calibration_io
  DEPENDS OpenCV CERES EIGEN3
)

# The ROS-free library: targets, multi-camera PnP, calibration.yaml. (The control-field calibration
# and the paper's validation are in calibration_validation.)
add_library(${PROJECT_NAME}
  src/targets.cpp
  src/multi_camera_pnp.cpp
)
target_include_directories(${PROJECT_NAME} PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> ${EIGEN3_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})
target_include_directories(${PROJECT_NAME} SYSTEM PUBLIC ${catkin_INCLUDE_DIRS})
target_link_libraries(${PROJECT_NAME} PUBLIC ${catkin_LIBRARIES} Ceres::ceres ${OpenCV_LIBS} PRIVATE yaml-cpp)
target_compile_options(${PROJECT_NAME} PRIVATE -Wall -Wextra)

# The node (thin over the library).
add_executable(positioning_node src/positioning_node.cpp src/positioning_node_main.cpp)
target_include_directories(positioning_node SYSTEM PRIVATE ${turntable_calibration_INCLUDE_DIRS})
target_link_libraries(positioning_node ${PROJECT_NAME} ${catkin_LIBRARIES} ${turntable_calibration_LIBRARIES})

install(TARGETS ${PROJECT_NAME}
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(TARGETS positioning_node
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(GTest REQUIRED)
  add_executable(test_positioning test/test_positioning.cpp)
  target_link_libraries(test_positioning ${PROJECT_NAME} GTest::gtest_main)
  add_test(NAME test_positioning COMMAND test_positioning
    --gtest_output=xml:${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/gtest-test_positioning.xml)
  set_tests_properties(test_positioning PROPERTIES TIMEOUT 120)
endif()
