# Configured by test_prerequisite.cpp: registers one pytest with no Python environment, which
# cmake/Testing.cmake must refuse under CI=true and only warn about otherwise.
cmake_minimum_required(VERSION 3.24)
project(gp_ci_configure_probe NONE)
enable_testing()
set(GP_PYTHON "")
include(${GP_REPO}/cmake/Testing.cmake)
gp_add_pytest(NAME probe_pytest SCRIPT probe.py LABELS unit)
