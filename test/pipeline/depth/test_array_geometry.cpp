// SPDX-License-Identifier: GPL-3.0-or-later
// ArrayGeometry: generalized disparity and plane-induced warps against direct projection.
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/depth/array_geometry.h"

namespace lfslam {
namespace {

// A 3-camera array along x with different intrinsics and a small rotation of camera 2.
Calibration makeArray() {
  std::vector<CameraModel> cams(3);
  for (int k = 0; k < 3; ++k) {
    cams[k].label = "cam" + std::to_string(k);
    cams[k].resolution = {320, 240};
    cams[k].fx = 300 + 10 * k;
    cams[k].fy = 305 + 10 * k;
    cams[k].cx = 160 + k;
    cams[k].cy = 120 - k;
  }
  std::vector<Eigen::Isometry3d> T(3, Eigen::Isometry3d::Identity());
  T[1].translation() = Eigen::Vector3d(-0.1, 0, 0);
  T[2].linear() = Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T[2].translation() = Eigen::Vector3d(-0.2, 0.003, 0.001);
  return Calibration(cams, T);
}

TEST(ArrayGeometry, WarpEqualsProjectionOfTheBackProjectedPoint) {
  const Calibration calib = makeArray();
  const ArrayGeometry g(calib, 1);
  EXPECT_EQ(g.referenceView(), 1);
  EXPECT_NEAR(g.unitBaseline(), 0.1, 1e-9);
  EXPECT_NEAR(g.disparityScale(), 310 * 0.1, 1e-9);
  EXPECT_NEAR(g.offset(0), -1.0, 1e-9);
  for (int from = 0; from < 3; ++from) {
    for (int to = 0; to < 3; ++to) {
      for (const double z : {0.7, 2.0, 9.0}) {
        const CameraModel& mf = g.model(from);
        const double u = 100, v = 170;
        const Eigen::Vector3d X_from((u - mf.cx) / mf.fx * z, (v - mf.cy) / mf.fy * z, z);
        const Eigen::Vector3d X_to = calib.transform(to, from) * X_from;
        const std::vector<cv::Point2d> px = g.model(to).project({{X_to.x(), X_to.y(), X_to.z()}});
        const float d = static_cast<float>(g.disparityOf(z));
        cv::Point2f p;
        const float d_to = g.transferDisparity(to, from, {100.f, 170.f}, d, &p);
        EXPECT_NEAR(p.x, px[0].x, 2e-3) << from << "->" << to << " z " << z;
        EXPECT_NEAR(p.y, px[0].y, 2e-3);
        EXPECT_NEAR(g.depthOf(d_to), X_to.z(), 1e-4 * z);
      }
    }
  }
}

TEST(ArrayGeometry, RectifiedPairGivesOrdinaryDisparity) {
  std::vector<CameraModel> cams(2);
  for (auto& c : cams) {
    c.resolution = {100, 100};
    c.fx = c.fy = 200;
    c.cx = c.cy = 50;
  }
  std::vector<Eigen::Isometry3d> T(2, Eigen::Isometry3d::Identity());
  T[1].translation() = Eigen::Vector3d(-0.5, 0, 0);  // camera 1 to the right of camera 0
  const ArrayGeometry g(Calibration(cams, T), 0);
  const cv::Point2f p = g.warp(1, 0).apply(60, 40, 7.0f);
  EXPECT_FLOAT_EQ(p.x, 53.0f);  // x_right = x_left - d
  EXPECT_FLOAT_EQ(p.y, 40.0f);
  EXPECT_DOUBLE_EQ(g.depthOf(10), 200 * 0.5 / 10);
}

TEST(ArrayGeometry, RejectsBadCameraLists) {
  const Calibration calib = makeArray();
  EXPECT_THROW(ArrayGeometry(calib, std::vector<int>{0}, 0), std::invalid_argument);
  EXPECT_THROW(ArrayGeometry(calib, std::vector<int>{0, 0}, 0), std::invalid_argument);
  EXPECT_THROW(ArrayGeometry(calib, std::vector<int>{0, 5}, 0), std::invalid_argument);
  EXPECT_THROW(ArrayGeometry(calib, std::vector<int>{0, 1}, 2), std::invalid_argument);
  const ArrayGeometry sub(calib, std::vector<int>{0, 2}, 2);
  EXPECT_EQ(sub.viewCount(), 2);
  EXPECT_EQ(sub.referenceView(), 1);
  EXPECT_EQ(sub.camera(0), 0);
  const Calibration part = sub.subsetCalibration();
  ASSERT_EQ(part.size(), 2);
  EXPECT_EQ(part.camera(1).fx, calib.camera(2).fx);
  EXPECT_TRUE(part.transform(1, 0).isApprox(calib.transform(2, 0), 1e-12));
}

}  // namespace
}  // namespace lfslam
