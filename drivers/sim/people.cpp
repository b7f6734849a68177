// SPDX-License-Identifier: GPL-3.0-or-later
#include "drivers/sim/people.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "drivers/sim/random.h"

namespace lfslam::sim {
namespace {

// A fixed light from above and in front for the people's shading (they are not in the baked
// lighting of the room).
const Eigen::Vector3d kLightDir = Eigen::Vector3d(0.3, 0.4, 0.87).normalized();

cv::Vec3f colourFrom(Rng& rng, double lo, double hi) {
  return cv::Vec3f(static_cast<float>(rng.uniform(lo, hi)), static_cast<float>(rng.uniform(lo, hi)),
                   static_cast<float>(rng.uniform(lo, hi)));
}

}  // namespace

Person::Person(TimedPath path, double height, uint64_t seed)
    : path_(std::move(path)), height_(height) {
  walked_.resize(path_.points.size(), 0.0);
  for (size_t i = 1; i < path_.points.size(); ++i) {
    const auto& p = path_.points[i - 1];
    const auto& q = path_.points[i];
    walked_[i] = walked_[i - 1] + std::hypot(q.x - p.x, q.y - p.y);
  }
  Rng rng(seed);
  shirt_ = colourFrom(rng, 30, 230);
  trousers_ = colourFrom(rng, 20, 120);
  const float tone = static_cast<float>(rng.uniform(0.35, 1.0));
  skin_ = cv::Vec3f(120, 150, 200) * tone + cv::Vec3f(20, 30, 40);
  hair_ = colourFrom(rng, 10, 80);
}

std::optional<Body> Person::bodyAt(double t) const {
  const auto& pts = path_.points;
  if (pts.empty() || t < pts.front().z || t > pts.back().z) return std::nullopt;
  size_t i = 0;
  while (i + 2 < pts.size() && pts[i + 1].z < t) ++i;
  const auto& p = pts[i];
  const auto& q = pts[std::min(i + 1, pts.size() - 1)];
  const double span = q.z - p.z;
  const double f = span > 1e-9 ? std::clamp((t - p.z) / span, 0.0, 1.0) : 0.0;
  const Eigen::Vector3d foot(p.x + f * (q.x - p.x), p.y + f * (q.y - p.y), 0);
  const double walked =
      walked_[i] + f * (walked_[std::min(i + 1, walked_.size() - 1)] - walked_[i]);

  // Heading: along the current segment, or the last one that moved when standing.
  Eigen::Vector2d heading(1, 0);
  for (size_t j = std::min(i + 1, pts.size() - 1); j > 0; --j) {
    const Eigen::Vector2d d(pts[j].x - pts[j - 1].x, pts[j].y - pts[j - 1].y);
    if (d.norm() > 1e-6) {
      heading = d.normalized();
      break;
    }
  }
  const bool moving = std::hypot(q.x - p.x, q.y - p.y) > 1e-6 && span > 1e-9;
  const Eigen::Vector3d fwd(heading.x(), heading.y(), 0), left(-heading.y(), heading.x(), 0),
      up(0, 0, 1);

  // Gait: one stride (two steps) per 1.4 m; legs and arms swing in opposite phase.
  const double h = height_;
  const double phase = walked * 2 * CV_PI / 1.4;
  const double swing = moving ? 0.35 * std::sin(phase) : 0.0;
  Body body;
  body.centre = foot;
  body.height = h;
  body.radius = 0.42 * h / 1.75;
  const Eigen::Vector3d hip = foot + up * (0.52 * h), shoulder = foot + up * (0.80 * h);
  body.parts.push_back(
      {foot + up * (0.93 * h), foot + up * (0.93 * h), 0.065 * h, skin_, hair_, 2});
  body.parts.push_back(
      {hip + up * (0.03 * h), shoulder - up * (0.02 * h), 0.095 * h, shirt_, shirt_ * 0.6f, 1});
  for (int s = -1; s <= 1; s += 2) {
    const double a = s * swing;
    const Eigen::Vector3d leg_top = hip + left * (s * 0.055 * h);
    const Eigen::Vector3d leg_dir = -up * std::cos(a) + fwd * std::sin(a);
    body.parts.push_back(
        {leg_top, leg_top + leg_dir * (0.47 * h), 0.048 * h, trousers_, trousers_, 0});
    const Eigen::Vector3d arm_top = shoulder + left * (s * 0.125 * h);
    const Eigen::Vector3d arm_dir = -up * std::cos(-a) + fwd * std::sin(-a) + left * (s * 0.08);
    body.parts.push_back(
        {arm_top, arm_top + arm_dir.normalized() * (0.36 * h), 0.032 * h, shirt_, shirt_, 0});
  }
  return body;
}

BodyView::BodyView(const Body& body, const Eigen::Vector3d& origin) : body_(body), origin_(origin) {
  if (body.parts.size() > kMaxParts)
    throw std::invalid_argument("BodyView: a body has more than 32 parts");
  for (const BodyPart& part : body.parts) {
    PartView v;
    v.ba = part.b - part.a;
    v.oa = origin - part.a;
    v.ob = origin - part.b;
    v.r2 = part.radius * part.radius;
    v.baba = v.ba.dot(v.ba);
    v.baoa = v.ba.dot(v.oa);
    const double oaoa = v.oa.dot(v.oa);
    v.axis_c = v.baba * oaoa - v.baoa * v.baoa - v.r2 * v.baba;
    v.sphere_c_a = oaoa - v.r2;
    v.sphere_c_b = v.ob.dot(v.ob) - v.r2;
    parts_.push_back(v);
  }
}

bool BodyView::trace(const Eigen::Vector3d& d, double dd, uint32_t parts, double& t_out,
                     cv::Vec3f& colour) const {
  double t_best = std::numeric_limits<double>::infinity();
  int best = -1;
  for (; parts != 0; parts &= parts - 1) {
    const int i = std::countr_zero(parts);
    const PartView& v = parts_[static_cast<size_t>(i)];
    double t = -1;
    if (v.baba > 1e-12) {
      // Capsule: the infinite cylinder first, then the end spheres.
      const double bard = v.ba.dot(d), rdoa = d.dot(v.oa);
      const double qa = v.baba * dd - bard * bard, qb = v.baba * rdoa - v.baoa * bard;
      const double h = qb * qb - qa * v.axis_c;
      if (h >= 0 && qa > 1e-18) {
        const double tc = (-qb - std::sqrt(h)) / qa;
        const double y = v.baoa + tc * bard;
        if (y > 0 && y < v.baba) {
          t = tc;
        } else {
          const bool at_a = y <= 0;
          const double sb = d.dot(at_a ? v.oa : v.ob);
          const double sh = sb * sb - dd * (at_a ? v.sphere_c_a : v.sphere_c_b);
          if (sh > 0) t = (-sb - std::sqrt(sh)) / dd;
        }
      }
    } else {
      const double sb = d.dot(v.oa), sh = sb * sb - dd * v.sphere_c_a;
      if (sh > 0) t = (-sb - std::sqrt(sh)) / dd;
    }
    if (t > 1e-9 && t < t_best) {
      t_best = t;
      best = i;
    }
  }
  if (best < 0) return false;
  const BodyPart& part = body_.parts[static_cast<size_t>(best)];
  const Eigen::Vector3d p = origin_ + t_best * d;
  // Normal: from the closest point of the part's axis.
  const Eigen::Vector3d ba = part.b - part.a;
  const double baba = ba.dot(ba);
  const double k = baba > 1e-12 ? std::clamp((p - part.a).dot(ba) / baba, 0.0, 1.0) : 0.0;
  const Eigen::Vector3d n = (p - (part.a + k * ba)) / part.radius;
  float shade = static_cast<float>(0.45 + 0.55 * std::max(0.0, n.dot(kLightDir)));
  cv::Vec3f c = part.colour;
  if (part.pattern == 1 && static_cast<int>(std::floor(p.z() / 0.035)) % 2 == 0) c = part.accent;
  if (part.pattern == 2 && n.z() > 0.3) c = part.accent;
  t_out = t_best;
  colour = c * shade;
  return true;
}

}  // namespace lfslam::sim
