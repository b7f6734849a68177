// SPDX-License-Identifier: GPL-3.0-or-later
// The acquisition queue must never block its producer and must account for every element.
#include "pipeline/core/ring_buffer.h"

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace lfslam {
namespace {

using std::chrono::milliseconds;

TEST(RingBuffer, DropOldestKeepsTheNewestElements) {
  RingBuffer<int> buffer(3, OverflowPolicy::kDropOldest);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(buffer.push(i));
  const RingBufferStats s = buffer.stats();
  EXPECT_EQ(s.pushed, 5u);
  EXPECT_EQ(s.dropped, 2u);
  EXPECT_EQ(s.depth, 3u);
  EXPECT_EQ(s.max_depth, 3u);
  for (int expected : {2, 3, 4}) EXPECT_EQ(buffer.pop(milliseconds(0)), expected);
  EXPECT_FALSE(buffer.pop(milliseconds(1)).has_value());
  EXPECT_EQ(buffer.stats().popped, 3u);
}

TEST(RingBuffer, DropNewestKeepsTheOldestElementsAndReportsTheDrop) {
  RingBuffer<int> buffer(3, OverflowPolicy::kDropNewest);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(buffer.push(i));
  EXPECT_FALSE(buffer.push(3));
  EXPECT_FALSE(buffer.push(4));
  const RingBufferStats s = buffer.stats();
  EXPECT_EQ(s.pushed, 5u);
  EXPECT_EQ(s.dropped, 2u);
  EXPECT_EQ(s.depth, 3u);
  for (int expected : {0, 1, 2}) EXPECT_EQ(buffer.pop(milliseconds(0)), expected);
}

TEST(RingBuffer, LatestHandsOutTheNewestAndCountsTheOlderAsSkipped) {
  RingBuffer<int> buffer(3, OverflowPolicy::kLatest);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(buffer.push(i));  // 0 and 1 overflow: dropped
  EXPECT_EQ(buffer.pop(milliseconds(0)), 4);                // 2 and 3 passed over: skipped
  RingBufferStats s = buffer.stats();
  EXPECT_EQ(s.dropped, 4u);
  EXPECT_EQ(s.skipped, 2u);
  EXPECT_EQ(s.popped, 1u);
  EXPECT_EQ(s.depth, 0u);
  EXPECT_FALSE(buffer.pop(milliseconds(1)).has_value());
  EXPECT_TRUE(buffer.push(5));
  EXPECT_EQ(buffer.pop(milliseconds(0)), 5);  // one waiting: nothing skipped
  s = buffer.stats();
  EXPECT_EQ(s.skipped, 2u);
  EXPECT_EQ(s.pushed, s.popped + s.dropped + s.depth);
}

TEST(RingBuffer, ZeroCapacityHoldsOne) {
  RingBuffer<int> buffer(0, OverflowPolicy::kDropOldest);
  EXPECT_EQ(buffer.capacity(), 1u);
  buffer.push(1);
  buffer.push(2);
  EXPECT_EQ(buffer.pop(milliseconds(0)), 2);
}

TEST(RingBuffer, CloseWakesAWaitingPopAndKeepsWhatIsInside) {
  RingBuffer<int> buffer(4, OverflowPolicy::kDropOldest);
  std::atomic<bool> returned{false};
  std::optional<int> result = 42;
  std::thread consumer([&] {
    result = buffer.pop(std::chrono::nanoseconds::max());  // would wait forever without close()
    returned = true;
  });
  std::this_thread::sleep_for(milliseconds(20));
  EXPECT_FALSE(returned.load());
  buffer.close();
  consumer.join();
  EXPECT_FALSE(result.has_value());

  RingBuffer<int> with_items(4, OverflowPolicy::kDropOldest);
  with_items.push(7);
  with_items.close();
  EXPECT_FALSE(with_items.push(8));
  EXPECT_EQ(with_items.pop(milliseconds(0)), 7);
  EXPECT_FALSE(with_items.pop(milliseconds(0)).has_value());
  const RingBufferStats s = with_items.stats();
  EXPECT_EQ(s.pushed, 2u);
  EXPECT_EQ(s.dropped, 1u);
  EXPECT_EQ(s.popped, 1u);
}

// A producer at full speed against a consumer that sleeps: the producer never waits, and every
// element is either popped, dropped or still inside.
void runSlowConsumer(OverflowPolicy policy) {
  RingBuffer<std::vector<int>> buffer(8, policy);
  constexpr int kItems = 20000;
  std::atomic<bool> producer_done{false};
  std::vector<int> seen;
  std::thread consumer([&] {
    while (true) {
      std::optional<std::vector<int>> item = buffer.pop(milliseconds(5));
      if (item) {
        seen.push_back(item->front());
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      } else if (producer_done) {
        break;
      }
    }
  });
  for (int i = 0; i < kItems; ++i) buffer.push(std::vector<int>(16, i));
  producer_done = true;
  // The consumer empties the rest, then sees a timeout.
  consumer.join();
  const RingBufferStats s = buffer.stats();
  EXPECT_EQ(s.pushed, static_cast<uint64_t>(kItems));
  EXPECT_EQ(s.pushed, s.popped + s.dropped + s.depth);
  EXPECT_EQ(s.depth, 0u);
  EXPECT_EQ(s.popped, seen.size());
  EXPECT_GT(s.dropped, 0u);  // 20000 pushes cannot all fit through a consumer sleeping 200 us
  EXPECT_LE(s.max_depth, 8u);
  for (size_t i = 1; i < seen.size(); ++i) ASSERT_LT(seen[i - 1], seen[i]) << "order broken";
  if (policy == OverflowPolicy::kLatest) {
    EXPECT_EQ(seen.back(), kItems - 1);  // the freshest element always gets through
    EXPECT_GT(s.skipped, 0u);            // and the consumer passed over the stale ones
  } else if (policy == OverflowPolicy::kDropOldest) {
    EXPECT_EQ(seen.back(), kItems - 1);
    EXPECT_EQ(s.skipped, 0u);  // first in, first out
  } else {
    EXPECT_EQ(seen.front(), 0);  // the first one is never displaced
  }
}

// A replay's producer: pushWait() blocks while the buffer is full, so a slow consumer gets every
// element in order and nothing is dropped; close() releases a waiting producer.
TEST(RingBuffer, PushWaitBlocksInsteadOfDropping) {
  RingBuffer<int> buffer(2, OverflowPolicy::kDropOldest);
  constexpr int kCount = 50;
  std::thread producer([&] {
    for (int i = 0; i < kCount; ++i) EXPECT_TRUE(buffer.pushWait(i));
    buffer.close();
  });
  std::vector<int> got;
  while (auto v = buffer.pop(std::chrono::seconds(10))) {
    got.push_back(*v);
    if (got.size() % 10 == 0) std::this_thread::sleep_for(milliseconds(5));
  }
  producer.join();
  ASSERT_EQ(got.size(), static_cast<size_t>(kCount));
  for (int i = 0; i < kCount; ++i) EXPECT_EQ(got[static_cast<size_t>(i)], i);
  const RingBufferStats s = buffer.stats();
  EXPECT_EQ(s.pushed, static_cast<uint64_t>(kCount));  // health reports these: every one counted
  EXPECT_EQ(s.popped, static_cast<uint64_t>(kCount));
  EXPECT_EQ(s.dropped, 0u);
  EXPECT_LE(s.max_depth, 2u);

  RingBuffer<int> full(1, OverflowPolicy::kDropOldest);
  EXPECT_TRUE(full.pushWait(1));
  std::atomic<bool> returned{false}, result{true};
  std::thread waiting([&] {
    result = full.pushWait(2);
    returned = true;
  });
  std::this_thread::sleep_for(milliseconds(30));
  EXPECT_FALSE(returned);  // still waiting for room
  full.close();
  waiting.join();
  EXPECT_FALSE(result);  // closed: not added, counted as dropped
  EXPECT_EQ(full.stats().pushed, 2u);
  EXPECT_EQ(full.stats().dropped, 1u);
  EXPECT_EQ(full.pop(milliseconds(0)), 1);
}

TEST(RingBuffer, SlowConsumerDropOldest) { runSlowConsumer(OverflowPolicy::kDropOldest); }
TEST(RingBuffer, SlowConsumerDropNewest) { runSlowConsumer(OverflowPolicy::kDropNewest); }
TEST(RingBuffer, SlowConsumerLatest) { runSlowConsumer(OverflowPolicy::kLatest); }

TEST(RingBuffer, ManyProducersAndConsumersAccountForEveryElement) {
  RingBuffer<int> buffer(16, OverflowPolicy::kDropOldest);
  constexpr int kProducers = 3, kConsumers = 2, kPerProducer = 5000;
  std::atomic<int> producers_left{kProducers};
  std::atomic<uint64_t> consumed{0};
  std::vector<std::thread> threads;
  for (int p = 0; p < kProducers; ++p)
    threads.emplace_back([&] {
      for (int i = 0; i < kPerProducer; ++i) buffer.push(i);
      if (--producers_left == 0) buffer.close();
    });
  for (int c = 0; c < kConsumers; ++c)
    threads.emplace_back([&] {
      // Returns nothing only once closed (all producers done) and empty.
      while (buffer.pop(std::chrono::nanoseconds::max())) ++consumed;
    });
  for (std::thread& t : threads) t.join();
  const RingBufferStats s = buffer.stats();
  EXPECT_EQ(s.pushed, static_cast<uint64_t>(kProducers * kPerProducer));
  EXPECT_EQ(s.pushed, s.popped + s.dropped + s.depth);
  EXPECT_EQ(s.depth, 0u);
  EXPECT_EQ(s.popped, consumed.load());
}

}  // namespace
}  // namespace lfslam
