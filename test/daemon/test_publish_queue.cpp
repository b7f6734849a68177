// SPDX-License-Identifier: GPL-3.0-or-later
// The acquisition side's publishing thread: sends run in order on another thread, posting never
// waits for a slow send, and every send is either run or counted as dropped.
#include "daemon/publish_queue.h"

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace lfslam {
namespace {

using namespace std::chrono_literals;

TEST(PublishQueue, RunsTheSendsInOrderOnItsOwnThread) {
  std::mutex mutex;
  std::vector<int> order;
  std::vector<std::thread::id> threads;
  {
    PublishQueue queue(100);
    for (int i = 0; i < 50; ++i)
      queue.post([&, i] {
        std::lock_guard lock(mutex);
        order.push_back(i);
        threads.push_back(std::this_thread::get_id());
      });
    queue.finish();  // runs what is queued
    EXPECT_EQ(queue.sent(), 50u);
    EXPECT_EQ(queue.dropped(), 0u);
    queue.post([&] { order.push_back(-1); });  // after finish(): dropped, never run
    EXPECT_EQ(queue.dropped(), 1u);
  }
  ASSERT_EQ(order.size(), 50u);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(order[static_cast<size_t>(i)], i);
  for (const std::thread::id& id : threads) EXPECT_NE(id, std::this_thread::get_id());
}

TEST(PublishQueue, AStalledSendNeverHoldsUpThePosterAndDropsAreCounted) {
  std::atomic<bool> started{false}, release{false};
  std::atomic<int> ran{0};
  PublishQueue queue(4);
  queue.post([&] {
    started = true;
    while (!release) std::this_thread::sleep_for(1ms);  // an LCM send that stalls
    ++ran;
  });
  while (!started) std::this_thread::sleep_for(1ms);  // the stalled send is running
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < 1000; ++i) queue.post([&] { ++ran; });
  EXPECT_LT(std::chrono::steady_clock::now() - start, 5s);  // would be forever if post() waited
  EXPECT_EQ(queue.dropped(), 996u);                         // 4 wait, the rest are dropped
  release = true;
  queue.finish();
  EXPECT_EQ(ran.load(), 5);
  EXPECT_EQ(queue.sent(), 5u);
}

TEST(PublishQueue, WaitingForRoomLosesNothing) {
  std::atomic<bool> started{false}, release{false}, posted_all{false};
  std::atomic<int> ran{0};
  PublishQueue queue(4, /*wait_for_room=*/true);
  queue.post([&] {
    started = true;
    while (!release) std::this_thread::sleep_for(1ms);
    ++ran;
  });
  while (!started) std::this_thread::sleep_for(1ms);
  std::thread poster([&] {
    for (int i = 0; i < 100; ++i) queue.post([&] { ++ran; });
    posted_all = true;
  });
  std::this_thread::sleep_for(50ms);
  EXPECT_FALSE(posted_all);  // waits for room behind the stalled send
  release = true;
  poster.join();
  queue.finish();
  EXPECT_EQ(ran.load(), 101);
  EXPECT_EQ(queue.dropped(), 0u);
}

}  // namespace
}  // namespace lfslam
