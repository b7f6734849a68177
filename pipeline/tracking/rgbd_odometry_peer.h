// SPDX-License-Identifier: GPL-3.0-or-later
// An outside peer for the tracker: OpenCV contrib's dense RGB-D odometry (cv::rgbd::RgbdOdometry,
// Steinbruecker et al. 2011), frame to frame, the poses chained. No map, no keyframes, no
// relocalisation: it shows what the light-field inputs give a tracker that is not ours.
#pragma once

#include <limits>
#include <memory>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace lfslam {

struct RgbdOdometryPeerOptions {
  double min_depth_m = 0.2;        ///< Pixels nearer than this are not used (the tracker's).
  double max_depth_m = 12.0;       ///< ... nor farther than this.
  double max_depth_diff_m = 0.07;  ///< Correspondences further apart in depth are dropped.
  double max_points_part = 0.07;   ///< Share of the pixels sampled (OpenCV's default).
};

/// What one snapshot gave.
struct RgbdOdometryPeerResult {
  bool lost = false;  ///< compute() failed: the pose is the last one, and the motion is lost.
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();  ///< Camera to world.
  double ms = 0;                                                     ///< Time taken, ms.
};

class RgbdOdometryPeer {
 public:
  /// `camera_matrix`: the pinhole camera of the (undistorted) images.
  explicit RgbdOdometryPeer(const cv::Matx33d& camera_matrix,
                            const RgbdOdometryPeerOptions& options = {});
  ~RgbdOdometryPeer();

  /// One snapshot: 8-bit image (gray or BGR) and CV_32FC1 z-depth in m (0 or NaN: unknown);
  /// `mask` (optional, CV_8UC1): pixels to use. The first call is the world (identity). A failed
  /// compute() keeps the last pose and starts again from this snapshot: a loss.
  RgbdOdometryPeerResult track(const cv::Mat& image, const cv::Mat& depth,
                               const cv::Mat& mask = {});

  int losses() const;  ///< Snapshots whose compute() failed.

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lfslam
