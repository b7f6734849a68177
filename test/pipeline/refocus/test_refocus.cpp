// SPDX-License-Identifier: GPL-3.0-or-later
// The focal-plane refocus brings exactly the focal plane into focus: on the simulator's empty
// room, pixels whose true depth is the focal depth match the reference view, others blur.
#include "pipeline/refocus/focal_plane_refocus.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "drivers/sim/simulator.h"

namespace lfslam {
namespace {

struct Scene {
  sim::Simulator sim;
  GroundTruthSnapshot gt;
  std::vector<cv::Mat> images;
};

Scene emptyRoom() {
  sim::SimulatorOptions o = sim::presetOptions("STATIC");
  o.array.noise_sigma = 0;
  o.array.exposure_spread = 0;
  o.array.width = 360;
  o.array.height = 270;
  o.array.fx = o.array.fy = 445;
  o.room.texel = 0.008;
  Scene s{sim::Simulator(o), {}, {}};
  s.gt = s.sim.render(40);
  for (const Frame& f : s.gt.snapshot.frames) s.images.push_back(f.image);
  return s;
}

// Mean absolute difference between `a` and `b` where `mask` is set.
double meanDiff(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  return cv::mean(d, mask)[0];
}

TEST(FocalPlaneRefocus, FocusesTheFocalPlaneAndBlursTheRest) {
  const Scene s = emptyRoom();
  const int ref = s.sim.referenceCamera();
  cv::Mat depth;  // true depth in the refocused (undistorted) geometry
  {
    const FocalPlaneRefocus geometry(s.sim.calibration(), ref, {});
    cv::Mat bd = s.gt.background_depth;
    // Nearest-neighbour depth into the undistorted image, via the reference's own map.
    cv::Mat mx, my;
    s.sim.calibration().camera(ref).undistortMaps(s.sim.calibration().camera(ref).cameraMatrix(),
                                                  bd.size(), mx, my);
    cv::remap(bd, depth, mx, my, cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
  }
  double lo, hi;
  cv::minMaxLoc(depth, &lo, &hi, nullptr, nullptr, depth > 0);
  const double z = 0.5 * (lo + hi);
  const FocalPlaneRefocus refocus(s.sim.calibration(), ref, {z});
  const std::vector<bool> all(s.images.size(), true);
  const cv::Mat out = refocus.refocus(s.images, all);
  const cv::Mat reference = refocus.undistortReference(s.images[static_cast<size_t>(ref)]);
  ASSERT_EQ(out.size(), reference.size());
  ASSERT_EQ(out.type(), CV_8UC3);
  cv::Mat gray_out, gray_ref;
  cv::cvtColor(out, gray_out, cv::COLOR_BGR2GRAY);
  cv::cvtColor(reference, gray_ref, cv::COLOR_BGR2GRAY);
  const cv::Mat in_focus = (depth > z * 0.98) & (depth < z * 1.02);
  const cv::Mat out_of_focus = ((depth > 0) & (depth < z * 0.6)) | (depth > z * 1.6);
  ASSERT_GT(cv::countNonZero(in_focus), 500);
  ASSERT_GT(cv::countNonZero(out_of_focus), 500);
  const double sharp = meanDiff(gray_out, gray_ref, in_focus);
  const double blurred = meanDiff(gray_out, gray_ref, out_of_focus);
  RecordProperty("in_focus_mad", std::to_string(sharp));
  RecordProperty("out_of_focus_mad", std::to_string(blurred));
  EXPECT_LT(sharp, 6.0);
  EXPECT_GT(blurred, 2 * sharp);
}

TEST(FocalPlaneRefocus, LeavesOutUnusableViewsAndRejectsBadInput) {
  const Scene s = emptyRoom();
  const int ref = s.sim.referenceCamera();
  const FocalPlaneRefocus refocus(s.sim.calibration(), ref, {3.0});
  // Only the reference: the output is the undistorted reference itself.
  std::vector<bool> only_ref(s.images.size(), false);
  only_ref[static_cast<size_t>(ref)] = true;
  const cv::Mat out = refocus.refocus(s.images, only_ref);
  EXPECT_LE(
      cv::norm(out, refocus.undistortReference(s.images[static_cast<size_t>(ref)]), cv::NORM_INF),
      1);
  EXPECT_THROW(FocalPlaneRefocus(s.sim.calibration(), 9, {3.0}), std::invalid_argument);
  EXPECT_THROW(FocalPlaneRefocus(s.sim.calibration(), ref, {-1.0}), std::invalid_argument);
  EXPECT_THROW(refocus.refocus({s.images[0]}, {true}), std::invalid_argument);
}

}  // namespace
}  // namespace lfslam
