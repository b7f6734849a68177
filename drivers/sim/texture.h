// SPDX-License-Identifier: GPL-3.0-or-later
// Textures of the static scene: seeded procedural images rich in corners at many scales (so that
// ORB and ELAS-style matching find features at any viewing distance), or image files.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace lfslam::sim {

/// What a surface looks like; picks palette and pattern of the procedural texture.
enum class TextureStyle { kWall, kFloor, kCeiling, kFurniture };

/// A texture with its mip pyramid.
struct Texture {
  std::vector<cv::Mat> levels;             ///< CV_8UC3 BGR; levels[0] is the full resolution.
  double texel = 0.004;                    ///< Metres per texel of levels[0].
  std::vector<cv::Vec2f> level_inv_texel;  ///< Texels per metre along s and t of each level.
};

/// A procedural albedo image of `size` texels of `texel` metres each. Deterministic in `seed`.
cv::Mat proceduralTexture(cv::Size size, double texel, TextureStyle style, uint64_t seed);

/// Builds the mip pyramid of the BGR image `base` (each level half the previous, area-averaged).
Texture makeTexture(cv::Mat base, double texel);

}  // namespace lfslam::sim
