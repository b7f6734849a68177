// SPDX-License-Identifier: GPL-3.0-or-later
// Options of the static-background depth stage: the ELAS parameters (names as
// libelas calls them) plus the multi-view ones. Disparities are generalized disparities
// in pixels (array_geometry.h); defaults are the light-field authors' values unless a comment
// says they were measured better here (docs/method.md).
#pragma once

#include <string>

namespace lfslam {

class ConfigReader;

/// The data term of the dense matching: how the K static rays' descriptors are compared.
enum class MatchCost {
  kVariance,  ///< The paper: variance of the descriptors across the static rays.
  kMedian,    ///< Robust (Vaish 2006): mean absolute deviation from the per-byte median.
};

/// How descriptors are read at the non-integer positions a warp gives.
enum class Sampling {
  kNearest,   ///< The nearest pixel (fast; integer arithmetic, bit-exact on every device).
  kBilinear,  ///< Bilinear interpolation of the descriptor bytes (sub-pixel accurate).
};

/// Which static rays the data term compares at an occlusion boundary (dense_matcher.h).
enum class OcclusionHandling {
  kAll,     ///< All static rays.
  kHalves,  ///< The better of {reference + views left of it} and {reference + views right of it}.
};

/// Lower-case config names ("variance", "median"; "nearest", "bilinear"; "all", "halves").
const char* toString(MatchCost cost);
const char* toString(Sampling sampling);
const char* toString(OcclusionHandling occlusion);

/// Largest DepthOptions::edge_radius (the cost per refined pixel grows with its square).
inline constexpr int kMaxEdgeRadius = 15;
/// Largest single_ray_sigma (px): its window is 6 sigma wide.
inline constexpr int kMaxSingleRaySigma = 100;

struct DepthOptions {
  // Disparity range and resolution.
  float disp_min = 0;    ///< Smallest disparity searched, px (generalized).
  float disp_max = 150;  ///< Largest disparity searched, px.
  float disp_step = 1;   ///< Spacing of the candidate disparities (labels), px.

  // Support points (ELAS).
  float support_threshold = 0.85f;       ///< Max. ratio best/second-best cost of a support match.
  int support_texture = 10;              ///< Min. descriptor texture of a support candidate.
  int candidate_stepsize = 5;            ///< Grid step of the support candidates, px.
  int incon_window_size = 5;             ///< Half-size, in grid cells, of the consistency window.
  int incon_threshold = 5;               ///< Max. disparity difference of agreeing neighbours, px.
  int incon_min_support = 8;             ///< Min. agreeing neighbours to keep a support point
                                         ///< (libelas 5; 8 measured better, docs/method.md).
  float lr_threshold = 2;                ///< Max. disparity difference of the left-right check, px.
  bool support_from_other_views = true;  ///< Add support points behind the reference's people,
                                         ///< matched between the other views.
  int min_support_points = 3;            ///< Fewer: the coarse plane-sweep prior is used instead.
  float support_edge_threshold = 1;  ///< Near people, drop support points with a neighbour within
                                     ///< 2 cells differing by more than this, px (0: off;
                                     ///< measured, docs/method.md).
  int support_border_cells = 0;      ///< Border points every this many candidate cells along the
                                     ///< image edges besides the four corners; 0: the corners only,
                                     ///< as libelas (measured better here, docs/method.md).

  // Prior (Delaunay triangulation, grid, uniform + Gaussian).
  int grid_size = 20;   ///< Cell size of the candidate grid, px.
  float beta = 0.001f;  ///< Weight of the data term against the prior.
  float gamma = 3;      ///< Uniform part of the prior.
  float sigma = 1;      ///< Width of the Gaussian part of the prior, px.
  float sradius = 2;    ///< Candidates within max(ceil(sigma * sradius), 2) px of the plane
                        ///< (libelas' robotics setting; 3, its Middlebury one, measured worse).

  // Dense matching.
  int match_texture = 1;                   ///< Min. texture of a static reference pixel matched.
  MatchCost cost = MatchCost::kMedian;     ///< Data term across the static rays (median: measured
                                           ///< better than the variance, docs/method.md).
  Sampling sampling = Sampling::kNearest;  ///< Descriptor reads at warped positions.
  bool subpixel = true;                    ///< Parabola through the costs of d-1, d, d+1.
  bool subsampling = true;  ///< Match every 2nd pixel in u and v, interpolate the rest (libelas'
                            ///< option; 4x cheaper, measured as good, docs/method.md).
  OcclusionHandling occlusion = OcclusionHandling::kHalves;  ///< Rays of the data term.

  // Post-processing.
  int speckle_size = 200;            ///< Segments smaller than this (px) are removed.
  float speckle_sim_threshold = 1;   ///< Max. disparity step inside a segment, px.
  int ipol_gap_width = 30;           ///< Gaps up to this width (px) are interpolated.
  bool filter_adaptive_mean = true;  ///< ELAS' adaptive mean filter.
  bool filter_median = false;        ///< 3x3 median filter.
  int edge_radius = 7;               ///< Window half-size (px) of the colour-guided vote against
                                     ///< foreground fattening (refineDisparityEdges); 0: off.
  float edge_sigma = 10;             ///< Colour difference (grey levels) of weight 1/e there.
  float single_ray_sigma = 20;       ///< Gaussian (px) of the fill of the dynamic pixels that only
                                     ///< one other view sees (fillSingleRayDisparities); 0: off.

  /// Number of candidate labels: disparity of label l is disp_min + l * disp_step.
  int labelCount() const;
  /// Checks ranges and consistency; throws std::invalid_argument naming the option.
  void validate() const;
};

/// Reads the keys of a `depth:` section (all optional, unknown keys rejected); throws ConfigError.
DepthOptions readDepthOptions(ConfigReader& cfg);

}  // namespace lfslam
