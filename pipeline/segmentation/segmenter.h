// Person segmentation per view: the dynamic probability of every pixel, and the static masks
// S^k the depth and refocus stages use. Backends: the simulator's ground truth, mask files of a
// dataset (and, in its own issue, a DNN).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/core/snapshot.h"

namespace lfslam {

/// Options of the masks.
struct SegmentationOptions {
  std::string kind = "ground_truth";  ///< "ground_truth" (simulator), "mask_files" or "none".
  double threshold = 0.7;  ///< Probability >= threshold is dynamic (the authors' 0.7).
  int dilation_px = 0;     ///< Dynamic regions grown by this radius (ellipse), px.
};

/// Segments the K frames of a snapshot.
class Segmenter {
 public:
  virtual ~Segmenter() = default;
  /// Per frame: CV_32FC1 probability of "dynamic" in [0, 1], the frame's raw image geometry;
  /// empty for a frame that is not usable (missing).
  virtual std::vector<cv::Mat> dynamicProbability(const Snapshot& snapshot) = 0;
  /// For messages.
  virtual std::string name() const = 0;
};

/// The static mask S^k of one probability map: CV_8UC1, 255 where probability < threshold
/// after growing the dynamic regions by dilation_px; all static (255) for an empty map.
cv::Mat staticMask(const cv::Mat& probability, cv::Size size, const SegmentationOptions& options);

}  // namespace lfslam
