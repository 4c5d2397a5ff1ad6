# Installed by catkin_python_setup() (CMakeLists.txt); not for pip.
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(packages=["calibration_validation"], package_dir={"": "src"}))
