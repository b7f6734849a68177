// Person segmentation per view: the dynamic probability of every pixel, and the static masks
// S^k the depth and refocus stages use. Backends: the simulator's ground truth and "none"
// (nothing dynamic); mask files are read by lfslam-refocus; the DNN comes in its own issue.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/core/snapshot.h"

namespace lfslam {

/// Options of the masks.
struct SegmentationOptions {
  std::string kind = "ground_truth";  ///< "ground_truth" (the simulator's masks) or "none".
  double threshold = 0.7;             ///< Probability >= threshold is dynamic (the authors' 0.7).
  int dilation_px = 0;                ///< Dynamic regions grown by this radius (ellipse), px.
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

/// The backend `options.kind` names; throws std::invalid_argument for an unknown one.
std::unique_ptr<Segmenter> makeSegmenter(const SegmentationOptions& options);

/// The static mask S^k of one probability map: CV_8UC1, 255 where probability < threshold
/// after growing the dynamic regions by dilation_px; all static (255) for an empty map.
cv::Mat staticMask(const cv::Mat& probability, cv::Size size, const SegmentationOptions& options);

}  // namespace lfslam
