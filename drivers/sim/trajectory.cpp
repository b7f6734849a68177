// SPDX-License-Identifier: GPL-3.0-or-later
#include "drivers/sim/trajectory.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace lfslam::sim {
namespace {

// Centripetal Catmull-Rom between p1 and p2 (no cusps or self-intersections within a segment).
cv::Point2d catmullRom(const cv::Point2d& p0, const cv::Point2d& p1, const cv::Point2d& p2,
                       const cv::Point2d& p3, double u) {
  auto knot = [](double t, const cv::Point2d& a, const cv::Point2d& b) {
    return t + std::sqrt(std::max(1e-9, cv::norm(b - a)));
  };
  const double t0 = 0, t1 = knot(t0, p0, p1), t2 = knot(t1, p1, p2), t3 = knot(t2, p2, p3);
  const double t = t1 + u * (t2 - t1);
  const cv::Point2d a1 = (t1 - t) / (t1 - t0) * p0 + (t - t0) / (t1 - t0) * p1;
  const cv::Point2d a2 = (t2 - t) / (t2 - t1) * p1 + (t - t1) / (t2 - t1) * p2;
  const cv::Point2d a3 = (t3 - t) / (t3 - t2) * p2 + (t - t2) / (t3 - t2) * p3;
  const cv::Point2d b1 = (t2 - t) / (t2 - t0) * a1 + (t - t0) / (t2 - t0) * a2;
  const cv::Point2d b2 = (t3 - t) / (t3 - t1) * a2 + (t - t1) / (t3 - t1) * a3;
  return (t2 - t) / (t2 - t1) * b1 + (t - t1) / (t2 - t1) * b2;
}

}  // namespace

Trajectory::Trajectory(const std::vector<cv::Point2d>& wp, bool closed) : closed_(closed) {
  if (wp.size() < 2) throw std::invalid_argument("path.waypoints: need at least 2 points");
  const int n = static_cast<int>(wp.size());
  auto point = [&](int i) {
    if (closed) return wp[static_cast<size_t>(((i % n) + n) % n)];
    // Open ends: mirror the neighbour so the spline starts and ends on the waypoints.
    if (i < 0) return 2 * wp[0] - wp[1];
    if (i >= n) return 2 * wp[static_cast<size_t>(n - 1)] - wp[static_cast<size_t>(n - 2)];
    return wp[static_cast<size_t>(i)];
  };
  const int segments = closed ? n : n - 1;
  constexpr int kSteps = 400;
  dense_.push_back(wp[0]);
  for (int s = 0; s < segments; ++s) {
    for (int k = 1; k <= kSteps; ++k) {
      dense_.push_back(catmullRom(point(s - 1), point(s), point(s + 1), point(s + 2),
                                  static_cast<double>(k) / kSteps));
    }
  }
  cumulative_.resize(dense_.size(), 0.0);
  for (size_t i = 1; i < dense_.size(); ++i)
    cumulative_[i] = cumulative_[i - 1] + cv::norm(dense_[i] - dense_[i - 1]);
  if (length() < 1e-6) throw std::invalid_argument("path.waypoints: the path has no length");
}

FloorPose Trajectory::at(double s) const {
  const double L = length();
  s = closed_ ? std::fmod(std::fmod(s, L) + L, L) : std::clamp(s, 0.0, L);
  const size_t i = std::min<size_t>(
      dense_.size() - 2,
      static_cast<size_t>(std::upper_bound(cumulative_.begin(), cumulative_.end(), s) -
                          cumulative_.begin()) -
          1);
  const double seg = cumulative_[i + 1] - cumulative_[i];
  const double f = seg > 0 ? (s - cumulative_[i]) / seg : 0.0;
  FloorPose pose;
  pose.position = dense_[i] + f * (dense_[i + 1] - dense_[i]);
  // Heading from a central difference over ~5 cm keeps it smooth across dense samples.
  const size_t lo = i >= 2 ? i - 2 : 0, hi = std::min(dense_.size() - 1, i + 3);
  const cv::Point2d d = dense_[hi] - dense_[lo];
  pose.heading = std::atan2(d.y, d.x);
  return pose;
}

std::vector<cv::Point2d> Trajectory::sample(double step) const {
  std::vector<cv::Point2d> out;
  for (double s = 0; s <= length(); s += step) out.push_back(at(s).position);
  return out;
}

Drive::Drive(Trajectory path, double speed, bool shuttle, double turn_rate)
    : path_(std::move(path)),
      speed_(speed),
      leg_s_(path_.length() / speed),
      turn_s_(shuttle ? CV_PI / turn_rate : 0),
      shuttle_(shuttle) {
  if (shuttle && path_.closed()) throw std::invalid_argument("path.shuttle: needs an open path");
}

Drive::Phase Drive::phaseAt(double t, double& into) const {
  double p = std::fmod(std::max(0.0, t), 2 * legPeriod());
  for (Phase phase : {Phase::kThere, Phase::kTurnAtEnd, Phase::kBack}) {
    const double span = phase == Phase::kTurnAtEnd ? turn_s_ : leg_s_;
    if (p < span) {
      into = p;
      return phase;
    }
    p -= span;
  }
  into = p;
  return Phase::kTurnAtStart;
}

FloorPose Drive::at(double t) const {
  if (!shuttle_) return path_.at(speed_ * std::max(0.0, t));
  double into = 0;
  const double L = path_.length();
  FloorPose pose;
  switch (phaseAt(t, into)) {
    case Phase::kThere:
      return path_.at(speed_ * into);
    case Phase::kTurnAtEnd:
      pose = path_.at(L);
      pose.heading += CV_PI * into / turn_s_;
      return pose;
    case Phase::kBack:
      pose = path_.at(L - speed_ * into);
      pose.heading += CV_PI;
      return pose;
    case Phase::kTurnAtStart:
      pose = path_.at(0);
      pose.heading += CV_PI * (1 + into / turn_s_);
      return pose;
  }
  return pose;
}

cv::Point2d Drive::ahead(double t, double distance) const {
  if (!shuttle_) return path_.at(speed_ * std::max(0.0, t) + distance).position;
  double into = 0;
  const double L = path_.length();
  switch (phaseAt(t, into)) {
    case Phase::kThere:
      return path_.at(speed_ * into + distance).position;
    case Phase::kTurnAtEnd:
      return path_.at(L - distance).position;
    case Phase::kBack:
      return path_.at(L - speed_ * into - distance).position;
    case Phase::kTurnAtStart:
      break;
  }
  return path_.at(distance).position;
}

Eigen::Isometry3d rigPose(const FloorPose& pose, double height, double pitch, double roll) {
  const double c = std::cos(pose.heading), s = std::sin(pose.heading);
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(s, -c, 0);  // right
  R.col(1) = Eigen::Vector3d(0, 0, -1);  // down
  R.col(2) = Eigen::Vector3d(c, s, 0);   // forward
  R = R * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
      Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ());
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, height);
  return T;
}

}  // namespace lfslam::sim
