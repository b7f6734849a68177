// SPDX-License-Identifier: GPL-3.0-or-later
// See-through refocus (the paper's equation 2): every dynamic pixel of the reference view becomes
// the average of the rays of the other views that are static in their own view, at the static
// background's disparity; static pixels keep their own value. CPU reference and OpenCL kernel.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/compute/compute_context.h"
#include "pipeline/depth/array_geometry.h"

namespace lfslam {

/// Optional inputs of the see-through refocus.
struct SeeThroughOptions {
  /// Per view, a gain per channel applied to its colours in float (photometric compensation
  /// without rounding the views to 8 bits first); empty: 1.
  std::vector<cv::Scalar> gains;
  /// Per view, nearestDisparities() of the reference's disparity map: a ray is not counted when
  /// something of the reference nearer than its point by more than visibility_margin lands on its
  /// pixel (the view sees that instead: a static occluder such as furniture); empty: no test.
  std::vector<cv::Mat> nearest;
  float visibility_margin = 1;  ///< Disparity margin of the visibility test, px.
};

/// Per view k (empty for the reference), CV_32FC1 of its size: the
/// largest reference disparity that lands on each pixel of view k when every reference pixel
/// with a valid disparity is warped there (the 2x2 pixels around its position each take it),
/// -1 where none lands. A forward z-buffer, for SeeThroughOptions::nearest.
std::vector<cv::Mat> nearestDisparities(const ArrayGeometry& geometry, const cv::Mat& disparity);

struct SeeThroughImage {
  cv::Mat image;   ///< CV_8UC3 (or CV_8UC1 like the inputs), the reference pinhole geometry.
  cv::Mat unseen;  ///< CV_8UC1, 255 where the reference pixel is dynamic and no view sees its
                   ///< background (no static ray, or no valid disparity); those pixels are 0.
  cv::Mat rays;    ///< CV_8UC1: the number of rays averaged (1 for static reference pixels).
};

/// CPU reference. `images[k]` are the views' pinhole images (all CV_8UC3 or all CV_8UC1),
/// `static_masks[k]` CV_8UC1 255 = static (all-zero for a missing view), `disparity` the
/// reference view's static-background disparity (CV_32FC1, < 0 invalid). Colour is sampled
/// bilinearly; a ray counts when the nearest mask pixel is static and it lies inside the image.
///
/// Per reference pixel p = (u, v): a static reference pixel (mask != 0) keeps its value (rays 1).
/// A dynamic one with d = disparity(p) >= 0 looks at every other view k at
/// x_k = geometry.warp(k, ref).apply(u, v, d); the ray counts when the point is in front of view
/// k (depthRatio > 0), x_k lies in [0, w_k - 1] x [0, h_k - 1] (so the 2x2 bilinear footprint is
/// inside) and the mask pixel nearest to x_k is static. The output is the mean of the counted
/// rays' bilinear samples, rounded half up; none counted (or d invalid): 0, unseen 255, rays 0.
///
/// A missing view may also be passed as an empty image, with an empty or all-zero mask; it then
/// contributes no rays. Misuse throws std::invalid_argument: image or mask count != viewCount(),
/// a size other than geometry.size(k), an empty reference, mixed or unsupported image types,
/// a mask that is not CV_8UC1, a disparity that is not CV_32FC1 of the reference's size.
///
/// With `options`: each ray's colour is multiplied by gains[k]; with `nearest`, a ray also needs
/// nearest[k] at the mask pixel nearest to x_k to be at most d + visibility_margin. Misuse of
/// `options` (counts other than viewCount(), a buffer not CV_32FC1 of the view's size) throws
/// std::invalid_argument too.
SeeThroughImage refocusSeeThroughCpu(const ArrayGeometry& geometry,
                                     const std::vector<cv::Mat>& images,
                                     const std::vector<cv::Mat>& static_masks,
                                     const cv::Mat& disparity,
                                     const SeeThroughOptions& options = {});

/// The OpenCL version; agrees with the CPU reference to +-1 grey level (rounding of the
/// bilinear weights) and exactly in `unseen` and `rays`. Not thread-safe.
/// The warp is evaluated with the CPU's float formula (no contraction, correctly rounded
/// division), so the ray selection is the same bit for bit. Only the dynamic reference pixels go
/// to the device, one work item each, with the other views packed into one image and one mask
/// buffer; static pixels are copied on the host, so the cost scales with the dynamic content.
/// Device buffers are kept between calls and grow as needed.
class SeeThroughRefocusKernel {
 public:
  /// Builds the CV_8UC3 kernel now; the CV_8UC1 one on first use.
  explicit SeeThroughRefocusKernel(ComputeContext& context);
  /// Same inputs, outputs and errors as refocusSeeThroughCpu().
  SeeThroughImage refocus(const ArrayGeometry& geometry, const std::vector<cv::Mat>& images,
                          const std::vector<cv::Mat>& static_masks, const cv::Mat& disparity,
                          const SeeThroughOptions& options = {});

 private:
  cl::Kernel& kernelFor(int channels);
  /// Work items per group, at most (the kernel's limit on the device may be lower); the global
  /// size is rounded up to it. PoCL runs 64 per group about 1.5x slower than 256; larger groups
  /// gained nothing measurable there.
  static constexpr size_t kWorkGroup = 256;

  ComputeContext& context_;
  cl::Kernel kernel_;       ///< CV_8UC3.
  cl::Kernel gray_kernel_;  ///< CV_8UC1, built on first use.
  DeviceBuffer images_, masks_, layout_, warps_, gains_, nearest_, pixels_, disparities_, colours_,
      rays_;
};

}  // namespace lfslam
