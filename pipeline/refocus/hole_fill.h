// SPDX-License-Identifier: GPL-3.0-or-later
// The pixels of the see-through image that no view sees (SeeThroughImage::unseen) are filled,
// never left black: a black hole costs several dB and gives the tracker strong false corners
// at its rim. What the static depth memory remembers there comes first; the rest is painted
// from the seen background beside the hole on the same row, from the farther side where the
// two sides lie at different depths (behind a person is the background, not the other person
// or the furniture beside them). The unseen mask stays as it is: those pixels are a guess, and
// the tracker leaves them out.
#pragma once

#include <opencv2/core.hpp>

namespace lfslam {

/// What fillUnseen() did.
struct HoleFillStats {
  int remembered = 0;  ///< Pixels that took the remembered background.
  int painted = 0;     ///< Pixels painted from the seen pixels beside them.
};

/// Fills `image` (CV_8UC1 or CV_8UC3) where `unseen` (CV_8UC1 of its size) is non-zero, in place:
/// - where `remembered_known` (CV_8UC1, optional) is non-zero, with `remembered` (the type of
///   `image`);
/// - else along its row from the nearest pixel on each side that is neither unseen nor left
///   to fill: where both exist and `disparity` (CV_32FC1, optional; <= 0 or NaN unknown) puts
///   one more than `depth_step_px` farther than the other, the farther one's value; else the two
///   blended by distance; with one side only, that side's value;
/// - a row with nothing to paint from takes the nearest filled pixel in its column, and an image
///   with nothing seen at all stays as it is.
/// Throws std::invalid_argument for mismatched sizes or types.
HoleFillStats fillUnseen(cv::Mat& image, const cv::Mat& unseen, const cv::Mat& disparity = {},
                         const cv::Mat& remembered = {}, const cv::Mat& remembered_known = {},
                         float depth_step_px = 1.0f);

}  // namespace lfslam
