# lfslam_depth: dense depth from the camera array; for now the ELAS-style pixel descriptors.
# The OpenCL source is embedded at build time so the installed daemon needs no .cl files.
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/descriptors_cl.h
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/descriptors.cl
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/descriptors_cl.h -DSYMBOL=kDescriptorsCl
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_cl.cmake
  DEPENDS descriptors.cl embed_cl.cmake
  COMMENT "Embedding descriptors.cl")
add_library(lfslam_depth descriptors.cpp ${CMAKE_CURRENT_BINARY_DIR}/descriptors_cl.h)
target_include_directories(lfslam_depth PUBLIC ${CMAKE_SOURCE_DIR}
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(lfslam_depth PUBLIC lfslam_compute opencv_core)
