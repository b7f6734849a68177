// SPDX-License-Identifier: GPL-3.0-or-later
// The disparity prior (ELAS; the paper's section III-C1): a Delaunay triangulation (CGAL) of the
// support points, one plane d = a u + b v + c per triangle, and a grid of candidate disparities;
// or, with too few support points, a coarse plane-sweep prior.
#pragma once

#include <array>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/depth/array_geometry.h"
#include "pipeline/depth/depth_options.h"
#include "pipeline/depth/descriptors.h"
#include "pipeline/depth/support_points.h"

namespace lfslam {

/// Most candidate labels one grid cell holds.
inline constexpr int kMaxGridCandidates = 63;

struct DisparityPrior {
  /// CV_32FC1, reference pinhole image size: the interpolated disparity mu (px) of each pixel;
  /// NaN where there is none (then only the grid's candidates are tried, with no prior bonus).
  cv::Mat mean;
  /// CV_16SC1, rows = grid_rows * grid_cols (row-major cells of grid_size px), cols =
  /// 1 + kMaxGridCandidates: column 0 is the count n, columns 1..n the candidate labels
  /// (label l is disparity disp_min + l * disp_step), ascending.
  cv::Mat grid;
  int grid_cols = 0;  ///< Cells per row.
  int grid_rows = 0;  ///< Cells per column.
  /// The triangles (indices into the support points), for pictures and tests.
  std::vector<std::array<int, 3>> triangles;
  bool plane_sweep_fallback = false;  ///< True when too few support points: a coarse sweep.
};

/// The prior from the support points; with fewer than options.min_support_points points that
/// are not kCorner it returns planeSweepPrior() instead. Points with a non-finite coordinate or
/// disparity are ignored. The Delaunay triangulation (CGAL, exact predicates) of the points gives
/// `triangles`; each triangle's plane through its three points fills the pixels it covers (edges
/// included) in `mean`. The grid: each point votes the labels within +-1 px of the label nearest
/// to its disparity into its cell and the 8 around it; a cell holds all labels voted for, or, if
/// more than kMaxGridCandidates, the most voted (ties: lower labels). Never throws for degenerate
/// input (collinear or too few points: NaN mean where no triangle); bad options or inputs throw
/// std::invalid_argument (checkDepthInputs()).
DisparityPrior buildDisparityPrior(const ArrayGeometry& geometry, const SupportPointSet& support,
                                   const std::vector<DescriptorImage>& descriptors,
                                   const std::vector<cv::Mat>& static_masks,
                                   const DepthOptions& options);

/// The fallback: per grid cell, the best few disparities of a plane sweep of the static rays'
/// descriptor variance over the whole range; mean is NaN (no plane), grid holds them. The cell's
/// sample pixels are a 4 x 4 lattice (step grid_size / 4); for each label, the rays of every
/// view (the reference included) that land on a static pixel there, at least 2, give the
/// variance (summed over the 16 bytes); a label's cost is its mean over the sample pixels, ranked
/// only where at least half as many pixels as at the best-covered label had 2 rays. The 3 best
/// labels more than 1 px apart, each with the labels within +-1 px, fill the cell; a cell
/// without any pair of static rays gets none.
DisparityPrior planeSweepPrior(const ArrayGeometry& geometry,
                               const std::vector<DescriptorImage>& descriptors,
                               const std::vector<cv::Mat>& static_masks,
                               const DepthOptions& options);

/// The prior's energy term P(delta) = [log(gamma) - log(gamma + exp(-delta^2 / (2 sigma^2)))]
/// / beta for a disparity delta px from the plane (<= 0: a bonus near the plane).
float priorEnergy(float delta, const DepthOptions& options);

}  // namespace lfslam
