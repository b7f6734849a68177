// SPDX-License-Identifier: GPL-3.0-or-later
#include "drivers/sim/texture.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "drivers/sim/random.h"

namespace lfslam::sim {
namespace {

struct Palette {
  std::array<cv::Vec3d, 4> base;  // candidate base colours (BGR, 0..255)
  double shape_contrast;          // how far shape colours stray from the base
  double shapes_per_m2;           // density of medium shapes
};

Palette paletteFor(TextureStyle style) {
  switch (style) {
    case TextureStyle::kWall:
      return {{{{200, 210, 215}, {170, 195, 210}, {205, 200, 180}, {180, 185, 200}}}, 110, 30};
    case TextureStyle::kFloor:
      return {{{{90, 120, 150}, {120, 120, 125}, {70, 95, 130}, {140, 140, 135}}}, 70, 40};
    case TextureStyle::kCeiling:
      return {{{{225, 225, 225}, {215, 220, 225}, {230, 225, 215}, {210, 210, 210}}}, 60, 12};
    case TextureStyle::kFurniture:
      return {{{{60, 90, 140}, {150, 110, 70}, {90, 140, 90}, {110, 110, 180}}}, 120, 60};
  }
  return paletteFor(TextureStyle::kWall);
}

cv::Scalar randomColour(Rng& rng, const cv::Vec3d& base, double contrast) {
  // Either a shade of the base colour or a saturated accent, so that edges have both
  // luminance and colour contrast.
  if (rng.uniform() < 0.25) {
    return cv::Scalar(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255));
  }
  const double shade = rng.uniform(-contrast, contrast);
  return cv::Scalar(std::clamp(base[0] + shade + rng.uniform(-20, 20), 0.0, 255.0),
                    std::clamp(base[1] + shade + rng.uniform(-20, 20), 0.0, 255.0),
                    std::clamp(base[2] + shade + rng.uniform(-20, 20), 0.0, 255.0));
}

// Smooth value noise in [-1, 1] at a feature size of `cell` texels.
cv::Mat valueNoise(cv::Size size, double cell, Rng& rng) {
  const int gw = std::max(2, static_cast<int>(std::ceil(size.width / cell)) + 2);
  const int gh = std::max(2, static_cast<int>(std::ceil(size.height / cell)) + 2);
  cv::Mat grid(gh, gw, CV_32F);
  for (int y = 0; y < gh; ++y)
    for (int x = 0; x < gw; ++x) grid.at<float>(y, x) = static_cast<float>(rng.uniform(-1, 1));
  cv::Mat big;
  cv::resize(grid, big, cv::Size(static_cast<int>(gw * cell), static_cast<int>(gh * cell)), 0, 0,
             cv::INTER_CUBIC);
  return big(cv::Rect(0, 0, size.width, size.height)).clone();
}

void drawShape(cv::Mat& img, Rng& rng, double size_px, const cv::Scalar& colour) {
  const cv::Point2d c(rng.uniform(0, img.cols), rng.uniform(0, img.rows));
  const int kind = rng.integer(0, 5);
  constexpr int kShift = 4;  // sub-texel precision of the drawing calls
  constexpr double kScale = 1 << kShift;
  auto fixed = [&](cv::Point2d p) {
    return cv::Point(cvRound(p.x * kScale), cvRound(p.y * kScale));
  };
  const int thickness = std::max(1, static_cast<int>(size_px * rng.uniform(0.05, 0.2)));
  switch (kind) {
    case 0:
    case 1: {  // rotated rectangle, filled or outline
      const double a = rng.uniform(0, CV_PI), w = size_px, h = size_px * rng.uniform(0.3, 1.0);
      std::vector<cv::Point> pts;
      for (const auto& [sx, sy] : std::array<std::pair<double, double>, 4>{
               {{-0.5, -0.5}, {0.5, -0.5}, {0.5, 0.5}, {-0.5, 0.5}}}) {
        pts.push_back(fixed({c.x + sx * w * std::cos(a) - sy * h * std::sin(a),
                             c.y + sx * w * std::sin(a) + sy * h * std::cos(a)}));
      }
      if (kind == 0) {
        cv::fillConvexPoly(img, pts, colour, cv::LINE_AA, kShift);
      } else {
        cv::polylines(img, pts, true, colour, thickness, cv::LINE_AA, kShift);
      }
      break;
    }
    case 2:  // disc
      cv::circle(img, fixed(c), cvRound(size_px * 0.5 * kScale), colour, cv::FILLED, cv::LINE_AA,
                 kShift);
      break;
    case 3: {  // triangle
      std::vector<cv::Point> pts;
      for (int i = 0; i < 3; ++i) {
        const double a = rng.uniform(0, 2 * CV_PI), r = size_px * rng.uniform(0.3, 0.7);
        pts.push_back(fixed({c.x + r * std::cos(a), c.y + r * std::sin(a)}));
      }
      cv::fillConvexPoly(img, pts, colour, cv::LINE_AA, kShift);
      break;
    }
    default: {  // line segment
      const double a = rng.uniform(0, CV_PI);
      const cv::Point2d d(std::cos(a) * size_px * 0.5, std::sin(a) * size_px * 0.5);
      cv::line(img, fixed(c - d), fixed(c + d), colour, thickness, cv::LINE_AA, kShift);
      break;
    }
  }
}

// Regular structure real rooms have: floor tiles, ceiling panels, furniture planks.
void drawGrid(cv::Mat& img, double pitch_px, const cv::Scalar& colour, int thickness) {
  for (double x = pitch_px; x < img.cols; x += pitch_px)
    cv::line(img, cv::Point(cvRound(x), 0), cv::Point(cvRound(x), img.rows), colour, thickness);
  for (double y = pitch_px; y < img.rows; y += pitch_px)
    cv::line(img, cv::Point(0, cvRound(y)), cv::Point(img.cols, cvRound(y)), colour, thickness);
}

}  // namespace

cv::Mat proceduralTexture(cv::Size size, double texel, TextureStyle style, uint64_t seed) {
  Rng rng(seed);
  const Palette pal = paletteFor(style);
  const cv::Vec3d base = pal.base[static_cast<size_t>(rng.integer(0, 3))];

  // Base colour with low and mid frequency brightness variation.
  cv::Mat low = valueNoise(size, 0.6 / texel, rng);
  cv::Mat mid = valueNoise(size, 0.05 / texel, rng);
  cv::Mat gain = 1.0f + 0.15f * low + 0.08f * mid;
  cv::Mat img(size, CV_8UC3);
  for (int y = 0; y < size.height; ++y) {
    const float* g = gain.ptr<float>(y);
    auto* p = img.ptr<cv::Vec3b>(y);
    for (int x = 0; x < size.width; ++x) {
      for (int ch = 0; ch < 3; ++ch) p[x][ch] = cv::saturate_cast<uchar>(base[ch] * g[x]);
    }
  }

  if (style == TextureStyle::kFloor) drawGrid(img, 0.5 / texel, cv::Scalar(base * 0.6), 2);
  if (style == TextureStyle::kCeiling) drawGrid(img, 0.6 / texel, cv::Scalar(base * 0.75), 3);

  // Shapes at three scales, large first so that smaller ones sit on top of them.
  const double area_m2 = size.area() * texel * texel;
  struct Scale {
    double lo_m, hi_m, density;
  };
  const std::array<Scale, 3> scales{{{0.12, 0.6, pal.shapes_per_m2 * 0.08},
                                     {0.025, 0.12, pal.shapes_per_m2},
                                     {0.008, 0.025, pal.shapes_per_m2 * 3}}};
  for (const Scale& s : scales) {
    const int count = static_cast<int>(area_m2 * s.density);
    for (int i = 0; i < count; ++i) {
      drawShape(img, rng, rng.logUniform(s.lo_m, s.hi_m) / texel,
                randomColour(rng, base, pal.shape_contrast));
    }
  }

  // Fine grain, as in paint, wood or fabric.
  for (int y = 0; y < size.height; ++y) {
    auto* p = img.ptr<cv::Vec3b>(y);
    for (int x = 0; x < size.width; ++x) {
      const uint64_t h = mix64(seed + static_cast<uint64_t>(y) * static_cast<uint64_t>(size.width) +
                               static_cast<uint64_t>(x));
      const int n = static_cast<int>(h & 15) - 8;
      for (int ch = 0; ch < 3; ++ch) p[x][ch] = cv::saturate_cast<uchar>(p[x][ch] + n);
    }
  }
  return img;
}

Texture makeTexture(cv::Mat base, double texel) {
  Texture tex;
  tex.texel = texel;
  const double len_s = base.cols * texel, len_t = base.rows * texel;
  cv::Mat level = std::move(base);
  for (;;) {
    cv::Mat bgra;
    cv::cvtColor(level, bgra, cv::COLOR_BGR2BGRA);
    tex.levels.push_back(bgra);
    tex.level_inv_texel.push_back(
        cv::Vec2f(static_cast<float>(level.cols / len_s), static_cast<float>(level.rows / len_t)));
    if (tex.levels.size() >= 8 || level.cols < 16 || level.rows < 16) break;
    cv::Mat next;
    cv::resize(level, next, cv::Size(level.cols / 2, level.rows / 2), 0, 0, cv::INTER_AREA);
    level = next;
  }
  return tex;
}

}  // namespace lfslam::sim
