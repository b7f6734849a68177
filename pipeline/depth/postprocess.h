// Post-processing of the dense disparity (ELAS; the paper's section III-D): speckle removal,
// gap interpolation, adaptive mean and median filters.
#pragma once

#include <opencv2/core.hpp>

#include "pipeline/depth/depth_options.h"

namespace lfslam {

/// Gap ends closer than this (px) are joined linearly; farther apart, the gap is a depth step and
/// takes the smaller disparity (the background, as ELAS fills it).
inline constexpr float kIpolSimilarEnds = 3.0f;
/// Half-width (px) of the adaptive mean's 1D windows (7 taps along rows, then along columns).
inline constexpr int kAdaptiveMeanRadius = 3;
/// Adaptive mean weight of a neighbour j of pixel p: max(0, kAdaptiveMeanRange - |d_j - d_p|)
/// (ELAS' bilateral-like weight), so neighbours across a step of 4 px or more do not count.
inline constexpr float kAdaptiveMeanRange = 4.0f;

/// In place on a CV_32FC1 disparity whose invalid pixels are kInvalidDisparity (-1; any negative
/// or NaN value counts as invalid and comes out as -1), in this order:
///  1. speckles: 4-connected segments of valid pixels whose neighbours differ by at most
///     speckle_sim_threshold, smaller than speckle_size px, become invalid;
///  2. gaps: invalid runs of at most ipol_gap_width px with valid ends on both sides, along rows
///     and then along columns, are filled: linearly between ends closer than kIpolSimilarEnds,
///     else with the smaller (farther) end;
///  3. filter_adaptive_mean: the separable adaptive mean (kAdaptiveMeanRadius,
///     kAdaptiveMeanRange) over valid pixels;
///  4. filter_median: the 3x3 median of the valid pixels around each valid pixel.
/// Invalid pixels that no gap fill reaches stay invalid; the filters never make a pixel valid.
/// An empty Mat is left as is; another type throws std::invalid_argument.
void postProcessDisparity(cv::Mat& disparity, const DepthOptions& options);

}  // namespace lfslam
