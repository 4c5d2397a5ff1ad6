# Used by catkin_python_setup() only; do not run by hand.
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(packages=["sweep_planner"], package_dir={"": "src"}))
