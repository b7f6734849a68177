// SPDX-License-Identifier: GPL-3.0-or-later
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

/// The robot's motion over time: along a Trajectory at constant speed. An open path ends where
/// the robot stops or, as a shuttle, is driven there and back again and again, the robot turning
/// on the spot (to its left) at each end.
class Drive {
 public:
  /// `turn_rate`: rad/s on the spot (shuttle only).
  Drive(Trajectory path, double speed, bool shuttle, double turn_rate);
  /// The robot's pose at time t, s (before 0: the start).
  FloorPose at(double t) const;
  /// The point `distance` m further along the route than the robot at time t, within the
  /// current leg (the one about to start while the robot turns).
  cv::Point2d ahead(double t, double distance) const;
  /// One leg (the path driven once) and, on a shuttle, the turn after it, s.
  double legPeriod() const { return leg_s_ + turn_s_; }
  /// The whole drive: the path once (a lap when closed), or there and back on a shuttle, s.
  double duration() const { return shuttle_ ? 2 * legPeriod() : leg_s_; }
  bool shuttle() const { return shuttle_; }

 private:
  // Where in the cycle there, turn, back, turn a shuttle is at time t.
  enum class Phase { kThere, kTurnAtEnd, kBack, kTurnAtStart };
  Phase phaseAt(double t, double& into) const;

  Trajectory path_;
  double speed_, leg_s_, turn_s_;
  bool shuttle_;
};

/// The rig's pose in the world: x right, y down, z forward (camera convention), at `height`
/// above the floor, with pitch and roll sway. Maps rig coordinates to world coordinates.
Eigen::Isometry3d rigPose(const FloorPose& pose, double height, double pitch, double roll);

}  // namespace lfslam::sim
