cmake_minimum_required(VERSION 3.10)
project(turntable_calibration_prediction)

# The predicted uncertainty of a planned sweep (issue 9), ROS-free C++ over turntable_calibration_core
# (and rig_sim's synthetic observations for the simulate mode). Below the binding
# turntable_calibration_py, which runs it in-process; the planner sweep_planner (Python) sits above.
find_package(catkin REQUIRED COMPONENTS turntable_calibration_core rig_sim)
find_package(Eigen3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core)
find_package(Boost REQUIRED COMPONENTS program_options)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES ${PROJECT_NAME}
  CATKIN_DEPENDS turntable_calibration_core rig_sim
)

add_library(${PROJECT_NAME} src/predictor.cpp src/rig_io.cpp)
target_include_directories(${PROJECT_NAME} PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> ${catkin_INCLUDE_DIRS} ${EIGEN3_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(${PROJECT_NAME} PUBLIC ${catkin_LIBRARIES} Ceres::ceres yaml-cpp)
target_compile_options(${PROJECT_NAME} PRIVATE -Wall -Wextra)

# predict_uncertainty IN.json [OUT.json]: see README.md for the schema.
add_executable(predict_uncertainty src/predict_uncertainty_main.cpp)
target_link_libraries(predict_uncertainty ${PROJECT_NAME} Boost::program_options)

install(TARGETS ${PROJECT_NAME} predict_uncertainty
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(test_predictor test/test_predictor.cpp)
  target_link_libraries(test_predictor ${PROJECT_NAME})
endif()
