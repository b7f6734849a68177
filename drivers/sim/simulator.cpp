// SPDX-License-Identifier: GPL-3.0-or-later
#include "drivers/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/core/utility.hpp>

#include "drivers/sim/random.h"
#include "drivers/sim/simd.h"

namespace lfslam::sim {
namespace {

constexpr int kTile = StaticView::kMaxSpan;  // pixels per side of a culling tile: a row is a span
constexpr double kDeg = CV_PI / 180.0;

// Normalised image-plane bounds of a box (8 corners indexed by 3 bits, as Box::corners()) seen
// from a camera. The part behind the near plane z = kNear is clipped off: the projection of the
// clipped box is bounded by its corners in front and the points where its edges cross the plane.
struct Bounds {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;  // empty: overlaps nothing
  void add(const Eigen::Vector3d& c) {
    x0 = std::min(x0, c.x() / c.z());
    x1 = std::max(x1, c.x() / c.z());
    y0 = std::min(y0, c.y() / c.z());
    y1 = std::max(y1, c.y() / c.z());
  }
};

Bounds boundsOf(const std::array<Eigen::Vector3d, 8>& corners,
                const Eigen::Isometry3d& T_cam_world) {
  constexpr double kNear = 0.02;
  std::array<Eigen::Vector3d, 8> c;
  for (size_t i = 0; i < 8; ++i) c[i] = T_cam_world * corners[i];
  Bounds b;
  for (size_t i = 0; i < 8; ++i) {
    if (c[i].z() >= kNear) b.add(c[i]);
    for (size_t bit = 1; bit < 8; bit <<= 1) {
      const size_t j = i | bit;
      if (j == i) continue;  // each edge once: from the corner with the bit clear
      const double za = c[i].z(), zb = c[j].z();
      if ((za < kNear) != (zb < kNear)) b.add(c[i] + (kNear - za) / (zb - za) * (c[j] - c[i]));
    }
  }
  return b;
}

bool overlaps(const Bounds& b, const cv::Vec4d& tile) {
  return !(b.x1 < tile[0] || b.x0 > tile[1] || b.y1 < tile[2] || b.y0 > tile[3]);
}

// Corners of the axis-aligned box around a body part (a capsule or a sphere).
std::array<Eigen::Vector3d, 8> partBoxCorners(const BodyPart& part) {
  const Eigen::Vector3d lo = part.a.cwiseMin(part.b).array() - part.radius;
  const Eigen::Vector3d hi = part.a.cwiseMax(part.b).array() + part.radius;
  std::array<Eigen::Vector3d, 8> out;
  for (int i = 0; i < 8; ++i) {
    out[static_cast<size_t>(i)] = Eigen::Vector3d(
        (i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z());
  }
  return out;
}

}  // namespace

Simulator::Simulator(SimulatorOptions options)
    : options_((validate(options), std::move(options))),
      trajectory_(options_.path.waypoints, options_.path.closed),
      drive_(trajectory_, options_.path.speed, options_.path.shuttle,
             options_.path.turn_rate_deg * kDeg),
      scene_(options_.room, options_.seed, trajectory_.sample(0.25)) {
  const auto& a = options_.array;
  reference_ = a.reference >= 0 ? a.reference : (a.cameras - 1) / 2;
  if (options_.path.snapshots > 0) {
    snapshot_count_ = options_.path.snapshots;
  } else {
    snapshot_count_ = static_cast<int>(drive_.duration() * options_.path.rate_hz) + 1;
  }
  buildArray();
  buildPeople();
}

void Simulator::buildArray() {
  const auto& a = options_.array;
  Rng rng(hash64(options_.seed, 0xa77a));
  std::vector<CameraModel> models;
  std::vector<Eigen::Isometry3d> T_cam_cam0;
  for (int k = 0; k < a.cameras; ++k) {
    CameraModel m;
    m.label = "cam" + std::to_string(k);
    m.resolution = cv::Size(a.width, a.height);
    const double j = a.intrinsics_jitter;
    m.fx = a.fx * (1 + rng.uniform(-j, j));
    m.fy = a.fy * (1 + rng.uniform(-j, j));
    m.cx = (a.cx >= 0 ? a.cx : (a.width - 1) / 2.0) + a.width * rng.uniform(-j, j);
    m.cy = (a.cy >= 0 ? a.cy : (a.height - 1) / 2.0) + a.height * rng.uniform(-j, j);
    m.distortion_model = DistortionModel::kRadTan;
    m.distortion = cv::Vec4d(a.distortion[0], a.distortion[1], a.distortion[2], a.distortion[3]);
    m.rostopic = "/" + m.label + "/image_raw";
    for (int o = 0; o < a.cameras; ++o)
      if (o != k) m.overlaps.push_back(o);
    models.push_back(m);

    const double r = a.rotation_jitter_deg * kDeg, p = a.position_jitter;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = (Eigen::AngleAxisd(rng.uniform(-r, r), Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(rng.uniform(-r, r), Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(rng.uniform(-r, r), Eigen::Vector3d::UnitZ()))
                     .toRotationMatrix();
    T.translation() = Eigen::Vector3d((k - (a.cameras - 1) / 2.0) * a.baseline + rng.uniform(-p, p),
                                      rng.uniform(-p, p), rng.uniform(-p, p));
    T_rig_cam_.push_back(T);
    gain_.push_back(1 + rng.uniform(-a.exposure_spread, a.exposure_spread));
  }
  for (int k = 0; k < a.cameras; ++k) {
    T_cam_cam0.push_back(T_rig_cam_[static_cast<size_t>(k)].inverse() * T_rig_cam_[0]);
  }
  calibration_ = Calibration(models, T_cam_cam0);

  // Per-pixel rays and per-tile bounds of the rays, for culling.
  for (int k = 0; k < a.cameras; ++k) {
    cv::Mat rays;
    calibration_.camera(k).normalizedRayMap().convertTo(rays, CV_32FC2);
    const int tw = (a.width + kTile - 1) / kTile, th = (a.height + kTile - 1) / kTile;
    cv::Mat bounds(th, tw, CV_64FC4);
    for (int ty = 0; ty < th; ++ty) {
      for (int tx = 0; tx < tw; ++tx) {
        cv::Vec4d b(1e300, -1e300, 1e300, -1e300);
        for (int y = ty * kTile; y < std::min(a.height, (ty + 1) * kTile); ++y) {
          for (int x = tx * kTile; x < std::min(a.width, (tx + 1) * kTile); ++x) {
            const cv::Vec2d r = rays.at<cv::Vec2f>(y, x);
            b[0] = std::min(b[0], r[0]);
            b[1] = std::max(b[1], r[0]);
            b[2] = std::min(b[2], r[1]);
            b[3] = std::max(b[3], r[1]);
          }
        }
        bounds.at<cv::Vec4d>(ty, tx) = b;
      }
    }
    rays_.push_back(rays);
    tile_bounds_.push_back(bounds);
  }
}

void Simulator::buildPeople() {
  auto forward = [](const FloorPose& p) {
    return cv::Point2d(std::cos(p.heading), std::sin(p.heading));
  };
  auto right = [](const FloorPose& p) {
    return cv::Point2d(std::sin(p.heading), -std::cos(p.heading));
  };

  // On a shuttle the scripts placed relative to the robot repeat on every leg, so that each
  // leg has the preset's dynamics; the first leg's people are those of the open path.
  const double last_s = timeSeconds(snapshot_count_ - 1);
  const int legs = drive_.shuttle() ? static_cast<int>(last_s / drive_.legPeriod()) + 1 : 1;
  std::vector<PersonScript> all(options_.people);
  for (int leg = 1; leg < legs; ++leg) {
    for (PersonScript s : options_.people) {
      if (s.kind == "path") continue;  // world waypoints: once
      s.time += leg * drive_.legPeriod();
      all.push_back(s);
    }
  }

  Rng rng(hash64(options_.seed, 0x9e091e));
  for (size_t i = 0; i < all.size(); ++i) {
    const PersonScript& s = all[i];
    TimedPath path;
    auto add = [&](cv::Point2d p, double t) { path.points.emplace_back(p.x, p.y, t); };
    const FloorPose at = drive_.at(s.time);
    const double walk_out = 0.45 * s.distance + 1.0;  // far enough to be out of the view
    if (s.kind == "cross") {
      const cv::Point2d c = at.position + s.distance * forward(at);
      const cv::Point2d across = s.side * right(at);
      const double walk = walk_out / s.speed;
      add(c - walk_out * across, s.time - walk);
      add(c, s.time);
      if (s.pause > 0) add(c, s.time + s.pause);
      add(c + walk_out * across, s.time + s.pause + walk);
    } else if (s.kind == "stand") {
      const cv::Point2d p = at.position + s.distance * forward(at) + s.lateral * right(at);
      const cv::Point2d out = (s.lateral < 0 ? -1.0 : 1.0) * right(at) * walk_out;
      const double walk = walk_out / s.speed;
      if (s.time > 0) add(p + out, s.time - walk);
      add(p, s.time);
      add(p, s.time + s.duration);
      add(p + out, s.time + s.duration + walk);
    } else if (s.kind == "lead") {
      // Walks ahead of the robot along its path, stepping in from and out to the side.
      auto ahead = [&](double t) {
        const FloorPose r = drive_.at(t);
        return cv::Point2d(drive_.ahead(t, s.distance) + s.lateral * right(r));
      };
      const cv::Point2d side_step = (s.lateral < 0 ? -1.0 : 1.0) * right(at) * walk_out;
      const double walk = walk_out / s.speed;
      if (s.time > 0) add(ahead(s.time) + side_step, s.time - walk);
      for (double t = s.time; t < s.time + s.duration; t += 0.25) add(ahead(t), t);
      const double t1 = s.time + s.duration;
      add(ahead(t1), t1);
      add(ahead(t1) + side_step, t1 + walk);
    } else if (s.kind == "path") {
      for (const auto& w : s.waypoints) path.points.push_back(w);
    } else {
      // (the first leg holds every script: an unknown kind is reported with its own index)
      throw std::invalid_argument("people[" + std::to_string(i) + "].kind: unknown '" + s.kind +
                                  "'");
    }
    const double height = s.height * (1 + rng.uniform(-0.04, 0.04));
    people_.emplace_back(std::move(path), height, hash64(options_.seed, 0x9e, i));
  }
}

int64_t Simulator::timestampNs(int index) const {
  return options_.path.start_time_ns +
         static_cast<int64_t>(std::llround(index * 1e9 / options_.path.rate_hz));
}

double Simulator::timeSeconds(int index) const { return index / options_.path.rate_hz; }

Eigen::Isometry3d Simulator::cameraPose(int index, int camera) const {
  const double t = timeSeconds(index);
  const FloorPose floor = drive_.at(t);
  const double sway = options_.path.sway_deg * kDeg;
  const double pitch = sway * std::sin(2 * CV_PI * 0.37 * t + 0.4);
  const double roll = 0.6 * sway * std::sin(2 * CV_PI * 0.53 * t + 1.1);
  return rigPose(floor, options_.array.mount_height, pitch, roll) *
         T_rig_cam_[static_cast<size_t>(camera)];
}

std::vector<Body> Simulator::bodies(int index) const {
  std::vector<Body> out;
  const double t = timeSeconds(index);
  for (const Person& p : people_) {
    if (auto b = p.bodyAt(t)) out.push_back(std::move(*b));
  }
  return out;
}

ViewRender Simulator::renderWith(int index, int camera, const std::vector<Body>& bodies,
                                 bool colour, bool want_static_image) const {
  const CameraModel& model = calibration_.camera(camera);
  const int W = model.resolution.width, H = model.resolution.height;
  const Eigen::Isometry3d T_world_cam = cameraPose(index, camera);
  const Eigen::Isometry3d T_cam_world = T_world_cam.inverse();
  const Eigen::Matrix3d R = T_world_cam.linear();
  const Eigen::Vector3d origin = T_world_cam.translation();
  const StaticView view(scene_, T_world_cam, 0.5 * (model.fx + model.fy));
  const float gain = static_cast<float>(gain_[static_cast<size_t>(camera)]);
  const float sigma = static_cast<float>(options_.array.noise_sigma);
  const uint32_t noise_key = static_cast<uint32_t>(
      hash64(options_.seed, 0x401fe, static_cast<uint64_t>(index), static_cast<uint64_t>(camera)));

  std::vector<Bounds> box_bounds;
  for (const Box& b : scene_.boxes()) box_bounds.push_back(boundsOf(b.corners(), T_cam_world));
  // People are culled per part: a tile tests only the parts whose boxes it overlaps.
  std::vector<BodyView> body_views;
  std::vector<std::vector<Bounds>> part_bounds(bodies.size());
  for (size_t i = 0; i < bodies.size(); ++i) {
    body_views.emplace_back(bodies[i], origin);
    for (const BodyPart& part : bodies[i].parts)
      part_bounds[i].push_back(boundsOf(partBoxCorners(part), T_cam_world));
  }

  ViewRender out;
  out.depth.create(H, W, CV_32F);
  out.mask.create(H, W, CV_8U);
  out.static_depth.create(H, W, CV_32F);
  if (colour) out.image.create(H, W, CV_8UC3);
  if (want_static_image) out.static_image.create(H, W, CV_8UC3);

  const cv::Mat& rays = rays_[static_cast<size_t>(camera)];
  const cv::Mat& tiles = tile_bounds_[static_cast<size_t>(camera)];
  cv::parallel_for_(cv::Range(0, tiles.rows), [&](const cv::Range& range) {
    std::vector<int> boxes;
    std::vector<std::pair<size_t, uint32_t>> people;  // body, mask of its parts in the tile
    for (int ty = range.start; ty < range.end; ++ty) {
      for (int tx = 0; tx < tiles.cols; ++tx) {
        const cv::Vec4d tb = tiles.at<cv::Vec4d>(ty, tx);
        boxes.clear();
        people.clear();
        for (size_t i = 0; i < box_bounds.size(); ++i)
          if (overlaps(box_bounds[i], tb)) boxes.push_back(static_cast<int>(i));
        for (size_t i = 0; i < part_bounds.size(); ++i) {
          uint32_t parts = 0;
          for (size_t j = 0; j < part_bounds[i].size(); ++j)
            if (overlaps(part_bounds[i][j], tb)) parts |= 1u << j;
          if (parts != 0) people.emplace_back(i, parts);
        }
        for (int y = ty * kTile; y < std::min(H, (ty + 1) * kTile); ++y) {
          const auto* ray = rays.ptr<cv::Vec2f>(y);
          float* depth = out.depth.ptr<float>(y);
          float* sdepth = out.static_depth.ptr<float>(y);
          uchar* mask = out.mask.ptr<uchar>(y);
          auto* img = colour ? out.image.ptr<cv::Vec3b>(y) : nullptr;
          auto* simg = want_static_image ? out.static_image.ptr<cv::Vec3b>(y) : nullptr;
          const int x0 = tx * kTile, x1 = std::min(W, (tx + 1) * kTile);
          // Rays are scaled to z = 1 in the camera, so the ray parameter is the z-depth.
          StaticHit hits[kTile];
          view.trace(ray + x0, x1 - x0, boxes.data(), static_cast<int>(boxes.size()), hits);
          // One stream per span (a span is rendered by one thread); 4 counters per pixel keep
          // the streams of a view distinct (W * H < 2^30).
          NoiseStream noise(noise_key + 4 * static_cast<uint32_t>(y * W + x0));
          for (int x = x0; x < x1; ++x) {
            const StaticHit& hit = hits[x - x0];
            float t = hit.t;
            cv::Vec3f c = hit.colour;
            bool person = false;
            if (!people.empty()) {
              const Eigen::Vector3d r(ray[x][0], ray[x][1], 1.0);
              const Eigen::Vector3d d = R * r;
              const double dsq = r.squaredNorm();
              for (const auto& [body, parts] : people) {
                double tp;
                cv::Vec3f cp;
                if (body_views[body].trace(d, dsq, parts, tp, cp) && tp < t) {
                  t = static_cast<float>(tp);
                  c = cp;
                  person = true;
                }
              }
            }
            depth[x] = t;
            sdepth[x] = hit.t;
            mask[x] = person ? 255 : 0;
            if (simg)
              storeBgr(gain * Float4{hit.colour[0], hit.colour[1], hit.colour[2], 0}, simg[x]);
            if (img) {
              Float4 v = gain * Float4{c[0], c[1], c[2], 0};
              if (sigma > 0) v += sigma * noise.next();
              storeBgr(v, img[x]);
            }
          }
        }
      }
    }
  });
  return out;
}

ViewRender Simulator::renderView(int index, int camera, bool with_people, bool colour) const {
  if (camera < 0 || camera >= calibration_.size())
    throw std::out_of_range("camera " + std::to_string(camera) + " is not in the array");
  return renderWith(index, camera, with_people ? bodies(index) : std::vector<Body>{}, colour,
                    colour);
}

GroundTruthSnapshot Simulator::render(int index) const {
  if (index < 0 || index >= snapshot_count_)
    throw std::out_of_range("snapshot " + std::to_string(index) + " is outside [0, " +
                            std::to_string(snapshot_count_) + ")");
  const std::vector<Body> people = bodies(index);
  GroundTruthSnapshot gt;
  gt.reference = reference_;
  gt.snapshot.seq = static_cast<uint64_t>(index);
  gt.snapshot.trigger_time_ns = timestampNs(index);
  for (int k = 0; k < calibration_.size(); ++k) {
    ViewRender v = renderWith(index, k, people, true, k == reference_);
    Frame f;
    f.camera = k;
    f.frame_id = static_cast<uint64_t>(index) + 1;
    f.camera_time_ns = gt.snapshot.trigger_time_ns;
    f.host_time_ns = gt.snapshot.trigger_time_ns;
    f.image = v.image;
    gt.snapshot.frames.push_back(f);
    gt.depth.push_back(v.depth);
    gt.masks.push_back(v.mask);
    if (k == reference_) {
      gt.background = v.static_image;
      gt.background_depth = v.static_depth;
      gt.coverage = cv::countNonZero(v.mask) / static_cast<double>(v.mask.total());
    }
  }
  gt.T_world_ref = cameraPose(index, reference_);
  return gt;
}

double Simulator::coverage(int index) const {
  const ViewRender v = renderWith(index, reference_, bodies(index), false, false);
  return cv::countNonZero(v.mask) / static_cast<double>(v.mask.total());
}

}  // namespace lfslam::sim
