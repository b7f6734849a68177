// SPDX-License-Identifier: GPL-3.0-or-later
// Dense MAP disparity: synthetic light fields rendered exactly from textured planes (ray-plane
// intersection per view pixel), priors built by hand; the CPU reference against the truth and
// by hand, and the OpenCL kernel against the CPU reference.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/depth/dense_matcher.h"
#include "test/support/opencl_test_env.h"

namespace lfslam {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// ---------------------------------------------------------------------------------------------
// A small exact renderer: a textured background plane and an optional textured, dynamic
// rectangle in front of it, seen by pinhole views without distortion.

// A plane n . X = offset in camera 0's frame, textured by (X . axis_u, X . axis_v) * texels/m.
struct Surface {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset = 3;
  Eigen::Vector3d axis_u = Eigen::Vector3d::UnitX(), axis_v = Eigen::Vector3d::UnitY();
  double texels_per_m = 60;
  cv::Mat texture;  // CV_32FC1, sampled bilinearly, coordinates wrapped (periodic)
  // Extent in texture coordinates (s, t) of a rectangle; unbounded when empty.
  std::optional<cv::Rect2d> extent;
};

// Smoothed uniform noise, contrast-stretched, 512x512.
cv::Mat noiseTexture(uint64_t seed) {
  cv::Mat noise(512, 512, CV_32FC1);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0.0, 255.0);
  cv::Mat padded;  // blurred periodically, so that the wrapped texture has no seam
  cv::copyMakeBorder(noise, padded, 8, 8, 8, 8, cv::BORDER_WRAP);
  cv::GaussianBlur(padded, padded, cv::Size(0, 0), 1.0);
  return (padded(cv::Rect(8, 8, 512, 512)) - 127.5) * 3.0 + 127.5;
}

float sampleTexture(const cv::Mat& tex, double s, double t) {
  const double fs = std::floor(s), ft = std::floor(t);
  const double as = s - fs, at = t - ft;
  auto at_wrapped = [&](long x, long y) {
    const int xi = static_cast<int>(((x % tex.cols) + tex.cols) % tex.cols);
    const int yi = static_cast<int>(((y % tex.rows) + tex.rows) % tex.rows);
    return static_cast<double>(tex.at<float>(yi, xi));
  };
  const long x = static_cast<long>(fs), y = static_cast<long>(ft);
  const double top = at_wrapped(x, y) * (1 - as) + at_wrapped(x + 1, y) * as;
  const double bottom = at_wrapped(x, y + 1) * (1 - as) + at_wrapped(x + 1, y + 1) * as;
  return static_cast<float>(top * (1 - at) + bottom * at);
}

// Ray parameter t of origin + t dir on the surface (inside its extent), or nullopt.
std::optional<double> hit(const Surface& s, const Eigen::Vector3d& origin,
                          const Eigen::Vector3d& dir, double* value) {
  const double denom = s.normal.dot(dir);
  if (std::abs(denom) < 1e-12) return std::nullopt;
  const double t = (s.offset - s.normal.dot(origin)) / denom;
  if (!(t > 0)) return std::nullopt;
  const Eigen::Vector3d X = origin + t * dir;
  const double u = X.dot(s.axis_u) * s.texels_per_m, v = X.dot(s.axis_v) * s.texels_per_m;
  if (s.extent && !s.extent->contains(cv::Point2d(u, v))) return std::nullopt;
  if (value) *value = sampleTexture(s.texture, u, v);
  return t;
}

struct Scene {
  Surface background;
  std::optional<Surface> occluder;  // dynamic in every view unless occluder_static
  bool occluder_static = false;     // a static object of the scene: not masked
};

struct LightField {
  std::vector<cv::Mat> images, masks;
  std::vector<DescriptorImage> descriptors;
};

LightField render(const Calibration& calib, const Scene& scene) {
  LightField lf;
  for (int k = 0; k < calib.size(); ++k) {
    const CameraModel& m = calib.camera(k);
    const Eigen::Isometry3d cam0_from_k = calib.transform(0, k);
    const Eigen::Vector3d origin = cam0_from_k.translation();
    cv::Mat image(m.resolution, CV_8UC1), mask(m.resolution, CV_8UC1);
    for (int y = 0; y < image.rows; ++y) {
      for (int x = 0; x < image.cols; ++x) {
        const Eigen::Vector3d dir =
            cam0_from_k.linear() * Eigen::Vector3d((x - m.cx) / m.fx, (y - m.cy) / m.fy, 1);
        double value = 0, occluder_value = 0;
        const auto t_bg = hit(scene.background, origin, dir, &value);
        const auto t_occ =
            scene.occluder ? hit(*scene.occluder, origin, dir, &occluder_value) : std::nullopt;
        const bool occluded = t_occ && (!t_bg || *t_occ < *t_bg);
        image.at<uchar>(y, x) = cv::saturate_cast<uchar>(occluded ? occluder_value : value);
        mask.at<uchar>(y, x) = occluded && !scene.occluder_static ? 0 : 255;
      }
    }
    lf.images.push_back(image);
    lf.masks.push_back(mask);
    lf.descriptors.push_back(computeDescriptorsCpu(image));
  }
  return lf;
}

// The true background disparity of every reference pixel.
cv::Mat trueDisparity(const Calibration& calib, const ArrayGeometry& g, const Surface& plane) {
  const int ref_cam = g.camera(g.referenceView());
  const CameraModel& m = calib.camera(ref_cam);
  const Eigen::Isometry3d cam0_from_ref = calib.transform(0, ref_cam);
  cv::Mat d(m.resolution, CV_32FC1, cv::Scalar(kNaN));
  for (int y = 0; y < d.rows; ++y) {
    for (int x = 0; x < d.cols; ++x) {
      // dir has z = 1 in the reference frame, so t is the reference's z-depth.
      const Eigen::Vector3d dir =
          cam0_from_ref.linear() * Eigen::Vector3d((x - m.cx) / m.fx, (y - m.cy) / m.fy, 1);
      Surface unbounded = plane;
      unbounded.extent.reset();
      const auto t = hit(unbounded, cam0_from_ref.translation(), dir, nullptr);
      if (t) d.at<float>(y, x) = static_cast<float>(g.disparityScale() / *t);
    }
  }
  return d;
}

// The 5-camera rectified array of the tests: 320x240, f 300 px, 0.1 m apart (S = 30 px m).
Calibration rectifiedArray(int K = 5, cv::Size size = {320, 240}) {
  std::vector<CameraModel> cams(static_cast<size_t>(K));
  std::vector<Eigen::Isometry3d> T(static_cast<size_t>(K), Eigen::Isometry3d::Identity());
  for (int k = 0; k < K; ++k) {
    CameraModel& c = cams[static_cast<size_t>(k)];
    c.label = "cam" + std::to_string(k);
    c.resolution = size;
    c.fx = c.fy = 300;
    c.cx = (size.width - 1) / 2.0;
    c.cy = (size.height - 1) / 2.0;
    T[static_cast<size_t>(k)].translation() = Eigen::Vector3d(-0.1 * k, 0, 0);
  }
  return Calibration(cams, T);
}

// 4 cameras of different sizes and intrinsics, slightly rotated: a generic calibrated array.
Calibration irregularArray() {
  const cv::Size sizes[4] = {{320, 240}, {300, 220}, {320, 240}, {288, 216}};
  std::vector<CameraModel> cams(4);
  std::vector<Eigen::Isometry3d> T(4, Eigen::Isometry3d::Identity());
  for (int k = 0; k < 4; ++k) {
    CameraModel& c = cams[static_cast<size_t>(k)];
    c.label = "cam" + std::to_string(k);
    c.resolution = sizes[k];
    c.fx = 290 + 7 * k;
    c.fy = 292 + 6 * k;
    c.cx = sizes[k].width / 2.0 + k - 1.5;
    c.cy = sizes[k].height / 2.0 - 0.5 * k;
    T[static_cast<size_t>(k)].linear() = (Eigen::AngleAxisd(0.01 * k, Eigen::Vector3d::UnitY()) *
                                          Eigen::AngleAxisd(0.005 * k, Eigen::Vector3d::UnitX()))
                                             .toRotationMatrix();
    T[static_cast<size_t>(k)].translation() = Eigen::Vector3d(-0.09 * k, 0.002 * k, 0.001 * k);
  }
  return Calibration(cams, T);
}

Surface plane(double depth_m, uint64_t seed) {
  Surface s;
  s.offset = depth_m;
  s.texture = noiseTexture(seed);
  return s;
}

// A plane through (0, 0, depth) in camera 0's frame, tilted by the two angles (rad).
Surface slantedPlane(double depth_m, double about_y, double about_x, uint64_t seed) {
  Surface s;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(about_y, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(about_x, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  s.normal = R * Eigen::Vector3d::UnitZ();
  s.axis_u = R * Eigen::Vector3d::UnitX();
  s.axis_v = R * Eigen::Vector3d::UnitY();
  s.offset = s.normal.dot(Eigen::Vector3d(0, 0, depth_m));
  s.texture = noiseTexture(seed);
  return s;
}

// ---------------------------------------------------------------------------------------------
// Priors by hand (layout of disparity_prior.h).

// Every cell holds `labels` (ascending, at most kMaxGridCandidates).
DisparityPrior gridPrior(cv::Size size, const DepthOptions& o, const cv::Mat& mean,
                         const std::vector<int>& labels) {
  DisparityPrior p;
  p.mean = mean.clone();
  p.grid_cols = (size.width + o.grid_size - 1) / o.grid_size;
  p.grid_rows = (size.height + o.grid_size - 1) / o.grid_size;
  p.grid = cv::Mat::zeros(p.grid_cols * p.grid_rows, 1 + kMaxGridCandidates, CV_16SC1);
  for (int c = 0; c < p.grid.rows; ++c) {
    p.grid.at<short>(c, 0) = static_cast<short>(labels.size());
    for (size_t i = 0; i < labels.size(); ++i)
      p.grid.at<short>(c, static_cast<int>(1 + i)) = static_cast<short>(labels[i]);
  }
  return p;
}

std::vector<int> allLabels(const DepthOptions& o) {
  std::vector<int> labels(static_cast<size_t>(o.labelCount()));
  for (size_t i = 0; i < labels.size(); ++i) labels[i] = static_cast<int>(i);
  return labels;
}

// Per cell: the labels around the true disparities of the cell's corners (+-1) and a decoy.
DisparityPrior cellPrior(const cv::Mat& truth, const DepthOptions& o, const cv::Mat& mean) {
  DisparityPrior p = gridPrior(truth.size(), o, mean, {});
  for (int cy = 0; cy < p.grid_rows; ++cy) {
    for (int cx = 0; cx < p.grid_cols; ++cx) {
      std::vector<int> labels = {o.labelCount() - 3};
      for (const int y : {cy * o.grid_size, std::min((cy + 1) * o.grid_size, truth.rows) - 1}) {
        for (const int x : {cx * o.grid_size, std::min((cx + 1) * o.grid_size, truth.cols) - 1}) {
          const int l =
              static_cast<int>(std::lround((truth.at<float>(y, x) - o.disp_min) / o.disp_step));
          for (int dl = -1; dl <= 1; ++dl)
            labels.push_back(std::clamp(l + dl, 0, o.labelCount() - 1));
        }
      }
      std::sort(labels.begin(), labels.end());
      labels.erase(std::unique(labels.begin(), labels.end()), labels.end());
      short* row = p.grid.ptr<short>(cy * p.grid_cols + cx);
      row[0] = static_cast<short>(labels.size());
      for (size_t i = 0; i < labels.size(); ++i) row[1 + i] = static_cast<short>(labels[i]);
    }
  }
  return p;
}

// ---------------------------------------------------------------------------------------------
// Statistics.

// Median |disparity - truth| over the pixels where `where` is set and the disparity is valid;
// the fraction of those pixels that are valid into *valid.
double medianError(const cv::Mat& disparity, const cv::Mat& truth, const cv::Mat& where,
                   double* valid = nullptr) {
  std::vector<double> errors;
  int considered = 0;
  for (int y = 0; y < disparity.rows; ++y) {
    for (int x = 0; x < disparity.cols; ++x) {
      if (!where.empty() && where.at<uchar>(y, x) == 0) continue;
      ++considered;
      const float d = disparity.at<float>(y, x);
      if (d == kInvalidDisparity) continue;
      errors.push_back(std::abs(d - truth.at<float>(y, x)));
    }
  }
  if (valid) *valid = considered ? static_cast<double>(errors.size()) / considered : 0;
  if (errors.empty()) return std::numeric_limits<double>::infinity();
  std::nth_element(errors.begin(), errors.begin() + static_cast<long>(errors.size() / 2),
                   errors.end());
  return errors[errors.size() / 2];
}

// Pixels at least `margin` px inside the image.
cv::Mat interior(cv::Size size, int margin) {
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  m(cv::Rect(margin, margin, size.width - 2 * margin, size.height - 2 * margin)).setTo(255);
  return m;
}

// Pixels whose disparity bits differ.
int differingPixels(const cv::Mat& a, const cv::Mat& b) {
  int n = 0;
  for (size_t i = 0; i < a.total(); ++i) {
    n += std::memcmp(a.ptr<float>() + i, b.ptr<float>() + i, sizeof(float)) != 0 ? 1 : 0;
  }
  return n;
}

// The per-pixel rule of dense_matcher.h: every pixel matched (subsampling has its own tests).
DepthOptions perPixelOptions() {
  DepthOptions o;
  o.subsampling = false;
  return o;
}

DepthOptions testOptions() {
  DepthOptions o = perPixelOptions();
  o.disp_min = 0;
  o.disp_max = 40;
  o.disp_step = 1;
  return o;
}

// ---------------------------------------------------------------------------------------------
// CPU reference against the truth.

TEST(DenseMatcher, PriorTableIsTheFormula) {
  const DepthOptions o;  // sigma 1, gamma 3, beta 0.001
  const std::vector<float> table = priorEnergyTable(o);
  ASSERT_EQ(table.size(), 8u * kPriorTableStepsPerPx + 1);
  EXPECT_NEAR(table[0], (std::log(3.0) - std::log(4.0)) / 0.001, 1e-3);
  const double d = 1.5;  // entry 96
  EXPECT_NEAR(table[96], (std::log(3.0) - std::log(3.0 + std::exp(-d * d / 2))) / 0.001, 1e-3);
  EXPECT_TRUE(std::is_sorted(table.begin(), table.end())) << "a bonus shrinking with |delta|";
  EXPECT_NEAR(table.back(), 0.0, 1e-6);
}

TEST(DenseMatcher, FrontoParallelPlaneGivesItsSubpixelDisparity) {
  const Calibration calib = rectifiedArray();
  const ArrayGeometry g(calib, 2);
  const float truth_d = 10.37f;
  const Scene scene{plane(g.disparityScale() / truth_d, 1), std::nullopt};
  const LightField lf = render(calib, scene);
  const cv::Mat truth = trueDisparity(calib, g, scene.background);
  DepthOptions o = testOptions();
  // An imperfect prior: 0.3 px off, with decoy grid candidates.
  const DisparityPrior prior = gridPrior(truth.size(), o, truth + 0.3, {3, 10, 11, 25, 37});
  const cv::Mat inner = interior(truth.size(), 4);
  double valid = 0;

  o.sampling = Sampling::kBilinear;
  const DenseDisparity bilinear = matchDenseCpu(g, lf.descriptors, lf.masks, prior, o);
  const double bilinear_error = medianError(bilinear.disparity, truth, inner, &valid);
  EXPECT_LT(bilinear_error, 0.1);
  EXPECT_GT(valid, 0.99);
  EXPECT_EQ(bilinear.disparity.type(), CV_32FC1);
  EXPECT_EQ(bilinear.rays.type(), CV_8UC1);
  // All five rays near the centre (the outer views see every centre pixel at d ~ 10).
  EXPECT_EQ(bilinear.rays.at<uchar>(120, 160), 5);

  o.sampling = Sampling::kNearest;
  const DenseDisparity nearest = matchDenseCpu(g, lf.descriptors, lf.masks, prior, o);
  EXPECT_LT(medianError(nearest.disparity, truth, inner, &valid), 0.25);
  EXPECT_GT(valid, 0.99);

  o.subpixel = false;
  const DenseDisparity integer = matchDenseCpu(g, lf.descriptors, lf.masks, prior, o);
  // The nearest label (10) everywhere inside, so the error is the fractional part.
  EXPECT_NEAR(medianError(integer.disparity, truth, inner), 0.37, 0.02);
  std::printf("fronto-parallel median error: bilinear %.4f px\n", bilinear_error);
}

TEST(DenseMatcher, SlantedPlaneWithOtherLabelSpacing) {
  const Calibration calib = rectifiedArray();
  const ArrayGeometry g(calib, 2);
  const Scene scene{slantedPlane(3.0, 0.5, 0.2, 2), std::nullopt};
  const LightField lf = render(calib, scene);
  const cv::Mat truth = trueDisparity(calib, g, scene.background);
  double lo, hi;
  cv::minMaxLoc(truth, &lo, &hi);
  ASSERT_GT(hi - lo, 4.0) << "a real slant";
  DepthOptions o = testOptions();
  o.disp_min = 2;
  o.disp_step = 0.5;  // labels l <-> 2 + 0.5 l
  // The prior wobbles by up to 0.4 px around the truth, as an interpolated one does.
  cv::Mat mean = truth.clone();
  for (int y = 0; y < mean.rows; ++y)
    for (int x = 0; x < mean.cols; ++x) mean.at<float>(y, x) += 0.4f * std::sin(x / 17.0f);
  const DisparityPrior prior = cellPrior(truth, o, mean);
  const cv::Mat inner = interior(truth.size(), 4);
  for (const OcclusionHandling occlusion : {OcclusionHandling::kAll, OcclusionHandling::kHalves}) {
    for (const MatchCost cost : {MatchCost::kVariance, MatchCost::kMedian}) {
      o.occlusion = occlusion;
      o.cost = cost;
      o.sampling = Sampling::kBilinear;
      double valid = 0;
      const DenseDisparity out = matchDenseCpu(g, lf.descriptors, lf.masks, prior, o);
      const double error = medianError(out.disparity, truth, inner, &valid);
      EXPECT_LT(error, 0.1) << toString(cost) << " " << toString(occlusion);
      EXPECT_GT(valid, 0.99) << toString(cost) << " " << toString(occlusion);
      std::printf("slanted plane median error, %s bilinear, %s rays: %.4f px\n", toString(cost),
                  toString(occlusion), error);
    }
  }
}

// Subsampling: the matched pixels (even u and v) are the full-resolution result bit for bit; on
// a slanted plane the others are its plane too; across the edge of a nearer static strip no pixel
// takes a disparity between the two surfaces, and the last row and column, odd (322 x 242 px),
// copy their matched neighbours.
TEST(DenseMatcher, SubsamplingKeepsTheMatchedPixelsAndInterpolatesTheRest) {
  const Calibration calib = rectifiedArray(5, {322, 242});
  const ArrayGeometry g(calib, 2);
  Scene scene;
  scene.background = slantedPlane(3.0, 0.5, 0.2, 2);
  Surface strip = plane(1.5, 4);
  strip.extent = cv::Rect2d(-6, -8, 9, 10);
  scene.occluder = strip;
  scene.occluder_static = true;
  const LightField lf = render(calib, scene);
  const cv::Mat truth = trueDisparity(calib, g, scene.background);
  DepthOptions o = testOptions();
  const DisparityPrior prior =
      gridPrior(truth.size(), o, cv::Mat(truth.size(), CV_32FC1, kNaN), allLabels(o));
  const DenseDisparity full = matchDenseCpu(g, lf.descriptors, lf.masks, prior, o);
  o.subsampling = true;
  const DenseDisparity sub = matchDenseCpu(g, lf.descriptors, lf.masks, prior, o);
  ASSERT_EQ(sub.disparity.size(), cv::Size(322, 242));

  const cv::Mat& d = sub.disparity;
  int matched_differing = 0, between = 0, interpolated = 0, copied = 0;
  for (int v = 0; v < d.rows; ++v) {
    for (int u = 0; u < d.cols; ++u) {
      const float value = d.at<float>(v, u);
      if (u % 2 == 0 && v % 2 == 0) {
        matched_differing += std::memcmp(&value, &full.disparity.at<float>(v, u), 4) != 0;
        continue;
      }
      const int u0 = u & ~1, v0 = v & ~1;
      const int u1 = std::min(u0 + 2, 320), v1 = std::min(v0 + 2, 240);  // last matched
      const float a = d.at<float>(v0, u0), b = d.at<float>(v0, u1);
      const float c = d.at<float>(v1, u0), e = d.at<float>(v1, u1);
      const float low = std::min({a, b, c, e}), high = std::max({a, b, c, e});
      if (low >= 0 && high - low <= kSubsamplingAgreement) {
        ++interpolated;
        between += value >= low && value <= high;
      } else {
        ++copied;
        EXPECT_EQ(value, a) << u << "," << v << ": across an edge, the matched pixel's value";
      }
      EXPECT_EQ(sub.rays.at<uchar>(v, u), sub.rays.at<uchar>(v0, u0)) << u << "," << v;
    }
  }
  EXPECT_EQ(matched_differing, 0);
  EXPECT_EQ(between, interpolated) << "interpolated values lie between their neighbours";
  EXPECT_GT(interpolated, static_cast<int>(d.total() / 2));
  EXPECT_GT(copied, 100) << "the strip's edges";
  for (int v = 0; v < d.rows; v += 2) EXPECT_EQ(d.at<float>(v, 321), d.at<float>(v, 320)) << v;
  for (int u = 0; u < d.cols; ++u) EXPECT_EQ(d.at<float>(241, u), d.at<float>(240, u)) << u;

  // The plane beside the strip: as good as matching every pixel.
  cv::Mat strip_halo;
  cv::dilate(full.disparity > truth + 2.0f, strip_halo, cv::Mat::ones(5, 5, CV_8UC1));
  const cv::Mat plane_only = interior(truth.size(), 6) & ~strip_halo;
  const double full_error = medianError(full.disparity, truth, plane_only);
  const double sub_error = medianError(sub.disparity, truth, plane_only);
  EXPECT_LT(sub_error, 0.25);
  EXPECT_LT(sub_error, full_error + 0.05);
  std::printf("slanted plane median error: every pixel %.4f px, subsampled %.4f px\n", full_error,
              sub_error);
}

// A nearer textured strip, dynamic in every view, covers the reference's centre: there the
// background's disparity comes from the other views' static rays. The dynamic masks are grown
// by 3 px, as the front-end does: a static pixel's descriptor reads up to 3 px around it, so
// without it the rays next to the strip carry its gradients (and with only two clean rays left
// some strip pixels then pick a wrong label).
struct OccluderCase {
  Calibration calib = rectifiedArray();
  ArrayGeometry g{calib, 2};
  Scene scene;
  LightField lf;
  cv::Mat truth;
  OccluderCase() {
    scene.background = plane(3.0, 3);  // d = 10
    Surface strip = plane(1.5, 4);     // d = 20, the ref camera at x = 0.2 m
    // 16 x 80 reference px: x in [0.2 - 8 * 1.5 / 300, ...], texels/m 60.
    const double px_m = 1.5 / 300;
    strip.extent =
        cv::Rect2d((0.2 - 8 * px_m) * 60, -40 * px_m * 60, 16 * px_m * 60, 80 * px_m * 60);
    scene.occluder = strip;
    lf = render(calib, scene);
    for (cv::Mat& m : lf.masks) cv::erode(m, m, cv::Mat::ones(7, 7, CV_8UC1));
    truth = trueDisparity(calib, g, scene.background);
  }
};

TEST(DenseMatcher, SeesThroughAnOccluderMaskedInAllViews) {
  const OccluderCase c;
  const cv::Mat dynamic_ref = c.lf.masks[2] == 0;
  ASSERT_GT(cv::countNonZero(dynamic_ref), 1000);
  DepthOptions o = testOptions();
  // No plane: every label is a candidate, so only the data term decides.
  const DisparityPrior prior =
      gridPrior(c.truth.size(), o, cv::Mat(c.truth.size(), CV_32FC1, kNaN), allLabels(o));
  for (const Sampling sampling : {Sampling::kNearest, Sampling::kBilinear}) {
    o.sampling = sampling;
    const DenseDisparity out = matchDenseCpu(c.g, c.lf.descriptors, c.lf.masks, prior, o);
    double valid = 0;
    EXPECT_LT(medianError(out.disparity, c.truth, dynamic_ref, &valid), 0.25) << toString(sampling);
    EXPECT_EQ(valid, 1.0) << "at least 2 views see the background behind every strip pixel";
    int near_background = 0;
    for (int y = 0; y < out.disparity.rows; ++y) {
      for (int x = 0; x < out.disparity.cols; ++x) {
        if (!dynamic_ref.at<uchar>(y, x)) continue;
        near_background += std::abs(out.disparity.at<float>(y, x) - 10.0f) < 0.5f ? 1 : 0;
        EXPECT_GE(out.rays.at<uchar>(y, x), 2);
        EXPECT_LE(out.rays.at<uchar>(y, x), 4) << "the reference's own ray is dynamic";
      }
    }
    EXPECT_EQ(near_background, cv::countNonZero(dynamic_ref)) << toString(sampling);
  }
  // Control: without the masks the strip's own disparity (20) wins there.
  std::vector<cv::Mat> all_static;
  for (const cv::Mat& m : c.lf.masks) all_static.push_back(cv::Mat(m.size(), CV_8UC1, 255));
  o.sampling = Sampling::kNearest;
  const DenseDisparity naive = matchDenseCpu(c.g, c.lf.descriptors, all_static, prior, o);
  EXPECT_NEAR(naive.disparity.at<float>(120, 160), 20.0f, 0.5f);
}

// A nearer textured box, static (not masked), in front of the textured plane, 5 views with the
// reference in the middle: the background beside the box's left and right edges is hidden by it
// in the views on one side (10.4 px per view step from the edge: the box is that much nearer), so
// there all rays mix box and background while one half sees only the background.
struct StaticOccluderCase {
  Calibration calib = rectifiedArray();
  ArrayGeometry g{calib, 2};
  Scene scene;
  LightField lf;
  cv::Mat truth;  // the disparity of the surface the reference sees
  cv::Mat band;   // background 4..20 px beside the box's left and right edges (the descriptors
                  // of nearer pixels read the box in the reference too)
  cv::Mat clear;  // background more than 24 px away from the box
  StaticOccluderCase() {
    scene.background = plane(30 / 9.6, 11);  // d = 9.6
    Surface box = plane(1.5, 12);            // d = 20; 60 x 100 ref px around the centre
    const double px_m = 1.5 / 300;
    box.extent =
        cv::Rect2d((0.2 - 30 * px_m) * 60, -50 * px_m * 60, 60 * px_m * 60, 100 * px_m * 60);
    scene.occluder = box;
    const cv::Mat on_box = render(calib, scene).masks[2] == 0;
    scene.occluder_static = true;
    lf = render(calib, scene);
    truth = trueDisparity(calib, g, scene.background);
    trueDisparity(calib, g, box).copyTo(truth, on_box);
    band = cv::Mat::zeros(truth.size(), CV_8UC1);
    for (int y = 0; y < truth.rows; ++y) {
      const uchar* row = on_box.ptr<uchar>(y);
      const uchar* first = std::find(row, row + truth.cols, 255);
      if (first == row + truth.cols) continue;
      const int x0 = static_cast<int>(first - row);
      const int x1 = static_cast<int>(std::find(first, row + truth.cols, 0) - row) - 1;
      for (int dx = 4; dx <= 20; ++dx) {
        band.at<uchar>(y, x0 - dx) = 255;
        band.at<uchar>(y, x1 + dx) = 255;
      }
    }
    cv::Mat near_box;
    cv::dilate(on_box, near_box, cv::Mat::ones(49, 49, CV_8UC1));
    clear = interior(truth.size(), 24) & ~near_box;
  }
};

// The fraction of the pixels of `where` whose disparity is within 0.5 px of the truth.
double fractionRight(const cv::Mat& disparity, const cv::Mat& truth, const cv::Mat& where) {
  int right = 0, considered = 0;
  for (int y = 0; y < disparity.rows; ++y) {
    for (int x = 0; x < disparity.cols; ++x) {
      if (!where.at<uchar>(y, x)) continue;
      ++considered;
      const float d = disparity.at<float>(y, x);
      right += d != kInvalidDisparity && std::abs(d - truth.at<float>(y, x)) < 0.5f ? 1 : 0;
    }
  }
  return considered ? static_cast<double>(right) / considered : 0;
}

TEST(DenseMatcher, HalvesMatchTheBackgroundBesideAStaticOccluder) {
  const StaticOccluderCase c;
  ASSERT_EQ(cv::countNonZero(c.band), 2 * 17 * 100);
  DepthOptions o = testOptions();
  o.disp_step = 0.5f;
  // No plane: every label of 4 .. 24 px is a candidate, so only the data term decides.
  std::vector<int> labels;
  for (int l = 8; l <= 48; ++l) labels.push_back(l);
  const DisparityPrior prior =
      gridPrior(c.truth.size(), o, cv::Mat(c.truth.size(), CV_32FC1, kNaN), labels);
  for (const Sampling sampling : {Sampling::kNearest, Sampling::kBilinear}) {
    for (const MatchCost cost : {MatchCost::kVariance, MatchCost::kMedian}) {
      o.sampling = sampling;
      o.cost = cost;
      o.occlusion = OcclusionHandling::kAll;
      const DenseDisparity all = matchDenseCpu(c.g, c.lf.descriptors, c.lf.masks, prior, o);
      o.occlusion = OcclusionHandling::kHalves;
      const DenseDisparity halves = matchDenseCpu(c.g, c.lf.descriptors, c.lf.masks, prior, o);
      const double band_all = fractionRight(all.disparity, c.truth, c.band);
      const double band_halves = fractionRight(halves.disparity, c.truth, c.band);
      const double clear_all = fractionRight(all.disparity, c.truth, c.clear);
      const double clear_halves = fractionRight(halves.disparity, c.truth, c.clear);
      const double error_all = medianError(all.disparity, c.truth, c.clear);
      const double error_halves = medianError(halves.disparity, c.truth, c.clear);
      const std::string what = std::string(toString(sampling)) + " " + toString(cost);
      // Measured: 0.66 .. 0.84 with all rays, 0.999 .. 1 with the halves.
      EXPECT_LT(band_all, 0.9) << what << ": the case is hard for all rays";
      EXPECT_GT(band_halves, 0.98) << what;
      EXPECT_GT(band_halves - band_all, 0.15) << what;
      // Away from the box (measured: >= 0.997 right, median error <= 0.05 px) both do well.
      EXPECT_GT(clear_all, 0.99) << what;
      EXPECT_GT(clear_halves, 0.99) << what;
      EXPECT_LT(error_all, 0.06) << what;
      EXPECT_LT(error_halves, 0.06) << what;
      std::printf(
          "static occluder, %s: right beside the edges %.3f all, %.3f halves; away from the box "
          "%.4f all, %.4f halves, median error %.4f all, %.4f halves\n",
          what.c_str(), band_all, band_halves, clear_all, clear_halves, error_all, error_halves);
    }
  }
}

// Three 16x4 views along x (ref = view 0, x_k = u - k d), every descriptor byte equal to one
// value per pixel, so the costs of ref pixel (12, 1) are known by hand at labels 2 and 4:
//   label 2: bytes 100, 100, 160 -> variance 16 * 2400 / 2 = 19200, median MAD 16 * 60 / 2 = 480
//   label 4: bytes 100, 132, 164 -> variance 16 * 2048 / 2 = 16384, median MAD 16 * 64 / 2 = 512
// so the variance picks 4 and the median (robust to the one outlier) picks 2.
struct HandCase {
  Calibration calib;
  std::unique_ptr<ArrayGeometry> g;
  std::vector<DescriptorImage> desc;
  std::vector<cv::Mat> masks;
  HandCase() {
    std::vector<CameraModel> cams(3);
    std::vector<Eigen::Isometry3d> T(3, Eigen::Isometry3d::Identity());
    for (int k = 0; k < 3; ++k) {
      cams[static_cast<size_t>(k)].resolution = {16, 4};
      cams[static_cast<size_t>(k)].fx = cams[static_cast<size_t>(k)].fy = 10;
      cams[static_cast<size_t>(k)].cx = 8;
      cams[static_cast<size_t>(k)].cy = 2;
      T[static_cast<size_t>(k)].translation() = Eigen::Vector3d(-0.1 * k, 0, 0);
    }
    calib = Calibration(cams, T);
    g = std::make_unique<ArrayGeometry>(calib, 0);
    for (int k = 0; k < 3; ++k) {
      cv::Mat d(4, 16, CV_8UC(16));
      for (int x = 0; x < 16; ++x) {
        for (int y = 0; y < 4; ++y)
          d.at<cv::Vec<uchar, 16>>(y, x) = cv::Vec<uchar, 16>::all(x % 2 ? 0 : 255);
      }
      desc.push_back(d);
      masks.push_back(cv::Mat(4, 16, CV_8UC1, 255));
    }
    set(0, 12, 100);
    set(1, 10, 100);  // label 2
    set(2, 8, 160);
    set(1, 8, 132);  // label 4
    set(2, 4, 164);
  }
  void set(int view, int x, uchar value) {
    desc[static_cast<size_t>(view)].at<cv::Vec<uchar, 16>>(1, x) = cv::Vec<uchar, 16>::all(value);
  }
  DisparityPrior prior(const DepthOptions& o, float mu, std::vector<int> labels) const {
    return gridPrior({16, 4}, o, cv::Mat(4, 16, CV_32FC1, mu), labels);
  }
};

TEST(DenseMatcher, VarianceAndMedianCostsByHand) {
  HandCase c;
  ASSERT_FLOAT_EQ(c.g->warp(2, 0).apply(12, 1, 2).x, 8.0f);
  DepthOptions o = perPixelOptions();
  o.disp_max = 7;
  o.subpixel = false;
  const DisparityPrior prior = c.prior(o, kNaN, {2, 4});
  o.cost = MatchCost::kVariance;
  EXPECT_EQ(matchDenseCpu(*c.g, c.desc, c.masks, prior, o).disparity.at<float>(1, 12), 4.0f);
  o.cost = MatchCost::kMedian;
  const DenseDisparity median = matchDenseCpu(*c.g, c.desc, c.masks, prior, o);
  EXPECT_EQ(median.disparity.at<float>(1, 12), 2.0f);
  EXPECT_EQ(median.rays.at<uchar>(1, 12), 3);
  // Without the third view's ray at label 2 the outlier is gone: both costs pick 2 (n = 2).
  c.masks[2].at<uchar>(1, 8) = 0;
  o.cost = MatchCost::kVariance;
  const DenseDisparity two = matchDenseCpu(*c.g, c.desc, c.masks, prior, o);
  EXPECT_EQ(two.disparity.at<float>(1, 12), 2.0f);
  EXPECT_EQ(two.rays.at<uchar>(1, 12), 2);
}

// Three 16x4 views along x, the reference in the middle (view 1), every descriptor byte equal
// to one value per pixel; at ref pixel (8, 1), label 2 is the truth with view `occluded` seeing
// an occluder (200), label 4 a decoy where all three are alike:
//   label 2: bytes 100 (ref), 100, 200: variance over all 16 * 6666.7 / 2 = 53333, over the
//            clean half 0; median MAD over all 16 * 100 / 2 = 800, over the clean half 0
//   label 4: bytes 100 (ref), 116, 132: variance over all 16 * 512 / 2 = 4096, halves 16 * 128;
//            median MAD over all 16 * 32 / 2 = 256, halves 16 * 16 / 1 = 256
// so all rays pick the decoy and the halves the truth, for both costs.
struct HalvesHandCase {
  Calibration calib;
  std::unique_ptr<ArrayGeometry> g;
  std::vector<DescriptorImage> desc;
  std::vector<cv::Mat> masks;
  explicit HalvesHandCase(int occluded) {
    std::vector<CameraModel> cams(3);
    std::vector<Eigen::Isometry3d> T(3, Eigen::Isometry3d::Identity());
    for (int k = 0; k < 3; ++k) {
      cams[static_cast<size_t>(k)].resolution = {16, 4};
      cams[static_cast<size_t>(k)].fx = cams[static_cast<size_t>(k)].fy = 10;
      cams[static_cast<size_t>(k)].cx = 8;
      cams[static_cast<size_t>(k)].cy = 2;
      T[static_cast<size_t>(k)].translation() = Eigen::Vector3d(-0.1 * k, 0, 0);
    }
    calib = Calibration(cams, T);
    g = std::make_unique<ArrayGeometry>(calib, 1);
    for (int k = 0; k < 3; ++k) {
      cv::Mat d(4, 16, CV_8UC(16));
      for (int x = 0; x < 16; ++x) {
        for (int y = 0; y < 4; ++y)
          d.at<cv::Vec<uchar, 16>>(y, x) = cv::Vec<uchar, 16>::all(x % 2 ? 0 : 255);
      }
      desc.push_back(d);
      masks.push_back(cv::Mat(4, 16, CV_8UC1, 255));
    }
    const int clean = 2 - occluded;
    set(1, 0.0f, 100);  // the reference's own pixel
    set(clean, 2, 100);
    set(occluded, 2, 200);
    set(clean, 4, 116);
    set(occluded, 4, 132);
  }
  // Sets view k's pixel where ref pixel (8, 1) lands at disparity d.
  void set(int view, float d, uchar value) {
    const cv::Point2f x = g->warp(view, 1).apply(8, 1, d);
    desc[static_cast<size_t>(view)].at<cv::Vec<uchar, 16>>(cvRound(x.y), cvRound(x.x)) =
        cv::Vec<uchar, 16>::all(value);
  }
  float disparity(const DepthOptions& o) const {
    const DisparityPrior prior = gridPrior({16, 4}, o, cv::Mat(4, 16, CV_32FC1, kNaN), {2, 4});
    return matchDenseCpu(*g, desc, masks, prior, o).disparity.at<float>(1, 8);
  }
};

TEST(DenseMatcher, HalvesKeepTheCleanSideByHand) {
  DepthOptions o = perPixelOptions();
  o.disp_max = 7;
  o.subpixel = false;
  for (const int occluded : {0, 2}) {  // the left and the right view
    HalvesHandCase c(occluded);
    ASSERT_EQ(c.g->warp(0, 1).apply(8, 1, 2).x, 10.0f) << "view 0 sees ref pixel u at u + d";
    for (const MatchCost cost : {MatchCost::kVariance, MatchCost::kMedian}) {
      o.cost = cost;
      o.occlusion = OcclusionHandling::kAll;
      EXPECT_EQ(c.disparity(o), 4.0f) << toString(cost) << " view " << occluded;
      o.occlusion = OcclusionHandling::kHalves;
      EXPECT_EQ(c.disparity(o), 2.0f) << toString(cost) << " view " << occluded;
    }
    // The reference pixel dynamic: one ray left on each side, so the halves use both, as all
    // rays do; label 2 compares 100 with 200, label 4 116 with 132.
    c.masks[1].at<uchar>(1, 8) = 0;
    for (const OcclusionHandling occlusion :
         {OcclusionHandling::kAll, OcclusionHandling::kHalves}) {
      o.occlusion = occlusion;
      EXPECT_EQ(c.disparity(o), 4.0f) << toString(occlusion);
    }
  }
}

TEST(DenseMatcher, TiesGoToTheSmallerLabelAndThePriorPulls) {
  HandCase c;
  for (auto& d : c.desc) d.reshape(1).setTo(100);  // zero variance at every label
  DepthOptions o = perPixelOptions();
  o.disp_max = 7;
  o.subpixel = false;
  EXPECT_EQ(matchDenseCpu(*c.g, c.desc, c.masks, c.prior(o, kNaN, {4, 2, 6}), o)
                .disparity.at<float>(1, 12),
            2.0f);
  // With a plane at 5.3 px the window 3..7 (R = 3) joins and the label nearest mu wins.
  EXPECT_EQ(
      matchDenseCpu(*c.g, c.desc, c.masks, c.prior(o, 5.3f, {2}), o).disparity.at<float>(1, 12),
      5.0f);
}

TEST(DenseMatcher, TooFewRaysGivesThePrior) {
  // K = 2: where the reference pixel is dynamic only one static ray is left.
  const Calibration calib = rectifiedArray(2);
  const ArrayGeometry g(calib, 0);
  const Scene scene{plane(3.0, 5), std::nullopt};
  LightField lf = render(calib, scene);
  const cv::Rect dynamic(100, 60, 80, 80);
  lf.masks[0](dynamic).setTo(0);
  DepthOptions o = testOptions();
  cv::Mat mean(240, 320, CV_32FC1, cv::Scalar(9.6f));
  mean(cv::Rect(140, 60, 40, 80)).setTo(kNaN);  // right part of the dynamic region: no plane
  const DisparityPrior prior = gridPrior(mean.size(), o, mean, {5, 10, 15});
  const DenseDisparity out = matchDenseCpu(g, lf.descriptors, lf.masks, prior, o);
  for (int y = dynamic.y; y < dynamic.y + dynamic.height; ++y) {
    for (int x = dynamic.x; x < dynamic.x + dynamic.width; ++x) {
      if (x < 140) {
        ASSERT_EQ(out.disparity.at<float>(y, x), 9.6f) << x << "," << y;
        ASSERT_EQ(out.rays.at<uchar>(y, x), 1);  // view 1 sees the pixel at x - 9.6
      } else {
        ASSERT_EQ(out.disparity.at<float>(y, x), kInvalidDisparity) << x << "," << y;
        ASSERT_EQ(out.rays.at<uchar>(y, x), 0);
      }
    }
  }
  // Below, both rays: the data term finds d = 10.
  const cv::Rect below(40, 160, 260, 70);
  EXPECT_LT(medianError(out.disparity(below), cv::Mat(below.size(), CV_32FC1, 10.0f), {}), 0.25);
  EXPECT_EQ(cv::countNonZero(out.rays(below) != 2), 0);
}

TEST(DenseMatcher, DegenerateContentNeverThrows) {
  const Calibration calib = rectifiedArray();
  const ArrayGeometry g(calib, 2);
  const Scene scene{plane(3.0, 6), std::nullopt};
  LightField lf = render(calib, scene);
  DepthOptions o = testOptions();
  cv::Mat mean(240, 320, CV_32FC1, cv::Scalar(10.0f));
  mean(cv::Rect(0, 0, 160, 240)).setTo(kNaN);
  const DisparityPrior prior = gridPrior(mean.size(), o, mean, {4, 10, 30});
  const cv::Mat inner = interior(mean.size(), 4);
  const cv::Mat truth(mean.size(), CV_32FC1, cv::Scalar(10.0f));

  // A missing view: all-zero mask and no descriptors.
  {
    std::vector<DescriptorImage> desc = lf.descriptors;
    std::vector<cv::Mat> masks = lf.masks;
    desc[4] = DescriptorImage();
    masks[4] = cv::Mat::zeros(240, 320, CV_8UC1);
    const DenseDisparity out = matchDenseCpu(g, desc, masks, prior, o);
    double valid = 0;
    EXPECT_LT(medianError(out.disparity, truth, inner, &valid), 0.25);
    EXPECT_GT(valid, 0.99);
    double max_rays;
    cv::minMaxLoc(out.rays, nullptr, &max_rays);
    EXPECT_EQ(max_rays, 4);
  }
  // Everything dynamic: the prior where there is one, invalid elsewhere; no rays.
  {
    std::vector<cv::Mat> masks(5, cv::Mat::zeros(240, 320, CV_8UC1));
    const DenseDisparity out = matchDenseCpu(g, lf.descriptors, masks, prior, o);
    EXPECT_EQ(cv::countNonZero(out.rays), 0);
    EXPECT_EQ(cv::countNonZero(out.disparity(cv::Rect(0, 0, 160, 240)) != kInvalidDisparity), 0);
    EXPECT_EQ(cv::countNonZero(out.disparity(cv::Rect(160, 0, 160, 240)) != 10.0f), 0);
  }
  // No texture: flat images have flat descriptors; static pixels are invalid.
  {
    const DescriptorImage flat = computeDescriptorsCpu(cv::Mat(240, 320, CV_8UC1, 77));
    const std::vector<DescriptorImage> desc(5, flat);
    const DenseDisparity out = matchDenseCpu(g, desc, lf.masks, prior, o);
    EXPECT_EQ(cv::countNonZero(out.disparity != kInvalidDisparity), 0);
    EXPECT_EQ(cv::countNonZero(out.rays), 0);
    // With the texture test off every candidate costs 0: the prior picks its plane (or the
    // smallest grid label where there is none).
    o.match_texture = 0;
    o.subpixel = false;
    const DenseDisparity untested = matchDenseCpu(g, desc, lf.masks, prior, o);
    EXPECT_EQ(untested.disparity.at<float>(100, 200), 10.0f);
    EXPECT_EQ(untested.disparity.at<float>(100, 100), 4.0f);
  }
  // An empty grid and a prior mean of NaN: nothing to try, all invalid.
  {
    DisparityPrior none;
    none.mean = cv::Mat(240, 320, CV_32FC1, kNaN);
    const DenseDisparity out = matchDenseCpu(g, lf.descriptors, lf.masks, none, o);
    EXPECT_EQ(cv::countNonZero(out.disparity != kInvalidDisparity), 0);
  }
}

TEST(DenseMatcher, RejectsInputsThatDoNotFit) {
  const Calibration calib = rectifiedArray(2);
  const ArrayGeometry g(calib, 0);
  const LightField lf = render(calib, Scene{plane(3.0, 7), std::nullopt});
  const DepthOptions o = testOptions();
  const DisparityPrior prior = gridPrior({320, 240}, o, cv::Mat(240, 320, CV_32FC1, kNaN), {1, 2});
  auto run = [&](std::vector<DescriptorImage> d, std::vector<cv::Mat> m, DisparityPrior p,
                 DepthOptions opt) { matchDenseCpu(g, d, m, p, opt); };
  EXPECT_NO_THROW(run(lf.descriptors, lf.masks, prior, o));
  EXPECT_THROW(run({lf.descriptors[0]}, lf.masks, prior, o), std::invalid_argument);
  EXPECT_THROW(run(lf.descriptors, {lf.masks[0]}, prior, o), std::invalid_argument);
  EXPECT_THROW(run(lf.descriptors, {lf.masks[0], lf.masks[1](cv::Rect(0, 0, 100, 100))}, prior, o),
               std::invalid_argument);
  EXPECT_THROW(run(lf.descriptors, {lf.masks[0], cv::Mat(240, 320, CV_32FC1)}, prior, o),
               std::invalid_argument);
  EXPECT_THROW(run({lf.descriptors[0], DescriptorImage()}, lf.masks, prior, o),
               std::invalid_argument)
      << "empty descriptors with static pixels";
  EXPECT_THROW(run({lf.descriptors[0], cv::Mat(240, 320, CV_8UC1)}, lf.masks, prior, o),
               std::invalid_argument);
  DisparityPrior bad = prior;
  bad.mean = cv::Mat(120, 160, CV_32FC1);
  EXPECT_THROW(run(lf.descriptors, lf.masks, bad, o), std::invalid_argument);
  bad = prior;
  bad.grid_cols += 1;
  EXPECT_THROW(run(lf.descriptors, lf.masks, bad, o), std::invalid_argument);
  bad = prior;
  bad.grid.convertTo(bad.grid, CV_32SC1);
  EXPECT_THROW(run(lf.descriptors, lf.masks, bad, o), std::invalid_argument);
  DepthOptions bad_options = o;
  bad_options.disp_step = 0;
  EXPECT_THROW(run(lf.descriptors, lf.masks, prior, bad_options), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// The OpenCL kernel against the CPU reference.

std::unique_ptr<ComputeContext>& sharedContext() {
  static std::unique_ptr<ComputeContext> context = ComputeContext::create();
  return context;
}

// A generic array (sizes, intrinsics, rotations), a slanted background, a dynamic occluder and
// a partial reference mask; the prior has a plane on part of the image and NaN elsewhere.
struct GenericCase {
  Calibration calib = irregularArray();
  ArrayGeometry g{calib, 1};
  Scene scene;
  LightField lf;
  DisparityPrior prior;
  DepthOptions o = testOptions();
  GenericCase() {
    scene.background = slantedPlane(2.5, -0.4, 0.15, 8);
    Surface strip = plane(1.4, 9);
    strip.extent = cv::Rect2d(-6, -8, 9, 10);
    scene.occluder = strip;
    lf = render(calib, scene);
    lf.masks[1](cv::Rect(30, 170, 60, 40)).setTo(0);  // a dynamic patch of static background
    const cv::Mat truth = trueDisparity(calib, g, scene.background);
    cv::Mat mean = truth + 0.35f;
    mean(cv::Rect(200, 0, 100, 220)).setTo(kNaN);
    prior = cellPrior(truth, o, mean);
  }
};

void expectBitExact(const DenseDisparity& cl, const DenseDisparity& cpu, const char* what) {
  ASSERT_EQ(cl.disparity.size(), cpu.disparity.size());
  ASSERT_EQ(cl.disparity.type(), CV_32FC1);
  ASSERT_EQ(cl.rays.type(), CV_8UC1);
  EXPECT_EQ(differingPixels(cl.disparity, cpu.disparity), 0) << what;
  EXPECT_EQ(cv::countNonZero(cl.rays != cpu.rays), 0) << what;
}

// Bilinear: the same float operations in the same order, so we expect equality; the stated
// tolerance is 1e-3 px at 99.9 % of the pixels (a device rounding differently may flip a near
// tie).
void expectClose(const DenseDisparity& cl, const DenseDisparity& cpu, const std::string& what) {
  ASSERT_EQ(cl.disparity.size(), cpu.disparity.size());
  int off = 0;
  for (size_t i = 0; i < cpu.disparity.total(); ++i) {
    off += std::abs(cl.disparity.ptr<float>()[i] - cpu.disparity.ptr<float>()[i]) > 1e-3f;
  }
  EXPECT_LE(off, static_cast<int>(cpu.disparity.total() / 1000)) << what;
  std::printf("%s on %s: %d pixels differ in their bits, %d by > 1e-3 px\n", what.c_str(),
              sharedContext()->deviceName().c_str(), differingPixels(cl.disparity, cpu.disparity),
              off);
}

constexpr OcclusionHandling kOcclusionModes[] = {OcclusionHandling::kAll,
                                                 OcclusionHandling::kHalves};

// The kernel against the CPU reference in every occlusion mode, sampling and cost, with and
// without subsampling: bit for bit with nearest sampling, within expectClose() with bilinear;
// `check(cpu, what)` sees each CPU result.
template <typename Check>
void expectKernelEqualsCpuInEveryMode(DenseMatchKernel& kernel, const ArrayGeometry& g,
                                      const LightField& lf, const DisparityPrior& prior,
                                      DepthOptions o, const std::string& label, Check&& check) {
  for (const bool subsampling : {false, true}) {
    for (const OcclusionHandling occlusion : kOcclusionModes) {
      for (const Sampling sampling : {Sampling::kNearest, Sampling::kBilinear}) {
        for (const MatchCost cost : {MatchCost::kVariance, MatchCost::kMedian}) {
          o.subsampling = subsampling;
          o.occlusion = occlusion;
          o.sampling = sampling;
          o.cost = cost;
          const std::string what = label + ", " + toString(sampling) + " " + toString(cost) + " " +
                                   toString(occlusion) + (subsampling ? ", subsampled" : "");
          const DenseDisparity cpu = matchDenseCpu(g, lf.descriptors, lf.masks, prior, o);
          const DenseDisparity cl = kernel.match(g, lf.descriptors, lf.masks, prior, o);
          if (sampling == Sampling::kNearest) {
            expectBitExact(cl, cpu, what.c_str());
          } else {
            expectClose(cl, cpu, what);
          }
          check(cpu, what);
        }
      }
    }
  }
}

TEST(DenseMatchKernel, EqualsTheCpuBitForBitWithNearestSampling) {
  SKIP_WITHOUT_OPENCL();
  GenericCase c;
  DenseMatchKernel kernel(*sharedContext());
  for (const OcclusionHandling occlusion : kOcclusionModes) {
    for (const MatchCost cost : {MatchCost::kVariance, MatchCost::kMedian}) {
      c.o.occlusion = occlusion;
      c.o.cost = cost;
      c.o.sampling = Sampling::kNearest;
      const DenseDisparity cpu = matchDenseCpu(c.g, c.lf.descriptors, c.lf.masks, c.prior, c.o);
      const DenseDisparity cl = kernel.match(c.g, c.lf.descriptors, c.lf.masks, c.prior, c.o);
      expectBitExact(cl, cpu, (std::string(toString(cost)) + " " + toString(occlusion)).c_str());
      // Sanity: most pixels got a disparity from the data term.
      EXPECT_GT(cv::countNonZero(cpu.rays >= 2), static_cast<int>(cpu.rays.total() * 0.8));
    }
  }
  // Again with other options on the same buffers (they are reused), and without sub-pixel.
  c.o.cost = MatchCost::kVariance;
  c.o.subpixel = false;
  c.o.sigma = 2.5f;
  c.o.disp_step = 0.5f;
  c.prior = cellPrior(trueDisparity(c.calib, c.g, c.scene.background), c.o, c.prior.mean);
  expectBitExact(kernel.match(c.g, c.lf.descriptors, c.lf.masks, c.prior, c.o),
                 matchDenseCpu(c.g, c.lf.descriptors, c.lf.masks, c.prior, c.o), "step 0.5");
  c.o.subsampling = true;
  expectBitExact(kernel.match(c.g, c.lf.descriptors, c.lf.masks, c.prior, c.o),
                 matchDenseCpu(c.g, c.lf.descriptors, c.lf.masks, c.prior, c.o), "subsampled");
}

TEST(DenseMatchKernel, EqualsTheCpuWithBilinearSampling) {
  SKIP_WITHOUT_OPENCL();
  GenericCase c;
  DenseMatchKernel kernel(*sharedContext());
  c.o.sampling = Sampling::kBilinear;
  for (const OcclusionHandling occlusion : kOcclusionModes) {
    for (const MatchCost cost : {MatchCost::kVariance, MatchCost::kMedian}) {
      c.o.occlusion = occlusion;
      c.o.cost = cost;
      expectClose(kernel.match(c.g, c.lf.descriptors, c.lf.masks, c.prior, c.o),
                  matchDenseCpu(c.g, c.lf.descriptors, c.lf.masks, c.prior, c.o),
                  std::string("bilinear ") + toString(cost) + " " + toString(occlusion));
    }
  }
}

TEST(DenseMatchKernel, EqualsTheCpuBesideAStaticOccluder) {
  SKIP_WITHOUT_OPENCL();
  const StaticOccluderCase c;
  DenseMatchKernel kernel(*sharedContext());
  DepthOptions o = testOptions();
  const DisparityPrior prior = cellPrior(c.truth, o, c.truth + 0.3f);
  expectKernelEqualsCpuInEveryMode(kernel, c.g, c.lf, prior, o, "static occluder",
                                   [](const DenseDisparity&, const std::string&) {});
  // The rule by hand, both sides, and its fallback (one ray on each side).
  for (const int occluded : {0, 2}) {
    HalvesHandCase h(occluded);
    h.masks[1].at<uchar>(1, 9) = 0;
    const DisparityPrior hand_prior =
        gridPrior({16, 4}, o, cv::Mat(4, 16, CV_32FC1, kNaN), {1, 2, 3, 4, 5});
    for (const MatchCost cost : {MatchCost::kVariance, MatchCost::kMedian}) {
      o.cost = cost;
      o.sampling = Sampling::kNearest;
      o.occlusion = OcclusionHandling::kHalves;
      expectBitExact(kernel.match(*h.g, h.desc, h.masks, hand_prior, o),
                     matchDenseCpu(*h.g, h.desc, h.masks, hand_prior, o), "by hand");
    }
  }
}

// A slanted plane with a strip in front, seen by `views` cameras, dynamic patches of static
// background in two views: the kernel must equal the CPU in every mode, and at least half of the
// pixels must have `min_rays` static rays (so that the path named in the test is taken).
void expectKernelEqualsCpuOnAnArray(int views, int reference, int patched_a, int patched_b,
                                    uint64_t seed, int min_rays, const std::string& what) {
  const Calibration calib = rectifiedArray(views);
  const ArrayGeometry g(calib, reference);
  Scene scene;
  scene.background = slantedPlane(3.0, 0.3, -0.1, seed);
  Surface strip = plane(1.4, seed + 1);
  strip.extent = cv::Rect2d(-6, -8, 9, 10);
  scene.occluder = strip;
  LightField lf = render(calib, scene);
  lf.masks[static_cast<size_t>(patched_a)](cv::Rect(40, 60, 70, 50)).setTo(0);
  lf.masks[static_cast<size_t>(patched_b)](cv::Rect(200, 100, 60, 80)).setTo(0);
  DepthOptions o = testOptions();
  const cv::Mat truth = trueDisparity(calib, g, scene.background);
  cv::Mat mean = truth + 0.35f;
  mean(cv::Rect(0, 0, 80, 120)).setTo(kNaN);
  const DisparityPrior prior = cellPrior(truth, o, mean);
  DenseMatchKernel kernel(*sharedContext());
  expectKernelEqualsCpuInEveryMode(
      kernel, g, lf, prior, o, what, [min_rays](const DenseDisparity& cpu, const std::string& w) {
        EXPECT_GT(cv::countNonZero(cpu.rays >= min_rays), static_cast<int>(cpu.rays.total() / 2))
            << w;
      });
}

// Nine views: the CPU matcher warps the views that move with d four at a time (here two groups),
// and the halves hold five rays each, so that the median's general path (a sort) runs too.
TEST(DenseMatchKernel, EqualsTheCpuWithNineViews) {
  SKIP_WITHOUT_OPENCL();
  expectKernelEqualsCpuOnAnArray(9, 4, 2, 7, 11, 5, "nine views");
}

// Six views: five move with d, one full group of four and a partial group of one, which the CPU
// matcher casts on separate paths (the full group's mask offsets and view bits four at a time).
TEST(DenseMatchKernel, EqualsTheCpuWithSixViews) {
  SKIP_WITHOUT_OPENCL();
  expectKernelEqualsCpuOnAnArray(6, 2, 1, 5, 13, 4, "six views");
}

TEST(DenseMatchKernel, EqualsTheCpuOnDegenerateInput) {
  SKIP_WITHOUT_OPENCL();
  DenseMatchKernel kernel(*sharedContext());
  // See-through strip; a missing view (empty descriptors); everything dynamic; no texture; K = 2.
  const OccluderCase c;
  DepthOptions o = testOptions();
  cv::Mat mean = c.truth.clone();
  mean(cv::Rect(0, 0, 100, 240)).setTo(kNaN);
  const DisparityPrior prior = gridPrior(c.truth.size(), o, mean, {0, 9, 10, 11, 20, 40});
  expectBitExact(kernel.match(c.g, c.lf.descriptors, c.lf.masks, prior, o),
                 matchDenseCpu(c.g, c.lf.descriptors, c.lf.masks, prior, o), "occluder");

  std::vector<DescriptorImage> desc = c.lf.descriptors;
  std::vector<cv::Mat> masks = c.lf.masks;
  desc[0] = DescriptorImage();
  masks[0] = cv::Mat::zeros(240, 320, CV_8UC1);
  expectBitExact(kernel.match(c.g, desc, masks, prior, o),
                 matchDenseCpu(c.g, desc, masks, prior, o), "missing view");

  const std::vector<cv::Mat> dynamic(5, cv::Mat::zeros(240, 320, CV_8UC1));
  expectBitExact(kernel.match(c.g, c.lf.descriptors, dynamic, prior, o),
                 matchDenseCpu(c.g, c.lf.descriptors, dynamic, prior, o), "all dynamic");

  const std::vector<DescriptorImage> flat(
      5, computeDescriptorsCpu(cv::Mat(240, 320, CV_8UC1, cv::Scalar(50))));
  expectBitExact(kernel.match(c.g, flat, c.lf.masks, prior, o),
                 matchDenseCpu(c.g, flat, c.lf.masks, prior, o), "no texture");

  const Calibration pair = rectifiedArray(2);
  const ArrayGeometry g2(pair, 0);
  LightField lf2 = render(pair, Scene{plane(3.0, 5), std::nullopt});
  lf2.masks[0](cv::Rect(100, 60, 80, 80)).setTo(0);
  expectBitExact(kernel.match(g2, lf2.descriptors, lf2.masks, prior, o),
                 matchDenseCpu(g2, lf2.descriptors, lf2.masks, prior, o), "K = 2");

  DisparityPrior bad = prior;
  bad.grid_rows = 0;
  EXPECT_THROW(kernel.match(c.g, c.lf.descriptors, c.lf.masks, bad, o), std::invalid_argument);
}

}  // namespace
}  // namespace lfslam
