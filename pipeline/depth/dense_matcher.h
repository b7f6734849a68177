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
//  - data term, with n >= 2 static rays (else the candidate is skipped), over the 16 bytes:
//    kVariance: sum_b sum_k (f_kb - mean_b)^2 / n; kMedian: sum_b sum_k |f_kb - med_b| / n with
//    med_b the lower median. kNearest reads the nearest pixel (integer sums, one division:
//    exact); kBilinear interpolates the bytes (reads clamped to the image) in float.
//  - energy = data + P(d - mu), P from priorEnergyTable() (0 when mu is not finite); the lowest
//    wins, ties to the smaller label. Sub-pixel: the parabola through E(l-1), E(l), E(l+1)
//    (neighbours evaluated when they were no candidates; none when one has no data or the
//    parabola is not convex), offset clamped to +-0.5 label.
//  - a static reference pixel whose descriptor texture (sum_b |f_b - 128|) is below
//    match_texture is invalid; with no candidate with data the disparity is mu when finite
//    (rays: the static rays at mu), else kInvalidDisparity.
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
/// otherwise 0.1 % of pixels beyond 1e-3 px. Builds one program per (K, cost, sampling) on first
/// use; device buffers are kept and reused while the sizes fit. Not thread-safe.
class DenseMatchKernel {
 public:
  explicit DenseMatchKernel(ComputeContext& context);
  DenseDisparity match(const ArrayGeometry& geometry,
                       const std::vector<DescriptorImage>& descriptors,
                       const std::vector<cv::Mat>& static_masks, const DisparityPrior& prior,
                       const DepthOptions& options);

 private:
  /// A device buffer that grows as needed and is kept between calls.
  struct DeviceBuffer {
    cl::Buffer buffer;
    size_t bytes = 0;
  };
  cl::Buffer& reserve(DeviceBuffer& b, size_t bytes);
  cl::Kernel& kernelFor(int views, MatchCost cost, Sampling sampling);

  ComputeContext& context_;
  std::map<std::tuple<int, int, int>, cl::Kernel> kernels_;  ///< (K, cost, sampling).
  DeviceBuffer descriptors_, masks_, views_, warps_, mean_, grid_, table_, disparity_, rays_;
  std::vector<float> table_host_;  ///< The prior table now on the device (compared per call).
};

}  // namespace lfslam
