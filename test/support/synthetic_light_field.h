// SPDX-License-Identifier: GPL-3.0-or-later
// Exact synthetic light fields for the depth tests: textured planes and rectangles seen by the
// pinhole views of a calibrated array. Every view pixel's ray is intersected with the surfaces
// and the nearest hit samples its texture (bilinear), so the views agree exactly with the
// geometry of array_geometry.h; dynamic surfaces (the "people") are dynamic in the masks, and
// the static background behind them is rendered too, with its depth, as ground truth.
//
//   const Calibration calib = synthetic::rectifiedArray(5, {320, 240}, 300, 0.1);
//   const ArrayGeometry geometry(calib, 2);
//   const auto lf = synthetic::render(calib, {0, 1, 2, 3, 4}, 2,
//                                     {synthetic::frontoParallel(1.5,
//                                     synthetic::noiseTexture(1))});
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/calibration.h"

namespace lfslam::synthetic {

/// A textured plane, or a rectangle of it, in the frame of the scene camera (see render()).
/// Texture pixel (s, t) sits at origin + s * texel_m * axis_u + t * texel_m * axis_v.
struct TexturedPlane {
  Eigen::Vector3d origin = {0, 0, 1};                 ///< Texture coordinate (0, 0), m.
  Eigen::Vector3d axis_u = Eigen::Vector3d::UnitX();  ///< Unit direction of texture columns.
  Eigen::Vector3d axis_v = Eigen::Vector3d::UnitY();  ///< Unit direction of texture rows.
  double texel_m = 0.005;                             ///< Size of one texture pixel, m.
  cv::Mat texture;  ///< CV_8UC1; mirrored beyond its edges on unbounded planes.
  /// The rectangle [0, extent_u] x [0, extent_v] (m, along the axes); infinite: the whole plane.
  double extent_u = std::numeric_limits<double>::infinity();
  double extent_v = std::numeric_limits<double>::infinity();
  bool dynamic = false;  ///< Pixels that see it are dynamic (mask 0), like a person.
};

/// What the views see.
struct LightField {
  std::vector<cv::Mat> images;        ///< CV_8UC1 per view: the nearest surface.
  std::vector<cv::Mat> static_masks;  ///< CV_8UC1 per view: 255 where that surface is static.
  std::vector<cv::Mat> background;    ///< CV_8UC1 per view: the nearest static surface only.
  /// CV_32FC1 per view: z-depth (m, in the view's frame) of the nearest static surface; NaN
  /// where the ray meets none.
  std::vector<cv::Mat> background_depth;
};

/// A K-camera array along the x axis, spaced `baseline_m`, identical pinhole cameras without
/// distortion (principal point at the image centre), camera k at x = k * baseline_m in camera
/// 0's frame: a rectified array where camera k + 1 is to the right of camera k.
inline Calibration rectifiedArray(int K, cv::Size size, double focal_px, double baseline_m) {
  std::vector<CameraModel> cams(static_cast<size_t>(K));
  std::vector<Eigen::Isometry3d> T(static_cast<size_t>(K), Eigen::Isometry3d::Identity());
  for (int k = 0; k < K; ++k) {
    CameraModel& c = cams[static_cast<size_t>(k)];
    c.label = "cam" + std::to_string(k);
    c.resolution = size;
    c.fx = c.fy = focal_px;
    c.cx = (size.width - 1) / 2.0;
    c.cy = (size.height - 1) / 2.0;
    c.distortion = cv::Vec4d(0, 0, 0, 0);
    T[static_cast<size_t>(k)].translation() = Eigen::Vector3d(-k * baseline_m, 0, 0);
  }
  return Calibration(cams, T);
}

/// Smooth random texture: uniform noise blurred by `blur_sigma` texels, stretched to 0..255.
inline cv::Mat noiseTexture(uint64_t seed, cv::Size size = {1024, 1024}, double blur_sigma = 1.0) {
  cv::Mat noise(size, CV_32FC1);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0.0, 1.0);
  cv::GaussianBlur(noise, noise, cv::Size(), blur_sigma);
  cv::Mat out;
  cv::normalize(noise, out, 0, 255, cv::NORM_MINMAX, CV_8UC1);
  return out;
}

/// An unbounded plane z = depth_m facing the scene camera, texture centred on its axis.
inline TexturedPlane frontoParallel(double depth_m, cv::Mat texture, double texel_m = 0.005) {
  TexturedPlane p;
  p.origin = {-texture.cols / 2.0 * texel_m, -texture.rows / 2.0 * texel_m, depth_m};
  p.texture = std::move(texture);
  p.texel_m = texel_m;
  return p;
}

/// A fronto-parallel rectangle at depth_m, centred at (x_m, y_m), of width x height m.
inline TexturedPlane rectangle(double depth_m, double x_m, double y_m, double width_m,
                               double height_m, cv::Mat texture, bool dynamic,
                               double texel_m = 0.005) {
  TexturedPlane p;
  p.origin = {x_m - width_m / 2, y_m - height_m / 2, depth_m};
  p.extent_u = width_m;
  p.extent_v = height_m;
  p.texture = std::move(texture);
  p.texel_m = texel_m;
  p.dynamic = dynamic;
  return p;
}

namespace detail {

inline int mirror(int i, int n) {
  if (n == 1) return 0;
  const int period = 2 * (n - 1);
  i %= period;
  if (i < 0) i += period;
  return i < n ? i : period - i;
}

inline float sampleBilinear(const cv::Mat& texture, double s, double t) {
  const double fs = std::floor(s), ft = std::floor(t);
  const int s0 = static_cast<int>(fs), t0 = static_cast<int>(ft);
  const double a = s - fs, b = t - ft;
  auto at = [&](int si, int ti) {
    return static_cast<double>(
        texture.at<uchar>(mirror(ti, texture.rows), mirror(si, texture.cols)));
  };
  return static_cast<float>((1 - b) * ((1 - a) * at(s0, t0) + a * at(s0 + 1, t0)) +
                            b * ((1 - a) * at(s0, t0 + 1) + a * at(s0 + 1, t0 + 1)));
}

// Ray parameter of the hit (the z-depth, for a direction with z = 1 in the view's frame), or
// +inf; the texture value in *value.
inline double intersect(const TexturedPlane& p, const Eigen::Vector3d& centre,
                        const Eigen::Vector3d& direction, float* value) {
  const Eigen::Vector3d normal = p.axis_u.cross(p.axis_v);
  const double denom = normal.dot(direction);
  if (std::abs(denom) < 1e-12) return std::numeric_limits<double>::infinity();
  const double t = normal.dot(p.origin - centre) / denom;
  if (!(t > 1e-9)) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d rel = centre + t * direction - p.origin;
  const double su = rel.dot(p.axis_u), sv = rel.dot(p.axis_v);
  if (su < 0 || sv < 0 || su > p.extent_u || sv > p.extent_v)
    return std::numeric_limits<double>::infinity();
  *value = sampleBilinear(p.texture, su / p.texel_m, sv / p.texel_m);
  return t;
}

}  // namespace detail

/// Renders the views `cameras` (calibration indices, in ArrayGeometry order) of `planes`, given
/// in the frame of calibration camera `scene_camera`. The cameras must be distortion-free (the
/// images are the pinhole images ArrayGeometry works on).
inline LightField render(const Calibration& calibration, const std::vector<int>& cameras,
                         int scene_camera, const std::vector<TexturedPlane>& planes) {
  LightField lf;
  for (const int cam : cameras) {
    const CameraModel& m = calibration.camera(cam);
    const Eigen::Isometry3d scene_from_cam = calibration.transform(scene_camera, cam);
    const Eigen::Vector3d centre = scene_from_cam.translation();
    cv::Mat image(m.resolution, CV_8UC1), mask(m.resolution, CV_8UC1);
    cv::Mat background(m.resolution, CV_8UC1), depth(m.resolution, CV_32FC1);
    for (int y = 0; y < m.resolution.height; ++y) {
      for (int x = 0; x < m.resolution.width; ++x) {
        const Eigen::Vector3d direction =
            scene_from_cam.linear() * Eigen::Vector3d((x - m.cx) / m.fx, (y - m.cy) / m.fy, 1);
        double nearest = std::numeric_limits<double>::infinity();
        double nearest_static = nearest;
        float value = 0, static_value = 0;
        bool dynamic = false;
        for (const TexturedPlane& p : planes) {
          float v = 0;
          const double t = detail::intersect(p, centre, direction, &v);
          if (t < nearest) {
            nearest = t;
            value = v;
            dynamic = p.dynamic;
          }
          if (!p.dynamic && t < nearest_static) {
            nearest_static = t;
            static_value = v;
          }
        }
        image.at<uchar>(y, x) = cv::saturate_cast<uchar>(value);
        mask.at<uchar>(y, x) = std::isfinite(nearest) && !dynamic ? 255 : 0;
        background.at<uchar>(y, x) = cv::saturate_cast<uchar>(static_value);
        depth.at<float>(y, x) = std::isfinite(nearest_static)
                                    ? static_cast<float>(nearest_static)
                                    : std::numeric_limits<float>::quiet_NaN();
      }
    }
    lf.images.push_back(image);
    lf.static_masks.push_back(mask);
    lf.background.push_back(background);
    lf.background_depth.push_back(depth);
  }
  return lf;
}

/// Adds independent Gaussian noise of `sigma` grey levels to every view's image (not to the
/// background ground truth), like camera noise: exact renderings match too easily.
inline void addNoise(LightField& lf, double sigma, uint64_t seed) {
  cv::RNG rng(seed);
  for (cv::Mat& image : lf.images) {
    cv::Mat noise(image.size(), CV_32FC1), noisy;
    rng.fill(noise, cv::RNG::NORMAL, 0.0, sigma);
    image.convertTo(noisy, CV_32FC1);
    noisy += noise;
    noisy.convertTo(image, CV_8UC1);  // Rounds and saturates.
  }
}

}  // namespace lfslam::synthetic
