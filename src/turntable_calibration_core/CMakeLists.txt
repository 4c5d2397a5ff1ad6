cmake_minimum_required(VERSION 3.10)
project(turntable_calibration_core)

# A ROS-free library (like tf2): catkin only exports it to the other packages of the workspace.
find_package(catkin REQUIRED)
find_package(Eigen3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d imgcodecs aruco)
find_package(yaml-cpp REQUIRED)
find_package(Boost REQUIRED COMPONENTS program_options)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES ${PROJECT_NAME}
  DEPENDS OpenCV CERES EIGEN3
)

add_library(${PROJECT_NAME}
  src/camera_model.cpp
  src/pose.cpp
  src/board.cpp
  src/board_yaml.cpp
  src/detection.cpp
  src/marker_detection.cpp
  src/corner_refinement.cpp
  src/calibration.cpp
  src/visibility.cpp
  src/projection_uncertainty.cpp
  src/model_selection.cpp
  src/fit_check.cpp
  src/validation.cpp
  src/initialisation.cpp
  src/hand_eye.cpp
  src/parameter_layout.cpp
  src/problem.cpp
  src/solve_passes.cpp
  src/observability.cpp
  src/covariance.cpp
  src/result_assembly.cpp
  src/standstill.cpp
  src/exposure_interpolation.cpp
  src/verification.cpp
  src/progress.cpp
  src/motion_profile.cpp
  src/rig_preflight.cpp
)
target_include_directories(${PROJECT_NAME} PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> ${EIGEN3_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(${PROJECT_NAME} PUBLIC Ceres::ceres ${OpenCV_LIBS} yaml-cpp)
target_compile_options(${PROJECT_NAME} PRIVATE -Wall -Wextra)

# Benchmark (prints figures; not a test): rosrun turntable_calibration_core benchmark_core
add_executable(benchmark_core bench/benchmark_core.cpp)
target_link_libraries(benchmark_core ${PROJECT_NAME} Boost::program_options)

# Study (prints figures): the clock offset and line delay estimated over seeds.
add_executable(time_offset_study bench/time_offset_study.cpp)
target_link_libraries(time_offset_study ${PROJECT_NAME} Boost::program_options)

install(TARGETS ${PROJECT_NAME} benchmark_core time_offset_study
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(test_calibration test/test_calibration.cpp test/main.cpp)
  target_link_libraries(test_calibration ${PROJECT_NAME})
  catkin_add_gtest(test_camera_model test/test_camera_model.cpp test/main.cpp)
  target_link_libraries(test_camera_model ${PROJECT_NAME})
  catkin_add_gtest(test_fit_check test/test_fit_check.cpp test/main.cpp)
  target_link_libraries(test_fit_check ${PROJECT_NAME})
  catkin_add_gtest(test_lens_models test/test_lens_models.cpp test/main.cpp)
  target_link_libraries(test_lens_models ${PROJECT_NAME})
  catkin_add_gtest(test_placements test/test_placements.cpp test/main.cpp)
  target_link_libraries(test_placements ${PROJECT_NAME})
  catkin_add_gtest(test_detection test/test_detection.cpp test/main.cpp)
  target_link_libraries(test_detection ${PROJECT_NAME})
  catkin_add_gtest(test_boards test/test_boards.cpp test/main.cpp)
  target_link_libraries(test_boards ${PROJECT_NAME})
  catkin_add_gtest(test_visibility test/test_visibility.cpp test/main.cpp)
  target_link_libraries(test_visibility ${PROJECT_NAME})
  catkin_add_gtest(test_standstill test/test_standstill.cpp test/main.cpp)
  target_link_libraries(test_standstill ${PROJECT_NAME})
  catkin_add_gtest(test_verification test/test_verification.cpp test/main.cpp)
  target_link_libraries(test_verification ${PROJECT_NAME})
  catkin_add_gtest(test_progress test/test_progress.cpp test/main.cpp)
  target_link_libraries(test_progress ${PROJECT_NAME})
  catkin_add_gtest(test_motion_profile test/test_motion_profile.cpp test/main.cpp)
  target_link_libraries(test_motion_profile ${PROJECT_NAME})
  catkin_add_gtest(test_rig_preflight test/test_rig_preflight.cpp test/main.cpp)
  target_link_libraries(test_rig_preflight ${PROJECT_NAME})
  catkin_add_gtest(test_time_offset test/test_time_offset.cpp test/main.cpp)
  target_link_libraries(test_time_offset ${PROJECT_NAME})
  # On the one file that reads it: an absolute path on a compile line makes ccache miss in another
  # checkout, so test/main.cpp (shared by every test) keeps a line without it.
  set_source_files_properties(test/test_detection.cpp PROPERTIES
    COMPILE_DEFINITIONS TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/test/data")
endif()
