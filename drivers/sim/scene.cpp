// SPDX-License-Identifier: GPL-3.0-or-later
#include "drivers/sim/scene.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <stdexcept>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/sim/random.h"
#include "drivers/sim/simd.h"

namespace lfslam::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct FurnitureKind {
  double w_lo, w_hi, d_lo, d_hi, h_lo, h_hi;  // size ranges, m
  bool against_wall;
};

// Cabinet, shelf, table, crate, pillar.
constexpr std::array<FurnitureKind, 5> kKinds{{{0.5, 1.2, 0.4, 0.6, 0.8, 2.0, true},
                                               {0.8, 1.6, 0.3, 0.4, 1.5, 2.2, true},
                                               {0.8, 1.6, 0.6, 1.0, 0.72, 0.78, false},
                                               {0.3, 0.7, 0.3, 0.7, 0.3, 0.8, false},
                                               {0.3, 0.5, 0.3, 0.5, -1, -1, false}}};

// Separating-axis test of two boxes' floor footprints.
bool footprintsOverlap(const Box& a, const Box& b, double gap) {
  auto axes = [](const Box& x) {
    return std::array<Eigen::Vector2d, 2>{Eigen::Vector2d(std::cos(x.yaw), std::sin(x.yaw)),
                                          Eigen::Vector2d(-std::sin(x.yaw), std::cos(x.yaw))};
  };
  const auto aa = axes(a), ba = axes(b);
  const Eigen::Vector2d d = (b.centre - a.centre).head<2>();
  for (const auto& axis : {aa[0], aa[1], ba[0], ba[1]}) {
    const double ra =
        a.half.x() * std::abs(aa[0].dot(axis)) + a.half.y() * std::abs(aa[1].dot(axis));
    const double rb =
        b.half.x() * std::abs(ba[0].dot(axis)) + b.half.y() * std::abs(ba[1].dot(axis));
    if (std::abs(d.dot(axis)) > ra + rb + gap) return false;
  }
  return true;
}

std::vector<cv::Mat> loadImages(const std::string& dir) {
  std::vector<cv::Mat> images;
  if (dir.empty()) return images;
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".PNG" || ext == ".JPG")
      files.push_back(e.path());
  }
  if (ec)
    throw std::invalid_argument("room.texture_dir: cannot read folder " + dir + ": " +
                                ec.message());
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    cv::Mat img = cv::imread(f.string(), cv::IMREAD_COLOR);
    if (img.empty())
      throw std::invalid_argument("room.texture_dir: cannot decode image " + f.string());
    images.push_back(img);
  }
  if (images.empty())
    throw std::invalid_argument("room.texture_dir: no PNG or JPEG images in " + dir);
  return images;
}

}  // namespace

std::array<Eigen::Vector3d, 8> Box::corners() const {
  std::array<Eigen::Vector3d, 8> out;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d s((i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 1 : -1);
    out[static_cast<size_t>(i)] = centre + R_world_box * s.cwiseProduct(half);
  }
  return out;
}

StaticScene::StaticScene(const RoomOptions& options, uint64_t seed,
                         const std::vector<cv::Point2d>& keep_clear)
    : options_(options), user_images_(loadImages(options.texture_dir)) {
  const double W = options.width, D = options.depth, H = options.height;
  Rng rng(hash64(seed, 0x5ce7e));

  // Lights in a 3 x 2 grid under the ceiling, a little jittered.
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 2; ++j)
      lights_.emplace_back(W * (i + 0.5) / 3 + rng.uniform(-0.5, 0.5),
                           D * (j + 0.5) / 2 + rng.uniform(-0.5, 0.5), H - 0.15);

  // Furniture, by rejection sampling: inside the room, off the robot's path, not overlapping.
  for (int n = 0; n < options.furniture; ++n) {
    for (int attempt = 0; attempt < 200; ++attempt) {
      const FurnitureKind& k = kKinds[static_cast<size_t>(rng.integer(0, 4))];
      Box b;
      const double w = rng.uniform(k.w_lo, k.w_hi), d = rng.uniform(k.d_lo, k.d_hi);
      const double h = k.h_lo < 0 ? H : rng.uniform(k.h_lo, k.h_hi);
      b.half = Eigen::Vector3d(w / 2, d / 2, h / 2);
      if (k.against_wall) {
        const int wall = rng.integer(0, 3);
        const double along = rng.uniform(0, 1);
        const double off = d / 2 + 0.02;
        switch (wall) {
          case 0:
            b.centre = {along * W, off, 0};
            b.yaw = 0;
            break;
          case 1:
            b.centre = {along * W, D - off, 0};
            b.yaw = CV_PI;
            break;
          case 2:
            b.centre = {off, along * D, 0};
            b.yaw = -CV_PI / 2;
            break;
          default:
            b.centre = {W - off, along * D, 0};
            b.yaw = CV_PI / 2;
            break;
        }
      } else {
        b.centre = {rng.uniform(0, W), rng.uniform(0, D), 0};
        b.yaw = rng.uniform(0, CV_PI);
      }
      b.centre.z() = h / 2;
      b.R_world_box = Eigen::AngleAxisd(b.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      bool ok = true;
      for (const auto& c : b.corners()) {
        if (c.x() < 0.01 || c.x() > W - 0.01 || c.y() < 0.01 || c.y() > D - 0.01) ok = false;
      }
      const double radius = std::hypot(b.half.x(), b.half.y());
      for (const auto& p : keep_clear) {
        if (std::hypot(p.x - b.centre.x(), p.y - b.centre.y()) < radius + 1.0) ok = false;
      }
      for (const Box& other : boxes_) ok = ok && !footprintsOverlap(b, other, 0.05);
      if (!ok) continue;
      boxes_.push_back(b);
      break;
    }
  }

  // Textures: room faces, then box faces. Normals point to the side that is seen.
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(),
                        Z = Eigen::Vector3d::UnitZ();
  uint64_t tex_seed = hash64(seed, 0x7e87);
  auto next_seed = [&] { return tex_seed = mix64(tex_seed); };
  // Face coordinates (s, t) are the two axes other than the face's own, in axis order.
  room_face_texture_[0] = static_cast<int>(textures_.size());
  addTexture(TextureStyle::kWall, D, H, next_seed(), {0, 0, 0}, Y, Z, X);
  room_face_texture_[1] = static_cast<int>(textures_.size());
  addTexture(TextureStyle::kWall, D, H, next_seed(), {W, 0, 0}, Y, Z, -X);
  room_face_texture_[2] = static_cast<int>(textures_.size());
  addTexture(TextureStyle::kWall, W, H, next_seed(), {0, 0, 0}, X, Z, Y);
  room_face_texture_[3] = static_cast<int>(textures_.size());
  addTexture(TextureStyle::kWall, W, H, next_seed(), {0, D, 0}, X, Z, -Y);
  room_face_texture_[4] = static_cast<int>(textures_.size());
  addTexture(TextureStyle::kFloor, W, D, next_seed(), {0, 0, 0}, X, Y, Z);
  room_face_texture_[5] = static_cast<int>(textures_.size());
  addTexture(TextureStyle::kCeiling, W, D, next_seed(), {0, 0, H}, X, Y, -Z);
  for (Box& b : boxes_) {
    for (int f = 0; f < 6; ++f) {
      const int axis = f / 2;
      const double sign = (f & 1) ? 1.0 : -1.0;
      const int sa = axis == 0 ? 1 : 0, ta = axis == 2 ? 1 : 2;
      Eigen::Vector3d local_origin = -b.half;
      local_origin[axis] = sign * b.half[axis];
      const Eigen::Vector3d origin = b.centre + b.R_world_box * local_origin;
      const Eigen::Vector3d axis_s = b.R_world_box.col(sa), axis_t = b.R_world_box.col(ta);
      const Eigen::Vector3d normal = sign * b.R_world_box.col(axis);
      b.face_texture[static_cast<size_t>(f)] = static_cast<int>(textures_.size());
      addTexture(TextureStyle::kFurniture, 2 * b.half[sa], 2 * b.half[ta], next_seed(), origin,
                 axis_s, axis_t, normal);
    }
  }
  for (const Texture& tex : textures_) {
    Mip m{};
    m.texel = static_cast<float>(tex.texel);
    m.last = static_cast<int>(std::min(tex.levels.size(), m.levels.size())) - 1;
    for (int l = 0; l <= m.last; ++l) {
      const cv::Mat& img = tex.levels[static_cast<size_t>(l)];
      const cv::Vec2f& ts = tex.level_inv_texel[static_cast<size_t>(l)];
      m.levels[static_cast<size_t>(l)] = {img.ptr<uint8_t>(),
                                          img.step[0],
                                          static_cast<float>(img.cols) - 1.001f,
                                          static_cast<float>(img.rows) - 1.001f,
                                          ts[0],
                                          ts[1]};
    }
    mips_.push_back(m);
  }
}

void StaticScene::addTexture(TextureStyle style, double len_s, double len_t, uint64_t seed,
                             const Eigen::Vector3d& origin, const Eigen::Vector3d& axis_s,
                             const Eigen::Vector3d& axis_t, const Eigen::Vector3d& normal) {
  const double texel = options_.texel;
  const cv::Size size(std::max(2, static_cast<int>(std::ceil(len_s / texel))),
                      std::max(2, static_cast<int>(std::ceil(len_t / texel))));
  cv::Mat albedo;
  if (user_images_.empty()) {
    albedo = proceduralTexture(size, texel, style, seed);
  } else {
    cv::resize(user_images_[textures_.size() % user_images_.size()], albedo, size, 0, 0,
               cv::INTER_LINEAR);
  }
  // Bake Lambertian lighting from the point lights on a coarse grid: it varies slowly, and a
  // baked, view-independent shading keeps every view photometrically consistent.
  const double cell = 0.05;
  const int gw = static_cast<int>(std::ceil(len_s / cell)) + 2;
  const int gh = static_cast<int>(std::ceil(len_t / cell)) + 2;
  cv::Mat shade(gh, gw, CV_32F);
  for (int j = 0; j < gh; ++j) {
    for (int i = 0; i < gw; ++i) {
      const Eigen::Vector3d p = origin + axis_s * (i * cell) + axis_t * (j * cell);
      double light = 0;
      for (const auto& l : lights_) {
        const Eigen::Vector3d v = l - p;
        const double r = v.norm();
        light += std::max(0.0, normal.dot(v) / r) / (1.0 + (r / 3.5) * (r / 3.5));
      }
      shade.at<float>(j, i) = static_cast<float>(options_.ambient + (1 - options_.ambient) *
                                                                        std::min(1.3, 0.9 * light));
    }
  }
  cv::Mat shade_full;
  cv::resize(shade, shade_full,
             cv::Size(static_cast<int>(gw * cell / texel), static_cast<int>(gh * cell / texel)), 0,
             0, cv::INTER_LINEAR);
  shade_full = shade_full(cv::Rect(0, 0, size.width, size.height));
  cv::Mat lit(size, CV_8UC3);
  for (int y = 0; y < size.height; ++y) {
    const auto* a = albedo.ptr<cv::Vec3b>(y);
    const float* s = shade_full.ptr<float>(y);
    auto* o = lit.ptr<cv::Vec3b>(y);
    for (int x = 0; x < size.width; ++x)
      for (int c = 0; c < 3; ++c) o[x][c] = cv::saturate_cast<uchar>(a[x][c] * s[x]);
  }
  textures_.push_back(makeTexture(lit, texel));
}

inline cv::Vec3f StaticScene::sample(int texture, float s, float t, float footprint_m) const {
  const Mip& mip = mips_[static_cast<size_t>(texture)];
  int level = 0;
  const float ratio = footprint_m / mip.texel;
  if (ratio >= 2.0f) {
    // ilogb(ratio) from the exponent bits: ratio is positive and normal here, and the libm call
    // costs more than the rest of the lookup.
    const int exponent = static_cast<int>(std::bit_cast<uint32_t>(ratio) >> 23) - 127;
    level = std::min(mip.last, exponent);
  }
  const MipLevel& lv = mip.levels[static_cast<size_t>(level)];
  const float u = std::clamp(s * lv.inv_s - 0.5f, 0.0f, lv.max_u);
  const float v = std::clamp(t * lv.inv_t - 0.5f, 0.0f, lv.max_v);
  const int x0 = static_cast<int>(u), y0 = static_cast<int>(v);
  const float fx = u - static_cast<float>(x0), fy = v - static_cast<float>(y0);
  // Four BGRA texels; the alpha byte pads each texel to 4 bytes for aligned loads.
  const uint8_t* r0 = lv.data + static_cast<size_t>(y0) * lv.step + 4 * static_cast<size_t>(x0);
  const uint8_t* r1 = r0 + lv.step;
  const float w00 = (1 - fx) * (1 - fy), w01 = fx * (1 - fy), w10 = (1 - fx) * fy, w11 = fx * fy;
  // All four channels at once, alpha included, in a 4-float vector (the compiler alone blends
  // two channels in a vector and one apart).
  const Float4 bgra = w00 * bytesToFloat4(r0) + w01 * bytesToFloat4(r0 + 4) +
                      w10 * bytesToFloat4(r1) + w11 * bytesToFloat4(r1 + 4);
  return cv::Vec3f(bgra[0], bgra[1], bgra[2]);
}

StaticView::StaticView(const StaticScene& scene, const Eigen::Isometry3d& T_world_cam, double focal)
    : scene_(scene), inv_focal_(static_cast<float>(1.0 / focal)) {
  const RoomOptions& o = scene.options_;
  const Eigen::Vector3d c = T_world_cam.translation();
  const Eigen::Vector3d far(o.width, o.depth, o.height);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R_world_cam_[i][j] = static_cast<float>(T_world_cam.linear()(i, j));
    to_far_[i] = static_cast<float>(far[i] - c[i]);
    to_near_[i] = static_cast<float>(-c[i]);
  }
  for (const Box& b : scene.boxes_) {
    BoxFrame f;
    const Eigen::Matrix3d R = b.R_world_box.transpose() * T_world_cam.linear();
    const Eigen::Vector3d origin = b.R_world_box.transpose() * (c - b.centre);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) f.R_box_cam[i][j] = static_cast<float>(R(i, j));
      f.lo[i] = static_cast<float>(-b.half[i] - origin[i]);
      f.hi[i] = static_cast<float>(b.half[i] - origin[i]);
    }
    boxes_.push_back(f);
  }
}

void StaticView::trace(const cv::Vec2f* rays, int count, const int* boxes, int box_count,
                       StaticHit* hits) const {
  constexpr float kInfF = std::numeric_limits<float>::infinity();
  constexpr int G = kMaxSpan / 4;  // groups of four rays
  // The ray tests run on four rays at a time, in vector extensions rather than relying on the
  // auto-vectoriser: it leaves their selects scalar unless allowed to ignore FP traps. Lanes
  // past `count` trace the optical axis and are dropped.
  Float4 x[G], y[G], d[3][G], t_best[G], hit_dir[3][G];
  Int4 axis[G], box_hit[G];
  for (int g = 0; g < G; ++g) {
    for (int k = 0; k < 4; ++k) {
      const int l = 4 * g + k;
      x[g][k] = l < count ? rays[l][0] : 0.0f;
      y[g][k] = l < count ? rays[l][1] : 0.0f;
    }
  }
  // The room: the camera is inside, so the ray leaves through the nearest of three faces.
  for (int g = 0; g < G; ++g) {
    Float4 t = splat(kInfF);
    Int4 a = splat(0);
    for (int i = 0; i < 3; ++i) {
      const Float4 di = R_world_cam_[i][0] * x[g] + R_world_cam_[i][1] * y[g] + R_world_cam_[i][2];
      d[i][g] = di;
      const Float4 ti =
          di != 0.0f ? (di > 0.0f ? splat(to_far_[i]) : splat(to_near_[i])) / di : splat(kInfF);
      a = ti < t ? splat(i) : a;
      t = ti < t ? ti : t;
    }
    t_best[g] = t;
    axis[g] = a;
    box_hit[g] = splat(-1);
    for (int i = 0; i < 3; ++i) hit_dir[i][g] = splat(0.0f);
  }
  for (int n = 0; n < box_count; ++n) {
    const BoxFrame& b = boxes_[static_cast<size_t>(boxes[n])];
    for (int g = 0; g < G; ++g) {
      Float4 ld[3];
      for (int i = 0; i < 3; ++i)
        ld[i] = b.R_box_cam[i][0] * x[g] + b.R_box_cam[i][1] * y[g] + b.R_box_cam[i][2];
      // Slabs: the ray is inside the box between the last entry and the first exit.
      Float4 t_near = splat(-kInfF), t_far = splat(kInfF);
      Int4 near_axis = splat(0);
      for (int i = 0; i < 3; ++i) {
        const Float4 inv = 1.0f / ld[i];
        const Float4 t1 = b.lo[i] * inv, t2 = b.hi[i] * inv;
        const Int4 swapped = t1 > t2;
        const Float4 enter = swapped ? t2 : t1, leave = swapped ? t1 : t2;
        near_axis = enter > t_near ? splat(i) : near_axis;
        t_near = enter > t_near ? enter : t_near;
        t_far = leave < t_far ? leave : t_far;
      }
      const Int4 nearer = (t_near <= t_far) & (t_near > 1e-6f) & (t_near < t_best[g]);
      t_best[g] = nearer ? t_near : t_best[g];
      box_hit[g] = nearer ? splat(boxes[n]) : box_hit[g];
      axis[g] = nearer ? near_axis : axis[g];
      for (int i = 0; i < 3; ++i) hit_dir[i][g] = nearer ? ld[i] : hit_dir[i][g];
    }
  }

  // Shading: one texture lookup per ray.
  for (int l = 0; l < count; ++l) {
    const int g = l / 4, k = l % 4;
    const float t = t_best[g][k];
    const int ax = axis[g][k], sa = ax == 0 ? 1 : 0, ta = ax == 2 ? 1 : 2;
    const float d_sq = x[g][k] * x[g][k] + y[g][k] * y[g][k] + 1.0f;
    const float d_norm_third = std::sqrt(d_sq) * (1.0f / 3);
    StaticHit& hit = hits[l];
    hit.t = t;
    const int box_index = box_hit[g][k];
    if (box_index < 0) {
      // Face coordinates are world coordinates of the hit (the room's corner is the origin).
      const float d_axis = d[ax][g][k];
      const float footprint = t * d_sq * inv_focal_ / std::max(std::abs(d_axis), d_norm_third);
      hit.colour =
          scene_.sample(scene_.room_face_texture_[2 * ax + (d_axis > 0 ? 1 : 0)],
                        t * d[sa][g][k] - to_near_[sa], t * d[ta][g][k] - to_near_[ta], footprint);
    } else {
      const Box& box = scene_.boxes_[static_cast<size_t>(box_index)];
      const BoxFrame& b = boxes_[static_cast<size_t>(box_index)];
      // The ray enters through the face whose normal opposes it; face coordinates start at the
      // box's -half corner.
      const float dir_axis = hit_dir[ax][g][k];
      const int face = 2 * ax + (dir_axis < 0 ? 1 : 0);
      const float footprint = t * d_sq * inv_focal_ / std::max(std::abs(dir_axis), d_norm_third);
      hit.colour = scene_.sample(box.face_texture[static_cast<size_t>(face)],
                                 t * hit_dir[sa][g][k] - b.lo[sa], t * hit_dir[ta][g][k] - b.lo[ta],
                                 footprint);
    }
  }
}

}  // namespace lfslam::sim
