// SPDX-License-Identifier: GPL-3.0-or-later
// The static depth memory by hand: a remembered plane seen from another pose has the disparity
// its geometry says; only measured pixels are kept; the newest keyframe wins; keyframes follow
// the interval and the count; a time going back restarts it; the constant-velocity pose. On the
// simulator: one snapshot's memory, at the true poses, predicts a later snapshot's true
// background disparity.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "drivers/sim/simulator.h"
#include "pipeline/frontend/light_field_frontend.h"
#include "pipeline/frontend/static_depth_memory.h"

namespace lfslam {
namespace {

// Five pinhole cameras 0.1 m apart along x, 200x150, f 200 px: disparity scale 20 px m.
Calibration pinholeArray() {
  std::vector<CameraModel> cams(5);
  std::vector<Eigen::Isometry3d> T(5, Eigen::Isometry3d::Identity());
  for (int k = 0; k < 5; ++k) {
    CameraModel& c = cams[static_cast<size_t>(k)];
    c.label = "cam" + std::to_string(k);
    c.resolution = {200, 150};
    c.fx = c.fy = 200;
    c.cx = 99.5;
    c.cy = 74.5;
    T[static_cast<size_t>(k)].translation() = Eigen::Vector3d(-0.1 * k, 0, 0);
  }
  return Calibration(cams, T);
}

// A front-end output whose reference sees a fronto-parallel plane at `z` m everywhere, all
// static (the memory reads disparity, rays and the reference's static mask).
FrontEndOutput planeOutput(const ArrayGeometry& g, double z) {
  FrontEndOutput out;
  const cv::Size size = g.size(g.referenceView());
  out.disparity = cv::Mat(size, CV_32FC1, cv::Scalar(g.disparityOf(z)));
  out.rays = cv::Mat(size, CV_8UC1, cv::Scalar(1));
  out.static_masks.assign(static_cast<size_t>(g.viewCount()), cv::Mat(size, CV_8UC1, 255));
  return out;
}

Eigen::Isometry3d moved(double x, double y, double z) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

TEST(StaticDepthMemory, APlaneSeenFromAnotherPose) {
  const Calibration calib = pinholeArray();
  const ArrayGeometry g(calib, 2);
  StaticDepthMemory memory(g, {});
  EXPECT_TRUE(memory.predict(Eigen::Isometry3d::Identity()).empty()) << "nothing remembered";
  ASSERT_TRUE(memory.remember(planeOutput(g, 3.0), Eigen::Isometry3d::Identity(), 0.0));

  // 0.5 m back (camera z points at the plane): 3.5 m away, and the border was not seen.
  const cv::Mat back = memory.predict(moved(0, 0, -0.5));
  ASSERT_EQ(back.type(), CV_32FC1);
  ASSERT_EQ(back.size(), cv::Size(200, 150));
  EXPECT_NEAR(back.at<float>(75, 100), g.disparityOf(3.5), 1e-4);
  EXPECT_TRUE(std::isnan(back.at<float>(0, 0)));
  EXPECT_TRUE(std::isnan(back.at<float>(149, 199)));
  const int finite = cv::countNonZero(back == back);  // NaN != NaN
  // The old view's 200x150 px at 3 m are 171x129 px at 3.5 m.
  EXPECT_NEAR(finite, 171 * 129, 171 * 129 * 0.05);

  // 0.3 m to the right: the same depth, and the right edge (beyond the old view) not seen.
  const cv::Mat right = memory.predict(moved(0.3, 0, 0));
  EXPECT_NEAR(right.at<float>(75, 50), g.disparityOf(3.0), 1e-4);
  EXPECT_TRUE(std::isnan(right.at<float>(75, 199)));  // 0.3 m at 3 m: 20 px not seen
  EXPECT_FALSE(std::isnan(right.at<float>(75, 170)));
}

TEST(StaticDepthMemory, OnlyMeasuredPixelsAndTheNewestKeyframeWins) {
  const Calibration calib = pinholeArray();
  const ArrayGeometry g(calib, 2);
  StaticDepthMemory memory(g, {});
  FrontEndOutput far = planeOutput(g, 3.0);
  // The right half is dynamic in the reference: one ray there (not measured) except a band
  // with two (measured: the other views agreed on it).
  far.static_masks[2](cv::Rect(100, 0, 100, 150)).setTo(0);
  far.rays(cv::Rect(150, 0, 20, 150)).setTo(2);
  ASSERT_TRUE(memory.remember(far, Eigen::Isometry3d::Identity(), 0.0));
  cv::Mat d = memory.predict(Eigen::Isometry3d::Identity());
  EXPECT_NEAR(d.at<float>(75, 40), g.disparityOf(3.0), 1e-4);
  EXPECT_TRUE(std::isnan(d.at<float>(75, 120))) << "one ray: not measured";
  EXPECT_NEAR(d.at<float>(75, 160), g.disparityOf(3.0), 1e-4) << "two rays: measured";
  // The front-end's own mask, where it has one, decides instead (the band was filled).
  far.measured = far.static_masks[2].clone();
  StaticDepthMemory by_mask(g, {});
  ASSERT_TRUE(by_mask.remember(far, Eigen::Isometry3d::Identity(), 0.0));
  EXPECT_TRUE(std::isnan(by_mask.predict(Eigen::Isometry3d::Identity()).at<float>(75, 160)));

  // A newer keyframe with a nearer plane over the top half only.
  FrontEndOutput near = planeOutput(g, 2.0);
  near.disparity(cv::Rect(0, 75, 200, 75)).setTo(-1.0f);  // invalid
  ASSERT_TRUE(memory.remember(near, Eigen::Isometry3d::Identity(), 1.0));
  d = memory.predict(Eigen::Isometry3d::Identity());
  EXPECT_NEAR(d.at<float>(30, 40), g.disparityOf(2.0), 1e-4) << "the newest";
  EXPECT_NEAR(d.at<float>(120, 40), g.disparityOf(3.0), 1e-4) << "the older, where it alone is";
}

TEST(StaticDepthMemory, KeyframesFollowTheIntervalAndTheCount) {
  const Calibration calib = pinholeArray();
  const ArrayGeometry g(calib, 2);
  StaticDepthMemoryOptions o;  // 0.5 s, 4 keyframes
  StaticDepthMemory memory(g, o);
  const FrontEndOutput out = planeOutput(g, 3.0);
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  EXPECT_TRUE(memory.remember(out, I, 0.0));
  EXPECT_FALSE(memory.remember(out, I, 0.2));
  EXPECT_TRUE(memory.remember(out, I, 0.5));
  for (double t = 1.0; t <= 3.0; t += 0.5) EXPECT_TRUE(memory.remember(out, I, t));
  EXPECT_EQ(memory.keyframeCount(), 4u);
  EXPECT_TRUE(memory.remember(out, I, 0.1)) << "time went back: a new start";
  EXPECT_EQ(memory.keyframeCount(), 1u);
  memory.clear();
  EXPECT_TRUE(memory.predict(I).empty());
  EXPECT_FALSE(memory.remember(FrontEndOutput{}, I, 5.0)) << "no disparity: nothing to keep";

  o.enabled = false;
  StaticDepthMemory off(g, o);
  EXPECT_FALSE(off.remember(out, I, 0.0));
  EXPECT_TRUE(off.predict(I).empty());
  o.enabled = true;
  o.keyframes = 0;
  EXPECT_THROW(StaticDepthMemory(g, o), std::invalid_argument);
  o.keyframes = 4;
  o.keyframe_interval_s = -1;
  EXPECT_THROW(StaticDepthMemory(g, o), std::invalid_argument);
}

TEST(StaticDepthMemory, ConstantVelocityPose) {
  Eigen::Isometry3d a = Eigen::Isometry3d::Identity(), b = a;
  b.linear() = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()).toRotationMatrix();
  b.translation() = Eigen::Vector3d(0.2, 0, 0.1);
  // Two steps of the same motion: b * (a^-1 b).
  const Eigen::Isometry3d c = extrapolatePose(a, 1.0, b, 2.0, 3.0);
  const Eigen::Isometry3d expected = b * (a.inverse() * b);
  EXPECT_LT((c.matrix() - expected.matrix()).norm(), 1e-9);
  // Half a step: the rotation by 0.15 rad in all.
  const Eigen::Isometry3d h = extrapolatePose(a, 1.0, b, 2.0, 2.5);
  EXPECT_NEAR(Eigen::AngleAxisd(h.rotation()).angle(), 0.15, 1e-9);
  EXPECT_TRUE(extrapolatePose(a, 2.0, b, 2.0, 3.0).isApprox(b)) << "no time between them";
}

// update() and predictAt(), as lfslamd uses them: the prediction is at the constant-velocity pose
// of the last two tracked updates, and a tracking lost for a second forgets the keyframes.
TEST(StaticDepthMemory, UpdatesPredictAtTheConstantVelocityPose) {
  const Calibration calib = pinholeArray();
  const ArrayGeometry g(calib, 2);
  StaticDepthMemory memory(g, {});
  EXPECT_TRUE(memory.predictAt(0.0).empty());
  const FrontEndOutput plane = planeOutput(g, 3.0);
  memory.update(plane, Eigen::Isometry3d::Identity(), 0.0, false);
  // One pose so far: no velocity, no prediction.
  EXPECT_TRUE(memory.predictAt(0.1).empty());
  memory.update(plane, moved(0, 0, -0.2), 0.1, false);  // backing away at 2 m/s
  EXPECT_EQ(memory.keyframeCount(), 1u) << "0.1 s: no new keyframe";
  // At 0.2 s the camera is 0.4 m back: 3.4 m from the first keyframe's plane.
  EXPECT_NEAR(memory.predictAt(0.2).at<float>(75, 100), g.disparityOf(3.4), 1e-4);
  // Lost: the snapshot is not remembered and nothing is predicted at the motion model's pose,
  // but the keyframes stay (the tracker relocalizes into the same map) until the tracking has
  // been lost for forget_lost_s (1 s).
  memory.update(planeOutput(g, 1.0), moved(0, 0, -0.4), 0.2, true);
  EXPECT_TRUE(memory.predictAt(0.3).empty()) << "lost: no prediction";
  memory.update(planeOutput(g, 1.0), moved(0, 0, -0.6), 0.8, true);
  EXPECT_EQ(memory.keyframeCount(), 1u) << "lost for 0.6 s: the keyframe stays";
  // 0.6 m back: the keyframe's plane 3.6 m away, not the lost snapshots' 1 m plane.
  EXPECT_NEAR(memory.predict(moved(0, 0, -0.6)).at<float>(75, 100), g.disparityOf(3.6), 1e-4);
  memory.update(plane, moved(0, 0, -0.6), 0.9, false);
  EXPECT_TRUE(memory.predictAt(1.0).empty()) << "one tracked pose since: no velocity yet";
  memory.update(plane, moved(0, 0, -0.6), 1.0, false);
  EXPECT_FALSE(memory.predictAt(1.1).empty()) << "two tracked: predicted again";
  memory.update(plane, moved(0, 0, -0.8), 1.2, true);
  EXPECT_EQ(memory.keyframeCount(), 2u);
  memory.update(plane, moved(0, 0, -0.8), 2.2, true);
  EXPECT_EQ(memory.keyframeCount(), 0u) << "lost for 1 s: forgotten";
}

// The plane at 3 m with a person on the reference's left half: the reference (`reference`
// everywhere) sees them, the other views the background behind them (`refocused`).
FrontEndOutput personOnTheLeft(const ArrayGeometry& g, const cv::Scalar& reference,
                               const cv::Scalar& refocused) {
  FrontEndOutput out = planeOutput(g, 3.0);
  const cv::Size size = out.disparity.size();
  out.reference = cv::Mat(size, CV_8UC3, reference);
  out.refocused = cv::Mat(size, CV_8UC3, refocused);
  cv::Mat static_ref(size, CV_8UC1, cv::Scalar(255));
  static_ref(cv::Rect(0, 0, size.width / 2, size.height)).setTo(0);
  out.static_masks[static_cast<size_t>(g.referenceView())] = static_ref;
  out.rays.setTo(2);
  return out;
}

// The memory keeps each point's grey (the reference's where it is static there, the
// see-through image's behind a person) and predicts it with the disparity; excluded pixels are
// not remembered.
TEST(StaticDepthMemory, RemembersTheBackgroundsGreyAndLeavesOutTheExcluded) {
  const Calibration calib = pinholeArray();
  const ArrayGeometry g(calib, 2);
  StaticDepthMemory memory(g, {});
  const FrontEndOutput out = personOnTheLeft(g, cv::Scalar::all(100), cv::Scalar::all(200));
  const cv::Size size = out.disparity.size();
  cv::Mat exclude = cv::Mat::zeros(size, CV_8UC1);
  exclude(cv::Rect(size.width - 40, 0, 40, 40)).setTo(255);  // found in front after all
  ASSERT_TRUE(memory.remember(out, Eigen::Isometry3d::Identity(), 0.0, exclude));
  cv::Mat grey;
  const cv::Mat d = memory.predict(Eigen::Isometry3d::Identity(), &grey);
  ASSERT_EQ(grey.type(), CV_32FC1);
  EXPECT_NEAR(grey.at<float>(75, 40), 200, 1e-3) << "behind the person: the see-through grey";
  EXPECT_NEAR(grey.at<float>(75, 160), 100, 1e-3) << "where the reference sees it: its own";
  EXPECT_TRUE(std::isnan(d.at<float>(10, size.width - 10))) << "excluded: not remembered";
  EXPECT_TRUE(std::isnan(grey.at<float>(10, size.width - 10)));
  EXPECT_FALSE(std::isnan(d.at<float>(60, size.width - 10)));
}

// ... and its colour, for the pixels no view sees: the same points, valid where the grey is.
TEST(StaticDepthMemory, RemembersTheBackgroundsColour) {
  const Calibration calib = pinholeArray();
  const ArrayGeometry g(calib, 2);
  StaticDepthMemory memory(g, {});
  const FrontEndOutput out = personOnTheLeft(g, {10, 20, 30}, {200, 150, 100});
  const cv::Size size = out.disparity.size();
  ASSERT_TRUE(memory.remember(out, Eigen::Isometry3d::Identity(), 0.0));
  cv::Mat grey, image;
  memory.predict(moved(0.05, 0, 0), &grey, &image);
  ASSERT_EQ(image.type(), CV_8UC3);
  EXPECT_EQ(image.at<cv::Vec3b>(75, 40), cv::Vec3b(200, 150, 100)) << "the see-through's";
  EXPECT_EQ(image.at<cv::Vec3b>(75, 160), cv::Vec3b(10, 20, 30)) << "the reference's own";
  // Moved 5 cm right, the plane at 3 m shifts 3.3 px left: the right border is not remembered.
  EXPECT_TRUE(std::isnan(grey.at<float>(75, size.width - 1)));
  EXPECT_FALSE(std::isnan(grey.at<float>(75, size.width - 10)));
  cv::Mat only_disparity;
  memory.predict(Eigen::Isometry3d::Identity(), nullptr, &only_disparity);
  EXPECT_TRUE(only_disparity.empty()) << "the image needs the grey";
}

// The simulator's poses and the front-end's pinhole geometry fit: the memory of a snapshot, at
// the true poses, gives a snapshot a second later its true background disparity.
TEST(StaticDepthMemory, PredictsTheSimulatorsBackgroundASecondLater) {
  sim::SimulatorOptions so = sim::presetOptions("B");
  so.array.width = 360;
  so.array.height = 270;
  so.array.fx = so.array.fy = 445;
  so.room.texel = 0.008;
  const sim::Simulator simulator(so);
  const ArrayGeometry geometry(simulator.calibration(), simulator.referenceCamera());
  FrontEndOptions fo;
  fo.backend = ComputeBackend::kCpu;
  fo.depth.disp_max = 80;
  LightFieldFrontEnd frontend(geometry, fo);
  const int later = 60, earlier = 50;
  const GroundTruthSnapshot a = simulator.render(earlier);
  FrontEndInput in;
  for (const Frame& f : a.snapshot.frames) in.images.push_back(f.image);
  in.dynamic_probability = a.masks;
  StaticDepthMemory memory(geometry, {});
  ASSERT_TRUE(memory.remember(frontend.process(in), a.T_world_ref, earlier * 0.1));
  const GroundTruthSnapshot b = simulator.render(later);
  ASSERT_GT((b.T_world_ref.translation() - a.T_world_ref.translation()).norm(), 0.05)
      << "the robot moved";
  const cv::Mat predicted = memory.predict(b.T_world_ref);

  cv::Mat mx, my, truth_depth;
  geometry.undistortMaps(geometry.referenceView(), mx, my);
  cv::remap(b.background_depth, truth_depth, mx, my, cv::INTER_NEAREST);
  std::vector<double> errors;
  for (int v = 0; v < predicted.rows; ++v)
    for (int u = 0; u < predicted.cols; ++u) {
      const float d = predicted.at<float>(v, u), z = truth_depth.at<float>(v, u);
      if (std::isfinite(d) && z > 0) errors.push_back(std::abs(d - geometry.disparityOf(z)));
    }
  ASSERT_GT(errors.size(), predicted.total() / 2);
  std::nth_element(errors.begin(), errors.begin() + static_cast<long>(errors.size() / 2),
                   errors.end());
  const double median = errors[errors.size() / 2];
  std::printf("predicted %.1f %% of the pixels, median disparity error %.3f px\n",
              100.0 * errors.size() / predicted.total(), median);
  EXPECT_LT(median, 0.3);
}

}  // namespace
}  // namespace lfslam
