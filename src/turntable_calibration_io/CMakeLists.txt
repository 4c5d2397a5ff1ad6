cmake_minimum_required(VERSION 3.10)
project(turntable_calibration_io)

# ROS-free (like the core): catkin only exports the library to the other packages.
find_package(catkin REQUIRED COMPONENTS turntable_calibration_core)
find_package(yaml-cpp REQUIRED)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES ${PROJECT_NAME}
  CATKIN_DEPENDS turntable_calibration_core
)

add_library(${PROJECT_NAME}
  src/atomic_file.cpp
  src/calibration_file.cpp
  src/observations_file.cpp
  src/exports.cpp
  src/sim_truth.cpp
  src/verification_file.cpp
  src/preflight_file.cpp
)
target_include_directories(${PROJECT_NAME} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_include_directories(${PROJECT_NAME} SYSTEM PUBLIC ${catkin_INCLUDE_DIRS})
target_link_libraries(${PROJECT_NAME} PUBLIC ${catkin_LIBRARIES} yaml-cpp)
target_compile_options(${PROJECT_NAME} PRIVATE -Wall -Wextra)

install(TARGETS ${PROJECT_NAME}
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(test_result_files test/test_result_files.cpp)
  target_link_libraries(test_result_files ${PROJECT_NAME})
  target_compile_definitions(test_result_files PRIVATE
    TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/test/data"
    CRASH_SHIM_SOURCE="${CMAKE_CURRENT_SOURCE_DIR}/../../test/fault_injection/crash_on_write.c")
endif()
