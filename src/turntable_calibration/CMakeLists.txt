cmake_minimum_required(VERSION 3.10)
project(turntable_calibration)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(catkin REQUIRED COMPONENTS
  turntable_calibration_core turntable_calibration_io turntable_calibration_msgs roscpp rosbag sensor_msgs geometry_msgs std_msgs
  visualization_msgs cv_bridge image_transport tf2 tf2_ros tf2_eigen camera_calibration_parsers topic_tools diagnostic_msgs)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(yaml-cpp REQUIRED)
find_package(Ceres REQUIRED)
find_package(Threads REQUIRED)
find_package(Boost REQUIRED COMPONENTS program_options)
# The chunks of compressed bags, decompressed as rosbag does (bag_decompression.cpp): libbz2, roslz4.
find_package(BZip2 REQUIRED)
find_library(ROSLZ4_LIBRARY roslz4 REQUIRED)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES ${PROJECT_NAME}
  CATKIN_DEPENDS turntable_calibration_core turntable_calibration_io turntable_calibration_msgs tf2_ros geometry_msgs roscpp rosbag sensor_msgs cv_bridge topic_tools
)

include_directories(include ${catkin_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})

# Shared by the node and the offline tool: configuration, message adapter, detection pool,
# pairing, result files, damaged-bag repair.
add_library(${PROJECT_NAME}
  src/message_adapter.cpp
  src/bag_repair.cpp
  src/bag_decompression.cpp
  src/joint_state_buffer.cpp
  src/clock_offset.cpp
  src/frame_selection.cpp
  src/calibration_config.cpp
  src/calibration_session.cpp
  src/results_io.cpp
  src/calibration_tf.cpp
  src/console.cpp
  src/verification_run.cpp
)
add_dependencies(${PROJECT_NAME} ${catkin_EXPORTED_TARGETS})
target_link_libraries(${PROJECT_NAME} ${catkin_LIBRARIES} ${OpenCV_LIBS} yaml-cpp Ceres::ceres Threads::Threads
                      BZip2::BZip2 ${ROSLZ4_LIBRARY})
# Where reindex_bag is installed (bag_repair.cpp looks beside the executable first). On that file
# only: an absolute path on every file's compile line makes ccache miss them all in another checkout.
set_source_files_properties(src/bag_repair.cpp PROPERTIES
  COMPILE_DEFINITIONS TC_LIBEXEC_DIR="${CMAKE_INSTALL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION}")

add_executable(calibrate_bag src/calibrate_bag.cpp)
add_dependencies(calibrate_bag ${catkin_EXPORTED_TARGETS})
target_link_libraries(calibrate_bag ${PROJECT_NAME} ${catkin_LIBRARIES} Boost::program_options)

add_executable(calibration_node src/calibration_node.cpp)
add_dependencies(calibration_node ${catkin_EXPORTED_TARGETS})
target_link_libraries(calibration_node ${PROJECT_NAME} ${catkin_LIBRARIES})

# What a preflight's bag says of the rig (issue 31; rig_preflight records the bag).
add_executable(preflight_bag src/preflight_bag.cpp)
add_dependencies(preflight_bag ${catkin_EXPORTED_TARGETS})
target_link_libraries(preflight_bag ${PROJECT_NAME} ${catkin_LIBRARIES} Boost::program_options)

# The one /tf_static publisher of a result file.
add_executable(calibration_tf_publisher src/calibration_tf_publisher_main.cpp)
add_dependencies(calibration_tf_publisher ${catkin_EXPORTED_TARGETS})
target_link_libraries(calibration_tf_publisher ${PROJECT_NAME} ${catkin_LIBRARIES})

install(TARGETS ${PROJECT_NAME} calibrate_bag calibration_node calibration_tf_publisher preflight_bag
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
# The solver configuration (it stays in config/ at the repository root), for an installed workspace.
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/../../config/solver.yaml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/config)
# The one reindex of damaged bags (calibrate_bag and the capture sequencer's --resume run it).
catkin_install_python(PROGRAMS scripts/reindex_bag DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(test_turntable_calibration test/test_session.cpp)
  target_link_libraries(test_turntable_calibration ${PROJECT_NAME} ${catkin_LIBRARIES})
  catkin_add_gtest(test_pairing_at_speed test/test_pairing_at_speed.cpp)
  target_link_libraries(test_pairing_at_speed ${PROJECT_NAME} ${catkin_LIBRARIES})
  catkin_add_gtest(test_message_adapter test/test_message_adapter.cpp)
  target_link_libraries(test_message_adapter ${PROJECT_NAME} ${catkin_LIBRARIES})
  catkin_add_gtest(test_clock_and_frames test/test_clock_and_frames.cpp)
  target_link_libraries(test_clock_and_frames ${PROJECT_NAME} ${catkin_LIBRARIES})
  catkin_add_gtest(test_frame_selection test/test_frame_selection.cpp)
  target_link_libraries(test_frame_selection ${PROJECT_NAME} ${catkin_LIBRARIES})
  # camN.yaml read back and rectified by image_geometry, as other ROS tools use it
  find_package(image_geometry REQUIRED)
  catkin_add_gtest(test_camera_info_rectification test/test_camera_info_rectification.cpp)
  target_include_directories(test_camera_info_rectification PRIVATE ${image_geometry_INCLUDE_DIRS})
  target_link_libraries(test_camera_info_rectification ${PROJECT_NAME} ${catkin_LIBRARIES} ${image_geometry_LIBRARIES})
endif()
