// SPDX-License-Identifier: GPL-3.0-or-later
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
#include "pipeline/segmentation/fused/fused_options.h"

namespace lfslam {

/// A snapshot the segmenter cannot segment (e.g. no mask file for its time); what() names the
/// file or time and camera. Thrown instead of guessing "all static", which would hide people.
struct SegmentationError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Options of the masks.
struct SegmentationOptions {
  std::string kind = "ground_truth";  ///< "ground_truth" (the simulator's masks), "dnn" (the
                                      ///< person network), "fused" (the network, the remembered
                                      ///< background's geometry and the last snapshot's
                                      ///< people), "mask_files" or "none".
  double threshold = 0.7;             ///< Probability >= threshold is dynamic (the authors' 0.7).
  int dilation_px = 0;                ///< Dynamic regions grown by this radius (ellipse), px.
  std::string cross_view = "auto";    ///< Carry each view's people into the other views
                                      ///< (frontend/mask_completion.h): "on", "off", or "auto"
                                      ///< (on for dnn, fused and mask_files, whose masks miss
                                      ///< people in some views; off for the simulator's).
  DnnSegmenterOptions dnn;            ///< kind "dnn" and "fused": the model and the detector.
  FusedSegmenterOptions fused;        ///< kind "fused": the geometric and temporal cues.
  std::string mask_folder;            ///< kind "mask_files": a dataset folder with segmasks/.
};

/// Whether `options` ask for the cross-view completion of the masks.
bool crossViewCompletion(const SegmentationOptions& options);

/// What the pipeline knows about a snapshot beyond its images, for segmenters with history.
struct SegmentationContext {
  /// The static background's predicted disparity in the reference view (pinhole geometry,
  /// CV_32FC1, NaN where unknown; StaticDepthMemory::predictAt); empty: nothing remembered.
  cv::Mat background_disparity;
  /// The same points' remembered grey level (0..255, CV_32FC1, NaN where unknown); empty
  /// unless the segmenter usesBackgroundGrey().
  cv::Mat background_grey;
  /// Rotation of the reference camera from the last segmented snapshot to this one (maps
  /// directions of the last camera frame into this one's).
  cv::Matx33d R_now_last = cv::Matx33d::eye();
  bool continuous = false;  ///< The last segmented snapshot was the one before, tracked.
};

/// Segments the K frames of a snapshot.
class Segmenter {
 public:
  virtual ~Segmenter() = default;
  /// Per frame: CV_32FC1 probability of "dynamic" in [0, 1], the frame's raw image geometry;
  /// empty for a frame that is not usable (missing).
  virtual std::vector<cv::Mat> dynamicProbability(const Snapshot& snapshot) = 0;
  /// The same with what the pipeline knows (SnapshotPipeline calls this one); segmenters without
  /// history ignore the context.
  virtual std::vector<cv::Mat> segment(const Snapshot& snapshot,
                                       const SegmentationContext& /*context*/) {
    return dynamicProbability(snapshot);
  }
  /// After the front-end, the static disparity it measured in the reference (pinhole geometry,
  /// CV_32FC1, <= 0 invalid) and the reference's static mask (CV_8UC1, 255 static). A segmenter
  /// with history returns the reference pixels it now takes for dynamic (CV_8UC1 255, same
  /// geometry: static there, but markedly nearer than the remembered background), which the
  /// static depth memory then leaves out; empty: none.
  virtual cv::Mat observeStaticDepth(const cv::Mat& /*disparity*/,
                                     const cv::Mat& /*static_reference*/) {
    return {};
  }
  /// Whether segment() reads SegmentationContext::background_grey (the pipeline predicts it only
  /// then: it costs a second z-buffer per remembered snapshot).
  virtual bool usesBackgroundGrey() const { return false; }
  /// For messages.
  virtual std::string name() const = 0;
  /// The last snapshot was segmented by a fall-back (the network alone, no map yet).
  virtual bool networkOnly() const { return false; }
};

/// CV_8UC1 255 where a probability map (CV_32FC1 in [0, 1], or CV_8UC1 scaled to 0..255 as
/// mask files are) reaches `threshold`.
cv::Mat dynamicMask(const cv::Mat& probability, double threshold);

/// The static mask S^k of one probability map: CV_8UC1, 255 where probability < threshold
/// after growing the dynamic regions by dilation_px; all static (255) for an empty map.
cv::Mat staticMask(const cv::Mat& probability, cv::Size size, const SegmentationOptions& options);

}  // namespace lfslam
