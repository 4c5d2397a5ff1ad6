cmake_minimum_required(VERSION 3.12)
project(turntable_calibration_py)

# The Python binding of the core (like tf2_py beside tf2): a pybind11 extension module
# `turntable_calibration_py._core`, installed inside the Python package of the same name
# (catkin_python_setup), so `import turntable_calibration_py as tcp` works after
# `source install/setup.bash` with Debian's /usr/bin/python3.
# turntable_calibration_prediction: the uncertainty predictor (bind_prediction.cpp), a library over the core.
find_package(catkin REQUIRED COMPONENTS turntable_calibration_core turntable_calibration_prediction)
# pybind11 builds for catkin's PYTHON_EXECUTABLE (Debian's /usr/bin/python3, first on PATH in scripts/).
find_package(pybind11 REQUIRED)
find_package(Eigen3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core)
find_package(yaml-cpp REQUIRED)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

catkin_python_setup()
catkin_package()

# One file per concept: src/binding/bind_<concept>.cpp defines bind_<concept>(m), declared in
# bindings.h and called from module.cpp. A new concept is a new file plus one line in module.cpp.
file(GLOB BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/binding/*.cpp)
pybind11_add_module(_core ${BINDING_SOURCES})
target_include_directories(_core PRIVATE ${catkin_INCLUDE_DIRS} ${EIGEN3_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS}
  ${CMAKE_CURRENT_SOURCE_DIR}/src/binding)
target_link_libraries(_core PRIVATE ${catkin_LIBRARIES} Ceres::ceres yaml-cpp)
target_compile_options(_core PRIVATE -Wall -Wextra)
# The core library lives in the install's lib/ (merged install): find it from the module's folder.
set_target_properties(_core PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_PYTHON_DESTINATION}
  INSTALL_RPATH "$ORIGIN/../../..;${CMAKE_INSTALL_PREFIX}/lib"
  BUILD_WITH_INSTALL_RPATH OFF)

install(TARGETS _core LIBRARY DESTINATION ${CATKIN_PACKAGE_PYTHON_DESTINATION})
