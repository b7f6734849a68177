# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_compute: a small typed OpenCL layer (device choice, program cache, cv::Mat transfers).
add_library(lfslam_compute compute_context.cpp)
target_include_directories(lfslam_compute PUBLIC ${CMAKE_SOURCE_DIR})
# PoCL and most deployed drivers are OpenCL C 1.2 devices: keep opencl.hpp to the 1.2 API.
target_compile_definitions(lfslam_compute PUBLIC
  CL_HPP_TARGET_OPENCL_VERSION=120 CL_HPP_MINIMUM_OPENCL_VERSION=120)
target_link_libraries(lfslam_compute PUBLIC OpenCL::OpenCL opencv_core)
