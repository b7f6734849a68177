// SPDX-License-Identifier: GPL-3.0-or-later
// The fused segmenter on a synthetic light field with known geometry: five pinhole views of a
// textured wall at 3 m and a textured "person" board at 1 m in front of it. The geometric cue
// finds the board in front of the remembered wall and nothing on the wall alone; without a
// remembered background the result is the network's alone and says so; a person the cues lose
// is carried for carry_snapshots and then dropped, and at once where the background is seen; a
// uniform board is found by the remembered appearance, and what the front-end measures in front
// of the remembered wall is returned and carried.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "pipeline/segmentation/fused/fused_segmenter.h"
#include "test/support/synthetic_light_field.h"

namespace lfslam {
namespace {

constexpr int kWidth = 200, kHeight = 150;
constexpr double kF = 200, kWallZ = 3.0, kBoardZ = 1.0;
const cv::Rect2d kBoard(-0.15, -0.2, 0.3, 0.4);  // m, in the reference camera's frame at kBoardZ

// Five pinhole cameras 0.1 m apart, camera k at x = 0.1 k; the reference is the centre one.
const Calibration kArray = synthetic::rectifiedArray(5, {kWidth, kHeight}, kF, 0.1);

// A smooth grey texture (value noise of `cell` m cells, bilinear), different per `salt`, coarse
// enough that every view samples it without aliasing.
uchar texture(double x, double y, double cell, int salt) {
  auto corner = [&](long cx, long cy) {
    uint32_t h = static_cast<uint32_t>(cx * 73856093L ^ cy * 19349663L ^ salt * 83492791L);
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    return 40.0 + h % 180;
  };
  const double gx = x / cell, gy = y / cell;
  const long cx = std::lround(std::floor(gx)), cy = std::lround(std::floor(gy));
  const double fx = gx - cx, fy = gy - cy;
  const double top = corner(cx, cy) * (1 - fx) + corner(cx + 1, cy) * fx;
  const double bottom = corner(cx, cy + 1) * (1 - fx) + corner(cx + 1, cy + 1) * fx;
  return static_cast<uchar>(std::lround(top * (1 - fy) + bottom * fy));
}

// View k of the scene (BGR), with or without the board; cameras at x = 0.1 (k - 2) m in the
// reference frame.
cv::Mat renderView(int k, bool board) {
  cv::Mat image(kHeight, kWidth, CV_8UC3);
  const double cam_x = 0.1 * (k - 2);
  for (int v = 0; v < kHeight; ++v)
    for (int u = 0; u < kWidth; ++u) {
      const double rx = (u - (kWidth - 1) / 2.0) / kF, ry = (v - (kHeight - 1) / 2.0) / kF;
      const double bx = cam_x + rx * kBoardZ, by = ry * kBoardZ;
      uchar g;
      if (board && kBoard.contains({bx, by}))
        g = texture(bx, by, 0.03, 2);
      else
        g = texture(cam_x + rx * kWallZ, ry * kWallZ, 0.08, 1);
      image.at<cv::Vec3b>(v, u) = cv::Vec3b(g, g, g);
    }
  return image;
}

// The board in the reference view (255).
cv::Mat boardMask() {
  cv::Mat m = cv::Mat::zeros(kHeight, kWidth, CV_8UC1);
  const double cx = (kWidth - 1) / 2.0, cy = (kHeight - 1) / 2.0;
  cv::rectangle(m, cv::Point(cvRound(cx + kBoard.x * kF), cvRound(cy + kBoard.y * kF)),
                cv::Point(cvRound(cx + kBoard.br().x * kF), cvRound(cy + kBoard.br().y * kF)), 255,
                cv::FILLED);
  return m;
}

Snapshot snapshot(bool board) {
  Snapshot s;
  for (int k = 0; k < 5; ++k) {
    Frame f;
    f.camera = k;
    f.image = renderView(k, board);
    s.frames.push_back(f);
  }
  return s;
}

// The "network": gives the masks it is told to (empty: finds nobody).
class ScriptedSegmenter : public Segmenter {
 public:
  explicit ScriptedSegmenter(cv::Mat* reference_mask) : mask_(reference_mask) {}
  std::vector<cv::Mat> dynamicProbability(const Snapshot& s) override {
    std::vector<cv::Mat> out(s.frames.size());
    if (!mask_->empty()) mask_->convertTo(out[2], CV_32F, 1.0 / 255);
    return out;
  }
  std::string name() const override { return "scripted"; }

 private:
  cv::Mat* mask_;
};

double iou(const cv::Mat& a, const cv::Mat& b) {
  const double i = cv::countNonZero(a & b), u = cv::countNonZero(a | b);
  return u > 0 ? i / u : 1.0;
}

struct Fixture : ::testing::Test {
  ArrayGeometry geometry{kArray, 2};
  cv::Mat network_mask;  // what the scripted network finds in the reference
  FusedSegmenter segmenter{geometry, FusedSegmenterOptions{}, 0.7,
                           std::make_unique<ScriptedSegmenter>(&network_mask)};

  SegmentationContext wallRemembered() const {
    SegmentationContext c;
    c.background_disparity =
        cv::Mat(kHeight, kWidth, CV_32FC1, cv::Scalar(geometry.disparityOf(kWallZ)));
    c.continuous = true;
    return c;
  }
  // Remembered, but not this background: nothing is known behind the pixels.
  SegmentationContext nothingKnown() const {
    SegmentationContext c;
    c.background_disparity =
        cv::Mat(kHeight, kWidth, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
    c.background_disparity.at<float>(0, 0) = static_cast<float>(geometry.disparityOf(kWallZ));
    c.continuous = true;
    return c;
  }
  cv::Mat referenceDynamic(const std::vector<cv::Mat>& probability) const {
    return probability[2] >= 0.7;
  }
};

TEST_F(Fixture, GeometryFindsWhatStandsInFrontOfTheRememberedBackground) {
  const std::vector<cv::Mat> p = segmenter.segment(snapshot(true), wallRemembered());
  const FusedSegmenterReport& r = segmenter.lastReport();
  EXPECT_FALSE(r.network_only);
  EXPECT_EQ(r.network_px, 0) << "the network found nobody: the geometry alone";
  EXPECT_GT(r.geometric_px, 0);
  const cv::Mat found = referenceDynamic(p), truth = boardMask();
  EXPECT_GE(iou(found, truth), 0.8) << "the board, found by its depth alone";
  EXPECT_LE(cv::countNonZero(found & ~truth), 0.03 * found.total()) << "and little wall";
  for (int k : {0, 1, 3, 4}) EXPECT_TRUE(p[static_cast<size_t>(k)].empty()) << "view " << k;
}

TEST_F(Fixture, NothingOnTheRememberedBackgroundAlone) {
  const cv::Mat found = referenceDynamic(segmenter.segment(snapshot(false), wallRemembered()));
  EXPECT_EQ(cv::countNonZero(found), 0);
  EXPECT_GT(segmenter.lastReport().verified_static_px, 0.8 * segmenter.lastReport().working_pixels)
      << "the wall is seen again: verified static";
}

TEST_F(Fixture, WithoutARememberedBackgroundTheNetworkAloneAndItSaysSo) {
  network_mask = boardMask();
  const std::vector<cv::Mat> p = segmenter.segment(snapshot(true), SegmentationContext{});
  EXPECT_TRUE(segmenter.networkOnly());
  EXPECT_TRUE(segmenter.lastReport().network_only);
  EXPECT_EQ(cv::countNonZero(referenceDynamic(p) != boardMask()), 0) << "the network's mask";
  const cv::Mat found = referenceDynamic(segmenter.segment(snapshot(true), wallRemembered()));
  EXPECT_FALSE(segmenter.networkOnly()) << "once a background is remembered";
  EXPECT_LE(cv::countNonZero(boardMask() & ~found), 0.05 * cv::countNonZero(boardMask()))
      << "the network's people stay (but for the edge rounding of the half resolution)";
}

TEST_F(Fixture, ANetworkFalsePersonOnTheRememberedWallIsDropped) {
  network_mask = boardMask();  // the network calls a patch of the wall a person
  const cv::Mat found = referenceDynamic(segmenter.segment(snapshot(false), wallRemembered()));
  EXPECT_EQ(cv::countNonZero(found), 0) << "every view sees the remembered wall there";
}

TEST_F(Fixture, APersonTheCuesLoseIsCarriedForAWhileThenDropped) {
  network_mask = boardMask();
  segmenter.segment(snapshot(true), nothingKnown());
  network_mask.release();  // the network loses the person (their head left the view)
  const int carry = FusedSegmenterOptions{}.carry_snapshots;
  for (int i = 1; i <= carry; ++i) {
    const cv::Mat found = referenceDynamic(segmenter.segment(snapshot(true), nothingKnown()));
    EXPECT_GE(iou(found, boardMask()), 0.9) << "carried, snapshot " << i;
  }
  const cv::Mat later = referenceDynamic(segmenter.segment(snapshot(true), nothingKnown()));
  EXPECT_EQ(cv::countNonZero(later), 0) << "nothing is carried for ever";
}

TEST_F(Fixture, ACarriedPersonIsDroppedWhereTheBackgroundIsSeenAgain) {
  network_mask = boardMask();
  segmenter.segment(snapshot(true), nothingKnown());
  network_mask.release();
  // The person walked away: the wall behind them is remembered and seen again.
  const cv::Mat found = referenceDynamic(segmenter.segment(snapshot(false), wallRemembered()));
  EXPECT_LE(cv::countNonZero(found), 0.02 * found.total());
}

TEST_F(Fixture, TheCarryFollowsTheCameraRotation) {
  network_mask = boardMask();
  segmenter.segment(snapshot(true), nothingKnown());
  network_mask.release();
  SegmentationContext turned = nothingKnown();
  // The camera turned by atan(20 / f) about its y axis: what was ahead moves 20 px to the left.
  const double a = std::atan2(20.0, kF);
  turned.R_now_last =
      cv::Matx33d(std::cos(a), 0, -std::sin(a), 0, 1, 0, std::sin(a), 0, std::cos(a));
  const cv::Mat found = referenceDynamic(segmenter.segment(snapshot(true), turned));
  cv::Mat shifted;
  const cv::Matx23d left(1, 0, -20, 0, 1, 0);
  cv::warpAffine(boardMask(), shifted, left, boardMask().size(), cv::INTER_NEAREST);
  EXPECT_GE(iou(found, shifted), 0.85) << "carried with the image motion of the turn";
}

// A board of one light grey (no texture at all) in front of the wall: every view sees the same
// grey wherever it looks into the board, so the geometric cue finds only its edges; the
// appearance cue sees that the reference no longer looks like the remembered wall.
TEST_F(Fixture, AUniformBoardIsFoundByTheRememberedAppearance) {
  Snapshot s = snapshot(true);
  const cv::Mat board = boardMask();
  for (Frame& f : s.frames) {
    cv::Mat without = renderView(f.camera, false), with = f.image;
    // Where the board is in this view: the textured render differs from the wall there.
    cv::Mat diff;
    cv::absdiff(with, without, diff);
    cv::Mat where;
    cv::cvtColor(diff, where, cv::COLOR_BGR2GRAY);
    f.image.setTo(cv::Scalar(250, 250, 250), where > 0);
  }
  SegmentationContext c = wallRemembered();
  cv::Mat wall;
  cv::cvtColor(renderView(2, false), wall, cv::COLOR_BGR2GRAY);
  wall.convertTo(c.background_grey, CV_32F);
  const cv::Mat found = referenceDynamic(segmenter.segment(s, c));
  const FusedSegmenterReport& r = segmenter.lastReport();
  const int board_px = cv::countNonZero(board) / 4;  // at the cues' half resolution
  EXPECT_GT(r.appearance_px, 0.6 * board_px) << "most of the board";
  EXPECT_LT(r.geometric_px, 0.3 * board_px) << "the geometry sees only its edges";
  EXPECT_LE(cv::countNonZero(found & ~board), 0.03 * found.total()) << "and little wall";
  // Without the appearance cue, far less of the board is found.
  FusedSegmenterOptions without;
  without.appearance = false;
  cv::Mat none;
  FusedSegmenter geometry_only(geometry, without, 0.7, std::make_unique<ScriptedSegmenter>(&none));
  const cv::Mat found_without = referenceDynamic(geometry_only.segment(s, c));
  EXPECT_GE(iou(found, board), 0.65);
  EXPECT_GE(iou(found, board), iou(found_without, board) + 0.2)
      << iou(found, board) << " " << iou(found_without, board);
}

TEST_F(Fixture, AnotherExposureIsNoPerson) {
  Snapshot s = snapshot(false);
  for (Frame& f : s.frames) f.image.convertTo(f.image, -1, 1.3);
  SegmentationContext c = wallRemembered();
  cv::Mat wall;
  cv::cvtColor(renderView(2, false), wall, cv::COLOR_BGR2GRAY);
  wall.convertTo(c.background_grey, CV_32F);
  EXPECT_EQ(cv::countNonZero(referenceDynamic(segmenter.segment(s, c))), 0);
  EXPECT_EQ(segmenter.lastReport().appearance_px, 0);
}

// After the front-end: static pixels measured markedly nearer than the remembered wall are
// someone the cues missed; the segmenter returns them (not to be remembered) and carries them.
TEST_F(Fixture, WhatTheFrontEndMeasuresInFrontIsReturnedAndCarried) {
  SegmentationContext c = wallRemembered();
  segmenter.segment(snapshot(false), c);  // the cues find nothing
  const cv::Mat all_static(kHeight, kWidth, CV_8UC1, cv::Scalar(255));
  cv::Mat measured(kHeight, kWidth, CV_32FC1, cv::Scalar(geometry.disparityOf(kWallZ)));
  EXPECT_EQ(cv::countNonZero(segmenter.observeStaticDepth(measured, all_static)), 0)
      << "the wall where the wall was remembered";
  segmenter.segment(snapshot(false), c);
  measured.setTo(geometry.disparityOf(kBoardZ), boardMask());
  const cv::Mat in_front = segmenter.observeStaticDepth(measured, all_static);
  EXPECT_GE(iou(in_front, boardMask()), 0.85);
  EXPECT_GT(segmenter.lastReport().in_front_px, 0);
  // The next snapshot: nothing known behind the pixels, no cue; the person is carried.
  const cv::Mat next = referenceDynamic(segmenter.segment(snapshot(true), nothingKnown()));
  EXPECT_GE(iou(next, boardMask()), 0.8);
}

TEST(FusedSegmenter, RejectsBadOptions) {
  const ArrayGeometry geometry(kArray, 2);
  cv::Mat none;
  FusedSegmenterOptions o;
  o.window_px = 4;
  EXPECT_THROW(FusedSegmenter(geometry, o, 0.7, std::make_unique<ScriptedSegmenter>(&none)),
               std::invalid_argument);
  o = {};
  o.agree_grey = 30;
  EXPECT_THROW(FusedSegmenter(geometry, o, 0.7, std::make_unique<ScriptedSegmenter>(&none)),
               std::invalid_argument);
  o = {};
  o.front_ratio = 0.9;
  EXPECT_THROW(FusedSegmenter(geometry, o, 0.7, std::make_unique<ScriptedSegmenter>(&none)),
               std::invalid_argument);
  EXPECT_THROW(FusedSegmenter(geometry, {}, 0.7, nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace lfslam
