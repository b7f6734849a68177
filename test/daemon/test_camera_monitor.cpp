// SPDX-License-Identifier: GPL-3.0-or-later
// Per-camera liveness as health reports it, on a virtual clock: silent when no frame comes,
// lost when the control channel is, back when frames come again; the daemon degraded while any
// camera is not ok; each episode counted once, and the transport counters passed through.
#include "daemon/camera_monitor.h"

#include <gtest/gtest.h>

namespace lfslam {
namespace {

constexpr int64_t kSecond = 1000000000;
constexpr int64_t kT0 = 50 * kSecond;  // the supervising thread's first update

std::vector<std::string> threeCameras() { return {"left", "centre", "right"}; }

TEST(CameraMonitor, ACameraThatNeverSendsIsSilentAfterTheLimitAndSaysSo) {
  CameraMonitor m(threeCameras(), kSecond);
  EXPECT_TRUE(m.update(kT0, {}).empty());
  for (int k = 0; k < 2; ++k) m.onFrame(k, true, kT0 + kSecond / 2);
  EXPECT_TRUE(m.update(kT0 + kSecond, {}).empty());  // exactly the limit: not yet
  EXPECT_FALSE(m.degraded());
  const std::vector<std::string> changes = m.update(kT0 + kSecond + kSecond / 5, {});
  ASSERT_EQ(changes.size(), 1u);
  EXPECT_EQ(changes[0],
            "camera right: silent, no frame for 1.2 s since the start (is it triggered?)");
  EXPECT_TRUE(m.degraded());
  const auto health = m.health(kT0 + 2 * kSecond, {});
  ASSERT_EQ(health.size(), 3u);
  EXPECT_EQ(health[0].state, "ok");
  EXPECT_EQ(health[2].state, "silent");
  EXPECT_EQ(health[2].silences, 1);
  EXPECT_EQ(health[2].last_frame_age_s, -1);  // never had a frame
  EXPECT_DOUBLE_EQ(health[0].last_frame_age_s, 1.5);
}

TEST(CameraMonitor, SilenceAfterFramesThenFramesAgainIsOneEpisode) {
  CameraMonitor m(threeCameras(), kSecond);
  m.update(kT0, {});
  auto all = [&](int64_t t) {
    for (int k = 0; k < 3; ++k) m.onFrame(k, true, t);
  };
  all(kT0 + kSecond / 10);
  m.onFrame(1, false, kT0 + kSecond / 5);  // a bad frame still shows the camera is alive
  EXPECT_TRUE(m.update(kT0 + kSecond, {}).empty());
  for (int64_t t = kT0 + kSecond; t < kT0 + 4 * kSecond; t += kSecond / 10) {
    m.onFrame(0, true, t);
    m.onFrame(2, true, t);
  }
  std::vector<std::string> changes = m.update(kT0 + 3 * kSecond, {});
  ASSERT_EQ(changes.size(), 1u);
  EXPECT_EQ(changes[0], "camera centre: silent, no frame for 2.8 s");
  EXPECT_TRUE(m.update(kT0 + 3500000000, {}).empty());  // still silent: no new line, no count
  m.onFrame(1, true, kT0 + 3600000000);
  changes = m.update(kT0 + 3700000000, {});
  ASSERT_EQ(changes.size(), 1u);
  EXPECT_EQ(changes[0], "camera centre: frames again (was silent)");
  EXPECT_FALSE(m.degraded());
  const auto health = m.health(kT0 + 4 * kSecond, {});
  EXPECT_EQ(health[1].state, "ok");
  EXPECT_EQ(health[1].silences, 1);
  EXPECT_EQ(health[1].frames, 3);
  EXPECT_EQ(health[1].bad_frames, 1);
  EXPECT_EQ(health[0].silences, 0);
}

TEST(CameraMonitor, ALostCameraIsLostUntilItsControlIsBackThenCountedAsReconnected) {
  CameraMonitor m(threeCameras(), kSecond);
  m.update(kT0, {});
  for (int k = 0; k < 3; ++k) m.onFrame(k, true, kT0 + 1);
  m.onLost(0);
  std::vector<std::string> changes = m.update(kT0 + kSecond / 2, {true, false, false});
  ASSERT_EQ(changes.size(), 1u);
  EXPECT_EQ(changes[0], "camera left: lost, reconnecting");
  EXPECT_TRUE(m.degraded());
  // Lost wins over silent while the control channel is down.
  for (int k = 1; k < 3; ++k) m.onFrame(k, true, kT0 + 3 * kSecond);
  EXPECT_TRUE(m.update(kT0 + 3 * kSecond, {true, false, false}).empty());
  EXPECT_EQ(m.health(kT0 + 3 * kSecond, {})[0].state, "lost");
  // Reconnected, but no frame yet: silent; then frames: ok.
  m.onReconnected(0);
  changes = m.update(kT0 + 3 * kSecond + 1, {false, false, false});
  ASSERT_EQ(changes.size(), 1u);
  EXPECT_EQ(changes[0], "camera left: silent, no frame for 3.0 s");
  m.onFrame(0, true, kT0 + 3 * kSecond + 2);
  changes = m.update(kT0 + 3 * kSecond + 3, {false, false, false});
  ASSERT_EQ(changes.size(), 1u);
  EXPECT_EQ(changes[0], "camera left: frames again (was silent)");
  const auto health = m.health(kT0 + 4 * kSecond, {});
  EXPECT_EQ(health[0].losses, 1);
  EXPECT_EQ(health[0].reconnects, 1);
  EXPECT_EQ(health[0].silences, 1);
  EXPECT_EQ(health[1].losses + health[2].losses + health[1].reconnects, 0);
  EXPECT_FALSE(m.degraded());
}

TEST(CameraMonitor, TransportCountersGoToTheirCameraAndForeignIndicesAreIgnored) {
  CameraMonitor m(threeCameras(), kSecond);
  m.update(kT0, {});
  m.onFrame(7, true, kT0);  // no such camera: ignored, no crash
  m.onFrame(-1, true, kT0);
  m.onLost(3);
  m.onReconnected(-2);
  std::vector<CameraStats> transport(3);
  transport[1].id_gaps = 4;
  transport[1].underruns = 5;
  transport[1].missing_packets = 6;
  transport[1].resent_packets = 7;
  transport[1].completed = 8;
  transport[1].failures = 9;
  transport[1].timeouts = 10;
  const auto health = m.health(kT0, transport);
  EXPECT_EQ(health[1].id_gaps, 4);
  EXPECT_EQ(health[1].underruns, 5);
  EXPECT_EQ(health[1].missing_packets, 6);
  EXPECT_EQ(health[1].resent_packets, 7);
  EXPECT_EQ(health[1].completed_buffers, 8);
  EXPECT_EQ(health[1].failed_buffers, 9);
  EXPECT_EQ(health[1].timeouts, 10);
  EXPECT_EQ(health[0].id_gaps + health[2].id_gaps, 0);
  for (const auto& h : health) EXPECT_EQ(h.frames + h.losses + h.reconnects, 0) << h.name;
}

}  // namespace
}  // namespace lfslam
