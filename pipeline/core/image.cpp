// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/core/image.h"

#include <opencv2/imgproc.hpp>

namespace lfslam {

cv::Mat toGray(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return gray;
}

}  // namespace lfslam
