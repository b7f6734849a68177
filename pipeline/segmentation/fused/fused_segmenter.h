// SPDX-License-Identifier: GPL-3.0-or-later
// The fused person segmenter: the network where it finds people, the light field's own geometry
// and the remembered background's appearance where the static background is remembered, and the
// people of the last snapshots carried into this one. A robot has no simulator to ask where the
// people are, and the person network misses them exactly where the see-through matters most (a
// torso filling the view, head out of it); the geometry does not care what the obstacle looks like,
// only that it stands in front of the background the array saw before.
//
// Geometric cue (reference view, at 1/`scale` resolution): the static depth memory predicts the
// background's disparity d_bg of every reference pixel at this snapshot's predicted pose. At d_bg
// every other view k is sampled where that background point lands (ArrayGeometry::warp). When
// two other views agree with each other there (they see the remembered surface) and the
// reference agrees with none of them, the reference sees something in front of the background:
// a dynamic candidate; so is a pixel where three or more views all disagree with the reference
// (the middle of a person close to the array, whom every view sees, each another part). Where
// the reference agrees with two views and has texture along the baseline, the background is
// measured again: those pixels are verified static. The views' gains are matched to the
// reference on the compared pixels, so a camera with another exposure is no person.
//
// Appearance cue: the memory also predicts the remembered background's grey. The reference
// (both blurred, the remembered one shifted by phase correlation, then the best integer shift
// around that, its gain matched on the verified static pixels) differs from it: something in
// front (a uniform shirt, which every view sees alike); looks like it: the background is seen
// again.
//
// Measured in front (observeStaticDepth, after the front-end): static reference pixels whose
// measured disparity is well above the remembered one are someone every cue missed; they are
// returned (the pipeline neither tracks nor remembers them) and count as evidence for the carry.
//
// Temporal cue: every pixel's age since a cue last found a person there, moved with the camera's
// rotation since then (the infinite homography K R K^-1); the pixels found in the last
// `carry_snapshots` snapshots but not in this one are carried, except where the background is
// seen again. So a person seen before stays found for a while when the cues lose them (the head
// out of view, the background behind not yet remembered), and is dropped once that background is
// measured again; nothing is carried for ever.
//
// Fusion (reference view): network | geometric | appearance | carried, closed (the gaps between
// the found parts of one person), then the seen-again pixels removed except the network's own,
// small regions dropped, holes inside a person filled unless verified static. The other views
// keep the network's masks; the front-end's cross-view completion (on for this segmenter)
// carries the reference's people into them. Without a remembered background (the first
// snapshots, after the memory forgot a lost tracking) the result is the network alone, and the
// report says so.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/depth/array_geometry.h"
#include "pipeline/segmentation/segmenter.h"

namespace lfslam {

/// One snapshot's cues, in reference pixels at the working resolution.
struct FusedSegmenterReport {
  bool network_only = true;    ///< No remembered background: the network's masks alone.
  int network_px = 0;          ///< Reference pixels the network marks dynamic (after the
                               ///< region veto: those the fusion keeps).
  int geometric_px = 0;        ///< Pixels the geometric cue marks dynamic.
  int appearance_px = 0;       ///< Pixels the appearance cue marks dynamic.
  int carried_px = 0;          ///< Pixels of the last snapshot's people kept.
  int in_front_px = 0;         ///< Static pixels measured in front of the remembered background.
  int verified_static_px = 0;  ///< Pixels where the reference sees the remembered background.
  int fused_px = 0;            ///< Pixels of the fused mask.
  int working_pixels = 0;      ///< Pixels of the working resolution (for fractions).
  cv::Mat network, geometric, appearance, in_front, carried, verified_static,
      fused;  ///< CV_8UC1 255, working res.
};

class FusedSegmenter : public Segmenter {
 public:
  /// `network`: the per-view cue (the person network; tests may give another backend), not null.
  /// Throws std::invalid_argument for options out of range.
  FusedSegmenter(const ArrayGeometry& geometry, FusedSegmenterOptions options, double threshold,
                 std::unique_ptr<Segmenter> network);
  ~FusedSegmenter() override;

  /// Without context: the network alone (lfslam-refocus --segment).
  std::vector<cv::Mat> dynamicProbability(const Snapshot& snapshot) override;
  std::vector<cv::Mat> segment(const Snapshot& snapshot,
                               const SegmentationContext& context) override;
  /// The static pixels of the reference whose measured disparity is more than front_ratio
  /// times the remembered one (plus a pixel): someone the cues missed. They are evidence of
  /// this snapshot for the carry, and returned so that the memory does not remember them.
  cv::Mat observeStaticDepth(const cv::Mat& disparity, const cv::Mat& static_reference) override;
  bool usesBackgroundGrey() const override { return options_.appearance; }
  std::string name() const override { return "fused (" + network_->name() + ")"; }
  bool networkOnly() const override { return report_.network_only; }

  const FusedSegmenterReport& lastReport() const { return report_; }

 private:
  /// The geometric cue on the views (grey, pinhole, working resolution, CV_32FC1; empty when
  /// missing): sets report_.geometric and report_.verified_static.
  void geometricCue(const std::vector<cv::Mat>& gray, const cv::Mat& background_disparity);
  /// The appearance cue on the reference (grey, working resolution): sets report_.appearance
  /// where it differs from the remembered background's grey and is not verified static, and
  /// adds to `seen_again` where it looks as that background did.
  void appearanceCue(const cv::Mat& g_ref, const cv::Mat& background_grey, cv::Mat& seen_again);
  /// The temporal cue: the pixels with evidence in the last carry_snapshots snapshots (moved by
  /// the camera's rotation) that have none now and where the background is not `seen_again`
  /// (verified static, or looking as remembered); updates age_.
  cv::Mat carriedMask(const SegmentationContext& context, const cv::Mat& evidence,
                      const cv::Mat& seen_again);
  cv::Mat toRawReference(const cv::Mat& fused_working) const;

  ArrayGeometry geometry_;
  FusedSegmenterOptions options_;
  double threshold_;
  std::unique_ptr<Segmenter> network_;
  int scale_;
  cv::Size working_size_;
  std::vector<cv::Mat> undistort_x_, undistort_y_;  // per view, full res (empty: pinhole)
  cv::Mat raw_to_pinhole_x_, raw_to_pinhole_y_;     // reference raw pixel -> working pixel
  cv::Mat age_;         // snapshots since each working pixel had evidence (255: never, or too long)
  cv::Mat background_;  // the last segment()'s remembered disparity (empty: none)
  cv::Mat checkable_;   // the last geometric cue's pixels that could be verified static
  FusedSegmenterReport report_;
};

}  // namespace lfslam
