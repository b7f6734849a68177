# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_dataset: dataset folders (the light-field authors' layout plus our ground truth) and
# contact sheets for looking at them.
add_library(lfslam_dataset dataset.cpp contact_sheet.cpp)
target_link_libraries(lfslam_dataset PUBLIC lfslam_core opencv_imgcodecs opencv_imgproc)
