// SPDX-License-Identifier: GPL-3.0-or-later
// Cross-view completion of the people masks: a person missed in some views is carried there from
// the views that found it, at the person's disparity.
#include "pipeline/frontend/mask_completion.h"

#include <gtest/gtest.h>

#include "test/support/synthetic_light_field.h"

namespace lfslam {
namespace {

double iou(const cv::Mat& a, const cv::Mat& b) {
  const int uni = cv::countNonZero(a | b);
  return uni == 0 ? 1.0 : static_cast<double>(cv::countNonZero(a & b)) / uni;
}

class MaskCompletion : public ::testing::Test {
 protected:
  void SetUp() override {
    calibration_ = synthetic::rectifiedArray(5, {240, 180}, 200, 0.1);
    geometry_ = std::make_unique<ArrayGeometry>(calibration_, 2);
    // A textured "person" 1.2 m from the array in front of a wall at 4 m.
    const synthetic::TexturedPlane person =
        synthetic::rectangle(1.2, 0.05, 0.0, 0.35, 0.6, synthetic::noiseTexture(7), true, 0.003);
    lf_ = synthetic::render(calibration_, {0, 1, 2, 3, 4}, 2,
                            {synthetic::frontoParallel(4.0, synthetic::noiseTexture(3)), person});
    synthetic::addNoise(lf_, 1.0, 11);
    for (const cv::Mat& s : lf_.static_masks) truth_.push_back(~s);
  }
  // Disparities of the test array: S = 200 px * 0.1 m = 20 px m; the person is at 16.7 px.
  static constexpr float kDispMax = 30;
  Calibration calibration_ = synthetic::rectifiedArray(2, {8, 8}, 10, 0.1);
  std::unique_ptr<ArrayGeometry> geometry_;
  synthetic::LightField lf_;
  std::vector<cv::Mat> truth_;  // 255 = person
};

TEST_F(MaskCompletion, CarriesAPersonIntoTheViewsThatMissedIt) {
  ASSERT_GT(cv::countNonZero(truth_[0]), 1000);
  std::vector<cv::Mat> masks = truth_;
  masks[0] = cv::Mat::zeros(masks[0].size(), CV_8UC1);  // the segmenter missed it here
  masks[4] = cv::Mat::zeros(masks[4].size(), CV_8UC1);  // and here
  MaskCompletionOptions o;
  o.enabled = true;
  o.block_px = 16;
  o.min_block_pixels = 16;
  o.sample_step = 2;
  const MaskCompletionStats stats =
      completeDynamicMasks(*geometry_, lf_.images, 0, kDispMax, 0.5f, o, masks);
  EXPECT_GT(stats.blocks, 10);
  EXPECT_GT(stats.added_px, 0);
  for (int k : {0, 4}) {
    EXPECT_GT(iou(masks[static_cast<size_t>(k)], truth_[static_cast<size_t>(k)]), 0.8)
        << "view " << k;
    // Nothing much beyond the person and the grown margin.
    EXPECT_LT(cv::countNonZero(masks[static_cast<size_t>(k)] & ~truth_[static_cast<size_t>(k)]),
              cv::countNonZero(truth_[static_cast<size_t>(k)]) / 4)
        << "view " << k;
  }
  for (int k : {1, 2, 3})
    EXPECT_LT(cv::countNonZero(masks[static_cast<size_t>(k)] & ~truth_[static_cast<size_t>(k)]),
              cv::countNonZero(truth_[static_cast<size_t>(k)]) / 4)
        << "view " << k << " had the person: it gains only the margin";
}

TEST_F(MaskCompletion, DisabledOrNothingDynamicChangesNothing) {
  std::vector<cv::Mat> masks = truth_;
  masks[0] = cv::Mat::zeros(masks[0].size(), CV_8UC1);
  MaskCompletionOptions o;  // disabled by default
  EXPECT_EQ(completeDynamicMasks(*geometry_, lf_.images, 0, kDispMax, 1, o, masks).added_px, 0);
  EXPECT_EQ(cv::countNonZero(masks[0]), 0);
  o.enabled = true;
  std::vector<cv::Mat> none(5);
  for (auto& m : none) m = cv::Mat::zeros(truth_[0].size(), CV_8UC1);
  EXPECT_EQ(completeDynamicMasks(*geometry_, lf_.images, 0, kDispMax, 1, o, none).added_px, 0);
  for (const auto& m : none) EXPECT_EQ(cv::countNonZero(m), 0);
}

TEST_F(MaskCompletion, MissingViewsStayEmptyAndMisfitsThrow) {
  std::vector<cv::Mat> masks = truth_;
  std::vector<cv::Mat> images = lf_.images;
  masks[4] = cv::Mat();
  images[4] = cv::Mat();
  masks[0] = cv::Mat::zeros(masks[0].size(), CV_8UC1);
  MaskCompletionOptions o;
  o.enabled = true;
  o.block_px = 16;
  o.min_block_pixels = 16;
  completeDynamicMasks(*geometry_, images, 0, kDispMax, 1, o, masks);
  EXPECT_TRUE(masks[4].empty());
  EXPECT_GT(iou(masks[0], truth_[0]), 0.7) << "carried from the views that remain";
  std::vector<cv::Mat> wrong = truth_;
  wrong[1] = cv::Mat::zeros(10, 10, CV_8UC1);
  EXPECT_THROW(completeDynamicMasks(*geometry_, lf_.images, 0, kDispMax, 1, o, wrong),
               std::invalid_argument);
  std::vector<cv::Mat> few(3);
  EXPECT_THROW(completeDynamicMasks(*geometry_, lf_.images, 0, kDispMax, 1, o, few),
               std::invalid_argument);
}

}  // namespace
}  // namespace lfslam
