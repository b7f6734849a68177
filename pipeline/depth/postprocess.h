// SPDX-License-Identifier: GPL-3.0-or-later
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
/// Half-size (px) of the band around depth steps that refineDisparityEdges() redecides: the
/// descriptors' footprint (pattern +-2 px plus the Sobel's +-1), how far a nearer surface's
/// disparity spreads onto the farther one beside it.
inline constexpr int kEdgeBand = 3;
/// Least Gaussian weight sum of measured pixels (of 1 for a window full of them) for which
/// fillSingleRayDisparities() replaces a pixel's disparity.
inline constexpr float kSingleRayMinWeight = 1e-4f;
/// Smallest disparity (px) fillSingleRayDisparities() writes: valid, at a finite depth.
inline constexpr float kMinFilledDisparity = 1e-3f;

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

/// Undoes foreground fattening at depth steps, in place on a disparity as above, with the
/// reference image as the guide. Votes: the valid pixels static in the reference (static_mask
/// 255). Steps: votes whose right or lower neighbour vote differs by more than
/// speckle_sim_threshold (a slanted surface has none). A vote p within kEdgeBand px of a step and
/// above the mid-range of the votes there (the near side: the spread is always of the nearer
/// surface, which every view sees, onto the farther one, which some views miss) is compared with
/// the votes q within edge_radius px whose offset from p is even in x + y: weight exp(-c /
/// edge_sigma), c the mean absolute difference of q's and p's colours over the channels of
/// `reference` (CV_8UC1 or CV_8UC3, the disparity's size). When the far side's weight is the
/// larger, p takes its weighted mean disparity. The window reaches past the spread band and a
/// depth step is usually a colour edge, so p follows the surface whose colour it has. Reads the
/// input only (the pixels are independent); other pixels are left as they are. Nothing happens
/// with edge_radius 0 or an empty disparity; other types or sizes throw std::invalid_argument.
void refineDisparityEdges(cv::Mat& disparity, const cv::Mat& reference, const cv::Mat& static_mask,
                          const DepthOptions& options);

/// The dynamic reference pixels that exactly one other view sees (`rays` == 1: the static rays
/// of a see-through refocus at this disparity, its visibility test included) have no data term:
/// the dense matcher leaves them the prior's plane `prior_mean` (DisparityPrior::mean), which is
/// off where its support points lie on other surfaces. The measured pixels around them say by
/// how much: valid pixels with a finite prior that are static in the reference (`static_mask`
/// 255) or have >= 2 rays. A 1-ray pixel takes the prior plus the normalized Gaussian mean (sigma
/// single_ray_sigma px) of their residuals (disparity - prior), so a plane the prior has right
/// stays exactly so and one it has off by a smooth offset is corrected (preset C: 1-ray pixels
/// within 0.5 px of the truth, 63 -> 69 %, docs/method.md). Pixels with too little measured
/// support nearby (weight sum < kSingleRayMinWeight) or no prior keep their value; a filled
/// value is at least kMinFilledDisparity. Nothing happens with single_ray_sigma 0 or an empty
/// disparity; other types or sizes (disparity and prior_mean CV_32FC1, rays and static_mask
/// CV_8UC1) throw std::invalid_argument. Returns the number of pixels it set (0: the disparity
/// is as it was, and a refocus at it need not run again).
int fillSingleRayDisparities(cv::Mat& disparity, const cv::Mat& rays, const cv::Mat& static_mask,
                             const cv::Mat& prior_mean, const DepthOptions& options);

}  // namespace lfslam
