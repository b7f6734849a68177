// SPDX-License-Identifier: GPL-3.0-or-later
// Classic synthetic-aperture refocus: the equal-weight average of all views projected onto a
// fronto-parallel focal plane of the reference camera (the paper's baseline; Isaksen 2000).
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/core/calibration.h"

namespace lfslam {

/// Options of the focal-plane refocus.
struct FocalPlaneRefocusOptions {
  double depth_m = 3.0;  ///< Distance of the focal plane from the reference camera (z), m.
};

class FocalPlaneRefocus {
 public:
  /// Precomputes, for every camera, where each pixel of the reference camera's undistorted
  /// (pinhole, same camera matrix) image lands on the focal plane and then in that camera's raw,
  /// distorted image. Throws std::invalid_argument for a bad reference or depth.
  FocalPlaneRefocus(const Calibration& calibration, int reference,
                    FocalPlaneRefocusOptions options);

  /// The refocused image: per pixel, the mean of the views that see the focal-plane point and
  /// are `usable` (a missing frame is left out); black where none does. Images are the raw
  /// frames, all CV_8UC1 or all CV_8UC3.
  cv::Mat refocus(const std::vector<cv::Mat>& images, const std::vector<bool>& usable) const;
  /// The reference frame undistorted to its pinhole image (the geometry of refocus()'s output).
  cv::Mat undistortReference(const cv::Mat& image) const;

  int reference() const { return reference_; }
  const FocalPlaneRefocusOptions& options() const { return options_; }

 private:
  int reference_;
  FocalPlaneRefocusOptions options_;
  std::vector<cv::Mat> map_x_, map_y_;  // per camera, CV_32FC1: raw pixel of each output pixel
  std::vector<cv::Mat> sees_;           // per camera, CV_8UC1: output pixels inside its image
  std::vector<cv::Size> resolution_;    // per camera: the raw image size the maps are for
};

}  // namespace lfslam
