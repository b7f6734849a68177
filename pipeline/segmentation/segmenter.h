// Person segmentation per view: the dynamic probability of every pixel, and the static masks
// S^k the depth and refocus stages use. Backends (segmenter_factory.h): the simulator's ground
// truth and "none" (nothing dynamic), the person network (dnn/) and dataset masks (mask_files/).
#pragma once

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/core/snapshot.h"
#include "pipeline/segmentation/dnn/dnn_options.h"

namespace lfslam {

/// A snapshot the segmenter cannot segment (e.g. no mask file for its time); what() names the
/// file or time and camera. Thrown instead of guessing "all static", which would hide people.
struct SegmentationError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Options of the masks.
struct SegmentationOptions {
  std::string kind = "ground_truth";  ///< "ground_truth" (the simulator's masks), "dnn" (the
                                      ///< person network), "mask_files" or "none".
  double threshold = 0.7;             ///< Probability >= threshold is dynamic (the authors' 0.7).
  int dilation_px = 0;                ///< Dynamic regions grown by this radius (ellipse), px.
  std::string cross_view = "auto";    ///< Carry each view's people into the other views
                                      ///< (frontend/mask_completion.h): "on", "off", or "auto"
                                      ///< (on for dnn and mask_files, whose masks miss people
                                      ///< in some views; off for the simulator's exact ones).
  DnnSegmenterOptions dnn;            ///< kind "dnn": the model and the person detector.
  std::string mask_folder;            ///< kind "mask_files": a dataset folder with segmasks/.
};

/// Whether `options` ask for the cross-view completion of the masks.
bool crossViewCompletion(const SegmentationOptions& options);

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
