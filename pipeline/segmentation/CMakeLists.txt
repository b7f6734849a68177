# lfslam_segmentation: per-view dynamic probabilities and the static masks.
add_library(lfslam_segmentation segmenter.cpp)
target_include_directories(lfslam_segmentation PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(lfslam_segmentation PUBLIC lfslam_core opencv_imgproc)
