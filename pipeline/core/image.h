// SPDX-License-Identifier: GPL-3.0-or-later
// Small image helpers shared by the stages.
#pragma once

#include <opencv2/core.hpp>

namespace lfslam {

/// The grey image of a Mono (returned as is, not copied), BGR or BGRA image.
cv::Mat toGray(const cv::Mat& image);

}  // namespace lfslam
