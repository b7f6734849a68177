// SPDX-License-Identifier: GPL-3.0-or-later
// People: volumetric walkers (a sphere and capsules) that follow timed paths, stop, enter and
// leave the view.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace lfslam::sim {

/// A timed path on the floor: where a person is at each time; present from the first to the
/// last point's time.
struct TimedPath {
  std::vector<cv::Point3d> points;  ///< (x, y, t): world position, m, and time, s; t ascending.
};

/// One body part at one instant, in world coordinates.
struct BodyPart {
  Eigen::Vector3d a, b;  ///< Segment end points (a == b: a sphere), m.
  double radius = 0;     ///< m.
  cv::Vec3f colour;      ///< Base colour (BGR 0..255).
  cv::Vec3f accent;      ///< Second colour: of the stripes, or of the hair.
  int pattern = 0;       ///< 0 plain, 1 horizontal stripes, 2 hair on top.
};

/// A person's body at one instant.
struct Body {
  std::vector<BodyPart> parts;
  Eigen::Vector3d centre;  ///< Foot point (floor) of the body, m.
  double radius = 0;       ///< Horizontal radius bounding every part, m.
  double height = 0;       ///< Top of the head, m.
};

/// A person: body proportions, clothes, and a path.
class Person {
 public:
  Person(TimedPath path, double height, uint64_t seed);
  /// The body at time t (s), or nothing when the person is not in the room then.
  std::optional<Body> bodyAt(double t) const;
  const TimedPath& path() const { return path_; }

 private:
  TimedPath path_;
  std::vector<double> walked_;  // distance walked at each path point, m
  double height_;
  cv::Vec3f shirt_, trousers_, skin_, hair_;
};

/// A body seen from one camera centre: the parts of its ray tests that depend on the centre
/// only, computed once per view, so that a pixel costs a few dot products per part. The body
/// must outlive the view.
class BodyView {
 public:
  /// Most parts a body may have (bits of a part mask).
  static constexpr size_t kMaxParts = 32;

  BodyView(const Body& body, const Eigen::Vector3d& origin);
  /// Nearest intersection of the ray origin + t * direction with the parts whose bits are set
  /// in `parts` (bit i: body.parts[i]; the caller culls the rest), with its shaded colour. `t`
  /// is in units of the (not necessarily unit) direction; returns false when the ray misses.
  bool trace(const Eigen::Vector3d& direction, double direction_sq, uint32_t parts, double& t,
             cv::Vec3f& colour) const;

 private:
  struct PartView {
    Eigen::Vector3d ba, oa, ob;     // axis b - a; origin - a; origin - b
    double r2, baba, baoa;          // radius^2, ba.ba, ba.oa
    double axis_c;                  // constant term of the infinite cylinder's quadratic
    double sphere_c_a, sphere_c_b;  // constant terms of the end spheres' quadratics
  };
  const Body& body_;
  Eigen::Vector3d origin_;
  std::vector<PartView> parts_;
};

}  // namespace lfslam::sim
