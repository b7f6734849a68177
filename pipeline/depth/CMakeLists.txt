# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_depth: static-background depth from the camera array: geometry, descriptors, support
# points, Delaunay prior (CGAL), dense MAP matching, post-processing. OpenCL sources are embedded
# at build time so the installed daemon needs no .cl files.
function(lfslam_embed_cl source symbol)
  get_filename_component(stem ${source} NAME_WE)
  add_custom_command(
    OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/${stem}_cl.h
    COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/${source}
            -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/${stem}_cl.h -DSYMBOL=${symbol}
            -P ${CMAKE_SOURCE_DIR}/pipeline/depth/embed_cl.cmake
    DEPENDS ${source} ${CMAKE_SOURCE_DIR}/pipeline/depth/embed_cl.cmake
    COMMENT "Embedding ${source}")
endfunction()

lfslam_embed_cl(descriptors.cl kDescriptorsCl)
set(LFSLAM_DEPTH_SOURCES
  array_geometry.cpp depth_options.cpp
  descriptors.cpp ${CMAKE_CURRENT_BINARY_DIR}/descriptors_cl.h
  support_points.cpp disparity_prior.cpp
  dense_matcher.cpp ${CMAKE_CURRENT_BINARY_DIR}/dense_matcher_cl.h
  postprocess.cpp
)
lfslam_embed_cl(dense_matcher.cl kDenseMatcherCl)
# No fused multiply-add: the kernel repeats these float expressions bit for bit, and the support
# points' SIMD scans must equal their portable versions (a -march with FMA would fuse them).
set_source_files_properties(dense_matcher.cpp support_points.cpp
  PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
find_package(CGAL REQUIRED)  # Delaunay triangulation of the support points (disparity_prior)
add_library(lfslam_depth ${LFSLAM_DEPTH_SOURCES})
target_include_directories(lfslam_depth PUBLIC ${CMAKE_SOURCE_DIR}
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(lfslam_depth PUBLIC lfslam_compute lfslam_core opencv_core opencv_imgproc
  PRIVATE CGAL::CGAL  # header-only; private keeps its -frounding-math off the users
)
