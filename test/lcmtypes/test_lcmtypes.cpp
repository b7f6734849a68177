// SPDX-License-Identifier: GPL-3.0-or-later
// The generated C++ LCM types encode and decode, and travel over the in-process (memq://) and
// log-file (file://) providers that the tests use instead of multicast.
#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>
#include <unistd.h>
#include <lcm/lcm-cpp.hpp>

#include "bot_core/image_t.hpp"
#include "bot_core/pose_t.hpp"
#include "lfslam/health_t.hpp"
#include "lfslam/snapshot_status_t.hpp"

namespace {

template <typename T>
T roundTrip(const T& msg) {
  std::vector<uint8_t> buf(static_cast<size_t>(msg.getEncodedSize()));
  EXPECT_EQ(msg.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  T out;
  EXPECT_EQ(out.decode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  return out;
}

TEST(LcmTypes, BotCoreFingerprintsAreLibbots) {
  // Base hashes of libbot's own generated bot_core types (member names, types and order).
  EXPECT_EQ(bot_core::pose_t::getHash(),
            (0x170b77d82958082fULL << 1) + (0x170b77d82958082fULL >> 63));
  EXPECT_EQ(bot_core::image_metadata_t::getHash(),
            (0x4d25b1a682bbfdc7ULL << 1) + (0x4d25b1a682bbfdc7ULL >> 63));
}

TEST(LcmTypes, RoundTrip) {
  bot_core::image_t img{};
  img.width = 2;
  img.height = 1;
  img.row_stride = 6;
  img.pixelformat = bot_core::image_t::PIXEL_FORMAT_RGB;
  img.data = {1, 2, 3, 4, 5, 6};
  img.size = 6;
  img.nmetadata = 0;
  const bot_core::image_t img2 = roundTrip(img);
  EXPECT_EQ(img2.data, img.data);
  EXPECT_EQ(img2.pixelformat, +bot_core::image_t::PIXEL_FORMAT_RGB);

  lfslam::snapshot_status_t st{};
  st.seq = 99;
  st.ncameras = 5;
  st.cameras.resize(5);
  st.cameras[3].problem = lfslam::camera_frame_status_t::PROBLEM_LATE;
  const lfslam::snapshot_status_t st2 = roundTrip(st);
  EXPECT_EQ(st2.seq, 99);
  EXPECT_EQ(+st2.cameras[3].problem, +lfslam::camera_frame_status_t::PROBLEM_LATE);
}

struct Receiver {
  int count = 0;
  int64_t last_snapshots = 0;
};

// Through LCM's C API: the C++ wrapper's typed subscribe trips UBSan inside lcm-cpp-impl.hpp
// (1.3.1), and the daemon only publishes.
void onHealth(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  auto* r = static_cast<Receiver*>(user);
  lfslam::health_t msg;
  if (msg.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
  ++r->count;
  r->last_snapshots = msg.snapshots;
}

TEST(LcmTypes, MemqProviderDeliversInProcess) {
  lcm::LCM lc("memq://");
  ASSERT_TRUE(lc.good());
  Receiver r;
  lcm_subscribe(lc.getUnderlyingLCM(), "HEALTH", onHealth, &r);
  lfslam::health_t h{};
  h.snapshots = 12;
  h.state = "running";
  ASSERT_EQ(lc.publish("HEALTH", &h), 0);
  EXPECT_GT(lc.handleTimeout(1000), 0);
  EXPECT_EQ(r.count, 1);
  EXPECT_EQ(r.last_snapshots, 12);
}

TEST(LcmTypes, FileProviderWritesALogThatReadsBack) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("lfslam-lcm-" + std::to_string(getpid()) + ".lcmlog"))
                               .string();
  {
    lcm::LCM writer("file://" + path + "?mode=w");
    ASSERT_TRUE(writer.good());
    bot_core::pose_t p{};
    for (int i = 0; i < 3; ++i) {
      p.utime = i;
      writer.publish("POSE", &p);
    }
  }
  lcm::LogFile log(path, "r");
  ASSERT_TRUE(log.good());
  int n = 0;
  while (const lcm::LogEvent* e = log.readNextEvent()) {
    bot_core::pose_t p;
    ASSERT_EQ(p.decode(e->data, 0, e->datalen), e->datalen);
    EXPECT_EQ(p.utime, n);
    EXPECT_EQ(e->channel, "POSE");
    ++n;
  }
  EXPECT_EQ(n, 3);
  std::remove(path.c_str());
}

}  // namespace
