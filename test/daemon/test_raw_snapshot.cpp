// SPDX-License-Identifier: GPL-3.0-or-later
// lfslam.raw_snapshot_t: a snapshot survives the message exactly (pixels, masks, ids, times,
// problems), and the decoder rejects every malformed buffer with RawSnapshotError, never more.
#include "daemon/raw_snapshot.h"

#include "pipeline/core/clock.h"

#include <vector>

#include <gtest/gtest.h>

namespace lfslam {
namespace {

Snapshot sample() {
  Snapshot s;
  s.seq = 41;
  s.trigger_time_ns = 1234567890123;
  s.assembled_ns = 1234567990123;
  s.utime = 1766620800123456;  // 2025-12-25 on the epoch
  for (int k = 0; k < 3; ++k) {
    Frame f;
    f.camera = k;
    f.frame_id = 65535 + static_cast<uint64_t>(k);
    f.camera_time_ns = 1000 + k;
    f.host_time_ns = 2000 + k;
    if (k == 1) {
      f.problem = FrameProblem::kMissing;  // no image, no mask
    } else {
      f.image = cv::Mat(3, 4, k == 0 ? CV_8UC3 : CV_8UC1);
      cv::randu(f.image, 0, 256);
      f.truth_mask = cv::Mat(3, 4, CV_8UC1, cv::Scalar(255));
      f.problem = k == 2 ? FrameProblem::kBadStatus : FrameProblem::kOk;
      f.buffer_status = k == 2 ? 1 : 0;
    }
    s.frames.push_back(f);
  }
  return s;
}

std::vector<uint8_t> encode(const lfslam::raw_snapshot_t& m) {
  std::vector<uint8_t> buf(static_cast<size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  return buf;
}

bool same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && (a.empty() || cv::norm(a, b) == 0);
}

TEST(RawSnapshot, RoundTripIsExact) {
  const Snapshot s = sample();
  const std::vector<uint8_t> buf = encode(toRawSnapshotMessage(s));
  const Snapshot d = decodeRawSnapshot(buf.data(), buf.size());
  EXPECT_EQ(d.seq, s.seq);
  EXPECT_EQ(d.trigger_time_ns, s.trigger_time_ns);
  EXPECT_EQ(d.assembled_ns, s.assembled_ns);
  EXPECT_EQ(d.utime, s.utime);  // a replay republishes the recorded utime
  ASSERT_EQ(d.frames.size(), s.frames.size());
  for (size_t k = 0; k < s.frames.size(); ++k) {
    const Frame &a = s.frames[k], &b = d.frames[k];
    EXPECT_EQ(b.camera, a.camera);
    EXPECT_EQ(b.frame_id, a.frame_id);
    EXPECT_EQ(b.camera_time_ns, a.camera_time_ns);
    EXPECT_EQ(b.host_time_ns, a.host_time_ns);
    EXPECT_EQ(b.problem, a.problem);
    EXPECT_EQ(b.buffer_status, a.buffer_status);
    EXPECT_TRUE(same(b.image, a.image)) << k;
    EXPECT_TRUE(same(b.truth_mask, a.truth_mask)) << k;
  }
  // A non-continuous (ROI) image is packed: the same pixels.
  Snapshot roi = s;
  cv::Mat big(10, 10, CV_8UC1);
  cv::randu(big, 0, 256);
  roi.frames[2].image = big(cv::Rect(2, 3, 4, 3));
  const std::vector<uint8_t> b2 = encode(toRawSnapshotMessage(roi));
  EXPECT_TRUE(same(decodeRawSnapshot(b2.data(), b2.size()).frames[2].image, roi.frames[2].image));
}

// LCM's utime is on the epoch (bot_core), the trigger time stays on CLOCK_MONOTONIC.
TEST(RawSnapshot, UtimeIsTheTriggerTimeOnTheEpoch) {
  Snapshot s = sample();
  s.utime = 0;
  s.trigger_time_ns = monotonicNs() - 250'000'000;
  const int64_t expected_us = realtimeNs() / 1000 - 250'000;
  const lfslam::raw_snapshot_t m = toRawSnapshotMessage(s);
  EXPECT_NEAR(static_cast<double>(m.utime), static_cast<double>(expected_us), 50'000.0);
  EXPECT_EQ(m.trigger_time_ns, s.trigger_time_ns);
  s.utime = 1766620800123456;
  EXPECT_EQ(toRawSnapshotMessage(s).utime, s.utime);
}

TEST(RawSnapshot, EveryTruncationAndCorruptionIsRejected) {
  const std::vector<uint8_t> buf = encode(toRawSnapshotMessage(sample()));
  for (size_t n = 0; n < buf.size(); ++n)
    EXPECT_THROW(decodeRawSnapshot(buf.data(), n), RawSnapshotError) << n;
  std::vector<uint8_t> longer = buf;
  longer.push_back(0);
  EXPECT_THROW(decodeRawSnapshot(longer.data(), longer.size()), RawSnapshotError);
  std::vector<uint8_t> hash = buf;
  hash[0] ^= 1;
  EXPECT_THROW(decodeRawSnapshot(hash.data(), hash.size()), RawSnapshotError);
  // Any single corrupted byte is either rejected or decodes into a consistent snapshot.
  for (size_t i = 8; i < buf.size(); ++i) {
    std::vector<uint8_t> bad = buf;
    bad[i] ^= 0x80;
    try {
      const Snapshot d = decodeRawSnapshot(bad.data(), bad.size());
      EXPECT_EQ(d.frames.size(), 3u);
    } catch (const RawSnapshotError&) {
    }
  }
}

TEST(RawSnapshot, InconsistentFieldsAreRejected) {
  auto rejects = [](auto edit) {
    lfslam::raw_snapshot_t m = toRawSnapshotMessage(sample());
    edit(m);
    const std::vector<uint8_t> buf = encode(m);
    EXPECT_THROW(decodeRawSnapshot(buf.data(), buf.size()), RawSnapshotError);
  };
  rejects([](lfslam::raw_snapshot_t& m) { m.frames[1].camera = 2; });
  rejects([](lfslam::raw_snapshot_t& m) { m.frames[0].problem = 9; });
  rejects([](lfslam::raw_snapshot_t& m) { m.frames[0].buffer_status = -1; });
  rejects([](lfslam::raw_snapshot_t& m) { m.frames[0].width = 5; });
  rejects([](lfslam::raw_snapshot_t& m) { m.frames[0].pixelformat = 42; });
  rejects([](lfslam::raw_snapshot_t& m) { m.frames[2].mask_height = 2; });
  rejects([](lfslam::raw_snapshot_t& m) { m.seq = -1; });
}

}  // namespace
}  // namespace lfslam
