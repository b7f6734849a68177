// SPDX-License-Identifier: GPL-3.0-or-later
// Dense MAP disparity of the static background in the reference view (the paper's section
// III-C2): per pixel, the prior's candidates; the data term compares the descriptors of the K
// warped pixels that are static in their own view (at least two, else no data term), plus the
// prior's energy; the best candidate, refined to sub-pixel. CPU reference and OpenCL kernel.
//
// Per reference pixel p (u, v), with mu = prior.mean(p):
//  - candidates: the labels within R = max(ceil(sigma * sradius), 2) px of mu (when mu is
//    finite) plus the labels of p's grid cell (u / grid_size, v / grid_size), each label in
//    [0, labelCount()) once; label l is the disparity d = disp_min + l * disp_step (float).
//  - rays: for every view k (the reference too), x_k = warp(k, ref).apply(u, v, d); the ray
//    counts when z > 0, the nearest pixel of x_k (floor(x + 0.5)) lies in view k and is static
//    there (static_masks[k] == 255).
//  - data term, with n >= 2 static rays (else the candidate is skipped), over a set of m >= 2 of
//    them and the 16 bytes: kVariance: sum_b sum_k (f_kb - mean_b)^2 / (m - 1); kMedian:
//    sum_b sum_k |f_kb - med_b| / (m - 1) with med_b the lower median. Both divide by m - 1 (in
//    both occlusion modes): by m, fewer rays give a smaller expected term, which favours the
//    candidates and halves with fewer rays (per byte, Gaussian noise sigma: the variance
//    0.67 sigma^2 at m = 3, 0.8 at m = 5; the deviation 0.56 and 0.66 sigma; by m - 1: sigma^2,
//    and 0.85 and 0.83 sigma). kNearest reads the nearest pixel (integer sums, one division:
//    exact); kBilinear interpolates the bytes (reads clamped to the image) in float.
//  - the set (options.occlusion): kAll: all n static rays. kHalves (occlusion boundaries of
//    static objects, where some views see the occluder and others the background; Kang,
//    Szeliski & Chai, CVPR 2001): the left half is the reference and the views with
//    offset(k) - offset(ref) < -1e-3 (ArrayGeometry::offset, units of the unit baseline), the
//    right half the reference and those with > 1e-3; a view within 1e-3 of the reference (across
//    the array) is in both. The data term (per candidate) is the smaller of the terms of the
//    halves that have >= 2 static rays; when neither has (then exactly one static ray on each side
//    and none at the reference), the term of all n. So a candidate has a data term exactly when n
//    >= 2, in both modes, and `rays` counts all n static rays in both.
//  - energy = data + P(d - mu), P from priorEnergyTable() (0 when mu is not finite); the lowest
//    wins, ties to the smaller label. Sub-pixel: the parabola through E(l-1), E(l), E(l+1)
//    (neighbours evaluated when they were no candidates; none when one has no data or the
//    parabola is not convex), offset clamped to +-0.5 label.
//  - a static reference pixel whose descriptor texture (sum_b |f_b - 128|) is below
//    match_texture is invalid; with no candidate with data the disparity is mu when finite
//    (rays: the static rays at mu), else kInvalidDisparity.
//  - subsampling (libelas' option): only pixels with even u and v are matched as above; each
//    other one is the bilinear interpolation of the matched pixels around it when all of them
//    are valid and within kSubsamplingAgreement px of each other, else the matched pixel at
//    (u & ~1, v & ~1) (its rays too). A matched pixel's result is the same as without it.
// The CPU and OpenCL versions evaluate these float expressions in the same order (no
// contraction, correctly rounded division), so they agree bit for bit on every input we test.
#pragma once

#include <map>
#include <tuple>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/compute/compute_context.h"
#include "pipeline/depth/array_geometry.h"
#include "pipeline/depth/depth_options.h"
#include "pipeline/depth/descriptors.h"
#include "pipeline/depth/disparity_prior.h"

namespace lfslam {

/// Value of an invalid disparity.
inline constexpr float kInvalidDisparity = -1.0f;

/// Entries of the prior lookup table per px of |d - mu|: entry i holds P(i / 64 px).
inline constexpr int kPriorTableStepsPerPx = 64;
/// Most views the dense matcher takes (its per-pixel arrays are sized by it).
inline constexpr int kMaxDenseViews = 32;
/// With DepthOptions::subsampling, the pixels matched: every this many in u and in v.
inline constexpr int kSubsamplingStep = 2;
/// ... and the others interpolated where the matched ones around agree within this, px.
inline constexpr float kSubsamplingAgreement = 1.0f;

struct DenseDisparity {
  cv::Mat disparity;  ///< CV_32FC1, px; kInvalidDisparity where no candidate had data or prior.
  cv::Mat rays;       ///< CV_8UC1: static rays counted at the chosen disparity (0..K).
};

/// The prior energy P(delta) of the dense matching at delta = i / kPriorTableStepsPerPx px,
/// i = 0 .. size-1, up to 8 sigma (beyond, |P| < 1e-13 |P(0)|; at most 2^20 entries); lookups
/// of larger |delta| take the last entry. Both matchers index it with round(|delta| * 64).
std::vector<float> priorEnergyTable(const DepthOptions& options);

/// CPU reference (parallel over rows). Inputs as findSupportPoints(): descriptors[k] and
/// static_masks[k] (CV_8UC1 255 = static) in view k's pinhole size; a view with no static pixel
/// (missing) may have empty descriptors. `prior` from buildDisparityPrior() with the same
/// options and geometry (mean CV_32FC1 of the reference size, grid as in disparity_prior.h;
/// cells beyond the grid take its last row / column). Throws std::invalid_argument for
/// inputs that do not fit (counts, sizes, types, options, K > kMaxDenseViews), never for their
/// content.
DenseDisparity matchDenseCpu(const ArrayGeometry& geometry,
                             const std::vector<DescriptorImage>& descriptors,
                             const std::vector<cv::Mat>& static_masks, const DisparityPrior& prior,
                             const DepthOptions& options);

/// The OpenCL version; equal to matchDenseCpu on the same input: bit for bit with nearest
/// sampling (integer costs); with bilinear too on PoCL, and the test allows a device that rounds
/// otherwise 0.1 % of pixels beyond 1e-3 px. Builds one program per (K, cost, sampling, halves)
/// on first use (the halves depend on the geometry's reference); device buffers are kept and
/// reused while the sizes fit. Not thread-safe.
class DenseMatchKernel {
 public:
  explicit DenseMatchKernel(ComputeContext& context);
  DenseDisparity match(const ArrayGeometry& geometry,
                       const std::vector<DescriptorImage>& descriptors,
                       const std::vector<cv::Mat>& static_masks, const DisparityPrior& prior,
                       const DepthOptions& options);

 private:
  /// (K, cost, sampling, left half, right half): the views of each half as bits, 0 with kAll.
  using KernelKey = std::tuple<int, int, int, unsigned, unsigned>;
  cl::Kernel& kernelFor(const ArrayGeometry& geometry, const DepthOptions& options);

  ComputeContext& context_;
  std::map<KernelKey, cl::Kernel> kernels_;
  DeviceBuffer descriptors_, masks_, views_, warps_, mean_, grid_, table_, disparity_, rays_;
  std::vector<float> table_host_;  ///< The prior table now on the device (compared per call).
};

}  // namespace lfslam
