// SPDX-License-Identifier: GPL-3.0-or-later
// A bounded queue between acquisition and the pipeline that never blocks its producer.
#pragma once

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <iterator>
#include <mutex>
#include <optional>
#include <utility>

namespace lfslam {

/// What push() does when the buffer is full, and which element pop() hands out.
enum class OverflowPolicy {
  kDropOldest,  ///< Full: discard the oldest element; pop() the oldest (first in, first out).
  kDropNewest,  ///< Full: discard the element being pushed (the pipeline sees an unbroken run).
  kLatest,      ///< Full: discard the oldest; pop() hands out the newest and discards the older
                ///< ones, counted as `skipped` (a consumer that wants the freshest result).
};

/// Counters of a RingBuffer.
struct RingBufferStats {
  uint64_t pushed = 0;   ///< push() calls.
  uint64_t popped = 0;   ///< Elements handed to consumers.
  uint64_t dropped = 0;  ///< Elements discarded by the overflow policy (`skipped` included).
  uint64_t skipped = 0;  ///< Of those, passed over by pop() for a newer one (kLatest).
  size_t depth = 0;      ///< Elements waiting now.
  size_t max_depth = 0;  ///< Most elements ever waiting.
};

/// Multi-producer, multi-consumer bounded buffer. push() never waits; pushWait() waits for room
/// (a producer that must lose nothing, e.g. a replay); pop() waits up to a timeout.
template <typename T>
class RingBuffer {
 public:
  /// `capacity` 0 is taken as 1.
  RingBuffer(size_t capacity, OverflowPolicy policy)
      : capacity_(capacity ? capacity : 1), policy_(policy) {}

  /// Adds `value`; when full, drops per the policy. Returns false when `value` itself was dropped
  /// or the buffer is closed.
  bool push(T value) {
    std::optional<T> evicted;  // destroyed after the lock is released (frames can be large)
    std::unique_lock lock(mutex_);
    ++stats_.pushed;
    if (closed_) {
      ++stats_.dropped;
      return false;
    }
    if (items_.size() >= capacity_) {
      ++stats_.dropped;
      if (policy_ == OverflowPolicy::kDropNewest) return false;
      evicted.emplace(std::move(items_.front()));
      items_.pop_front();
    }
    items_.push_back(std::move(value));
    stats_.max_depth = std::max(stats_.max_depth, items_.size());
    lock.unlock();
    ready_.notify_one();
    return true;
  }

  /// Adds `value`, waiting while the buffer is full: nothing is dropped. Returns false (and
  /// counts `value` as dropped) when the buffer is or gets closed.
  bool pushWait(T value) {
    std::unique_lock lock(mutex_);
    ++stats_.pushed;
    space_.wait(lock, [&] { return items_.size() < capacity_ || closed_; });
    if (closed_) {
      ++stats_.dropped;
      return false;
    }
    items_.push_back(std::move(value));
    stats_.max_depth = std::max(stats_.max_depth, items_.size());
    lock.unlock();
    ready_.notify_one();
    return true;
  }

  /// The oldest element (kLatest: the newest, the older ones discarded), waiting up to
  /// `timeout`; nothing on timeout or when closed and empty. A timeout of nanoseconds::max()
  /// waits without limit.
  std::optional<T> pop(std::chrono::nanoseconds timeout) {
    std::unique_lock lock(mutex_);
    const auto ready = [&] { return !items_.empty() || closed_; };
    // wait_for adds the timeout to now(): a huge one would overflow, so wait without a limit.
    if (timeout >= kForever) {
      ready_.wait(lock, ready);
    } else if (!ready_.wait_for(lock, timeout, ready)) {
      return std::nullopt;
    }
    if (items_.empty()) return std::nullopt;
    std::deque<T> passed_over;  // destroyed after the lock is released
    if (policy_ == OverflowPolicy::kLatest && items_.size() > 1) {
      const size_t older = items_.size() - 1;
      stats_.skipped += older;
      stats_.dropped += older;
      passed_over.insert(passed_over.end(), std::make_move_iterator(items_.begin()),
                         std::make_move_iterator(items_.end() - 1));
      items_.erase(items_.begin(), items_.end() - 1);
    }
    T value = std::move(items_.front());
    items_.pop_front();
    ++stats_.popped;
    lock.unlock();
    space_.notify_all();
    return value;
  }

  /// Wakes every waiting pop() and pushWait(); later pushes are dropped. Elements already in
  /// stay poppable.
  void close() {
    {
      std::lock_guard lock(mutex_);
      closed_ = true;
    }
    ready_.notify_all();
    space_.notify_all();
  }

  RingBufferStats stats() const {
    std::lock_guard lock(mutex_);
    RingBufferStats s = stats_;
    s.depth = items_.size();
    return s;
  }
  size_t capacity() const { return capacity_; }

 private:
  static constexpr std::chrono::nanoseconds kForever = std::chrono::hours(24 * 365 * 100);
  const size_t capacity_;
  const OverflowPolicy policy_;
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::condition_variable space_;  // pushWait() waits on it
  std::deque<T> items_;
  RingBufferStats stats_;
  bool closed_ = false;
};

}  // namespace lfslam
