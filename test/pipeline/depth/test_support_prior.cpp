// SPDX-License-Identifier: GPL-3.0-or-later
// Support points and the disparity prior on exact synthetic light fields (synthetic_light_field.h):
// known planes give known disparities, an occluder must be seen through with the other views.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "pipeline/depth/descriptors.h"
#include "pipeline/depth/disparity_prior.h"
#include "pipeline/depth/support_points.h"
#include "test/support/synthetic_light_field.h"

namespace lfslam {
namespace {

constexpr int kViews = 5;
constexpr int kReference = 2;
const cv::Size kSize(320, 240);
constexpr double kFocal = 300, kBaseline = 0.1;  // S = 30 px m: d = 30 / z

struct Scene {
  Calibration calibration;
  ArrayGeometry geometry;
  synthetic::LightField light_field;
  std::vector<DescriptorImage> descriptors;
};

// Renders `planes` seen by a rectified array of `views` cameras (reference `reference`), with
// camera noise of `noise_sigma` grey levels, and computes the descriptors.
Scene makeScene(const std::vector<synthetic::TexturedPlane>& planes, int views = kViews,
                int reference = kReference, double noise_sigma = 0) {
  Calibration calib = synthetic::rectifiedArray(views, kSize, kFocal, kBaseline);
  std::vector<int> cameras;
  for (int k = 0; k < views; ++k) cameras.push_back(k);
  ArrayGeometry geometry(calib, reference);
  synthetic::LightField lf = synthetic::render(calib, cameras, reference, planes);
  if (noise_sigma > 0) synthetic::addNoise(lf, noise_sigma, 42);
  std::vector<DescriptorImage> descriptors;
  for (const cv::Mat& image : lf.images) descriptors.push_back(computeDescriptorsCpu(image));
  return {std::move(calib), std::move(geometry), std::move(lf), std::move(descriptors)};
}

SupportPointSet support(const Scene& s, const DepthOptions& options = {}) {
  return findSupportPoints(s.geometry, s.descriptors, s.light_field.static_masks, options);
}

int countSource(const SupportPointSet& set, SupportSource source) {
  return static_cast<int>(std::count_if(set.points.begin(), set.points.end(),
                                        [&](const SupportPoint& p) { return p.source == source; }));
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

std::vector<short> cellLabels(const DisparityPrior& prior, int cell) {
  const short* row = prior.grid.ptr<short>(cell);
  return std::vector<short>(row + 1, row + 1 + row[0]);
}

TEST(SupportPoints, FrontoParallelPlaneGivesItsDisparity) {
  const double d_true = 17.4;  // Not a label: needs the sub-pixel refinement.
  const Scene s = makeScene({synthetic::frontoParallel(30 / d_true, synthetic::noiseTexture(1))});
  const SupportPointSet set = support(s);
  EXPECT_EQ(set.candidates, 63 * 47) << "every grid pixel is static and textured";
  EXPECT_GT(set.from_reference, set.candidates * 8 / 10);
  EXPECT_EQ(set.from_other_views, 0) << "nothing is dynamic in the reference";
  double worst = 0;
  for (const SupportPoint& p : set.points) {
    if (p.source == SupportSource::kReference) worst = std::max(worst, std::abs(p.d - d_true));
  }
  EXPECT_LT(worst, 0.5);
  // The four corners span the image; border points between them on request.
  EXPECT_EQ(countSource(set, SupportSource::kCorner), 4);
  DepthOptions bordered;
  bordered.support_border_cells = 10;  // every 50 px: 7 + 5 + 7 + 5 segments on 320 x 240
  const SupportPointSet with_border = support(s, bordered);
  EXPECT_EQ(countSource(with_border, SupportSource::kCorner), 24);
  for (const SupportPoint& p : with_border.points) {
    if (p.source == SupportSource::kCorner) {
      EXPECT_TRUE(p.u == 0 || p.v == 0 || p.u == 319 || p.v == 239) << p.u << "," << p.v;
    }
  }
  for (const cv::Point2f c :
       {cv::Point2f(0, 0), cv::Point2f(319, 0), cv::Point2f(0, 239), cv::Point2f(319, 239)}) {
    EXPECT_TRUE(std::any_of(set.points.begin(), set.points.end(),
                            [&](const SupportPoint& p) {
                              return p.source == SupportSource::kCorner && p.u == c.x &&
                                     p.v == c.y && std::abs(p.d - d_true) < 0.5;
                            }))
        << "corner " << c;
  }
  std::printf("fronto-parallel d=%.1f: %d candidates, %d kept, %d inconsistent, worst %.3f px\n",
              d_true, set.candidates, set.from_reference, set.removed_inconsistent, worst);
}

TEST(DisparityPrior, SlantedPlaneMeanFollowsThePlane) {
  // A plane through z = 2 m on the axis, turned 35 degrees about y and 15 about x: d from ~11 to
  // ~21 px across the image.
  synthetic::TexturedPlane plane = synthetic::frontoParallel(2.0, synthetic::noiseTexture(2));
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(0.26, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  plane.axis_u = R * Eigen::Vector3d::UnitX();
  plane.axis_v = R * Eigen::Vector3d::UnitY();
  plane.origin = Eigen::Vector3d(0, 0, 2.0) - 512 * plane.texel_m * (plane.axis_u + plane.axis_v);
  const Scene s = makeScene({plane});
  const DepthOptions options;
  const SupportPointSet set = support(s, options);
  const DisparityPrior prior =
      buildDisparityPrior(s.geometry, set, s.descriptors, s.light_field.static_masks, options);
  ASSERT_FALSE(prior.plane_sweep_fallback);
  EXPECT_FALSE(prior.triangles.empty());
  ASSERT_EQ(prior.mean.type(), CV_32FC1);
  ASSERT_EQ(prior.mean.size(), kSize);
  std::vector<double> errors;
  int nan = 0;
  const cv::Mat& depth = s.light_field.background_depth[kReference];
  double d_lo = 1e9, d_hi = 0;
  for (int y = 0; y < kSize.height; ++y) {
    for (int x = 0; x < kSize.width; ++x) {
      const float mu = prior.mean.at<float>(y, x);
      const double d_true = 30.0 / depth.at<float>(y, x);
      d_lo = std::min(d_lo, d_true), d_hi = std::max(d_hi, d_true);
      if (std::isnan(mu)) {
        ++nan;
        continue;
      }
      errors.push_back(std::abs(mu - d_true));
    }
  }
  EXPECT_GT(d_hi - d_lo, 8) << "the plane must really be slanted";
  EXPECT_EQ(nan, 0) << "the border points make the triangulation cover the image";
  const double med = median(errors);
  std::vector<double> sorted = errors;
  std::sort(sorted.begin(), sorted.end());
  const double p95 = sorted[sorted.size() * 95 / 100];
  EXPECT_LT(med, 0.15);
  EXPECT_LT(p95, 0.6);
  // The grid offers the true label in (nearly) every cell.
  int cells_with_truth = 0;
  for (int cell = 0; cell < prior.grid_rows * prior.grid_cols; ++cell) {
    const int cx = std::min(kSize.width - 1, (cell % prior.grid_cols) * 20 + 10);
    const int cy = std::min(kSize.height - 1, (cell / prior.grid_cols) * 20 + 10);
    const short truth = static_cast<short>(std::lround(30.0 / depth.at<float>(cy, cx)));
    const std::vector<short> labels = cellLabels(prior, cell);
    if (std::find(labels.begin(), labels.end(), truth) != labels.end()) ++cells_with_truth;
  }
  EXPECT_GE(cells_with_truth, prior.grid_rows * prior.grid_cols * 95 / 100);
  std::printf(
      "slanted d %.1f..%.1f: %d points, %zu triangles, mean error median %.3f p95 %.3f px,"
      " true label in %d/%d cells\n",
      d_lo, d_hi, set.from_reference, prior.triangles.size(), med, p95, cells_with_truth,
      prior.grid_rows * prior.grid_cols);
}

TEST(DisparityPrior, GridLayoutAndLabels) {
  const Scene s = makeScene({synthetic::frontoParallel(1.5, synthetic::noiseTexture(3))});  // d 20
  DepthOptions options;
  const SupportPointSet set = support(s, options);
  const DisparityPrior prior =
      buildDisparityPrior(s.geometry, set, s.descriptors, s.light_field.static_masks, options);
  EXPECT_EQ(prior.grid_cols, 16);
  EXPECT_EQ(prior.grid_rows, 12);
  ASSERT_EQ(prior.grid.type(), CV_16SC1);
  ASSERT_EQ(prior.grid.rows, 16 * 12);
  ASSERT_EQ(prior.grid.cols, 1 + kMaxGridCandidates);
  for (int cell = 0; cell < prior.grid.rows; ++cell) {
    const std::vector<short> labels = cellLabels(prior, cell);
    EXPECT_TRUE(std::is_sorted(labels.begin(), labels.end()));
    EXPECT_EQ(std::adjacent_find(labels.begin(), labels.end()), labels.end()) << "unique";
    // d = 20 and its +-1 px neighbours, nothing else on a single plane.
    EXPECT_EQ(labels, (std::vector<short>{19, 20, 21})) << "cell " << cell;
  }
  for (const auto& t : prior.triangles)
    for (const int i : t) EXPECT_TRUE(i >= 0 && i < static_cast<int>(set.points.size()));

  // A non-finite point is ignored and the triangles still index the given points.
  SupportPointSet with_nan = set;
  with_nan.points.insert(with_nan.points.begin(), {std::nanf(""), 10, 20});
  const DisparityPrior skipped =
      buildDisparityPrior(s.geometry, with_nan, s.descriptors, s.light_field.static_masks, options);
  ASSERT_EQ(skipped.triangles.size(), prior.triangles.size());
  for (size_t t = 0; t < prior.triangles.size(); ++t)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(skipped.triangles[t][c], prior.triangles[t][c] + 1);
  EXPECT_EQ(cv::norm(skipped.mean, prior.mean, cv::NORM_INF), 0);

  // A finer step: labels of 0.5 px, +-1 px around the nearest label.
  options.disp_step = 0.5f;
  const DisparityPrior fine = buildDisparityPrior(s.geometry, support(s, options), s.descriptors,
                                                  s.light_field.static_masks, options);
  EXPECT_EQ(cellLabels(fine, 50), (std::vector<short>{38, 39, 40, 41, 42}));
}

// The prior's mean as disparity_prior.h defines it: each triangle in turn (the later one wins on
// shared edges) over its whole bounding box, a pixel taken where all three barycentric weights
// are >= -1e-7, the plane's value.
cv::Mat meanByDefinition(const std::vector<SupportPoint>& points,
                         const std::vector<std::array<int, 3>>& triangles, cv::Size size) {
  cv::Mat mean(size, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  auto edge = [](double px, double py, double qx, double qy, double x, double y) {
    return (qx - px) * (y - py) - (qy - py) * (x - px);
  };
  for (const auto& t : triangles) {
    const SupportPoint &a = points[static_cast<size_t>(t[0])],
                       &b = points[static_cast<size_t>(t[1])],
                       &c = points[static_cast<size_t>(t[2])];
    const double ux1 = b.u - a.u, vy1 = b.v - a.v, dd1 = b.d - a.d;
    const double ux2 = c.u - a.u, vy2 = c.v - a.v, dd2 = c.d - a.d;
    const double det = ux1 * vy2 - ux2 * vy1;
    if (!(std::abs(det) > 1e-9)) continue;
    const double alpha = (dd1 * vy2 - dd2 * vy1) / det, beta = (ux1 * dd2 - ux2 * dd1) / det;
    const double gamma = a.d - alpha * a.u - beta * a.v;
    const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({a.u, b.u, c.u}))));
    const int x1 =
        std::min(size.width - 1, static_cast<int>(std::floor(std::max({a.u, b.u, c.u}))));
    const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({a.v, b.v, c.v}))));
    const int y1 =
        std::min(size.height - 1, static_cast<int>(std::floor(std::max({a.v, b.v, c.v}))));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const double w0 = edge(b.u, b.v, c.u, c.v, x, y) / det;
        const double w1 = edge(c.u, c.v, a.u, a.v, x, y) / det;
        const double w2 = edge(a.u, a.v, b.u, b.v, x, y) / det;
        if (w0 < -1e-7 || w1 < -1e-7 || w2 < -1e-7) continue;
        mean.at<float>(y, x) = static_cast<float>(alpha * x + beta * y + gamma);
      }
    }
  }
  return mean;
}

// Bit for bit the definition (the prior fills rows in parallel bands and skips the parts of a
// row outside the triangle): random points at sub-pixel and integer positions, near-horizontal
// and near-vertical edges, slivers, points on the border and outside the image.
TEST(DisparityPrior, MeanIsItsDefinitionBitForBit) {
  const Scene s = makeScene({synthetic::frontoParallel(1.5, synthetic::noiseTexture(3))});
  cv::RNG rng(17);
  for (int round = 0; round < 4; ++round) {
    SupportPointSet set;
    const int n = round == 0 ? 40 : 600;
    for (int i = 0; i < n; ++i) {
      float u = static_cast<float>(rng.uniform(-5.0, kSize.width + 5.0));
      float v = static_cast<float>(rng.uniform(-5.0, kSize.height + 5.0));
      if (round == 1) u = std::round(u), v = std::round(v);                   // on pixels
      if (round == 2 && i % 3 == 0) v = std::round(v / 20) * 20 + 1e-3f * i;  // flat edges
      if (round == 3 && i % 3 == 0) u = std::round(u / 20) * 20 + 1e-4f * i;  // steep edges
      set.points.push_back({u, v, static_cast<float>(rng.uniform(2.0, 40.0))});
    }
    const DisparityPrior prior =
        buildDisparityPrior(s.geometry, set, s.descriptors, s.light_field.static_masks, {});
    ASSERT_GT(prior.triangles.size(), 10u);
    const cv::Mat expected = meanByDefinition(set.points, prior.triangles, kSize);
    int differing = 0;
    for (int i = 0; i < static_cast<int>(expected.total()); ++i)
      differing += std::memcmp(prior.mean.ptr<float>() + i, expected.ptr<float>() + i, 4) != 0;
    EXPECT_EQ(differing, 0) << "round " << round;
  }
}

// A textured box at 1 m (0.3 m wide: 90 px in the reference) in front of a background at 3 m,
// with camera noise.
Scene boxScene(bool dynamic) {
  return makeScene(
      {synthetic::frontoParallel(3.0, synthetic::noiseTexture(4)),
       synthetic::rectangle(1.0, 0.0, 0.0, 0.3, 0.3, synthetic::noiseTexture(5), dynamic)},
      kViews, kReference, 2.0);
}
// The box as an occluder ("person", dynamic in every view).
Scene occluderScene() { return boxScene(true); }

TEST(SupportPoints, StaticOcclusionBoundariesGiveFewOutliers) {
  // The box static: background pixels beside it are hidden in one neighbour; the left-right
  // check must catch the wrong matches there.
  const Scene s = boxScene(false);
  const SupportPointSet set = support(s);
  const cv::Mat& depth = s.light_field.background_depth[kReference];
  int wrong = 0;
  for (const SupportPoint& p : set.points) {
    if (p.source != SupportSource::kReference) continue;
    if (std::abs(p.d - 30 / depth.at<float>(cvRound(p.v), cvRound(p.u))) > 1) ++wrong;
  }
  EXPECT_GT(set.from_reference, set.candidates * 9 / 10);
  EXPECT_LE(wrong, set.from_reference / 200);
  std::printf("static box: %d of %d points more than 1 px off\n", wrong, set.from_reference);
}

TEST(SupportPoints, RepetitiveTextureIsAmbiguous) {
  // Vertical stripes of period 8 px and camera noise: every eighth disparity fits as well, the
  // ratio test must reject (nearly) all.
  cv::Mat stripes(64, 1024, CV_8UC1);
  for (int x = 0; x < stripes.cols; ++x)
    stripes.col(x).setTo(cv::saturate_cast<uchar>(128 + 100 * std::sin(x * 2 * CV_PI / 8)));
  const Scene s = makeScene({synthetic::frontoParallel(1.5, stripes)}, kViews, kReference, 3.0);
  const SupportPointSet set = support(s);
  EXPECT_GT(set.candidates, 1000);
  EXPECT_LE(set.from_reference, set.candidates / 50);
  std::printf("stripes: %d of %d candidates kept\n", set.from_reference, set.candidates);
}

TEST(SupportPoints, OtherViewsSeeBehindTheOccluder) {
  const Scene s = occluderScene();
  const cv::Mat& ref_mask = s.light_field.static_masks[kReference];
  ASSERT_GT(cv::countNonZero(ref_mask == 0), 80 * 80);  // 90 x 90 px occluded
  const SupportPointSet set = support(s);
  int behind = 0, deep_behind = 0;
  double worst_other = 0, worst_ref = 0;
  for (const SupportPoint& p : set.points) {
    const int x = cvRound(p.u), y = cvRound(p.v);
    if (p.source == SupportSource::kReference) {
      EXPECT_EQ(ref_mask.at<uchar>(y, x), 255) << "a reference point on the occluder";
      worst_ref = std::max(worst_ref, std::abs(p.d - 10.0));
    } else if (p.source == SupportSource::kOtherViews) {
      ++behind;
      EXPECT_EQ(ref_mask.at<uchar>(y, x), 0) << "other-view points only behind the occluder";
      worst_other = std::max(worst_other, std::abs(p.d - 10.0));
      if (std::abs(p.u - 159.5) < 35 && std::abs(p.v - 119.5) < 35) ++deep_behind;
    }
  }
  EXPECT_LT(worst_ref, 1.0) << "reference points are on the background (d 10), not the occluder";
  EXPECT_LT(worst_other, 0.5);
  EXPECT_EQ(behind, set.from_other_views);
  EXPECT_GE(behind, 40);
  EXPECT_GT(deep_behind, 10) << "not only at the occluder's rim";
  EXPECT_GT(set.removed_duplicate, 0) << "several other views see the same background";
  std::printf(
      "occluder: %d reference points (worst %.3f px), %d behind it (worst %.3f px, %d "
      "deep), %d duplicates, %d inconsistent removed\n",
      set.from_reference, worst_ref, behind, worst_other, deep_behind, set.removed_duplicate,
      set.removed_inconsistent);

  // The prior behind the occluder is the background plane.
  const DisparityPrior prior =
      buildDisparityPrior(s.geometry, set, s.descriptors, s.light_field.static_masks, {});
  std::vector<double> errors;
  for (int y = 0; y < kSize.height; ++y)
    for (int x = 0; x < kSize.width; ++x)
      if (ref_mask.at<uchar>(y, x) == 0)
        errors.push_back(std::abs(prior.mean.at<float>(y, x) - 10));
  EXPECT_LT(median(errors), 0.3);
}

// An image with the content of `m` in a view into a larger one: rows not continuous.
cv::Mat inLargerImage(const cv::Mat& m) {
  cv::Mat big = cv::Mat::zeros(m.rows + 3, m.cols + 5, m.type());
  cv::Mat view = big(cv::Rect(2, 1, m.cols, m.rows));
  m.copyTo(view);
  return view;
}

void expectSamePoints(const SupportPointSet& a, const SupportPointSet& b, const char* what) {
  EXPECT_EQ(a.candidates, b.candidates) << what;
  EXPECT_EQ(a.removed_inconsistent, b.removed_inconsistent) << what;
  EXPECT_EQ(a.removed_duplicate, b.removed_duplicate) << what;
  ASSERT_EQ(a.points.size(), b.points.size()) << what;
  for (size_t i = 0; i < a.points.size(); ++i) {
    EXPECT_EQ(a.points[i].u, b.points[i].u) << what << " point " << i;
    EXPECT_EQ(a.points[i].v, b.points[i].v) << what << " point " << i;
    EXPECT_EQ(a.points[i].d, b.points[i].d) << what << " point " << i;
    EXPECT_EQ(a.points[i].source, b.points[i].source) << what << " point " << i;
  }
}

TEST(SupportPoints, SameResultForAnyInputLayout) {
  // Continuous inputs take the vectorised scans where the CPU has them; views into larger
  // images (and masks with 1 for static) take the portable ones: the same points, bit for bit.
  const Scene s = occluderScene();
  std::vector<DescriptorImage> descriptors;
  std::vector<cv::Mat> masks;
  for (size_t k = 0; k < s.descriptors.size(); ++k) {
    descriptors.push_back(inLargerImage(s.descriptors[k]));
    masks.push_back(inLargerImage(s.light_field.static_masks[k] / 255));
    ASSERT_FALSE(descriptors.back().isContinuous());
  }
  DepthOptions nearest;
  DepthOptions bilinear;
  bilinear.sampling = Sampling::kBilinear;
  for (const DepthOptions& o : {nearest, bilinear}) {
    const SupportPointSet direct = support(s, o);
    EXPECT_GT(direct.from_other_views, 0);
    expectSamePoints(direct, findSupportPoints(s.geometry, descriptors, masks, o),
                     toString(o.sampling));
  }
}

TEST(SupportPoints, VectorisedScansAreThePortableOnesBitForBit) {
  // Sub-pixel and odd disparity steps put the warped samples between pixels (with whole steps in
  // this rectified array they land on pixels, where any rounding agrees), and scattered dynamic
  // pixels in every view make the mask reads matter: the vectorised scans (continuous inputs)
  // must give the portable scans' points (views into larger images), bit for bit.
  Scene s = occluderScene();
  cv::RNG rng(23);
  for (cv::Mat& mask : s.light_field.static_masks) {
    cv::Mat holes(mask.size(), CV_8UC1);
    rng.fill(holes, cv::RNG::UNIFORM, 0, 100);
    mask = mask.clone();
    mask.setTo(0, holes < 3);
  }
  std::vector<DescriptorImage> descriptors;
  std::vector<cv::Mat> masks;
  for (size_t k = 0; k < s.descriptors.size(); ++k) {
    descriptors.push_back(inLargerImage(s.descriptors[k]));
    masks.push_back(inLargerImage(s.light_field.static_masks[k] / 255));
  }
  // With AVX2 on the machine, both the AVX2 and the SSE2 scans.
  for (const bool avx2 : {true, false}) {
    allowSupportPointAvx2(avx2);
    for (const Sampling sampling : {Sampling::kNearest, Sampling::kBilinear}) {
      for (const float step : {0.37f, 0.5f, 1.3f}) {
        DepthOptions o;
        o.sampling = sampling;
        o.disp_step = step;
        o.disp_max = 40;
        const SupportPointSet direct = support(s, o);
        EXPECT_GT(direct.points.size(), 50u) << toString(sampling) << " step " << step;
        expectSamePoints(direct, findSupportPoints(s.geometry, descriptors, masks, o),
                         (toString(sampling) + std::string(avx2 ? ", avx2" : ", sse2")).c_str());
      }
    }
  }
  allowSupportPointAvx2(true);
}

TEST(SupportPoints, BilinearReadsAtSubPixelSteps) {
  const double d_true = 17.4;
  const Scene s = makeScene({synthetic::frontoParallel(30 / d_true, synthetic::noiseTexture(1))});
  DepthOptions options;
  options.sampling = Sampling::kBilinear;
  options.disp_step = 0.25f;
  const SupportPointSet set = support(s, options);
  std::vector<double> errors;
  for (const SupportPoint& p : set.points)
    if (p.source == SupportSource::kReference) errors.push_back(std::abs(p.d - d_true));
  ASSERT_GT(static_cast<int>(errors.size()), set.candidates * 8 / 10);
  const double worst = *std::max_element(errors.begin(), errors.end());
  std::printf("bilinear, step 0.25: %zu of %d candidates kept, median error %.3f, worst %.3f px\n",
              errors.size(), set.candidates, median(errors), worst);
  EXPECT_LT(median(errors), 0.1);
  EXPECT_LT(worst, 0.25);
}

TEST(SupportPoints, NoOtherViewPointsWhenSwitchedOff) {
  const Scene s = occluderScene();
  DepthOptions options;
  options.support_from_other_views = false;
  const SupportPointSet set = support(s, options);
  EXPECT_EQ(set.from_other_views, 0);
  EXPECT_EQ(countSource(set, SupportSource::kOtherViews), 0);
  EXPECT_GT(set.from_reference, 1000);
}

TEST(SupportPoints, NoTextureFallsBackToThePlaneSweep) {
  synthetic::TexturedPlane flat =
      synthetic::frontoParallel(2.0, cv::Mat(64, 64, CV_8UC1, cv::Scalar(90)));
  const Scene s = makeScene({flat});
  const DepthOptions options;
  SupportPointSet set;
  ASSERT_NO_THROW(set = support(s, options));
  EXPECT_EQ(set.candidates, 0) << "no grid pixel has texture";
  EXPECT_TRUE(set.points.empty());
  DisparityPrior prior;
  ASSERT_NO_THROW(prior = buildDisparityPrior(s.geometry, set, s.descriptors,
                                              s.light_field.static_masks, options));
  EXPECT_TRUE(prior.plane_sweep_fallback);
  EXPECT_EQ(prior.grid.rows, prior.grid_rows * prior.grid_cols);
  EXPECT_EQ(cv::countNonZero(prior.mean == prior.mean), 0) << "mean is NaN everywhere";
  EXPECT_TRUE(prior.triangles.empty());
}

TEST(SupportPoints, EverythingDynamicGivesNothingAndNoThrow) {
  const Scene s = makeScene({synthetic::frontoParallel(1.5, synthetic::noiseTexture(6))});
  std::vector<cv::Mat> masks(kViews, cv::Mat::zeros(kSize, CV_8UC1));
  SupportPointSet set;
  ASSERT_NO_THROW(set = findSupportPoints(s.geometry, s.descriptors, masks, {}));
  EXPECT_TRUE(set.points.empty());
  DisparityPrior prior;
  ASSERT_NO_THROW(prior = buildDisparityPrior(s.geometry, set, s.descriptors, masks, {}));
  EXPECT_TRUE(prior.plane_sweep_fallback);
  EXPECT_EQ(cv::countNonZero(prior.grid.col(0)), 0) << "no static rays: no candidates";
}

TEST(SupportPoints, TwoViews) {
  // K = 2 with an occluder: only the reference's own points (no second other view to pair with).
  const Scene s =
      makeScene({synthetic::frontoParallel(2.5, synthetic::noiseTexture(7)),
                 synthetic::rectangle(1.0, 0.0, 0.0, 0.2, 0.2, synthetic::noiseTexture(8), true)},
                2, 0);
  const SupportPointSet set = support(s);
  EXPECT_EQ(set.from_other_views, 0);
  EXPECT_GT(set.from_reference, 1000);
  for (const SupportPoint& p : set.points) {
    if (p.source == SupportSource::kReference) {
      EXPECT_NEAR(p.d, 12.0, 1.0);
    }
  }
  const DisparityPrior prior =
      buildDisparityPrior(s.geometry, set, s.descriptors, s.light_field.static_masks, {});
  EXPECT_FALSE(prior.plane_sweep_fallback);
}

TEST(SupportPoints, MissingViewsAreSkipped) {
  Scene s = makeScene({synthetic::frontoParallel(1.5, synthetic::noiseTexture(9))});
  const int full = support(s).from_reference;
  // View 3 missing (all-zero mask, no descriptors): view 1 alone.
  s.light_field.static_masks[3] = cv::Mat::zeros(kSize, CV_8UC1);
  s.descriptors[3] = DescriptorImage();
  SupportPointSet set = support(s);
  EXPECT_GT(set.from_reference, full * 8 / 10);
  for (const SupportPoint& p : set.points) EXPECT_NEAR(p.d, 20.0, 0.5);
  // Both neighbours missing: the next views on each side (two baselines away) take over.
  s.light_field.static_masks[1] = cv::Mat::zeros(kSize, CV_8UC1);
  set = support(s);
  EXPECT_GT(set.from_reference, full * 7 / 10);
  for (const SupportPoint& p : set.points) EXPECT_NEAR(p.d, 20.0, 0.5);
}

TEST(SupportPoints, DynamicPixelsOfNeighboursAreNotMatched) {
  // Columns 100..219 of both neighbours marked dynamic (their content is still the plane, d 20):
  // a reference pixel whose match lies there in both has no static ray to match against.
  Scene s = makeScene({synthetic::frontoParallel(1.5, synthetic::noiseTexture(13))});
  for (const int k : {1, 3}) s.light_field.static_masks[k].colRange(100, 220).setTo(0);
  const SupportPointSet set = support(s);
  int inside = 0;
  for (const SupportPoint& p : set.points) {
    if (p.source != SupportSource::kReference) continue;
    EXPECT_NEAR(p.d, 20.0, 0.5);
    if (p.u >= 124 && p.u <= 195) ++inside;  // u - 20 and u + 20 both in 102..217
  }
  EXPECT_EQ(inside, 0);
  EXPECT_GT(set.from_reference, 1000);
}

TEST(DisparityPrior, PlaneSweepFallbackFindsThePlane) {
  const Scene s = makeScene({synthetic::frontoParallel(2.0, synthetic::noiseTexture(10))});  // 15
  DepthOptions options;
  options.min_support_points = 1000000;  // Force the fallback.
  const DisparityPrior prior = buildDisparityPrior(s.geometry, support(s, options), s.descriptors,
                                                   s.light_field.static_masks, options);
  ASSERT_TRUE(prior.plane_sweep_fallback);
  int with_truth = 0;
  for (int cell = 0; cell < prior.grid.rows; ++cell) {
    const std::vector<short> labels = cellLabels(prior, cell);
    EXPECT_LE(labels.size(), 9u);
    if (std::find(labels.begin(), labels.end(), 15) != labels.end()) ++with_truth;
  }
  EXPECT_GE(with_truth, prior.grid.rows * 95 / 100);
  std::printf("plane sweep: true label in %d/%d cells\n", with_truth, prior.grid.rows);
}

TEST(SupportPoints, FilterMergesDuplicatesAndDropsOutliers) {
  DepthOptions options;                // step 5, window 5 cells, threshold 5 px, min support 5
  options.support_edge_threshold = 0;  // the depth-edge step on its own below
  std::vector<SupportPoint> points;
  for (int v = 0; v < 10; ++v)
    for (int u = 0; u < 10; ++u)
      if (!(u == 7 && v == 7)) points.push_back({u * 5.f, v * 5.f, 20, SupportSource::kReference});
  points.push_back({25.f, 25.f, 60, SupportSource::kReference});   // An outlier beside (5,5).
  points.push_back({34.f, 36.f, 19, SupportSource::kOtherViews});  // Three in cell (7, 7).
  points.push_back({35.5f, 34.f, 40, SupportSource::kOtherViews});
  points.push_back({36.f, 35.f, 21.5f, SupportSource::kOtherViews});
  points.push_back({10.5f, 10.f, 20, SupportSource::kOtherViews});  // In a reference point's cell.
  points.push_back({0, 0, 20, SupportSource::kCorner});             // Passed through.
  SupportPointSet counts;
  const std::vector<SupportPoint> kept = filterSupportPoints(points, options, &counts);
  EXPECT_EQ(counts.removed_duplicate, 3);
  EXPECT_EQ(counts.removed_inconsistent, 1);
  EXPECT_EQ(kept.size(), 99u + 1u + 1u);
  EXPECT_TRUE(
      std::none_of(kept.begin(), kept.end(), [](const SupportPoint& p) { return p.d == 60; }));
  const auto merged = std::find_if(kept.begin(), kept.end(), [](const SupportPoint& p) {
    return p.source == SupportSource::kOtherViews;
  });
  ASSERT_NE(merged, kept.end());
  EXPECT_EQ(merged->d, 21.5f) << "the median of 19, 21.5, 40";
  EXPECT_EQ(merged->u, 36.f);
  EXPECT_EQ(countSource({kept, 0, 0, 0, 0, 0}, SupportSource::kCorner), 1);
}

TEST(SupportPoints, FilterDropsPointsBesideDepthEdgesNearPeople) {
  // A wall at d = 20 with a step to d = 30 at u >= 50, on the 5 px grid; behind a person at
  // u = 20..30 the points come from the other views, and one more at (45, 25), beside the step.
  DepthOptions options;  // support_edge_threshold 1 px, radius 2 cells = 10 px
  std::vector<SupportPoint> wall;
  for (int v = 0; v < 12; ++v)
    for (int u = 0; u < 16; ++u)
      wall.push_back({u * 5.f, v * 5.f, u >= 10 ? 30.f : 20.f, SupportSource::kReference});
  SupportPointSet counts;
  EXPECT_EQ(filterSupportPoints(wall, options, &counts).size(), wall.size())
      << "no people: nothing dropped";
  EXPECT_EQ(counts.removed_at_edges, 0);

  std::vector<SupportPoint> points = wall;
  for (SupportPoint& p : points)
    if ((p.u >= 20 && p.u <= 30) || (p.u == 45 && p.v == 25)) p.source = SupportSource::kOtherViews;
  const std::vector<SupportPoint> kept = filterSupportPoints(points, options, &counts);
  auto has = [&](float u, float v) {
    return std::any_of(kept.begin(), kept.end(),
                       [&](const SupportPoint& p) { return p.u == u && p.v == v; });
  };
  EXPECT_FALSE(has(45, 25)) << "beside the step, near people";
  EXPECT_FALSE(has(50, 25)) << "across the step from it";
  EXPECT_TRUE(has(45, 45)) << "beside the step, no people within 10 px";
  EXPECT_TRUE(has(25, 25)) << "behind the person, on the smooth wall";
  EXPECT_TRUE(has(35, 25)) << "near people, 15 px from the step";
  EXPECT_EQ(counts.removed_at_edges, static_cast<int>(points.size() - kept.size()));
  options.support_edge_threshold = 10;  // above the step: nothing dropped
  EXPECT_EQ(filterSupportPoints(points, options, nullptr).size(), points.size());
}

TEST(DisparityPrior, PriorEnergy) {
  const DepthOptions o;  // beta 0.001, gamma 3, sigma 1
  EXPECT_NEAR(priorEnergy(0, o), (std::log(3.0) - std::log(4.0)) / 0.001, 1e-2);
  EXPECT_NEAR(priorEnergy(1, o), (std::log(3.0) - std::log(3.0 + std::exp(-0.5))) / 0.001, 1e-2);
  EXPECT_NEAR(priorEnergy(-1, o), priorEnergy(1, o), 1e-4);
  EXPECT_LT(priorEnergy(0, o), priorEnergy(1, o));
  EXPECT_NEAR(priorEnergy(20, o), 0, 1e-3);
}

TEST(SupportPoints, MisuseThrows) {
  const Scene s = makeScene({synthetic::frontoParallel(1.5, synthetic::noiseTexture(11))});
  const std::vector<cv::Mat>& masks = s.light_field.static_masks;
  std::vector<DescriptorImage> three(s.descriptors.begin(), s.descriptors.begin() + 3);
  EXPECT_THROW(findSupportPoints(s.geometry, three, masks, {}), std::invalid_argument);
  std::vector<cv::Mat> small = masks;
  small[1] = cv::Mat::ones(10, 10, CV_8UC1);
  EXPECT_THROW(findSupportPoints(s.geometry, s.descriptors, small, {}), std::invalid_argument);
  std::vector<DescriptorImage> gray = s.descriptors;
  gray[0] = s.light_field.images[0];
  EXPECT_THROW(findSupportPoints(s.geometry, gray, masks, {}), std::invalid_argument);
  std::vector<DescriptorImage> missing = s.descriptors;
  missing[4] = DescriptorImage();  // Descriptors missing but the mask says static.
  EXPECT_THROW(findSupportPoints(s.geometry, missing, masks, {}), std::invalid_argument);
  EXPECT_THROW(buildDisparityPrior(s.geometry, {}, three, masks, {}), std::invalid_argument);
  EXPECT_THROW(planeSweepPrior(s.geometry, s.descriptors, small, {}), std::invalid_argument);
}

}  // namespace
}  // namespace lfslam
