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
