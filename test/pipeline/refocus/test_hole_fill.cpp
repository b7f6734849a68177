// SPDX-License-Identifier: GPL-3.0-or-later
// fillUnseen(): the pixels no view sees take the remembered background, else the farther side
// of the hole on their row; nothing stays black.
#include <gtest/gtest.h>

#include <stdexcept>

#include <opencv2/core.hpp>

#include "pipeline/refocus/hole_fill.h"

namespace lfslam {
namespace {

// A row picture: grey 50 at disparity 2 (far) on the left, 200 at disparity 10 (near) on the
// right, a hole of unseen pixels between columns 20 and 40 (black, as the refocus leaves it).
struct Row {
  cv::Mat image = cv::Mat(8, 60, CV_8UC1, cv::Scalar(50));
  cv::Mat disparity = cv::Mat(8, 60, CV_32FC1, cv::Scalar(2));
  cv::Mat unseen = cv::Mat::zeros(8, 60, CV_8UC1);
  Row() {
    image.colRange(40, 60).setTo(200);
    disparity.colRange(40, 60).setTo(10);
    unseen.colRange(20, 40).setTo(255);
    image.setTo(0, unseen);
  }
};

TEST(HoleFill, TheFartherSideFillsTheHole) {
  Row r;
  const HoleFillStats stats = fillUnseen(r.image, r.unseen, r.disparity);
  EXPECT_EQ(stats.painted, 8 * 20);
  EXPECT_EQ(stats.remembered, 0);
  for (int u = 20; u < 40; ++u) EXPECT_EQ(r.image.at<uchar>(3, u), 50) << u;
  // The far side on the right instead: the right's value.
  Row flipped;
  flipped.disparity.colRange(0, 20).setTo(12);
  fillUnseen(flipped.image, flipped.unseen, flipped.disparity);
  for (int u = 20; u < 40; ++u) EXPECT_EQ(flipped.image.at<uchar>(3, u), 200) << u;
}

TEST(HoleFill, SidesAtOneDepthAreBlendedAndWithoutDepthToo) {
  Row r;
  r.disparity.setTo(5);
  fillUnseen(r.image, r.unseen, r.disparity);
  EXPECT_NEAR(r.image.at<uchar>(0, 20), 50 + 150 / 21.0, 1);
  EXPECT_NEAR(r.image.at<uchar>(0, 39), 200 - 150 / 21.0, 1);
  for (int u = 21; u < 40; ++u) EXPECT_GE(r.image.at<uchar>(0, u), r.image.at<uchar>(0, u - 1));
  Row no_depth;
  fillUnseen(no_depth.image, no_depth.unseen);
  EXPECT_EQ(cv::norm(no_depth.image, r.image, cv::NORM_INF), 0);
}

TEST(HoleFill, TheRememberedBackgroundComesFirst) {
  Row r;
  cv::Mat remembered(r.image.size(), CV_8UC1, cv::Scalar(120));
  cv::Mat known = cv::Mat::zeros(r.image.size(), CV_8UC1);
  known(cv::Rect(20, 0, 10, 8)).setTo(1);
  const HoleFillStats stats = fillUnseen(r.image, r.unseen, r.disparity, remembered, known);
  EXPECT_EQ(stats.remembered, 8 * 10);
  EXPECT_EQ(stats.painted, 8 * 10);
  EXPECT_EQ(r.image.at<uchar>(2, 25), 120);
  // The rest of the hole lies between the remembered 120 (at disparity 2) and the near 200.
  EXPECT_EQ(r.image.at<uchar>(2, 35), 120);
  EXPECT_EQ(r.image.at<uchar>(2, 10), 50) << "seen pixels are untouched";
  EXPECT_EQ(r.image.at<uchar>(2, 50), 200);
}

TEST(HoleFill, WholeRowsTakeTheirColumnAndColourWorks) {
  cv::Mat image(10, 12, CV_8UC3, cv::Scalar(10, 20, 30));
  image.rowRange(5, 10).setTo(cv::Scalar(70, 80, 90));
  cv::Mat unseen = cv::Mat::zeros(10, 12, CV_8UC1);
  unseen.rowRange(0, 3).setTo(255);  // whole rows: nothing beside them
  unseen(cv::Rect(0, 6, 12, 4)).setTo(255);
  image.setTo(cv::Scalar::all(0), unseen);
  fillUnseen(image, unseen);
  EXPECT_EQ(image.at<cv::Vec3b>(0, 4), cv::Vec3b(10, 20, 30)) << "from row 3 below";
  EXPECT_EQ(image.at<cv::Vec3b>(9, 4), cv::Vec3b(70, 80, 90)) << "from row 5 above";
  cv::Mat black;
  cv::inRange(image, cv::Scalar::all(0), cv::Scalar::all(0), black);
  EXPECT_EQ(cv::countNonZero(black), 0);
  // Nothing seen at all: nothing to paint from, the image stays.
  cv::Mat all = cv::Mat::zeros(4, 4, CV_8UC1), everything(4, 4, CV_8UC1, cv::Scalar(255));
  EXPECT_EQ(fillUnseen(all, everything).painted, 0);
}

TEST(HoleFill, MisuseThrows) {
  Row r;
  cv::Mat f32(r.image.size(), CV_32FC1);
  EXPECT_THROW(fillUnseen(f32, r.unseen), std::invalid_argument);
  EXPECT_THROW(fillUnseen(r.image, r.unseen.colRange(0, 10).clone()), std::invalid_argument);
  EXPECT_THROW(fillUnseen(r.image, r.unseen, r.image), std::invalid_argument);
  EXPECT_THROW(fillUnseen(r.image, r.unseen, r.disparity, r.image), std::invalid_argument)
      << "remembered without its mask";
}

}  // namespace
}  // namespace lfslam
