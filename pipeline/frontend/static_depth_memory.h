// SPDX-License-Identifier: GPL-3.0-or-later
// The static background's depth remembered across snapshots. Behind a person that only one other
// view sees, a snapshot has no data term and takes a plane of the prior, which is wrong where the
// plane bridges a crease (wall and floor) behind them; a second earlier, the person stood
// elsewhere and the reference saw that background itself. The memory keeps the measured static
// depth of a few earlier snapshots (keyframes) with their poses and predicts the disparity of a
// new reference pose from them; the front-end gives it to the pixels that one other view sees
// (FrontEndInput::remembered_disparity).
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "pipeline/depth/array_geometry.h"

namespace lfslam {

struct FrontEndInput;
struct FrontEndOutput;

struct StaticDepthMemoryOptions {
  bool enabled = true;               ///< Off: remember() keeps nothing, predict() gives nothing.
  double keyframe_interval_s = 0.5;  ///< A snapshot becomes a keyframe this long after the last.
  int keyframes = 4;                 ///< Keyframes kept (the newest): 2 s of history by default.
  double forget_lost_s = 1.0;        ///< Tracking lost this long: the keyframes are forgotten.
};

/// Not thread-safe: one instance beside each front-end.
class StaticDepthMemory {
 public:
  /// Throws std::invalid_argument for a keyframe count < 1 or a negative interval.
  StaticDepthMemory(const ArrayGeometry& geometry, StaticDepthMemoryOptions options);

  /// Takes `out` as a keyframe when keyframe_interval_s has passed since the last one (or there
  /// is none): its measured pixels (FrontEndOutput::measured; without it, those with a valid
  /// disparity that are static in the reference or have >= 2 rays), every second one in u and
  /// v, as 3D points of the reference camera at `T_world_ref` (camera to world), each with its
  /// grey level: the reference's own where it is static there, else the see-through image's
  /// (what the other views saw behind a person). Returns whether
  /// it became one. A time before the newest keyframe's restarts the memory (a replay that
  /// jumped back).
  /// `exclude` (CV_8UC1 of the reference, optional): pixels not to remember (what the
  /// segmenter found in front of the background after the front-end ran).
  bool remember(const FrontEndOutput& out, const Eigen::Isometry3d& T_world_ref, double time_s,
                const cv::Mat& exclude = {});

  /// The keyframes' points seen from a reference camera at `T_world_ref`: CV_32FC1 disparity of
  /// the reference's pinhole geometry, NaN where none lands. A point covers the 2x2 pixels
  /// around its projection, the nearest point wins within a keyframe and the newest keyframe
  /// wins over older ones. Empty when there is nothing remembered. With `grey`, also the
  /// remembered background's grey level (0..255) of the same points: CV_32FC1, NaN where none
  /// lands or the keyframe had no image. With `image` (needs `grey`), the same points' pixels in
  /// the type of the remembered images (CV_8UC3 or CV_8UC1), valid where `grey` is finite: what
  /// the front-end fills the pixels no view sees with.
  cv::Mat predict(const Eigen::Isometry3d& T_world_ref, cv::Mat* grey = nullptr,
                  cv::Mat* image = nullptr) const;

  /// What a caller with a tracker does after tracking a snapshot: records its pose for
  /// predictAt(), then remember() it. A lost snapshot (its pose is the motion model's) is not
  /// remembered and nothing is predicted until two snapshots are tracked again; once the tracking
  /// has been lost for forget_lost_s the keyframes are forgotten. A tracker that relocalizes
  /// within a few snapshots finds the same map, and the segmenter gets back the background it
  /// needs most when people cover the view.
  void update(const FrontEndOutput& out, const Eigen::Isometry3d& T_world_ref, double time_s,
              bool lost, const cv::Mat& exclude = {});
  /// ... and before the next one's front-end: predict() at the pose the last two update()s
  /// extrapolate to `time_s` (constant velocity). Empty when nothing is remembered or the last
  /// two update()s were not both tracked (no velocity yet).
  cv::Mat predictAt(double time_s) const;

  /// predict() at `T_world_ref` into what the front-end takes (`input.images` already set):
  /// remembered_disparity and, where the remembered images have the views' pixel type,
  /// remembered_image with remembered_known (where the grey is finite). `grey` as predict()'s.
  void predictInput(const Eigen::Isometry3d& T_world_ref, FrontEndInput& input,
                    cv::Mat* grey = nullptr) const;
  /// predictInput() at the pose predictAt(time_s) predicts at; false (input untouched) where it
  /// predicts nothing.
  bool predictInputAt(double time_s, FrontEndInput& input) const;

  /// The pose predictAt(time_s) predicts at, and the last update()'s pose; false where
  /// predictAt() gives nothing.
  bool predictedMotion(double time_s, Eigen::Isometry3d* T_world_last,
                       Eigen::Isometry3d* T_world_predicted) const;

  /// Forgets everything (tracking lost: the poses no longer relate the keyframes).
  void clear() { keyframes_.clear(); }
  size_t keyframeCount() const { return keyframes_.size(); }

 private:
  struct Keyframe {
    Eigen::Isometry3d T_world_ref;
    double time_s = 0;
    std::vector<Eigen::Vector3f> points;  ///< In the keyframe's reference camera frame, m.
    std::vector<uint8_t> grey;            ///< Per point (empty: the output had no image).
    std::vector<cv::Vec3b> colour;        ///< Per point beside grey (mono: grey three times).
  };
  /// One keyframe's points seen from `T_world_ref`: the nearest's depth `z` (CV_32FC1, m; inf
  /// where none lands) and index `point` (CV_32SC1, -1 where none) on every pixel it covers.
  void project(const Keyframe& k, const Eigen::Isometry3d& T_world_ref, cv::Mat& z,
               cv::Mat& point) const;

  ArrayGeometry geometry_;
  StaticDepthMemoryOptions options_;
  std::deque<Keyframe> keyframes_;  ///< Oldest first.
  int image_type_ = CV_8UC1;        ///< The type of the last remembered image.
  /// The poses and times of the last two update()s (time < 0: none yet).
  Eigen::Isometry3d last_pose_ = Eigen::Isometry3d::Identity(), previous_pose_ = last_pose_;
  double last_time_s_ = -1, previous_time_s_ = -1;
  int tracked_in_a_row_ = 0;  ///< update()s since the last lost one (or the start).
  double lost_since_s_ = -1;  ///< Time of the first of the current run of lost updates (< 0: none).
};

/// The pose at `t_now` if the camera keeps the motion from `T_prev` (at t_prev) to `T_last` (at
/// t_last), rotation and translation scaled in T_last's frame; T_last when t_last <= t_prev.
Eigen::Isometry3d extrapolatePose(const Eigen::Isometry3d& T_prev, double t_prev,
                                  const Eigen::Isometry3d& T_last, double t_last, double t_now);

}  // namespace lfslam
