// SPDX-License-Identifier: GPL-3.0-or-later
#include "daemon/publish_queue.h"

#include <chrono>

namespace lfslam {

PublishQueue::PublishQueue(size_t capacity, bool wait_for_room)
    : queue_(capacity, OverflowPolicy::kDropOldest),
      wait_for_room_(wait_for_room),
      thread_([this] { run(); }) {}

PublishQueue::~PublishQueue() { finish(); }

void PublishQueue::post(std::function<void()> send) {
  if (wait_for_room_) {
    queue_.pushWait(std::move(send));
  } else {
    queue_.push(std::move(send));
  }
}

void PublishQueue::finish() {
  queue_.close();  // pop() hands out what is left, then nothing
  if (thread_.joinable()) thread_.join();
}

void PublishQueue::run() {
  while (std::optional<std::function<void()>> send = queue_.pop(std::chrono::nanoseconds::max())) {
    (*send)();
    ++sent_;
  }
}

}  // namespace lfslam
