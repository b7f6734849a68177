# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_tracking: the RGB-D feature tracker on the refocused image and the static depth.
find_package(Eigen3 REQUIRED NO_MODULE)
add_library(lfslam_tracking rgbd_tracker.cpp optimization.cpp)
target_include_directories(lfslam_tracking PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(lfslam_tracking PUBLIC Eigen3::Eigen opencv_core lfslam_core
                      PRIVATE opencv_features2d opencv_calib3d opencv_imgproc)

# lfslam_rgbd_peer: OpenCV contrib's RgbdOdometry as an outside peer for the evaluation
# (docs/evaluation.md). Its own library, so the tracker itself does not need opencv_contrib.
find_package(OpenCV 4.6 QUIET COMPONENTS rgbd)
if(NOT TARGET opencv_rgbd)
  message(FATAL_ERROR "OpenCV's rgbd module (opencv_contrib) not found: install "
                      "libopencv-contrib-dev (tools/setup)")
endif()
add_library(lfslam_rgbd_peer rgbd_odometry_peer.cpp)
target_include_directories(lfslam_rgbd_peer PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(lfslam_rgbd_peer PUBLIC Eigen3::Eigen opencv_core lfslam_core
                      PRIVATE opencv_rgbd opencv_imgproc)
