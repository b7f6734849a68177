# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_snapshot_pipeline: one snapshot through segmentation, the front-end, the tracker and the
# static depth memory (snapshot_pipeline.h), for lfslamd and the tools.
add_library(lfslam_snapshot_pipeline snapshot_pipeline.cpp)
target_link_libraries(lfslam_snapshot_pipeline PUBLIC lfslam_frontend lfslam_tracking
                      lfslam_segmenters)
