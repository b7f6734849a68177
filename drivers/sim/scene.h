// SPDX-License-Identifier: GPL-3.0-or-later
// The static scene: a textured room with furniture, traced one ray at a time.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "drivers/sim/sim_options.h"
#include "drivers/sim/texture.h"

namespace lfslam::sim {

/// A box standing on the floor, rotated about the vertical axis.
struct Box {
  Eigen::Vector3d centre;             ///< World position of its centre, m.
  Eigen::Vector3d half;               ///< Half extents along its own axes, m.
  double yaw = 0;                     ///< Rotation about world z, rad.
  Eigen::Matrix3d R_world_box;        ///< From yaw.
  std::array<int, 6> face_texture{};  ///< Texture of faces -x, +x, -y, +y, -z, +z.
  /// The 8 corners in world coordinates.
  std::array<Eigen::Vector3d, 8> corners() const;
};

/// Where a ray meets the static scene.
struct StaticHit {
  float t = 0;       ///< Ray parameter: the hit is origin + t * direction (the z-depth).
  cv::Vec3f colour;  ///< Lit albedo (BGR, 0..255), before the sensor.
};

class StaticScene;

/// The static scene seen from one camera pose: the per-view constants of every ray test, in
/// single precision, so that the per-pixel work is a few multiply-adds per surface.
class StaticView {
 public:
  /// Most rays one trace() call takes: a row of a culling tile.
  static constexpr int kMaxSpan = 16;

  StaticView(const StaticScene& scene, const Eigen::Isometry3d& T_world_cam, double focal);
  /// Traces `count` (at most kMaxSpan) camera rays (x, y, 1), given by their normalised
  /// coordinates, into `hits`. Only the boxes listed in `boxes` (indices, `box_count` of them)
  /// are tested: the caller culls the rest.
  void trace(const cv::Vec2f* rays, int count, const int* boxes, int box_count,
             StaticHit* hits) const;

 private:
  // Plain arrays, not Eigen products: at -O2 GCC leaves Eigen's 3x3 products out of line,
  // which costs more than the arithmetic in this per-pixel code. The ray tests run over a span
  // of rays per surface, four rays per vector operation.
  struct BoxFrame {
    float R_box_cam[3][3];  // camera-frame directions into the box frame
    float lo[3], hi[3];     // box faces relative to the camera centre, in the box frame
  };
  const StaticScene& scene_;
  float R_world_cam_[3][3];
  float to_far_[3], to_near_[3];  // room bounds minus the camera centre, per axis
  float inv_focal_;
  std::vector<BoxFrame> boxes_;
};

class StaticScene {
 public:
  /// Builds the room, places furniture away from `keep_clear` (points on the robot's path),
  /// and bakes the lighting into the textures.
  StaticScene(const RoomOptions& options, uint64_t seed,
              const std::vector<cv::Point2d>& keep_clear);

  const std::vector<Box>& boxes() const { return boxes_; }
  const RoomOptions& options() const { return options_; }

 private:
  friend class StaticView;
  /// Bilinear lookup at face coordinates (s, t) in metres, at the mip level of a pixel
  /// footprint of `footprint_m` metres.
  cv::Vec3f sample(int texture, float s, float t, float footprint_m) const;
  void addTexture(TextureStyle style, double len_s, double len_t, uint64_t seed,
                  const Eigen::Vector3d& origin, const Eigen::Vector3d& axis_s,
                  const Eigen::Vector3d& axis_t, const Eigen::Vector3d& normal);

  // Each texture's levels as raw pointers and float bounds: the per-ray lookup then reads one
  // flat record instead of going through std::vector and cv::Mat headers.
  struct MipLevel {
    const uint8_t* data;
    size_t step;
    float max_u, max_v;  // largest in-bounds texel coordinates
    float inv_s, inv_t;  // texels per metre
  };
  struct Mip {
    float texel;
    int last;  // index of the coarsest level
    std::array<MipLevel, 8> levels;
  };

  RoomOptions options_;
  std::vector<Texture> textures_;
  std::vector<Mip> mips_;
  std::vector<Box> boxes_;
  std::vector<Eigen::Vector3d> lights_;
  std::vector<cv::Mat> user_images_;
  int room_face_texture_[6] = {};  // -x, +x, -y, +y, floor, ceiling
};

}  // namespace lfslam::sim
