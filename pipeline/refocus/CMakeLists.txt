# lfslam_refocus: synthetic-aperture refocusing: the focal-plane baseline and the see-through
# refocus of the static background (CPU reference and OpenCL kernel).
set(LFSLAM_REFOCUS_SOURCES focal_plane_refocus.cpp
  # [see-through sources]
)
# [see-through embed]
add_library(lfslam_refocus ${LFSLAM_REFOCUS_SOURCES})
target_include_directories(lfslam_refocus PUBLIC ${CMAKE_SOURCE_DIR}
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(lfslam_refocus PUBLIC lfslam_core lfslam_depth opencv_imgproc)
