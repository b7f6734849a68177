// SPDX-License-Identifier: GPL-3.0-or-later
// The simulator's reference camera as the trackers' tests see it: its views undistorted to the
// pinhole camera matrix, with their true depth and pose.
#pragma once

#include <string>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "drivers/sim/simulator.h"

namespace lfslam {

class SimulatedReferenceView {
 public:
  explicit SimulatedReferenceView(const std::string& preset)
      : simulator_(sim::presetOptions(preset)), ref_(simulator_.referenceCamera()) {
    const CameraModel& model = simulator_.calibration().camera(ref_);
    K_ = model.cameraMatrix();
    model.undistortMaps(K_, model.resolution, map_x_, map_y_);
  }

  struct View {
    cv::Mat image, depth;              ///< Undistorted 8-bit image; z-depth, m.
    Eigen::Isometry3d T_world_camera;  ///< The true pose.
  };
  /// Snapshot `index` without people.
  View view(int index) const {
    const sim::ViewRender r = simulator_.renderView(index, ref_, false, true);
    View v;
    cv::remap(r.image, v.image, map_x_, map_y_, cv::INTER_LINEAR);
    cv::remap(r.depth, v.depth, map_x_, map_y_, cv::INTER_NEAREST);
    v.T_world_camera = simulator_.cameraPose(index, ref_);
    return v;
  }
  /// The pinhole camera of the undistorted views.
  const cv::Matx33d& cameraMatrix() const { return K_; }

 private:
  sim::Simulator simulator_;
  int ref_;
  cv::Matx33d K_;
  cv::Mat map_x_, map_y_;
};

}  // namespace lfslam
