# lfslam_tracking: the RGB-D feature tracker on the refocused image and the static depth.
find_package(Eigen3 REQUIRED NO_MODULE)
add_library(lfslam_tracking rgbd_tracker.cpp optimization.cpp)
target_include_directories(lfslam_tracking PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(lfslam_tracking PUBLIC Eigen3::Eigen opencv_core
                      PRIVATE opencv_features2d opencv_calib3d opencv_imgproc)
