# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_evaluation: trajectory evaluation against ground truth (ATE, RPE, relative errors).
add_library(lfslam_evaluation trajectory.cpp)
target_include_directories(lfslam_evaluation PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(lfslam_evaluation PUBLIC Eigen3::Eigen)
