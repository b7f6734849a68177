add_subdirectory(core)
add_subdirectory(compute)
add_subdirectory(depth)
add_subdirectory(refocus)
add_subdirectory(segmentation)
# Until the front-end lands (issue 4, in progress).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/frontend/light_field_frontend.cpp)
  add_subdirectory(frontend)
endif()
