// SPDX-License-Identifier: GPL-3.0-or-later
// A thread of its own for the messages made where waiting is not allowed: the acquisition side
// (trigger pulses, snapshot statuses, raw snapshots) posts them and goes on; an LCM send that
// stalls (a full socket buffer, a slow file) then delays only this thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <thread>

#include "pipeline/core/ring_buffer.h"

namespace lfslam {

class PublishQueue {
 public:
  /// Starts the publishing thread; at most `capacity` sends wait (0 is taken as 1). With
  /// `wait_for_room` post() waits instead of dropping: for a source that is not on real time
  /// (an unpaced simulation), which may wait and must lose nothing.
  explicit PublishQueue(size_t capacity, bool wait_for_room = false);
  /// finish()es.
  ~PublishQueue();
  PublishQueue(const PublishQueue&) = delete;
  PublishQueue& operator=(const PublishQueue&) = delete;

  /// Queues `send` to run on the publishing thread, in order. Unless `wait_for_room`, never
  /// waits: when `capacity` sends are already waiting, the oldest is dropped and counted. After
  /// finish(): dropped.
  void post(std::function<void()> send);
  /// Runs what is queued, then ends the thread. Idempotent.
  void finish();
  /// Sends dropped for want of room (or posted after finish()).
  uint64_t dropped() const { return queue_.stats().dropped; }
  /// Sends run so far.
  uint64_t sent() const { return sent_.load(); }

 private:
  void run();
  RingBuffer<std::function<void()>> queue_;
  const bool wait_for_room_;
  std::atomic<uint64_t> sent_{0};
  std::thread thread_;
};

}  // namespace lfslam
