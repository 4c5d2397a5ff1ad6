cmake_minimum_required(VERSION 3.10)
project(multicam_positioning)

find_package(catkin REQUIRED COMPONENTS
  turntable_calibration_core turntable_calibration_io turntable_calibration rig_sim roscpp tf2 tf2_ros tf2_eigen geometry_msgs sensor_msgs std_msgs cv_bridge)
find_package(Eigen3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d)
find_package(yaml-cpp REQUIRED)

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

# The ROS-free library: targets, multi-camera PnP, control-field calibration, calibration.yaml.
add_library(${PROJECT_NAME}
  src/targets.cpp
  src/multi_camera_pnp.cpp
  src/control_field_calibration.cpp
)
target_include_directories(${PROJECT_NAME} PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> ${EIGEN3_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})
target_include_directories(${PROJECT_NAME} SYSTEM PUBLIC ${catkin_INCLUDE_DIRS})
target_link_libraries(${PROJECT_NAME} PUBLIC ${catkin_LIBRARIES} Ceres::ceres ${OpenCV_LIBS} PRIVATE yaml-cpp)
target_compile_options(${PROJECT_NAME} PRIVATE -Wall -Wextra)

# The node (thin over the library) and the static tf publisher of a calibration.yaml.
add_executable(positioning_node src/positioning_node.cpp src/positioning_node_main.cpp)
target_link_libraries(positioning_node ${PROJECT_NAME} ${catkin_LIBRARIES})
add_executable(calibration_tf_publisher src/calibration_tf_publisher.cpp)
target_link_libraries(calibration_tf_publisher ${PROJECT_NAME} ${catkin_LIBRARIES})

# The paper's validation in simulation (DESIGN.md §6.4: a program that prints figures).
add_executable(paper_validation tools/paper_validation.cpp)
target_link_libraries(paper_validation ${PROJECT_NAME} ${catkin_LIBRARIES} yaml-cpp)
target_compile_definitions(paper_validation PRIVATE
  MP_DEFAULT_SIM_WORLD="${CMAKE_CURRENT_SOURCE_DIR}/../../config/sim_world.yaml"
  MP_DEFAULT_VALIDATION="${CMAKE_CURRENT_SOURCE_DIR}/../../config/validation_sim.yaml")

install(TARGETS ${PROJECT_NAME}
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(TARGETS positioning_node calibration_tf_publisher paper_validation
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
