// SPDX-License-Identifier: GPL-3.0-or-later
// The DNN person segmenter: the network on every whole frame for people near the array, and on
// square crops around HOG people detections for people at a distance, merged by maximum.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/segmentation/dnn/dnn_options.h"
#include "pipeline/segmentation/dnn/person_network.h"
#include "pipeline/segmentation/segmenter.h"

namespace lfslam {

/// Per-call figures of the last snapshot, for benchmarks and health.
struct DnnSegmenterStats {
  int network_inputs = 0;  ///< Full frames plus crops sent through the network.
  int detections = 0;      ///< People boxes the detector found over all views.
  double detector_ms = 0;  ///< Wall time of detection (all views, in parallel).
  double network_ms = 0;   ///< Wall time of pre-processing, network and merging.
};

class DnnSegmenter : public Segmenter {
 public:
  /// Loads and checks the model (SegmentationError naming the file when it is unusable);
  /// std::invalid_argument for options out of range.
  explicit DnnSegmenter(const DnnSegmenterOptions& options);

  std::vector<cv::Mat> dynamicProbability(const Snapshot& snapshot) override;
  /// "dnn (model path)": the log says which model a run used.
  std::string name() const override { return "dnn (" + modelPath() + ")"; }

  /// The same for plain images (8-bit BGR or mono; empty = missing): lfslam-refocus and tests.
  std::vector<cv::Mat> probabilities(const std::vector<cv::Mat>& images);

  /// People boxes of one image, px of that image, strongest first (empty without a detector).
  std::vector<cv::Rect> detectPeople(const cv::Mat& image) const;

  const DnnSegmenterStats& lastStats() const { return stats_; }
  const std::string& modelPath() const { return network_.path(); }

 private:
  DnnSegmenterOptions options_;
  PersonNetwork network_;
  DnnSegmenterStats stats_;
};

}  // namespace lfslam
