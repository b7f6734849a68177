// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/segmentation/segmenter.h"

#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace lfslam {

bool crossViewCompletion(const SegmentationOptions& options) {
  if (options.cross_view == "on") return true;
  if (options.cross_view == "off") return false;
  return options.kind == "dnn" || options.kind == "fused" || options.kind == "mask_files";
}

cv::Mat dynamicMask(const cv::Mat& probability, double threshold) {
  cv::Mat dynamic;
  if (probability.type() == CV_8UC1)
    cv::compare(probability, threshold * 255.0 - 1e-6, dynamic, cv::CMP_GE);
  else if (probability.type() == CV_32FC1)
    cv::compare(probability, threshold, dynamic, cv::CMP_GE);
  else
    throw std::invalid_argument("segmentation: probability map must be CV_32FC1 or CV_8UC1");
  return dynamic;
}

cv::Mat staticMask(const cv::Mat& probability, cv::Size size, const SegmentationOptions& options) {
  if (probability.empty()) return cv::Mat(size, CV_8UC1, cv::Scalar(255));
  if (probability.size() != size)
    throw std::invalid_argument("segmentation: probability map is " +
                                std::to_string(probability.cols) + "x" +
                                std::to_string(probability.rows) + ", the image " +
                                std::to_string(size.width) + "x" + std::to_string(size.height));
  cv::Mat dynamic = dynamicMask(probability, options.threshold);
  if (options.dilation_px > 0) {
    const int d = 2 * options.dilation_px + 1;
    cv::dilate(dynamic, dynamic, cv::getStructuringElement(cv::MORPH_ELLIPSE, {d, d}));
  }
  cv::Mat is_static;
  cv::bitwise_not(dynamic, is_static);
  return is_static;
}

}  // namespace lfslam
