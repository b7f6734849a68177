# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_refocus: synthetic-aperture refocusing: the focal-plane baseline and the see-through
# refocus of the static background (CPU reference and OpenCL kernel).
set(LFSLAM_REFOCUS_SOURCES focal_plane_refocus.cpp
  see_through_refocus.cpp hole_fill.cpp ${CMAKE_CURRENT_BINARY_DIR}/see_through_refocus_cl.h
)
lfslam_embed_cl(see_through_refocus.cl kSeeThroughRefocusCl)
# No fused multiply-add: the kernel repeats ViewWarp::apply's float expression bit for bit.
set_source_files_properties(see_through_refocus.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
add_library(lfslam_refocus ${LFSLAM_REFOCUS_SOURCES})
target_include_directories(lfslam_refocus PUBLIC ${CMAKE_SOURCE_DIR}
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(lfslam_refocus PUBLIC lfslam_core lfslam_depth opencv_imgproc)
