# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_segmentation_fused: the network, the remembered background's geometry and the last
# snapshot's people, fused (fused_segmenter.h).
add_library(lfslam_segmentation_fused fused_segmenter.cpp)
target_link_libraries(lfslam_segmentation_fused PUBLIC lfslam_segmentation lfslam_depth
                      opencv_imgproc)
