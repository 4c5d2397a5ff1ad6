cmake_minimum_required(VERSION 3.10)
project(rig_sim)

# A ROS-free library (like tf2): catkin only exports it to the other packages of the workspace.
find_package(catkin REQUIRED COMPONENTS turntable_calibration_core)
find_package(Eigen3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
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
  CATKIN_DEPENDS turntable_calibration_core
  DEPENDS OpenCV EIGEN3
)

add_library(${PROJECT_NAME}
  src/sim_world.cpp
  src/renderer.cpp
  src/joint_path.cpp
  src/synthetic_observations.cpp
  src/faults.cpp
  src/turntable_motion.cpp
  src/sweep_timeline.cpp
)
target_include_directories(${PROJECT_NAME} PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> ${catkin_INCLUDE_DIRS} ${EIGEN3_INCLUDE_DIR}
  ${OpenCV_INCLUDE_DIRS})
target_link_libraries(${PROJECT_NAME} PUBLIC ${catkin_LIBRARIES} ${OpenCV_LIBS} PRIVATE yaml-cpp)
target_compile_options(${PROJECT_NAME} PRIVATE -Wall -Wextra)

# Benchmark (DESIGN.md §6.4: a program that prints figures, not a timed test):
#   rosrun rig_sim render_benchmark [sim_world.yaml] [--frames N] [--png DIR] [--size WxH]
#       [--exposure-ms E --speed-deg W [--line-delay-us D]]
add_executable(render_benchmark bench/render_benchmark.cpp)
target_link_libraries(render_benchmark ${PROJECT_NAME} ${OpenCV_LIBS} Boost::program_options yaml-cpp)
# The default sim worlds of the tools are the installed copies (below): no path into the sources.
# Both folders are compiled into one generated file (build_paths/), not into -D definitions, so
# that a build of another checkout of the same code hits ccache for every other file.
set(RIG_SIM_INSTALLED_CONFIG "${CMAKE_INSTALL_PREFIX}/${CATKIN_PACKAGE_SHARE_DESTINATION}/config")
get_filename_component(RIG_SIM_SOURCE_CONFIG "${CMAKE_CURRENT_SOURCE_DIR}/../../config" ABSOLUTE)
configure_file(build_paths/build_paths.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/build_paths.cpp @ONLY)
add_library(rig_sim_build_paths STATIC ${CMAKE_CURRENT_BINARY_DIR}/build_paths.cpp)
target_include_directories(rig_sim_build_paths PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/build_paths)
target_link_libraries(render_benchmark rig_sim_build_paths)
#   rosrun rig_sim board_render_benchmark [--frames N] [--png DIR]: one frame per board type, A0 size
add_executable(board_render_benchmark bench/board_render_benchmark.cpp)
target_link_libraries(board_render_benchmark ${PROJECT_NAME} ${OpenCV_LIBS} Boost::program_options yaml-cpp
                      rig_sim_build_paths)

# Camera-to-camera accuracy against the number of board placements (issue 10):
#   rosrun rig_sim placements_benchmark [sim_world.yaml] [--seeds N] [--noise PX] [--grid OxI]
add_executable(placements_benchmark bench/placements_benchmark.cpp)
target_link_libraries(placements_benchmark ${PROJECT_NAME} ${OpenCV_LIBS} Boost::program_options)
target_link_libraries(placements_benchmark rig_sim_build_paths)

# target_coverage_study (issue 15): the paper grid alone and with a near, overfilling ChArUco board.
add_executable(target_coverage_study bench/target_coverage_study.cpp)
target_link_libraries(target_coverage_study ${PROJECT_NAME} ${OpenCV_LIBS} Boost::program_options)
target_link_libraries(target_coverage_study rig_sim_build_paths)

# corner_noise_study: the corner error of rendered frames split into the part common to every noise
# seed (renderer and detector) and the part the seeds average.
#   rosrun rig_sim corner_noise_study [--world FILE] [--seeds N] [--supersampling S]
add_executable(corner_noise_study bench/corner_noise_study.cpp)
target_link_libraries(corner_noise_study ${PROJECT_NAME} ${OpenCV_LIBS} Boost::program_options yaml-cpp
                      rig_sim_build_paths)

# motion_blur_study (issue 32): the corner error and sigma of frames exposed while the turntable
# turns, per angular speed, exposure time and rolling-shutter line delay; or of a sweep file's frames.
#   rosrun rig_sim motion_blur_study [--world FILE] [--seeds N] [--axis outer|inner] [--speeds L] [--exposures L]
#       [--line-delays L]
#   rosrun rig_sim motion_blur_study --world FILE --sweep SWEEP_FILE [--every N] [--frame-rate HZ]
add_executable(motion_blur_study bench/motion_blur_study.cpp)
target_link_libraries(motion_blur_study ${PROJECT_NAME} ${OpenCV_LIBS} Boost::program_options yaml-cpp
                      rig_sim_build_paths)

# make_sim_bag: the bag of a simulated sequencer run, written without a ROS master (issue 5).
# A tool of this package, not part of the library: it alone links rosbag and the messages, so the
# library stays ROS-free (`rosrun rig_sim make_sim_bag`).
find_package(rosbag REQUIRED)
find_package(cv_bridge REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(turntable_calibration_msgs REQUIRED)
find_package(turntable_calibration_io REQUIRED)  # the sim truth file
find_package(Threads REQUIRED)
add_executable(make_sim_bag tools/make_sim_bag.cpp)
# This package's own headers first: the merged install's include/ (where the other packages'
# headers are) may hold an older copy of them.
target_include_directories(make_sim_bag BEFORE PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(make_sim_bag PRIVATE ${rosbag_INCLUDE_DIRS} ${cv_bridge_INCLUDE_DIRS}
  ${sensor_msgs_INCLUDE_DIRS} ${std_msgs_INCLUDE_DIRS} ${turntable_calibration_msgs_INCLUDE_DIRS}
  ${turntable_calibration_io_INCLUDE_DIRS})
target_link_libraries(make_sim_bag ${PROJECT_NAME} ${turntable_calibration_io_LIBRARIES} ${rosbag_LIBRARIES} ${cv_bridge_LIBRARIES} ${OpenCV_LIBS}
  Threads::Threads Boost::program_options)
target_compile_options(make_sim_bag PRIVATE -Wall -Wextra)
add_dependencies(make_sim_bag ${turntable_calibration_msgs_EXPORTED_TARGETS})

# observations.yaml of a sim sweep without rendering (synthetic corners): large re-solves.
add_executable(make_sim_observations tools/make_sim_observations.cpp)
target_include_directories(make_sim_observations BEFORE PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(make_sim_observations PRIVATE ${turntable_calibration_io_INCLUDE_DIRS})
target_link_libraries(make_sim_observations ${PROJECT_NAME} ${turntable_calibration_io_LIBRARIES} Boost::program_options)

# The re-verification's false-alarm and detection rates over noise seeds (issue 17; prints figures):
#   rosrun rig_sim verification_study [sim_world.yaml] [--poses FILE] [--calibration FILE] [--seeds N]
add_executable(verification_study bench/verification_study.cpp)
target_include_directories(verification_study BEFORE PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(verification_study PRIVATE ${turntable_calibration_io_INCLUDE_DIRS})
target_link_libraries(verification_study ${PROJECT_NAME} ${turntable_calibration_io_LIBRARIES} Boost::program_options)
target_link_libraries(verification_study rig_sim_build_paths)

install(TARGETS ${PROJECT_NAME}
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(TARGETS render_benchmark board_render_benchmark corner_noise_study motion_blur_study placements_benchmark target_coverage_study make_sim_bag make_sim_observations verification_study RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
# The sim world files (they stay in config/ at the repository root), for the tools' defaults and
# for other packages' tools (share/rig_sim/config/).
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/../../config/sim_world.yaml
              ${CMAKE_CURRENT_SOURCE_DIR}/../../config/sim_world_placements.yaml
              ${CMAKE_CURRENT_SOURCE_DIR}/../../config/sim_world_fisheye.yaml
              ${CMAKE_CURRENT_SOURCE_DIR}/../../config/sim_world_charuco.yaml
              ${CMAKE_CURRENT_SOURCE_DIR}/../../config/sim_world_wide_fisheye.yaml
        DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/config)

if(CATKIN_ENABLE_TESTING)
  # Plain GTest (built with `all`, run by ctest / colcon test), results where catkin expects them.
  find_package(GTest REQUIRED)
  foreach(t test_sim_world test_renderer test_placements test_synthetic_observations test_marker_boards test_faults test_motion_exposure test_sweep_timeline)
    add_executable(${t} test/${t}.cpp)
    target_link_libraries(${t} ${PROJECT_NAME} ${OpenCV_LIBS} GTest::gtest_main yaml-cpp)
    target_link_libraries(${t} rig_sim_build_paths)
    add_test(NAME ${t} COMMAND ${t}
      --gtest_output=xml:${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/gtest-${t}.xml)
  endforeach()
endif()
