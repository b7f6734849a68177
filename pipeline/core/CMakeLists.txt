# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_core: images, snapshots, calibration, configuration reading.
add_library(lfslam_core
  calibration.cpp
  config_reader.cpp
  image.cpp
  pfm.cpp
  snapshot.cpp
)
target_include_directories(lfslam_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(lfslam_core
  PUBLIC opencv_core opencv_imgproc opencv_calib3d Eigen3::Eigen yaml-cpp)

# lfslam_version: the project version and the checkout's git description, refreshed at every
# build (cmake/GitVersion.cmake writes the header only when it changes).
set(LFSLAM_VERSION_HEADER ${CMAKE_BINARY_DIR}/generated/lfslam_version.h)
add_custom_target(lfslam_version_header
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${LFSLAM_VERSION_HEADER}
          -DVERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/GitVersion.cmake
  BYPRODUCTS ${LFSLAM_VERSION_HEADER}
  COMMENT "" VERBATIM)
add_library(lfslam_version version.cpp)
add_dependencies(lfslam_version lfslam_version_header)
target_include_directories(lfslam_version PUBLIC ${CMAKE_SOURCE_DIR}
  PRIVATE ${CMAKE_BINARY_DIR}/generated)

# lfslam_command_line: the programs' shared argv convention (CLI11, header-only in Debian).
add_library(lfslam_command_line command_line.cpp)
target_link_libraries(lfslam_command_line PUBLIC lfslam_version CLI11::CLI11)
