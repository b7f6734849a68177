// SPDX-License-Identifier: GPL-3.0-or-later
// A contact sheet of one snapshot, for people to look at: the K views, their masks and depth,
// and the reference view's true background.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "pipeline/dataset/ground_truth.h"

namespace lfslam {

/// Options of the contact sheet.
struct ContactSheetOptions {
  double scale = 0.5;      ///< Size of each tile relative to the camera image.
  double max_depth = 8.0;  ///< Depth mapped to the far end of the colour map, m.
};

/// Rows: images; images with the person masks tinted red; depth (TURBO colour map, near = red);
/// then the reference image, its true background and the background's depth. `title` heads it.
cv::Mat contactSheet(const GroundTruthSnapshot& snapshot, const std::string& title,
                     const ContactSheetOptions& options = {});

}  // namespace lfslam
