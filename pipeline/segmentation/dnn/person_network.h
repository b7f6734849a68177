// SPDX-License-Identifier: GPL-3.0-or-later
// The person-segmentation network (ONNX through OpenCV DNN): images in, person probability out.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

namespace lfslam {

/// A loaded, checked segmentation network. Not thread-safe (OpenCV's Net is not); it uses
/// OpenCV's thread pool inside each call.
class PersonNetwork {
 public:
  /// Loads `model_path` and runs it once on a blank input of input_size to check it: throws
  /// SegmentationError naming the file and the reason when it is missing, unreadable, not an
  /// ONNX graph OpenCV can run, or does not map 3 x H x W to 1 x H x W probabilities.
  PersonNetwork(const std::string& model_path, cv::Size input_size);

  /// Person probability of each input, CV_32FC1 in [0, 1] at input_size. Inputs are 8-bit
  /// BGR (CV_8UC3) at input_size. `batch`: one forward for all (else one each).
  std::vector<cv::Mat> run(const std::vector<cv::Mat>& inputs, bool batch);

  /// Probability of a whole image (8-bit BGR or mono, any size): the image stretched to
  /// input_size, the output stretched back, both bilinear, as MediaPipe's own graph does.
  cv::Mat probability(const cv::Mat& image);

  cv::Size inputSize() const { return input_size_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  cv::Size input_size_;
  cv::dnn::Net net_;
};

/// An 8-bit image as BGR (mono is replicated); throws std::invalid_argument for other types.
cv::Mat toBgr(const cv::Mat& image);

/// The network input of `region` of a BGR image (the region may reach outside: zeros there):
/// MediaPipe's ImageToTensor, an affine warp that maps the region's corners onto the tensor's
/// corners, bilinear. cv::resize maps pixel centres instead, which costs 0.03 in mask IoU
/// against MediaPipe's runtime.
cv::Mat networkInput(const cv::Mat& bgr, const cv::Rect& region, cv::Size input_size);

}  // namespace lfslam
