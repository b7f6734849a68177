// SPDX-License-Identifier: GPL-3.0-or-later
// postProcessDisparity: speckles, gap interpolation, adaptive mean and median (ELAS-style);
// refineDisparityEdges: the colour-guided vote against foreground fattening at depth steps;
// fillSingleRayDisparities: the prior corrected by the measured residuals where one view sees.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <opencv2/core.hpp>

#include "pipeline/depth/dense_matcher.h"
#include "pipeline/depth/postprocess.h"

namespace lfslam {
namespace {

// Every stage off; each test switches on the one it checks.
DepthOptions nothingOn() {
  DepthOptions o;
  o.speckle_size = 0;
  o.ipol_gap_width = 0;
  o.filter_adaptive_mean = false;
  o.filter_median = false;
  o.edge_radius = 0;
  return o;
}

int countInvalid(const cv::Mat& d) {
  int n = 0;
  for (int i = 0; i < static_cast<int>(d.total()); ++i) n += d.at<float>(i) < 0;
  return n;
}

TEST(PostProcess, RemovesSpecklesAndKeepsLargeSegments) {
  cv::Mat d(100, 120, CV_32FC1, cv::Scalar(10.0f));
  // A gentle ramp: steps of 0.05 px join the whole background into one segment.
  for (int x = 0; x < d.cols; ++x) d.col(x) += 0.05f * static_cast<float>(x);
  d(cv::Rect(20, 20, 5, 5)) = 40.0f;    // 25 px speckle: removed (< 200)
  d(cv::Rect(60, 30, 20, 20)) = 30.0f;  // 400 px segment: kept
  DepthOptions o = nothingOn();
  o.speckle_size = 200;
  o.speckle_sim_threshold = 1;
  cv::Mat out = d.clone();
  postProcessDisparity(out, o);
  for (int y = 20; y < 25; ++y)
    for (int x = 20; x < 25; ++x) EXPECT_EQ(out.at<float>(y, x), kInvalidDisparity);
  EXPECT_EQ(countInvalid(out), 25);
  EXPECT_EQ(out.at<float>(40, 70), 30.0f);
  EXPECT_EQ(out.at<float>(90, 100), d.at<float>(90, 100));

  // The same speckle made of noisy values is one segment too (steps <= threshold) ...
  cv::Mat noisy = d.clone();
  noisy(cv::Rect(20, 20, 5, 5)) = 40.0f;
  noisy.at<float>(22, 22) = 40.9f;
  postProcessDisparity(noisy, o);
  EXPECT_EQ(countInvalid(noisy), 25);
  // ... but a step above the threshold splits a region: two 150 px halves (300 px together).
  cv::Mat split(100, 120, CV_32FC1, cv::Scalar(5.0f));
  split(cv::Rect(50, 50, 10, 15)) = 20.0f;
  split(cv::Rect(60, 50, 10, 15)) = 21.5f;
  cv::Mat joined = split.clone();
  postProcessDisparity(split, o);
  EXPECT_EQ(countInvalid(split), 300);
  o.speckle_sim_threshold = 1.5f;  // the same step now joins them into one 300 px segment
  postProcessDisparity(joined, o);
  EXPECT_EQ(countInvalid(joined), 0);
}

TEST(PostProcess, InterpolatesGapsLinearlyOrWithTheFarSide) {
  DepthOptions o = nothingOn();
  o.ipol_gap_width = 10;
  cv::Mat d(3, 40, CV_32FC1, cv::Scalar(kInvalidDisparity));
  // Row 0: similar ends 10 and 12 around a 9 px gap: linear.
  d.at<float>(0, 0) = 10.0f;
  d.at<float>(0, 10) = 12.0f;
  // Row 1: a depth step 20 -> 8 around a 10 px gap: the far side (8) fills it.
  d.at<float>(1, 5) = 20.0f;
  d.at<float>(1, 16) = 8.0f;
  // Row 2: an 11 px gap (> ipol_gap_width): stays invalid.
  d.at<float>(2, 3) = 10.0f;
  d.at<float>(2, 15) = 10.0f;
  // Columns are 3 px long, so the column pass fills a pixel only between two valid rows; in the
  // columns used here the middle row or an end row stays invalid, except where noted below.
  cv::Mat out = d.clone();
  postProcessDisparity(out, o);
  for (int x = 1; x < 10; ++x)
    EXPECT_NEAR(out.at<float>(0, x), 10.0f + 0.2f * static_cast<float>(x), 1e-5) << x;
  for (int x = 6; x < 16; ++x) EXPECT_EQ(out.at<float>(1, x), 8.0f) << x;
  for (int x = 4; x < 15; ++x) {
    // Column x has row 1 valid (from the row pass) and row 0 valid for x < 10: row 2 has no
    // valid end below it, so it stays invalid.
    EXPECT_EQ(out.at<float>(2, x), kInvalidDisparity) << x;
  }
  // Outside any pair of valid ends (the borders): untouched.
  EXPECT_EQ(out.at<float>(0, 39), kInvalidDisparity);
  EXPECT_EQ(out.at<float>(1, 0), kInvalidDisparity);
}

TEST(PostProcess, ColumnPassFillsVerticalGaps) {
  DepthOptions o = nothingOn();
  o.ipol_gap_width = 5;
  cv::Mat d(20, 3, CV_32FC1, cv::Scalar(kInvalidDisparity));
  d.at<float>(2, 1) = 4.0f;
  d.at<float>(7, 1) = 6.0f;   // 4 px gap, similar ends: linear
  d.at<float>(12, 1) = 6.0f;  // 4 px gap, equal ends
  cv::Mat out = d.clone();
  postProcessDisparity(out, o);
  for (int y = 3; y < 7; ++y)
    EXPECT_NEAR(out.at<float>(y, 1), 4.0f + 0.4f * static_cast<float>(y - 2), 1e-5);
  for (int y = 8; y < 12; ++y) EXPECT_EQ(out.at<float>(y, 1), 6.0f);
  EXPECT_EQ(out.at<float>(15, 1), kInvalidDisparity);
  EXPECT_EQ(out.at<float>(5, 0), kInvalidDisparity);
}

TEST(PostProcess, MedianRemovesASingleOutlierAndLeavesInvalidPixels) {
  DepthOptions o = nothingOn();
  o.filter_median = true;
  cv::Mat d(9, 9, CV_32FC1, cv::Scalar(7.0f));
  d.at<float>(4, 4) = 30.0f;
  d.at<float>(1, 1) = kInvalidDisparity;
  cv::Mat out = d.clone();
  postProcessDisparity(out, o);
  EXPECT_EQ(out.at<float>(4, 4), 7.0f);
  EXPECT_EQ(out.at<float>(1, 1), kInvalidDisparity);
  EXPECT_EQ(countInvalid(out), 1);
  // A step edge survives the median.
  cv::Mat step(9, 9, CV_32FC1, cv::Scalar(5.0f));
  step.colRange(5, 9) = 15.0f;
  cv::Mat step_out = step.clone();
  postProcessDisparity(step_out, o);
  EXPECT_EQ(cv::norm(step_out, step, cv::NORM_INF), 0.0);
}

TEST(PostProcess, AdaptiveMeanSmoothsNoiseButKeepsSteps) {
  DepthOptions o = nothingOn();
  o.filter_adaptive_mean = true;
  cv::Mat d(40, 60, CV_32FC1);
  cv::RNG rng(3);
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x)
      d.at<float>(y, x) = (x < 30 ? 10.0f : 30.0f) + static_cast<float>(rng.gaussian(0.5));
  d.at<float>(20, 10) = kInvalidDisparity;
  cv::Mat out = d.clone();
  postProcessDisparity(out, o);
  auto noise = [](const cv::Mat& m, int x0, float truth) {
    double sq = 0;
    int n = 0;
    for (int y = 5; y < 35; ++y)
      for (int x = x0; x < x0 + 20; ++x)
        if (m.at<float>(y, x) >= 0) sq += std::pow(m.at<float>(y, x) - truth, 2), ++n;
    return std::sqrt(sq / n);
  };
  EXPECT_LT(noise(out, 5, 10.0f), 0.5 * noise(d, 5, 10.0f));
  EXPECT_LT(noise(out, 35, 30.0f), 0.5 * noise(d, 35, 30.0f));
  // Across the 20 px step neighbours have no weight: the pixels beside it keep their level.
  for (int y = 0; y < d.rows; ++y) {
    EXPECT_LT(out.at<float>(y, 29), 13.0f);
    EXPECT_GT(out.at<float>(y, 30), 27.0f);
  }
  EXPECT_EQ(out.at<float>(20, 10), kInvalidDisparity);
  EXPECT_EQ(countInvalid(out), 1);
}

// The adaptive mean as postprocess.h defines it, one pixel at a time: rows, then columns.
cv::Mat adaptiveMeanByDefinition(const cv::Mat& d) {
  cv::Mat rows = d.clone(), out = d.clone();
  auto pass = [](const cv::Mat& src, cv::Mat& dst, bool horizontal) {
    for (int y = 0; y < src.rows; ++y) {
      for (int x = 0; x < src.cols; ++x) {
        const float dp = src.at<float>(y, x);
        if (!(dp >= 0)) continue;
        float weight_sum = 0, sum = 0;
        for (int t = -kAdaptiveMeanRadius; t <= kAdaptiveMeanRadius; ++t) {
          const int xx = horizontal ? x + t : x, yy = horizontal ? y : y + t;
          if (xx < 0 || yy < 0 || xx >= src.cols || yy >= src.rows) continue;
          const float dj = src.at<float>(yy, xx);
          if (!(dj >= 0)) continue;
          const float weight = std::max(0.0f, kAdaptiveMeanRange - std::abs(dj - dp));
          weight_sum += weight;
          sum += weight * dj;
        }
        dst.at<float>(y, x) = sum / weight_sum;
      }
    }
  };
  pass(d, rows, true);
  pass(rows, out, false);
  return out;
}

// Bit for bit the definition (the filter works four pixels at a time where it can): sizes that
// are no multiple of four and smaller than the window, steps, invalid pixels, -0.
TEST(PostProcess, AdaptiveMeanIsItsDefinitionBitForBit) {
  DepthOptions o = nothingOn();
  o.filter_adaptive_mean = true;
  cv::RNG rng(11);
  for (const cv::Size size : {cv::Size(61, 43), cv::Size(720, 540), cv::Size(5, 9), cv::Size(1, 7),
                              cv::Size(9, 1), cv::Size(16, 16)}) {
    cv::Mat d(size, CV_32FC1);
    for (int y = 0; y < d.rows; ++y) {
      for (int x = 0; x < d.cols; ++x) {
        const double u = rng.uniform(0.0, 1.0);
        d.at<float>(y, x) =
            u < 0.1    ? kInvalidDisparity
            : u < 0.12 ? -0.0f
                       : static_cast<float>((x / 13 % 3) * 3.5 + y * 0.01 + rng.gaussian(0.8));
      }
    }
    cv::Mat clipped = d.clone();  // below 0 is invalid (postprocess.h), as -1
    for (int i = 0; i < static_cast<int>(clipped.total()); ++i)
      if (clipped.at<float>(i) < 0) clipped.at<float>(i) = kInvalidDisparity;
    const cv::Mat expected = adaptiveMeanByDefinition(clipped);
    cv::Mat out = d.clone();
    postProcessDisparity(out, o);
    ASSERT_EQ(out.size(), expected.size());
    int differing = 0;
    for (int i = 0; i < static_cast<int>(out.total()); ++i)
      differing += std::memcmp(out.ptr<float>() + i, expected.ptr<float>() + i, 4) != 0;
    EXPECT_EQ(differing, 0) << size;
  }
}

TEST(PostProcess, InvalidStaysInvalidWhereNothingMayFillIt) {
  DepthOptions o;  // The defaults: everything but the median on.
  o.filter_median = true;
  // A large valid block in the middle; all around it invalid up to the borders.
  cv::Mat d(120, 160, CV_32FC1, cv::Scalar(kInvalidDisparity));
  d(cv::Rect(40, 30, 80, 60)) = 12.0f;
  d.at<float>(0, 0) = -7.0f;                                    // other negative: invalid too
  d.at<float>(0, 1) = std::numeric_limits<float>::quiet_NaN();  // NaN: invalid
  cv::Mat out = d.clone();
  postProcessDisparity(out, o);
  for (int y = 0; y < d.rows; ++y) {
    for (int x = 0; x < d.cols; ++x) {
      const bool inside = x >= 40 && x < 120 && y >= 30 && y < 90;
      if (inside)
        EXPECT_FLOAT_EQ(out.at<float>(y, x), 12.0f);
      else
        ASSERT_EQ(out.at<float>(y, x), kInvalidDisparity) << x << "," << y;
    }
  }
}

TEST(PostProcess, DegenerateInputDoesNotCrash) {
  DepthOptions o;
  o.filter_median = true;
  cv::Mat empty;
  EXPECT_NO_THROW(postProcessDisparity(empty, o));
  EXPECT_TRUE(empty.empty());
  cv::Mat invalid(50, 70, CV_32FC1, cv::Scalar(kInvalidDisparity));
  postProcessDisparity(invalid, o);
  EXPECT_EQ(countInvalid(invalid), 50 * 70);
  cv::Mat one(1, 1, CV_32FC1, cv::Scalar(3.0f));
  postProcessDisparity(one, o);  // a single pixel is a speckle
  EXPECT_EQ(one.at<float>(0, 0), kInvalidDisparity);
  cv::Mat wrong(10, 10, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(postProcessDisparity(wrong, o), std::invalid_argument);
}

TEST(PostProcess, WorksInPlaceOnAView) {
  DepthOptions o = nothingOn();
  o.ipol_gap_width = 5;
  cv::Mat big(10, 30, CV_32FC1, cv::Scalar(99.0f));
  cv::Mat roi = big(cv::Rect(5, 2, 10, 3));
  roi = kInvalidDisparity;
  roi.col(0) = 4.0f;
  roi.col(4) = 4.0f;
  postProcessDisparity(roi, o);
  EXPECT_EQ(big.at<float>(3, 7), 4.0f);                // filled inside the view
  EXPECT_EQ(big.at<float>(3, 12), kInvalidDisparity);  // 5 px gap to the view's border: open
  EXPECT_EQ(big.at<float>(0, 0), 99.0f);               // outside untouched
}

// A fronto-parallel step: a bright textured surface (disparity 12) right of x = 40 in front of a
// dark textured wall (disparity 4), with the matcher's foreground fattening: the near disparity
// reaches kEdgeBand px onto the wall. The guided vote gives the wall back; the surface keeps
// its edge.
TEST(PostProcess, EdgeRefinementUndoesForegroundFattening) {
  constexpr int kEdge = 40;
  cv::Mat image(60, 80, CV_8UC3), truth(60, 80, CV_32FC1);
  cv::RNG rng(5);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      const bool near = x >= kEdge;
      const int base = near ? 200 : 50;
      image.at<cv::Vec3b>(y, x) = cv::Vec3b::all(static_cast<uchar>(base + rng.uniform(-20, 21)));
      truth.at<float>(y, x) = near ? 12.0f : 4.0f;
    }
  cv::Mat fat = truth.clone();
  fat.colRange(kEdge - kEdgeBand, kEdge) = 12.0f;
  const cv::Mat all_static(image.size(), CV_8UC1, cv::Scalar(255));
  DepthOptions o = nothingOn();
  o.edge_radius = 7;
  cv::Mat out = fat.clone();
  refineDisparityEdges(out, image, all_static, o);
  EXPECT_EQ(cv::norm(out, truth, cv::NORM_INF), 0.0);

  // Off, nothing changes.
  DepthOptions off = o;
  off.edge_radius = 0;
  out = fat.clone();
  refineDisparityEdges(out, image, all_static, off);
  EXPECT_EQ(cv::norm(out, fat, cv::NORM_INF), 0.0);

  // Pixels not static in the reference (a person, whose disparity comes from the other views)
  // neither vote nor change; invalid pixels stay invalid.
  cv::Mat mask = all_static.clone();
  mask(cv::Rect(kEdge - 2, 10, 2, 10)) = 0;  // inside the fattened band
  out = fat.clone();
  out.at<float>(30, kEdge - 1) = kInvalidDisparity;
  cv::Mat before = out.clone();
  refineDisparityEdges(out, image, mask, o);
  EXPECT_EQ(out.at<float>(30, kEdge - 1), kInvalidDisparity);
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      if (!mask.at<uchar>(y, x)) {
        EXPECT_EQ(out.at<float>(y, x), before.at<float>(y, x)) << x << "," << y;
      } else if (out.at<float>(y, x) >= 0) {
        EXPECT_EQ(out.at<float>(y, x), truth.at<float>(y, x)) << x << "," << y;
      }
    }

  cv::Mat gray(10, 10, CV_8UC1, cv::Scalar(0)), wrong(10, 10, CV_8UC1, cv::Scalar(0));
  cv::Mat d(10, 10, CV_32FC1, cv::Scalar(1.0f));
  EXPECT_THROW(refineDisparityEdges(wrong, gray, gray, o), std::invalid_argument);
  EXPECT_THROW(refineDisparityEdges(d, image, gray, o), std::invalid_argument);
  EXPECT_THROW(refineDisparityEdges(d, gray, d, o), std::invalid_argument);
}

TEST(PostProcess, EdgeRefinementKeepsSmoothSurfacesAndThinStructures) {
  // A slanted plane, 0.5 px per column (3 px across the band, but no step between neighbours
  // larger than speckle_sim_threshold), is left as it is, whatever its texture.
  cv::Mat image(40, 60, CV_8UC1), ramp(40, 60, CV_32FC1);
  cv::RNG rng(7);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      image.at<uchar>(y, x) = static_cast<uchar>(rng.uniform(0, 256));
      ramp.at<float>(y, x) = 5.0f + 0.5f * static_cast<float>(x);
    }
  const cv::Mat all_static(image.size(), CV_8UC1, cv::Scalar(255));
  DepthOptions o = nothingOn();
  o.edge_radius = 7;
  cv::Mat out = ramp.clone();
  refineDisparityEdges(out, image, all_static, o);
  EXPECT_EQ(cv::norm(out, ramp, cv::NORM_INF), 0.0);

  // A 3 px wide bright pole in front of a dark wall keeps its disparity: its own colour outweighs
  // the wall inside the window.
  cv::Mat pole_image(40, 60, CV_8UC1, cv::Scalar(40)), pole(40, 60, CV_32FC1, cv::Scalar(3.0f));
  pole_image.colRange(30, 33) = 220;
  pole.colRange(30, 33) = 9.0f;
  out = pole.clone();
  refineDisparityEdges(out, pole_image, all_static, o);
  EXPECT_EQ(cv::norm(out, pole, cv::NORM_INF), 0.0);
}

// A slanted plane seen by every view, except a 24 x 24 block of dynamic reference pixels that one
// other view sees (rays 1): the dense matcher left the prior's value there.
struct SingleRayScene {
  cv::Mat truth, prior, disparity, rays, static_mask;
  cv::Rect block{30, 20, 24, 24};
  explicit SingleRayScene(float prior_offset)
      : truth(60, 80, CV_32FC1),
        rays(60, 80, CV_8UC1, cv::Scalar(3)),
        static_mask(60, 80, CV_8UC1, cv::Scalar(255)) {
    for (int y = 0; y < truth.rows; ++y)
      for (int x = 0; x < truth.cols; ++x)
        truth.at<float>(y, x) =
            10.0f + 0.05f * static_cast<float>(x) + 0.02f * static_cast<float>(y);
    prior = truth + prior_offset;
    disparity = truth.clone();
    prior(block).copyTo(disparity(block));
    static_mask(block) = 0;
    rays(block) = 1;
  }
};

DepthOptions singleRayOn(float sigma = 8) {
  DepthOptions o = nothingOn();
  o.single_ray_sigma = sigma;
  return o;
}

TEST(PostProcess, SingleRayPixelsTakeThePriorCorrectedByTheMeasuredResiduals) {
  SingleRayScene scene(1.5f);  // the prior is off by 1.5 px everywhere
  cv::Mat out = scene.disparity.clone();
  fillSingleRayDisparities(out, scene.rays, scene.static_mask, scene.prior, singleRayOn());
  EXPECT_LT(cv::norm(out(scene.block), scene.truth(scene.block), cv::NORM_INF), 1e-3);
  cv::Mat outside = out != scene.disparity;
  outside(scene.block) = 0;
  EXPECT_EQ(cv::countNonZero(outside), 0) << "only the 1-ray pixels change";
}

TEST(PostProcess, SingleRayFillKeepsAPriorThatIsRight) {
  // A plain mean of the measured disparities would bend the slanted plane towards the side the
  // measured pixels are on (0.05 px per px, 12 px in: 0.6 px); the residuals are all zero.
  SingleRayScene scene(0.0f);
  cv::Mat out = scene.disparity.clone();
  fillSingleRayDisparities(out, scene.rays, scene.static_mask, scene.prior, singleRayOn());
  EXPECT_LT(cv::norm(out, scene.truth, cv::NORM_INF), 1e-3);
}

TEST(PostProcess, SingleRayFillLeavesOtherPixelsAndUnsupportedOnes) {
  SingleRayScene scene(1.5f);
  // Inside the block: a pixel with two rays (measured: the truth), one with none, one without a
  // prior.
  scene.rays.at<uchar>(25, 35) = 2;
  scene.disparity.at<float>(25, 35) = scene.truth.at<float>(25, 35);
  scene.rays.at<uchar>(26, 35) = 0;
  scene.prior.at<float>(27, 35) = std::numeric_limits<float>::quiet_NaN();
  cv::Mat out = scene.disparity.clone();
  fillSingleRayDisparities(out, scene.rays, scene.static_mask, scene.prior, singleRayOn());
  for (const cv::Point p : {cv::Point(35, 25), cv::Point(35, 26), cv::Point(35, 27)})
    EXPECT_EQ(out.at<float>(p), scene.disparity.at<float>(p)) << p;
  EXPECT_NEAR(out.at<float>(28, 35), scene.truth.at<float>(28, 35), 1e-3);

  // All dynamic, all 1-ray: nothing is measured, nothing changes; sigma 0 is off.
  SingleRayScene alone(1.5f);
  alone.static_mask = 0;
  alone.rays = 1;
  out = alone.disparity.clone();
  fillSingleRayDisparities(out, alone.rays, alone.static_mask, alone.prior, singleRayOn());
  EXPECT_EQ(cv::norm(out, alone.disparity, cv::NORM_INF), 0.0);
  out = scene.disparity.clone();
  fillSingleRayDisparities(out, scene.rays, scene.static_mask, scene.prior, singleRayOn(0));
  EXPECT_EQ(cv::norm(out, scene.disparity, cv::NORM_INF), 0.0);
}

TEST(PostProcess, SingleRayFillRejectsMismatchedInputs) {
  SingleRayScene scene(1.5f);
  cv::Mat out = scene.disparity.clone();
  const DepthOptions o = singleRayOn();
  EXPECT_THROW(fillSingleRayDisparities(out, scene.rays(cv::Rect(0, 0, 10, 10)), scene.static_mask,
                                        scene.prior, o),
               std::invalid_argument);
  cv::Mat prior16;
  scene.prior.convertTo(prior16, CV_16SC1);
  EXPECT_THROW(fillSingleRayDisparities(out, scene.rays, scene.static_mask, prior16, o),
               std::invalid_argument);
  DepthOptions bad;
  bad.single_ray_sigma = -1;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace lfslam
