// SPDX-License-Identifier: GPL-3.0-or-later
// OpenCV's RgbdOdometry as the evaluation's peer: it tracks the simulator's static scene with
// exact depth, and a failed compute() is a loss that keeps the last pose.
#include "pipeline/tracking/rgbd_odometry_peer.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "test/support/simulated_reference_view.h"

namespace lfslam {
namespace {

// The simulator's STATIC scene, made once for both tests.
const SimulatedReferenceView& views() {
  static const SimulatedReferenceView v("STATIC");
  return v;
}

TEST(RgbdOdometryPeerOnTheSimulator, StaticSceneDriftsLittle) {
  RgbdOdometryPeer peer(views().cameraMatrix());
  const SimulatedReferenceView::View first = views().view(0);
  const Eigen::Isometry3d T_w0 = first.T_world_camera;
  EXPECT_FALSE(peer.track(first.image, first.depth).lost);
  double worst = 0, worst_deg = 0, path = 0;
  Eigen::Vector3d previous = Eigen::Vector3d::Zero();
  for (int i = 1; i <= 30; ++i) {
    const SimulatedReferenceView::View v = views().view(i);
    const RgbdOdometryPeerResult r = peer.track(v.image, v.depth);
    ASSERT_FALSE(r.lost) << "snapshot " << i;
    const Eigen::Isometry3d truth = T_w0.inverse() * v.T_world_camera;
    const Eigen::Isometry3d error = truth.inverse() * r.T_world_camera;
    worst = std::max(worst, error.translation().norm());
    worst_deg = std::max(worst_deg, Eigen::AngleAxisd(error.rotation()).angle() * 180 / M_PI);
    path += (truth.translation() - previous).norm();
    previous = truth.translation();
  }
  std::printf("  path %.3f m, worst position error %.4f m, %.3f deg\n", path, worst, worst_deg);
  EXPECT_GT(path, 0.3) << "the robot moved";
  // A wrong chaining order (Rt inverted) ends about twice the path off; drift is ~1 %.
  EXPECT_LT(worst, 0.03);
  EXPECT_LT(worst_deg, 1.0);
  EXPECT_EQ(peer.losses(), 0);
}

TEST(RgbdOdometryPeerOnTheSimulator, FailedComputeIsALossThatKeepsThePose) {
  RgbdOdometryPeer peer(views().cameraMatrix());
  const SimulatedReferenceView::View start = views().view(0);
  peer.track(start.image, start.depth);
  const SimulatedReferenceView::View v = views().view(2);
  const cv::Mat &image = v.image, &depth = v.depth;
  const RgbdOdometryPeerResult moved = peer.track(image, depth);
  ASSERT_FALSE(moved.lost);
  EXPECT_GT(moved.T_world_camera.translation().norm(), 0.02) << "two snapshots at 0.4 m/s";
  // No known depth: nothing to align.
  const RgbdOdometryPeerResult lost = peer.track(image, cv::Mat::zeros(depth.size(), CV_32FC1));
  EXPECT_TRUE(lost.lost);
  EXPECT_EQ(peer.losses(), 1);
  EXPECT_TRUE(lost.T_world_camera.isApprox(moved.T_world_camera));
  EXPECT_THROW(peer.track(image, cv::Mat(depth.size(), CV_16UC1)), std::invalid_argument);
}

}  // namespace
}  // namespace lfslam
