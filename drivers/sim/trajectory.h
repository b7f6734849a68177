// The robot's path: a centripetal Catmull-Rom spline through waypoints, driven at constant speed.
#pragma once

#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace lfslam::sim {

/// A pose of the rig on the floor.
struct FloorPose {
  cv::Point2d position;  ///< World x, y, m.
  double heading = 0;    ///< Direction of travel, rad from world +x towards +y.
};

class Trajectory {
 public:
  /// Needs at least two waypoints; a closed path returns to the first one.
  Trajectory(const std::vector<cv::Point2d>& waypoints, bool closed);
  /// Path length, m.
  double length() const { return cumulative_.back(); }
  /// Pose at arc length s (clamped to the path; wraps for a closed path).
  FloorPose at(double s) const;
  /// Points every `step` metres along the path.
  std::vector<cv::Point2d> sample(double step) const;
  bool closed() const { return closed_; }

 private:
  std::vector<cv::Point2d> dense_;  // the spline, sampled finely
  std::vector<double> cumulative_;  // arc length at each dense point
  bool closed_;
};

/// The rig's pose in the world: x right, y down, z forward (camera convention), at `height`
/// above the floor, with pitch and roll sway. Maps rig coordinates to world coordinates.
Eigen::Isometry3d rigPose(const FloorPose& pose, double height, double pitch, double roll);

}  // namespace lfslam::sim
