# SPDX-License-Identifier: GPL-3.0-or-later
cmake_minimum_required(VERSION 3.25)
project(lfslam VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(LFSLAM_BUILD_TESTS "Build the tests" ON)
set(LFSLAM_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined or thread")

add_compile_options(-Wall -Wextra -Wpedantic)
if(LFSLAM_SANITIZE)
  # -g1: line tables and function names, what the sanitizers' stack traces and suppressions
  # need; full debug info made the sanitizer builds, CI's longest steps, a quarter slower.
  add_compile_options(-fsanitize=${LFSLAM_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all
    -g1)
  add_link_options(-fsanitize=${LFSLAM_SANITIZE})
endif()

find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
find_package(Threads REQUIRED)
find_package(OpenCL REQUIRED)

add_subdirectory(lcmtypes)
add_subdirectory(pipeline)
add_subdirectory(drivers)
add_subdirectory(daemon)
add_subdirectory(tools)
option(LFSLAM_FUZZ "Build the libFuzzer targets in fuzz/ (clang; tools/fuzz)" OFF)
if(LFSLAM_FUZZ)
  add_subdirectory(fuzz)
endif()
include(cmake/Install.cmake)  # install rules and the Debian package (docs/deploy.md)
if(LFSLAM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()
