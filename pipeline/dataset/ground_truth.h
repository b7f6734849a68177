// SPDX-License-Identifier: GPL-3.0-or-later
// A snapshot with its ground truth, as the simulator makes it and a dataset folder stores it.
#pragma once

#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "pipeline/core/snapshot.h"

namespace lfslam {

struct GroundTruthSnapshot {
  Snapshot snapshot;           ///< The K images with ids and time stamps.
  int reference = 0;           ///< Index of the reference camera.
  std::vector<cv::Mat> depth;  ///< Per view: z-depth of every pixel, m, CV_32FC1 (people included).
  std::vector<cv::Mat>
      masks;           ///< Per view: 255 where a person is nearer than the static scene, CV_8UC1.
  cv::Mat background;  ///< Reference view without people (no sensor noise), CV_8UC3.
  cv::Mat background_depth;  ///< z-depth of the static scene in the reference view, m, CV_32FC1.
  Eigen::Isometry3d T_world_ref = Eigen::Isometry3d::Identity();  ///< Reference camera to world.
  double coverage = 0;  ///< Fraction of the reference view covered by people.
};

}  // namespace lfslam
