// SPDX-License-Identifier: GPL-3.0-or-later
// See-through refocus (equation 2) on a synthetic light field: a rectified pinhole array looking
// at a randomly textured fronto-parallel background with a nearer rectangular occluder.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "pipeline/depth/dense_matcher.h"
#include "pipeline/refocus/see_through_refocus.h"
#include "test/support/opencl_test_env.h"

namespace lfslam {
namespace {

constexpr double kFocal = 300;      // px
constexpr double kBaseline = 0.1;   // m between adjacent cameras
constexpr double kBackgroundZ = 4;  // m: disparity S / Z = 300 * 0.1 / 4 = 7.5 px
constexpr double kOccluderZ = 1;    // m: 30 px
constexpr float kBackgroundDisparity = static_cast<float>(kFocal * kBaseline / kBackgroundZ);
constexpr int kMaskGrowPx = 2;  // the masks' dynamic regions are grown like a segmenter's

// Camera k at x = k * kBaseline in camera 0's frame, all looking along z; `sizes` per camera.
Calibration makeArray(const std::vector<cv::Size>& sizes) {
  std::vector<CameraModel> cams(sizes.size());
  std::vector<Eigen::Isometry3d> T(sizes.size(), Eigen::Isometry3d::Identity());
  for (size_t k = 0; k < sizes.size(); ++k) {
    cams[k].label = "cam" + std::to_string(k);
    cams[k].resolution = sizes[k];
    cams[k].fx = cams[k].fy = kFocal;
    cams[k].cx = (sizes[k].width - 1) / 2.0;
    cams[k].cy = (sizes[k].height - 1) / 2.0;
    T[k].translation() = Eigen::Vector3d(-kBaseline * static_cast<double>(k), 0, 0);
  }
  return Calibration(cams, T);
}

Calibration makeArray(int cameras = 5) {
  return makeArray(std::vector<cv::Size>(static_cast<size_t>(cameras), cv::Size(320, 240)));
}

// The scene in camera 0's frame: texture on the plane z = kBackgroundZ (1 texel ~ 1 px there),
// an axis-aligned rectangle [x0, x1] x [y0, y1] on the plane z = kOccluderZ.
struct Scene {
  cv::Mat texture;  // CV_32FC3
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  cv::Point2d texture_origin{260, 200};  // texel of the point (0, 0, kBackgroundZ)
};

// An occluder `width_px` x 60 px wide in the image of camera `centre_camera`, centred in it.
Scene makeScene(int centre_camera, double width_px, uint64_t seed = 7) {
  Scene s;
  cv::Mat noise(400, 640, CV_32FC3);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0.0, 255.0);
  cv::GaussianBlur(noise, s.texture, cv::Size(0, 0), 1.5);
  cv::normalize(s.texture, s.texture, 10, 245, cv::NORM_MINMAX);
  const double half_w = width_px / 2 / kFocal * kOccluderZ;
  const double centre_x = centre_camera * kBaseline;
  s.x0 = centre_x - half_w;
  s.x1 = centre_x + half_w;
  s.y0 = -30 / kFocal * kOccluderZ;
  s.y1 = 30 / kFocal * kOccluderZ;
  return s;
}

struct RenderedView {
  cv::Mat image;       // CV_8UC3
  cv::Mat background;  // CV_8UC3, the same view without the occluder
  cv::Mat mask;        // CV_8UC1, 255 = static
};

RenderedView render(const Calibration& calib, int k, const Scene& s) {
  const CameraModel& m = calib.camera(k);
  const double cam_x = k * kBaseline;
  cv::Mat map_x(m.resolution, CV_32FC1), map_y(m.resolution, CV_32FC1);
  cv::Mat occluder(m.resolution, CV_8UC1, cv::Scalar(0));
  for (int v = 0; v < m.resolution.height; ++v) {
    for (int u = 0; u < m.resolution.width; ++u) {
      const double rx = (u - m.cx) / m.fx, ry = (v - m.cy) / m.fy;
      map_x.at<float>(v, u) = static_cast<float>(
          (rx * kBackgroundZ + cam_x) / kBackgroundZ * kFocal + s.texture_origin.x);
      map_y.at<float>(v, u) = static_cast<float>(ry * kFocal + s.texture_origin.y);
      const double ox = rx * kOccluderZ + cam_x, oy = ry * kOccluderZ;
      if (ox >= s.x0 && ox <= s.x1 && oy >= s.y0 && oy <= s.y1) occluder.at<uchar>(v, u) = 255;
    }
  }
  RenderedView out;
  cv::Mat background;
  cv::remap(s.texture, background, map_x, map_y, cv::INTER_CUBIC, cv::BORDER_REFLECT);
  background.convertTo(out.background, CV_8UC3);
  out.image = out.background.clone();
  out.image.setTo(cv::Scalar(40, 60, 230), occluder);  // a red person-like block
  cv::Mat grown;
  cv::dilate(occluder, grown,
             cv::getStructuringElement(cv::MORPH_RECT,
                                       cv::Size(2 * kMaskGrowPx + 1, 2 * kMaskGrowPx + 1)));
  out.mask = 255 - grown;
  return out;
}

struct LightField {
  std::vector<cv::Mat> images, backgrounds, masks;
};

LightField renderAll(const Calibration& calib, const std::vector<int>& cameras, const Scene& s) {
  LightField lf;
  for (const int k : cameras) {
    RenderedView v = render(calib, k, s);
    lf.images.push_back(v.image);
    lf.backgrounds.push_back(v.background);
    lf.masks.push_back(v.mask);
  }
  return lf;
}

cv::Mat constantDisparity(cv::Size size, float d) { return cv::Mat(size, CV_32FC1, cv::Scalar(d)); }

double psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& region) {
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  diff.convertTo(diff, CV_64F);
  diff = diff.mul(diff);
  const cv::Scalar sum = cv::sum(diff.setTo(0, region == 0));
  const double mse =
      (sum[0] + sum[1] + sum[2]) / (diff.channels() * std::max(1, cv::countNonZero(region)));
  return 10 * std::log10(255.0 * 255.0 / std::max(mse, 1e-12));
}

// The outputs' invariants for any input: static pixels are the reference's own, unseen pixels
// are dynamic, black and have no rays.
void expectConsistent(const SeeThroughImage& out, const cv::Mat& reference, const cv::Mat& mask,
                      int max_rays) {
  ASSERT_EQ(out.image.size(), reference.size());
  ASSERT_EQ(out.image.type(), reference.type());
  cv::Mat static_diff;
  cv::absdiff(out.image, reference, static_diff);
  static_diff.setTo(0, mask == 0);
  EXPECT_EQ(cv::countNonZero(static_diff.reshape(1)), 0) << "static pixels changed";
  for (int y = 0; y < mask.rows; ++y) {
    for (int x = 0; x < mask.cols; ++x) {
      const int rays = out.rays.at<uchar>(y, x);
      const bool unseen = out.unseen.at<uchar>(y, x) == 255;
      if (mask.at<uchar>(y, x) != 0) {
        ASSERT_EQ(rays, 1);
        ASSERT_FALSE(unseen);
      } else {
        ASSERT_LE(rays, max_rays);
        ASSERT_EQ(unseen, rays == 0) << x << "," << y;
        ASSERT_TRUE(out.unseen.at<uchar>(y, x) == 0 || unseen);
        if (unseen) {
          const uchar* p = out.image.ptr<uchar>(y) + x * out.image.channels();
          for (int c = 0; c < out.image.channels(); ++c) ASSERT_EQ(p[c], 0);
        }
      }
    }
  }
}

TEST(SeeThroughRefocus, OccluderDisappearsAtTheBackgroundDisparity) {
  const Calibration calib = makeArray();
  const ArrayGeometry geometry(calib, 2);
  const Scene scene = makeScene(2, 30);
  const LightField lf = renderAll(calib, {0, 1, 2, 3, 4}, scene);
  const cv::Mat disparity = constantDisparity(geometry.size(2), kBackgroundDisparity);
  const SeeThroughImage out = refocusSeeThroughCpu(geometry, lf.images, lf.masks, disparity);
  expectConsistent(out, lf.images[2], lf.masks[2], 4);

  const cv::Mat dynamic = lf.masks[2] == 0;
  ASSERT_GT(cv::countNonZero(dynamic), 30 * 60);
  EXPECT_EQ(cv::countNonZero(out.unseen), 0) << "every background point is seen by some view";
  const double refocused_db = psnr(out.image, lf.backgrounds[2], dynamic);
  const double input_db = psnr(lf.images[2], lf.backgrounds[2], dynamic);
  RecordProperty("psnr_db", std::to_string(refocused_db));
  std::printf("PSNR in the dynamic region: refocused %.1f dB, input %.1f dB\n", refocused_db,
              input_db);
  EXPECT_GT(refocused_db, 35.0);
  EXPECT_LT(input_db, 15.0);

  // At a wrong disparity the rays fetch other background points: far from the truth.
  const SeeThroughImage wrong = refocusSeeThroughCpu(geometry, lf.images, lf.masks,
                                                     constantDisparity(geometry.size(2), 15.0f));
  const cv::Mat wrong_seen = dynamic & (wrong.unseen == 0);
  ASSERT_GT(cv::countNonZero(wrong_seen), 500);
  EXPECT_LT(psnr(wrong.image, lf.backgrounds[2], wrong_seen), 25.0);
}

TEST(SeeThroughRefocus, UnseenWhereNoViewSeesTheBackground) {
  // Two views and a 100 px occluder: view 1 is shifted by 22.5 px against the occluder, so
  // most of the occluded background is hidden in it too.
  const Calibration calib = makeArray();
  const ArrayGeometry geometry(calib, std::vector<int>{1, 2}, 2);
  const Scene scene = makeScene(2, 100);
  const LightField lf = renderAll(calib, {1, 2}, scene);
  const cv::Mat disparity = constantDisparity(geometry.size(1), kBackgroundDisparity);
  const SeeThroughImage out = refocusSeeThroughCpu(geometry, lf.images, lf.masks, disparity);
  expectConsistent(out, lf.images[1], lf.masks[1], 1);
  // Expected from the scene: a reference pixel at u sees its background in view 1 at
  // u + 7.5 (rays hit the nearest mask pixel, rounded up at .5).
  int expected_unseen = 0;
  for (int y = 0; y < 240; ++y) {
    for (int x = 0; x < 320; ++x) {
      if (lf.masks[1].at<uchar>(y, x) != 0) continue;
      const int xk = static_cast<int>(std::floor(x + kBackgroundDisparity + 0.5f));
      const bool hidden = xk > 319 || lf.masks[0].at<uchar>(y, xk) == 0;
      expected_unseen += hidden;
      ASSERT_EQ(out.unseen.at<uchar>(y, x) == 255, hidden) << x << "," << y;
    }
  }
  EXPECT_GT(expected_unseen, 75 * 60);  // (104 - 22.5) columns x 64 rows, roughly
  EXPECT_LT(expected_unseen, 85 * 66);
  // The seen part is the background.
  const cv::Mat seen = (lf.masks[1] == 0) & (out.unseen == 0);
  EXPECT_GT(cv::countNonZero(seen), 20 * 60);
  EXPECT_GT(psnr(out.image, lf.backgrounds[1], seen), 35.0);
}

TEST(SeeThroughRefocus, MissingViewsAndInvalidDisparityGiveNoRays) {
  const Calibration calib = makeArray();
  const ArrayGeometry geometry(calib, 2);
  const Scene scene = makeScene(2, 100);
  LightField lf = renderAll(calib, {0, 1, 2, 3, 4}, scene);
  const cv::Mat disparity = constantDisparity(geometry.size(2), kBackgroundDisparity);

  // Views 3 and 4 missing (all-zero masks), view 0 missing as an empty image: only view 1
  // remains, which must give exactly the two-view result.
  LightField missing = lf;
  missing.masks[3] = cv::Mat::zeros(240, 320, CV_8UC1);  // (the copies share lf's pixels)
  missing.masks[4] = cv::Mat::zeros(240, 320, CV_8UC1);
  missing.images[0] = cv::Mat();
  missing.masks[0] = cv::Mat();
  const SeeThroughImage out =
      refocusSeeThroughCpu(geometry, missing.images, missing.masks, disparity);
  expectConsistent(out, lf.images[2], lf.masks[2], 1);
  const ArrayGeometry pair(calib, std::vector<int>{1, 2}, 2);
  const SeeThroughImage two = refocusSeeThroughCpu(pair, {lf.images[1], lf.images[2]},
                                                   {lf.masks[1], lf.masks[2]}, disparity);
  EXPECT_EQ(cv::norm(out.image, two.image, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(out.unseen, two.unseen, cv::NORM_INF), 0);
  EXPECT_GT(cv::countNonZero(out.unseen), 75 * 60);

  // Every other view missing: every dynamic pixel is unseen.
  for (const int k : {0, 1, 3, 4}) missing.masks[k] = cv::Mat::zeros(240, 320, CV_8UC1);
  missing.images[0] = lf.images[0];
  const SeeThroughImage none =
      refocusSeeThroughCpu(geometry, missing.images, missing.masks, disparity);
  expectConsistent(none, lf.images[2], lf.masks[2], 0);
  EXPECT_EQ(cv::countNonZero(none.unseen), cv::countNonZero(lf.masks[2] == 0));

  // An invalid disparity on the left half: unseen there, the right half as before.
  cv::Mat half = disparity.clone();
  half.colRange(0, 160) = kInvalidDisparity;
  const SeeThroughImage part = refocusSeeThroughCpu(geometry, lf.images, lf.masks, half);
  const SeeThroughImage full = refocusSeeThroughCpu(geometry, lf.images, lf.masks, disparity);
  expectConsistent(part, lf.images[2], lf.masks[2], 4);
  const cv::Mat dynamic = lf.masks[2] == 0;
  EXPECT_EQ(cv::countNonZero(part.unseen.colRange(0, 160)),
            cv::countNonZero(dynamic.colRange(0, 160)));
  EXPECT_EQ(cv::norm(part.image.colRange(160, 320), full.image.colRange(160, 320), cv::NORM_INF),
            0);

  // Everything dynamic: no crash, no static ray anywhere if every mask is zero.
  std::vector<cv::Mat> zero(5, cv::Mat::zeros(240, 320, CV_8UC1));
  const SeeThroughImage all = refocusSeeThroughCpu(geometry, lf.images, zero, disparity);
  EXPECT_EQ(cv::countNonZero(all.unseen), 240 * 320);
  EXPECT_EQ(cv::countNonZero(all.rays), 0);
}

// Views of one colour each: the output is exactly the rounded mean of the counted views.
std::vector<cv::Mat> flatViews() {
  const cv::Scalar colours[5] = {{10, 20, 30}, {11, 21, 31}, {0, 0, 0}, {12, 22, 32}, {13, 23, 34}};
  std::vector<cv::Mat> images;
  for (const cv::Scalar& c : colours) images.emplace_back(240, 320, CV_8UC3, c);
  images[2](cv::Rect(100, 60, 120, 120)) = cv::Scalar(200, 200, 200);  // the occluder
  return images;
}

TEST(SeeThroughRefocus, MeanOfTheCountedRaysRoundedHalfUp) {
  const Calibration calib = makeArray();
  const ArrayGeometry geometry(calib, 2);
  const std::vector<cv::Mat> images = flatViews();
  std::vector<cv::Mat> masks(5);
  for (cv::Mat& m : masks) m = cv::Mat(240, 320, CV_8UC1, cv::Scalar(255));
  masks[2](cv::Rect(100, 60, 120, 120)) = 0;
  const cv::Mat disparity = constantDisparity({320, 240}, kBackgroundDisparity);
  const SeeThroughImage all = refocusSeeThroughCpu(geometry, images, masks, disparity);
  // (10+11+12+13)/4 = 11.5 -> 12, 21.5 -> 22, 31.75 -> 32.
  const cv::Mat dynamic = masks[2] == 0;
  EXPECT_EQ(cv::countNonZero(all.rays == 4), cv::countNonZero(dynamic));
  cv::Mat expected = images[2].clone();
  expected.setTo(cv::Scalar(12, 22, 32), dynamic);
  EXPECT_EQ(cv::norm(all.image, expected, cv::NORM_INF), 0);
  // Without view 4: (10+11+12)/3 = 11 exactly, and so on.
  masks[4].setTo(0);
  const SeeThroughImage three = refocusSeeThroughCpu(geometry, images, masks, disparity);
  EXPECT_EQ(cv::countNonZero(three.rays == 3), cv::countNonZero(dynamic));
  expected.setTo(cv::Scalar(11, 21, 31), dynamic);
  EXPECT_EQ(cv::norm(three.image, expected, cv::NORM_INF), 0);
}

// A static box nearer than the background, beside the reference's person: view 2 (right of the
// reference) sees the box where it would see part of the person's background. Camera 1 is the
// reference; a point at disparity d lands at u + d in view 0 and at u - d in view 2.
struct StaticOccluderCase {
  ArrayGeometry geometry{makeArray(3), 1};
  std::vector<cv::Mat> images, masks;
  cv::Mat disparity = constantDisparity({320, 240}, 5);
  StaticOccluderCase() {
    const double grey[3] = {60, 90, 200};
    for (int k = 0; k < 3; ++k) {
      images.emplace_back(240, 320, CV_8UC3, cv::Scalar::all(grey[k]));
      masks.emplace_back(240, 320, CV_8UC1, cv::Scalar(255));
    }
    masks[1].colRange(100, 150) = 0;       // the person, background at d = 5
    disparity.colRange(150, 200) = 15.0f;  // the box: in view 2 at [135, 185)
  }
};

TEST(SeeThroughRefocus, NearestDisparitiesAreAForwardZBuffer) {
  const StaticOccluderCase c;
  const std::vector<cv::Mat> nearest = nearestDisparities(c.geometry, c.disparity);
  ASSERT_EQ(nearest.size(), 3u);
  EXPECT_TRUE(nearest[1].empty());  // the reference
  ASSERT_EQ(nearest[2].type(), CV_32FC1);
  // View 2: the box's 15 where it lands, the background's 5 elsewhere, -1 where nothing lands
  // (the 15 px that the box's shift uncovers on the right, minus the 2x2 splat).
  EXPECT_EQ(nearest[2].at<float>(120, 160), 15.0f);
  EXPECT_EQ(nearest[2].at<float>(120, 100), 5.0f);
  EXPECT_EQ(nearest[2].at<float>(120, 190), -1.0f);
  EXPECT_EQ(nearest[0].at<float>(120, 190), 15.0f);  // view 0: the box at [165, 215)
  EXPECT_EQ(nearest[0].at<float>(120, 150), 5.0f);
  EXPECT_THROW(nearestDisparities(c.geometry, cv::Mat(10, 10, CV_32FC1, cv::Scalar(1))),
               std::invalid_argument);
}

TEST(SeeThroughRefocus, NearestDisparitiesMatchTheirDefinition) {
  // Random disparities with invalid and non-finite ones, on a width that is no multiple of 4
  // (the vectorised loop and its scalar tail), and views of other sizes.
  const Calibration calib = makeArray({{333, 201}, {321, 203}, {318, 199}});
  const ArrayGeometry geometry(calib, 1);
  cv::Mat disparity(geometry.size(1), CV_32FC1);
  cv::RNG rng(5);
  rng.fill(disparity, cv::RNG::UNIFORM, -2.0, 40.0);
  disparity.at<float>(7, 320) = std::numeric_limits<float>::quiet_NaN();
  disparity.at<float>(9, 3) = std::numeric_limits<float>::infinity();
  const std::vector<cv::Mat> nearest = nearestDisparities(geometry, disparity);
  for (int k : {0, 2}) {
    const ViewWarp& w = geometry.warp(k, 1);
    cv::Mat expected(geometry.size(k), CV_32FC1, cv::Scalar(-1));
    for (int v = 0; v < disparity.rows; ++v)
      for (int u = 0; u < disparity.cols; ++u) {
        const float d = disparity.at<float>(v, u);
        const float fu = static_cast<float>(u), fv = static_cast<float>(v);
        if (!(d >= 0) || !(w.depthRatio(fu, fv, d) > 0)) continue;
        const cv::Point2f p = w.apply(fu, fv, d);
        if (!(p.x >= 0 && p.y >= 0 && p.x <= expected.cols - 1 && p.y <= expected.rows - 1))
          continue;
        const int x0 = static_cast<int>(p.x), y0 = static_cast<int>(p.y);
        for (int y = y0; y <= std::min(y0 + 1, expected.rows - 1); ++y)
          for (int x = x0; x <= std::min(x0 + 1, expected.cols - 1); ++x)
            expected.at<float>(y, x) = std::max(expected.at<float>(y, x), d);
      }
    EXPECT_EQ(cv::norm(nearest[static_cast<size_t>(k)], expected, cv::NORM_INF), 0) << k;
  }
}

TEST(SeeThroughRefocus, VisibilityTestDropsTheRaysAStaticOccluderHides) {
  const StaticOccluderCase c;
  SeeThroughOptions options;
  options.nearest = nearestDisparities(c.geometry, c.disparity);
  const SeeThroughImage with =
      refocusSeeThroughCpu(c.geometry, c.images, c.masks, c.disparity, options);
  const SeeThroughImage without = refocusSeeThroughCpu(c.geometry, c.images, c.masks, c.disparity);
  expectConsistent(with, c.images[1], c.masks[1], 2);
  for (int u = 100; u < 150; ++u) {
    SCOPED_TRACE(u);
    EXPECT_EQ(without.rays.at<uchar>(120, u), 2);  // mean of 60 and 200
    EXPECT_EQ(without.image.at<cv::Vec3b>(120, u)[0], 130);
    if (u < 139) {  // view 2 sees the background: both rays
      EXPECT_EQ(with.rays.at<uchar>(120, u), 2);
      EXPECT_EQ(with.image.at<cv::Vec3b>(120, u)[0], 130);
    } else if (u >= 141) {  // view 2 sees the box there: view 0 only
      EXPECT_EQ(with.rays.at<uchar>(120, u), 1);
      EXPECT_EQ(with.image.at<cv::Vec3b>(120, u)[0], 60);
    }
  }
  // A margin as large as the box's lead keeps every ray.
  options.visibility_margin = 10.5f;
  EXPECT_EQ(cv::norm(refocusSeeThroughCpu(c.geometry, c.images, c.masks, c.disparity, options).rays,
                     without.rays, cv::NORM_INF),
            0);
  // Misuse: counts and buffer types.
  SeeThroughOptions bad;
  bad.gains.assign(2, cv::Scalar::all(1));
  EXPECT_THROW(refocusSeeThroughCpu(c.geometry, c.images, c.masks, c.disparity, bad),
               std::invalid_argument);
  bad.gains.clear();
  bad.nearest = options.nearest;
  bad.nearest[0] = cv::Mat(240, 320, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(refocusSeeThroughCpu(c.geometry, c.images, c.masks, c.disparity, bad),
               std::invalid_argument);
}

TEST(SeeThroughRefocus, GainsScaleEachViewsColours) {
  const StaticOccluderCase c;
  SeeThroughOptions options;
  options.gains = {cv::Scalar(0.5, 1, 1), cv::Scalar::all(1), cv::Scalar(1, 1, 0.5)};
  const SeeThroughImage out =
      refocusSeeThroughCpu(c.geometry, c.images, c.masks, c.disparity, options);
  const cv::Vec3b p = out.image.at<cv::Vec3b>(120, 110);
  EXPECT_EQ(p[0], 115);  // (0.5 * 60 + 200) / 2
  EXPECT_EQ(p[1], 130);
  EXPECT_EQ(p[2], 80);  // (60 + 0.5 * 200) / 2
  EXPECT_EQ(out.image.at<cv::Vec3b>(120, 20), c.images[1].at<cv::Vec3b>(120, 20));  // static
}

TEST(SeeThroughRefocus, GrayImages) {
  const Calibration calib = makeArray();
  const ArrayGeometry geometry(calib, 2);
  const Scene scene = makeScene(2, 30);
  const LightField lf = renderAll(calib, {0, 1, 2, 3, 4}, scene);
  std::vector<cv::Mat> gray(5);
  for (size_t k = 0; k < 5; ++k) cv::cvtColor(lf.images[k], gray[k], cv::COLOR_BGR2GRAY);
  cv::Mat background_gray;
  cv::cvtColor(lf.backgrounds[2], background_gray, cv::COLOR_BGR2GRAY);
  const cv::Mat disparity = constantDisparity(geometry.size(2), kBackgroundDisparity);
  const SeeThroughImage out = refocusSeeThroughCpu(geometry, gray, lf.masks, disparity);
  ASSERT_EQ(out.image.type(), CV_8UC1);
  expectConsistent(out, gray[2], lf.masks[2], 4);
  EXPECT_GT(psnr(out.image, background_gray, lf.masks[2] == 0), 35.0);
  // The colour result's rays are the same (the ray choice does not depend on the pixels).
  const SeeThroughImage colour = refocusSeeThroughCpu(geometry, lf.images, lf.masks, disparity);
  EXPECT_EQ(cv::norm(out.rays, colour.rays, cv::NORM_INF), 0);
}

// The misuse cases, for the CPU function or the kernel.
template <typename Refocus>
void expectMisuseThrows(Refocus refocus) {
  const Calibration calib = makeArray(3);
  const ArrayGeometry geometry(calib, 1);
  const cv::Mat image(240, 320, CV_8UC3, cv::Scalar(1, 2, 3));
  const cv::Mat mask(240, 320, CV_8UC1, cv::Scalar(0));
  const cv::Mat disparity = constantDisparity({320, 240}, 3);
  const std::vector<cv::Mat> images(3, image), masks(3, mask);
  EXPECT_NO_THROW(refocus(geometry, images, masks, disparity));
  EXPECT_THROW(refocus(geometry, {image, image}, masks, disparity), std::invalid_argument);
  EXPECT_THROW(refocus(geometry, images, {mask, mask}, disparity), std::invalid_argument);
  EXPECT_THROW(refocus(geometry, {image, image(cv::Rect(0, 0, 300, 240)), image}, masks, disparity),
               std::invalid_argument);
  const cv::Mat gray(240, 320, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(refocus(geometry, {image, image, gray}, masks, disparity), std::invalid_argument);
  const cv::Mat wide(240, 320, CV_16UC3, cv::Scalar(0));
  EXPECT_THROW(refocus(geometry, {wide, wide, wide}, masks, disparity), std::invalid_argument);
  EXPECT_THROW(refocus(geometry, images, {mask, image, mask}, disparity), std::invalid_argument);
  EXPECT_THROW(refocus(geometry, images, {mask, mask(cv::Rect(0, 0, 320, 200)), mask}, disparity),
               std::invalid_argument);
  EXPECT_THROW(refocus(geometry, images, masks, cv::Mat(240, 320, CV_64FC1, cv::Scalar(3))),
               std::invalid_argument);
  EXPECT_THROW(refocus(geometry, images, masks, disparity(cv::Rect(0, 0, 100, 100))),
               std::invalid_argument);
  EXPECT_THROW(refocus(geometry, {image, cv::Mat(), image}, masks, disparity),
               std::invalid_argument);  // empty reference
  // A missing (empty) view with a static pixel in its mask is a contradiction...
  cv::Mat one_static = mask.clone();
  one_static.at<uchar>(5, 5) = 255;
  EXPECT_THROW(refocus(geometry, {cv::Mat(), image, image}, {one_static, mask, mask}, disparity),
               std::invalid_argument);
  // ... but with an empty or all-zero mask it is fine.
  EXPECT_NO_THROW(refocus(geometry, {cv::Mat(), image, image}, {cv::Mat(), mask, mask}, disparity));
  EXPECT_NO_THROW(refocus(geometry, {cv::Mat(), image, image}, masks, disparity));
}

TEST(SeeThroughRefocus, MisuseThrows) {
  expectMisuseThrows([](const ArrayGeometry& g, const std::vector<cv::Mat>& i,
                        const std::vector<cv::Mat>& m,
                        const cv::Mat& d) { return refocusSeeThroughCpu(g, i, m, d); });
}

class SeeThroughRefocusOpenCl : public ::testing::Test {
 protected:
  void SetUp() override {
    SKIP_WITHOUT_OPENCL();
    context_ = ComputeContext::create();
    kernel_.emplace(*context_);
  }
  std::unique_ptr<ComputeContext> context_;
  std::optional<SeeThroughRefocusKernel> kernel_;
};

// Colour within +-1 grey level, unseen and rays equal.
void expectAgree(const SeeThroughImage& cpu, const SeeThroughImage& cl) {
  ASSERT_EQ(cl.image.size(), cpu.image.size());
  ASSERT_EQ(cl.image.type(), cpu.image.type());
  EXPECT_LE(cv::norm(cl.image, cpu.image, cv::NORM_INF), 1.0);
  EXPECT_EQ(cv::norm(cl.unseen, cpu.unseen, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(cl.rays, cpu.rays, cv::NORM_INF), 0);
}

TEST_F(SeeThroughRefocusOpenCl, AgreesWithTheCpuOnViewsOfDifferentSizes) {
  // Camera 4 is smaller, camera 0 larger; a noisy disparity with invalid pixels and extra
  // dynamic blobs in every view exercise all the branches and the packing offsets.
  const Calibration calib = makeArray({{340, 250}, {320, 240}, {320, 240}, {320, 240}, {300, 230}});
  const ArrayGeometry geometry(calib, 2);
  const Scene scene = makeScene(2, 60);
  LightField lf = renderAll(calib, {0, 1, 2, 3, 4}, scene);
  cv::RNG rng(11);
  for (cv::Mat& m : lf.masks)
    for (int i = 0; i < 12; ++i)
      cv::circle(m, {rng.uniform(0, m.cols), rng.uniform(0, m.rows)}, rng.uniform(3, 20), 0, -1);
  cv::Mat disparity(geometry.size(2), CV_32FC1);
  rng.fill(disparity, cv::RNG::UNIFORM, kBackgroundDisparity - 4, kBackgroundDisparity + 4);
  for (int i = 0; i < 2000; ++i)
    disparity.at<float>(rng.uniform(0, 240), rng.uniform(0, 320)) = kInvalidDisparity;
  // Some far-off disparities make rays leave the smaller and larger views.
  disparity(cv::Rect(100, 80, 40, 40)) = 45.0f;

  const SeeThroughImage cpu = refocusSeeThroughCpu(geometry, lf.images, lf.masks, disparity);
  const SeeThroughImage cl = kernel_->refocus(geometry, lf.images, lf.masks, disparity);
  expectAgree(cpu, cl);
  EXPECT_GT(cv::countNonZero(cpu.unseen), 0);
  EXPECT_GT(cv::countNonZero((cpu.rays >= 2) & (lf.masks[2] == 0)), 1000);

  // With gains and the visibility test (from the same noisy disparity).
  SeeThroughOptions options;
  options.gains = {cv::Scalar(0.9, 1.1, 1), cv::Scalar(1, 1, 1.2), cv::Scalar::all(1),
                   cv::Scalar(1.05, 0.95, 1), cv::Scalar(0.8, 0.8, 0.8)};
  options.nearest = nearestDisparities(geometry, disparity);
  const SeeThroughImage cpu_options =
      refocusSeeThroughCpu(geometry, lf.images, lf.masks, disparity, options);
  expectAgree(cpu_options, kernel_->refocus(geometry, lf.images, lf.masks, disparity, options));
  EXPECT_GT(cv::norm(cpu_options.rays, cpu.rays, cv::NORM_L1), 100);  // the test drops rays

  // Gray, and a second call reusing the buffers with a missing view and fewer dynamic pixels.
  std::vector<cv::Mat> gray(5);
  for (size_t k = 0; k < 5; ++k) cv::cvtColor(lf.images[k], gray[k], cv::COLOR_BGR2GRAY);
  expectAgree(refocusSeeThroughCpu(geometry, gray, lf.masks, disparity),
              kernel_->refocus(geometry, gray, lf.masks, disparity));
  expectAgree(refocusSeeThroughCpu(geometry, gray, lf.masks, disparity, options),
              kernel_->refocus(geometry, gray, lf.masks, disparity, options));
  lf.images[4] = cv::Mat();
  lf.masks[4] = cv::Mat();
  expectAgree(refocusSeeThroughCpu(geometry, lf.images, lf.masks, disparity),
              kernel_->refocus(geometry, lf.images, lf.masks, disparity));
  expectAgree(refocusSeeThroughCpu(geometry, lf.images, lf.masks, disparity, options),
              kernel_->refocus(geometry, lf.images, lf.masks, disparity, options));
}

TEST_F(SeeThroughRefocusOpenCl, OccluderDisappears) {
  const Calibration calib = makeArray();
  const ArrayGeometry geometry(calib, 2);
  const LightField lf = renderAll(calib, {0, 1, 2, 3, 4}, makeScene(2, 30));
  const cv::Mat disparity = constantDisparity(geometry.size(2), kBackgroundDisparity);
  const SeeThroughImage cl = kernel_->refocus(geometry, lf.images, lf.masks, disparity);
  expectConsistent(cl, lf.images[2], lf.masks[2], 4);
  EXPECT_EQ(cv::countNonZero(cl.unseen), 0);
  EXPECT_GT(psnr(cl.image, lf.backgrounds[2], lf.masks[2] == 0), 35.0);
  expectAgree(refocusSeeThroughCpu(geometry, lf.images, lf.masks, disparity), cl);
}

TEST_F(SeeThroughRefocusOpenCl, MeanOfTheCountedRays) {
  const Calibration calib = makeArray();
  const ArrayGeometry geometry(calib, 2);
  const std::vector<cv::Mat> images = flatViews();
  std::vector<cv::Mat> masks(5);
  for (cv::Mat& m : masks) m = cv::Mat(240, 320, CV_8UC1, cv::Scalar(255));
  masks[2](cv::Rect(100, 60, 120, 120)) = 0;
  const cv::Mat disparity = constantDisparity({320, 240}, kBackgroundDisparity);
  const SeeThroughImage cl = kernel_->refocus(geometry, images, masks, disparity);
  expectAgree(refocusSeeThroughCpu(geometry, images, masks, disparity), cl);
  EXPECT_EQ(cv::countNonZero(cl.rays == 4), 120 * 120);
  // Nothing dynamic: no work item at all, the reference comes back as it is.
  for (cv::Mat& m : masks) m.setTo(255);
  const SeeThroughImage none = kernel_->refocus(geometry, images, masks, disparity);
  EXPECT_EQ(cv::norm(none.image, images[2], cv::NORM_INF), 0);
  EXPECT_EQ(cv::countNonZero(none.rays == 1), 320 * 240);
  EXPECT_EQ(cv::countNonZero(none.unseen), 0);
}

TEST_F(SeeThroughRefocusOpenCl, MisuseThrows) {
  expectMisuseThrows([this](const ArrayGeometry& g, const std::vector<cv::Mat>& i,
                            const std::vector<cv::Mat>& m,
                            const cv::Mat& d) { return kernel_->refocus(g, i, m, d); });
}

}  // namespace
}  // namespace lfslam
