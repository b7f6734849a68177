// SPDX-License-Identifier: GPL-3.0-or-later
// A free-running master's frames must become trigger events that let the synchronizer assemble
// every snapshot from the right frames: across the id wrap, with lost master frames, drifting
// clocks, unstamped frames and a master that restarts.
#include "drivers/free_run_trigger.h"

#include <algorithm>
#include <climits>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "drivers/synchronizer.h"

namespace lfslam {
namespace {

constexpr int64_t kPeriod = 100'000'000;  // 10 Hz
constexpr int kCameras = 5;

// Camera k's frame of true trigger n (a count from 0): its own clock, a first id near the wrap,
// arrival 10 to 14 ms after the exposure, the trigger index painted into its single pixel.
RawFrame frameOf(int camera, int n, int64_t t0 = 1'000'000'000'000) {
  RawFrame f;
  f.camera = camera;
  const uint32_t first_id = 65530 - 3 * camera;
  f.frame_id = (first_id - 1 + static_cast<uint32_t>(n)) % 65535 + 1;  // 65535 -> 1
  const int64_t exposure = t0 + n * kPeriod;
  const int64_t jitter = ((n * 7919 + camera * 104729) % 400) * 10'000;  // 0..4 ms
  f.camera_time_ns = exposure + (camera + 1) * 3'000'000'000'000LL + (n % 5) * 100'000;
  f.host_time_ns = exposure + 10'000'000 + jitter;
  f.image = cv::Mat(1, 1, CV_8UC1, cv::Scalar(n % 256));
  return f;
}

FreeRunTriggerOptions options() {
  FreeRunTriggerOptions o;
  o.master = 2;
  o.master_name = "cam2";
  return o;
}

TEST(FreeRunTrigger, MasterFramesGiveOneEventPerFrameAcrossTheIdWrap) {
  FreeRunTrigger trigger(options());
  std::vector<TriggerEvent> events;
  trigger.start(10, [&](const TriggerEvent& e) { events.push_back(e); });
  for (int n = 0; n < 20; ++n) {
    trigger.onFrame(frameOf(0, n));  // not the master: no event
    trigger.onFrame(frameOf(2, n));
  }
  ASSERT_EQ(events.size(), 20u);
  for (size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].seq, i);
    if (i > 0) {
      EXPECT_GT(events[i].time_ns, events[i - 1].time_ns);
    }
    // Never after the master frame's own arrival, so no frame arrives before its trigger.
    EXPECT_LE(events[i].time_ns, frameOf(2, static_cast<int>(i)).host_time_ns);
  }
  EXPECT_EQ(trigger.overruns(), 0u);
  EXPECT_EQ(trigger.name(), "free_run:cam2");
}

TEST(FreeRunTrigger, TimesFollowTheFastestArrivalMinusTheMargin) {
  FreeRunTriggerOptions o = options();
  o.margin_ns = 1'000'000;
  FreeRunTrigger trigger(o);
  std::vector<TriggerEvent> events;
  trigger.start(10, [&](const TriggerEvent& e) { events.push_back(e); });
  for (int n = 0; n < 40; ++n) trigger.onFrame(frameOf(2, n));
  // After many frames the mapping is the lowest latency seen: the event sits at the exposure
  // (t0 + n * period) plus the fastest transport (10 ms + the lowest jitter) minus the margin.
  int64_t fastest = INT64_MAX;
  for (int n = 0; n < 40; ++n) {
    const RawFrame f = frameOf(2, n);
    fastest = std::min(fastest, f.host_time_ns - f.camera_time_ns);
  }
  const RawFrame last = frameOf(2, 39);
  EXPECT_EQ(events.back().time_ns, last.camera_time_ns + fastest - o.margin_ns);
}

TEST(FreeRunTrigger, LostMasterFramesAreSkippedSeqsAndCounted) {
  FreeRunTrigger trigger(options());
  std::vector<TriggerEvent> events;
  trigger.start(10, [&](const TriggerEvent& e) { events.push_back(e); });
  for (int n : {0, 1, 2, 5, 6, 7}) trigger.onFrame(frameOf(2, n));
  ASSERT_EQ(events.size(), 6u);
  EXPECT_EQ(events[3].seq, 5u);
  EXPECT_EQ(trigger.overruns(), 2u);
  trigger.onFrame(frameOf(2, 6));  // a repeat gives nothing
  EXPECT_EQ(events.size(), 6u);
}

TEST(FreeRunTrigger, UnstampedFramesArePlacedOnePeriodPerId) {
  FreeRunTrigger trigger(options());
  std::vector<TriggerEvent> events;
  trigger.start(10, [&](const TriggerEvent& e) { events.push_back(e); });
  trigger.onFrame(frameOf(2, 0));
  RawFrame bad = frameOf(2, 2);
  bad.status = BufferStatus::kMissingPackets;
  trigger.onFrame(bad);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[1].seq, 2u);
  EXPECT_EQ(events[1].time_ns, events[0].time_ns + 2 * kPeriod);
}

TEST(FreeRunTrigger, ARestartedMasterContinuesTheSeqByTheTimeThatPassed) {
  FreeRunTrigger trigger(options());
  std::vector<TriggerEvent> events;
  trigger.start(10, [&](const TriggerEvent& e) { events.push_back(e); });
  for (int n = 0; n < 5; ++n) trigger.onFrame(frameOf(2, n));
  trigger.rearm();
  // Power-cycled: ids and camera clock start again, ten periods later.
  for (int n = 0; n < 3; ++n) {
    RawFrame f = frameOf(2, 15 + n);
    f.frame_id = static_cast<uint32_t>(1 + n);
    f.camera_time_ns = 5'000'000 + n * kPeriod;
    trigger.onFrame(f);
  }
  ASSERT_EQ(events.size(), 8u);
  EXPECT_EQ(events[5].seq, 15u);
  EXPECT_EQ(events[7].seq, 17u);
}

TEST(FreeRunTrigger, StopEndsTheEvents) {
  FreeRunTrigger trigger(options());
  int events = 0;
  trigger.start(10, [&](const TriggerEvent&) { ++events; });
  trigger.onFrame(frameOf(2, 0));
  trigger.stop();
  trigger.onFrame(frameOf(2, 1));
  EXPECT_EQ(events, 1);
  EXPECT_THROW(trigger.start(0, nullptr), std::invalid_argument);
}

TEST(FreeRunTrigger, RouteHoldsSlaveFramesThatCameBeforeTheirMasterFrame) {
  FreeRunTrigger trigger(options());
  std::vector<std::pair<int, int64_t>> order;  // (camera, arrival) as passed on
  std::vector<TriggerEvent> events;
  trigger.start(10, [&](const TriggerEvent& e) {
    events.push_back(e);
    order.emplace_back(-1, e.time_ns);  // the event, in the sink's order
  });
  const auto sink = [&](RawFrame&& f) { order.emplace_back(f.camera, f.host_time_ns); };
  RawFrame early = frameOf(0, 0);
  early.host_time_ns = frameOf(2, 0).host_time_ns - 1'000'000;  // before the master's frame
  trigger.route(std::move(early), sink);
  EXPECT_TRUE(order.empty()) << "held until its trigger exists";
  trigger.route(frameOf(2, 0), sink);
  ASSERT_EQ(order.size(), 3u);
  EXPECT_EQ(order[0].first, -1);  // the event first,
  EXPECT_EQ(order[1].first, 2);   // then the master's frame,
  EXPECT_EQ(order[2].first, 0);   // then the held slave frame
  RawFrame after = frameOf(1, 0);
  after.host_time_ns = frameOf(2, 0).host_time_ns + 3'000'000;
  trigger.route(std::move(after), sink);
  EXPECT_EQ(order.size(), 4u) << "a slave frame right after the master's goes straight on";
  // The master's next frame never comes: a held frame goes on half a period after arrival.
  RawFrame orphan = frameOf(3, 1);
  const int64_t arrived = orphan.host_time_ns;
  trigger.route(std::move(orphan), sink);
  EXPECT_EQ(order.size(), 4u);
  trigger.release(arrived + kPeriod / 4, sink);
  EXPECT_EQ(order.size(), 4u);
  trigger.release(arrived + kPeriod, sink);
  ASSERT_EQ(order.size(), 5u);
  EXPECT_EQ(order[4].first, 3);
}

// The whole path: every camera's frames to the synchronizer through route(), the master's also
// making the events; slave frames often arrive before the master's.
TEST(FreeRunTrigger, TheSynchronizerAssemblesEverySnapshotFromTheRightFrames) {
  SynchronizerOptions so;
  so.cameras = kCameras;
  so.period_ns = kPeriod;
  std::vector<Snapshot> snapshots;
  Synchronizer sync(so, [&](Snapshot&& s) { snapshots.push_back(std::move(s)); });
  FreeRunTrigger trigger(options());
  trigger.start(10, [&](const TriggerEvent& e) { sync.onTrigger(e); });
  constexpr int kFrames = 60;
  for (int n = 0; n < kFrames; ++n) {
    std::vector<RawFrame> frames;
    for (int k = 0; k < kCameras; ++k) frames.push_back(frameOf(k, n));
    std::sort(frames.begin(), frames.end(), [](const RawFrame& a, const RawFrame& b) {
      return a.host_time_ns < b.host_time_ns;  // in arrival order
    });
    for (RawFrame& f : frames) {
      const int64_t arrival = f.host_time_ns;
      trigger.route(std::move(f), [&](RawFrame&& g) { sync.onFrame(std::move(g)); });
      trigger.release(arrival, [&](RawFrame&& g) { sync.onFrame(std::move(g)); });
      sync.advanceTo(arrival);
    }
  }
  sync.flush();
  ASSERT_GE(snapshots.size(), static_cast<size_t>(kFrames - 1));
  size_t complete = 0;
  for (const Snapshot& s : snapshots) {
    for (const Frame& f : s.frames) {
      if (f.image.empty()) continue;
      EXPECT_EQ(f.image.at<uint8_t>(0, 0), s.seq % 256)
          << "camera " << f.camera << " seq " << s.seq;
    }
    complete += s.complete();
  }
  // The first frames of each camera teach the synchronizer the clock offsets.
  EXPECT_GE(complete, static_cast<size_t>(kFrames - 3));
  EXPECT_EQ(sync.stats().rearms, 0u);
}

}  // namespace
}  // namespace lfslam
