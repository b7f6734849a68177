// SPDX-License-Identifier: GPL-3.0-or-later
// Cross-view completion of the people masks. A segmenter that works per view misses people in
// some views (a person cut by the image border, seen from the side) while it finds them in
// others; one view that calls a person static poisons the refocused image and the depth there.
// Every view's people are carried into the other views through the array's geometry, at the
// disparity that best matches them, and painted there as dynamic.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/depth/array_geometry.h"

namespace lfslam {

/// Options of completeDynamicMasks().
struct MaskCompletionOptions {
  bool enabled = false;       ///< Carry every view's people into the other views (for segmenter
                              ///< masks; exact masks lose a little by it).
  int block_px = 48;          ///< Blocks of a view's people that get one disparity each, px.
  int min_block_pixels = 64;  ///< Dynamic pixels a block needs to be carried, px.
  int sample_step = 4;        ///< Matching samples every n-th pixel of a block in x and y.
  int coarse_step = 6;        ///< Candidate disparities first every n steps, then refined.
  int grow_px = 2;            ///< Carried regions are closed and grown by this, px.
};

/// What completeDynamicMasks() did.
struct MaskCompletionStats {
  int blocks = 0;     ///< Blocks carried over.
  long added_px = 0;  ///< Pixels that became dynamic, all views.
};

/// Completes `dynamic` (per view: CV_8UC1, 255 = person, in the undistorted pinhole geometry of
/// `geometry`; empty for a missing view) in place. `gray`: the views' undistorted 8-bit gray
/// images (empty = missing). Each block of a view's original people gets the disparity in
/// [disp_min, disp_max] (step disp_step) with the least mean absolute grey difference against
/// the other views, and is painted into every other view at that disparity.
MaskCompletionStats completeDynamicMasks(const ArrayGeometry& geometry,
                                         const std::vector<cv::Mat>& gray, float disp_min,
                                         float disp_max, float disp_step,
                                         const MaskCompletionOptions& options,
                                         std::vector<cv::Mat>& dynamic);

}  // namespace lfslam
