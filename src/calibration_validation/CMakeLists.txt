cmake_minimum_required(VERSION 3.10)
project(calibration_validation)

# The paper's validation (Xu et al. 2019, §4): the control-field calibration (the comparison method)
# and the simulated Tables 2/3 study. Built on the positioning library (multicam_positioning) and
# the sim world (rig_sim); ROS-free apart from catkin.
find_package(catkin REQUIRED COMPONENTS turntable_calibration_core turntable_calibration_io multicam_positioning rig_sim)
find_package(Eigen3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core calib3d)
find_package(yaml-cpp REQUIRED)
find_package(Boost REQUIRED COMPONENTS program_options)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

# The Python side: a calibration against the sim truth (src/calibration_validation/sim_truth.py).
catkin_python_setup()

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES ${PROJECT_NAME}
  CATKIN_DEPENDS turntable_calibration_core turntable_calibration_io multicam_positioning
  DEPENDS OpenCV CERES EIGEN3
)

# The control-field calibration: each camera's pose by PnP in a control field, averaged.
add_library(${PROJECT_NAME} src/control_field_calibration.cpp)
target_include_directories(${PROJECT_NAME} PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> ${EIGEN3_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})
target_include_directories(${PROJECT_NAME} SYSTEM PUBLIC ${catkin_INCLUDE_DIRS})
target_link_libraries(${PROJECT_NAME} PUBLIC ${catkin_LIBRARIES} ${OpenCV_LIBS})
target_compile_options(${PROJECT_NAME} PRIVATE -Wall -Wextra)

# The paper's validation in simulation (DESIGN.md §6.4: a program that prints figures). Its default
# files are the installed ones (no path into the source tree): rig_sim's sim world and this
# package's config/validation_sim.yaml.
get_filename_component(RIG_SIM_SHARE_DIR "${rig_sim_DIR}/.." ABSOLUTE)
add_executable(paper_validation tools/paper_validation.cpp)
target_link_libraries(paper_validation ${PROJECT_NAME} ${catkin_LIBRARIES} yaml-cpp Boost::program_options)
target_compile_options(paper_validation PRIVATE -Wall -Wextra)
target_compile_definitions(paper_validation PRIVATE
  MP_DEFAULT_SIM_WORLD="${RIG_SIM_SHARE_DIR}/config/sim_world.yaml"
  MP_DEFAULT_VALIDATION="${CMAKE_INSTALL_PREFIX}/${CATKIN_PACKAGE_SHARE_DESTINATION}/config/validation_sim.yaml")

install(TARGETS ${PROJECT_NAME}
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(TARGETS paper_validation RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
catkin_install_python(PROGRAMS scripts/compare_with_truth DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
# The workspace's config files of the validation (they stay in config/ at the repository root).
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/../../config/validation_sim.yaml
              ${CMAKE_CURRENT_SOURCE_DIR}/../../config/control_field_targets.yaml
        DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/config)

if(CATKIN_ENABLE_TESTING)
  find_package(GTest REQUIRED)
  add_executable(test_control_field_calibration test/test_control_field_calibration.cpp)
  target_link_libraries(test_control_field_calibration ${PROJECT_NAME} GTest::gtest_main)
  # The synthetic rig of the positioning tests (test sources only; nothing installed refers to it).
  target_include_directories(test_control_field_calibration PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR}/../multicam_positioning/test)
  add_test(NAME test_control_field_calibration COMMAND test_control_field_calibration
    --gtest_output=xml:${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/gtest-test_control_field_calibration.xml)
  set_tests_properties(test_control_field_calibration PROPERTIES TIMEOUT 120)
endif()
