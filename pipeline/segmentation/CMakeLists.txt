# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_segmentation: the Segmenter interface and the static masks; one folder per backend;
# lfslam_segmenters: the factory that knows every backend.
add_library(lfslam_segmentation segmenter.cpp)
target_include_directories(lfslam_segmentation PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(lfslam_segmentation PUBLIC lfslam_core opencv_imgproc)
add_subdirectory(mask_files)
add_subdirectory(dnn)
add_subdirectory(fused)
add_library(lfslam_segmenters segmenter_factory.cpp)
target_link_libraries(lfslam_segmenters PUBLIC lfslam_segmentation lfslam_segmentation_dnn
                      lfslam_segmentation_mask_files lfslam_segmentation_fused)
