# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_segmentation_mask_files: dynamic masks read from a dataset's segmasks/ folder.
add_library(lfslam_segmentation_mask_files mask_file_segmenter.cpp)
target_link_libraries(lfslam_segmentation_mask_files PUBLIC lfslam_segmentation lfslam_dataset
                      PRIVATE opencv_imgcodecs)
