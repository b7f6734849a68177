# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_frontend: the light-field front-end, all stages of one snapshot.
add_library(lfslam_frontend light_field_frontend.cpp mask_completion.cpp static_depth_memory.cpp)
target_include_directories(lfslam_frontend PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(lfslam_frontend PUBLIC lfslam_depth lfslam_refocus lfslam_segmentation)
