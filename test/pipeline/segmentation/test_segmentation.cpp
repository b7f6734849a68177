// SPDX-License-Identifier: GPL-3.0-or-later
// Static masks from dynamic probabilities, and the segmenter backends.
#include <gtest/gtest.h>

#include "pipeline/segmentation/segmenter_factory.h"

namespace lfslam {
namespace {

TEST(StaticMask, ThresholdsProbabilitiesAndMasks) {
  cv::Mat prob(4, 4, CV_32FC1, cv::Scalar(0.2));
  prob.at<float>(1, 1) = 0.7f;   // exactly the threshold: dynamic
  prob.at<float>(2, 2) = 0.69f;  // just below: static
  SegmentationOptions o;
  const cv::Mat s = staticMask(prob, prob.size(), o);
  EXPECT_EQ(s.at<uchar>(1, 1), 0);
  EXPECT_EQ(s.at<uchar>(2, 2), 255);
  EXPECT_EQ(cv::countNonZero(s), 15);
  cv::Mat mask8 = cv::Mat::zeros(4, 4, CV_8UC1);
  mask8.at<uchar>(0, 3) = 255;
  EXPECT_EQ(cv::countNonZero(staticMask(mask8, mask8.size(), o)), 15);
  EXPECT_EQ(cv::countNonZero(staticMask(cv::Mat(), {4, 4}, o)), 16) << "empty: nothing dynamic";
}

TEST(StaticMask, DilationGrowsTheDynamicRegion) {
  cv::Mat prob = cv::Mat::zeros(21, 21, CV_32FC1);
  prob.at<float>(10, 10) = 1;
  SegmentationOptions o;
  o.dilation_px = 3;
  const cv::Mat s = staticMask(prob, prob.size(), o);
  EXPECT_EQ(s.at<uchar>(10, 13), 0);
  EXPECT_EQ(s.at<uchar>(10, 14), 255);
  EXPECT_EQ(s.at<uchar>(13, 10), 0);
  EXPECT_EQ(s.at<uchar>(13, 13), 255) << "an ellipse, not a square";
}

TEST(StaticMask, RejectsMisfits) {
  SegmentationOptions o;
  EXPECT_THROW(staticMask(cv::Mat::zeros(4, 4, CV_32FC1), {5, 4}, o), std::invalid_argument);
  EXPECT_THROW(staticMask(cv::Mat::zeros(4, 4, CV_16UC1), {4, 4}, o), std::invalid_argument);
}

TEST(Segmenter, GroundTruthPassesTheSimulatorsMasksAndNamesAMissingOne) {
  SegmentationOptions o;
  auto seg = makeSegmenter(o);
  Snapshot s;
  s.frames.resize(3);
  for (int k = 0; k < 3; ++k) {
    s.frames[k].camera = k;
    s.frames[k].image = cv::Mat::zeros(2, 2, CV_8UC1);
    s.frames[k].truth_mask = cv::Mat(2, 2, CV_8UC1, cv::Scalar(k * 100));
  }
  s.frames[1].image = cv::Mat();  // missing frame
  const std::vector<cv::Mat> p = seg->dynamicProbability(s);
  ASSERT_EQ(p.size(), 3u);
  EXPECT_TRUE(p[1].empty());
  EXPECT_EQ(p[2].at<uchar>(0, 0), 200);
  s.frames[2].truth_mask = cv::Mat();
  try {
    seg->dynamicProbability(s);
    FAIL() << "no ground truth must throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("camera 2"), std::string::npos) << e.what();
  }
  o.kind = "none";
  EXPECT_EQ(makeSegmenter(o)->dynamicProbability(s).size(), 3u);
  o.kind = "magic";
  EXPECT_THROW(makeSegmenter(o), std::invalid_argument);
}

}  // namespace
}  // namespace lfslam
