// SPDX-License-Identifier: GPL-3.0-or-later
// ELAS-style pixel descriptors (Geiger et al., ACCV 2010) for dense matching: a CPU reference
// and an OpenCL kernel that agree bit for bit.
//
// Definition (ours; libelas is GPL-3, only the idea is taken):
//  1. Sobel gradients of the gray image I, reads clamped to the image (replicated border):
//       du(x,y) = [I(x+1,y-1) + 2 I(x+1,y) + I(x+1,y+1)] - [I(x-1,y-1) + 2 I(x-1,y) + I(x-1,y+1)]
//       dv(x,y) = [I(x-1,y+1) + 2 I(x,y+1) + I(x+1,y+1)] - [I(x-1,y-1) + 2 I(x,y-1) + I(x+1,y-1)]
//     stored as gu = clamp(du + 128, 0, 255), gv = clamp(dv + 128, 0, 255) (128 means 0; no
//     scaling, so gradients beyond +-127 saturate).
//  2. The descriptor of pixel (x,y) is 16 bytes, sample positions clamped to the image:
//       bytes  0..11: gu at (x+dx, y+dy) for kDuPattern, the 5x5 diamond without its centre:
//                     (0,-2) (-1,-1) (0,-1) (1,-1) (-2,0) (-1,0) (1,0) (2,0) (-1,1) (0,1) (1,1)
//                     (0,2)
//       bytes 12..15: gv at kDvPattern, the 4-neighbourhood: (0,-1) (-1,0) (1,0) (0,1)
// Borders: every pixel gets a descriptor, none is zeroed; the clamped reads repeat edge pixels,
// so e.g. on a horizontal ramp du in the first and last column is half its interior value.
#pragma once

#include <array>

#include <opencv2/core.hpp>

#include "pipeline/compute/compute_context.h"

namespace lfslam {

/// Bytes per descriptor.
inline constexpr int kDescriptorBytes = 16;
/// CV_8UC(16), the size of the image: byte k of pixel (x,y) is at(y, x)[k], laid out row-major
/// and continuous, so pixel (x,y) starts at data + (y * cols + x) * 16.
using DescriptorImage = cv::Mat;

/// A sample position relative to the described pixel.
struct PatternOffset {
  int dx;  ///< Columns to the right.
  int dy;  ///< Rows down.
};

/// Sample offsets (dx, dy) of the du bytes 0..11.
inline constexpr std::array<PatternOffset, 12> kDuPattern = {{{0, -2},
                                                              {-1, -1},
                                                              {0, -1},
                                                              {1, -1},
                                                              {-2, 0},
                                                              {-1, 0},
                                                              {1, 0},
                                                              {2, 0},
                                                              {-1, 1},
                                                              {0, 1},
                                                              {1, 1},
                                                              {0, 2}}};
/// Sample offsets (dx, dy) of the dv bytes 12..15.
inline constexpr std::array<PatternOffset, 4> kDvPattern = {{{0, -1}, {-1, 0}, {1, 0}, {0, 1}}};

/// The CPU reference of the descriptors of a CV_8UC1 image (throws cv::Exception otherwise).
DescriptorImage computeDescriptorsCpu(const cv::Mat& gray);

/// The OpenCL version. Builds its program once per context (the context caches it). One
/// instance is not thread-safe (kernel arguments are per instance); use one per thread.
class DescriptorKernel {
 public:
  /// Builds (or takes from the cache) the descriptor program; throws ComputeError on failure.
  explicit DescriptorKernel(ComputeContext& context);
  /// Descriptors of a CV_8UC1 image, identical to computeDescriptorsCpu(gray).
  DescriptorImage compute(const cv::Mat& gray);

 private:
  ComputeContext& context_;
  cl::Kernel sobel_;
  cl::Kernel describe_;
  DeviceBuffer image_, grad_u_, grad_v_, descriptors_;  ///< Kept between calls.
};

}  // namespace lfslam
