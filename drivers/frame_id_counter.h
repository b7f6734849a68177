// SPDX-License-Identifier: GPL-3.0-or-later
// One camera's raw frame ids -> a monotonic counter, and the ids that never came.
#pragma once

#include <cstdint>
#include <optional>

namespace lfslam {

/// Unwraps raw frame ids, which count modulo `modulus` and, for GigE Vision, skip 0 (they go
/// from modulus-1 to 1), into a 64-bit counter that never wraps. The first id is taken as it is.
/// An id a little older than the newest (at most `reorder_window` back: a frame that newer ones
/// overtook) gets its own older value and fills the gap it had left; an id already seen gives
/// nothing; any other id counts forward (a restart's jump too), the ids in between as gaps.
/// Not thread-safe: one per camera, fed from its stream thread.
class FrameIdCounter {
 public:
  /// `modulus` 0 stands for 2^32; `reorder_window` is at most 63.
  FrameIdCounter(uint64_t modulus, bool skips_zero, uint64_t reorder_window);

  /// The unwrapped id of `raw_id`, or nothing for an id already seen.
  std::optional<uint64_t> unwrap(uint32_t raw_id);
  /// Ids skipped so far and not filled by a late frame since.
  uint64_t gaps() const { return gaps_; }
  /// The newest unwrapped id (0 before the first).
  uint64_t newest() const { return newest_; }

 private:
  uint64_t cycle_;
  uint64_t reorder_window_;
  bool seen_any_ = false;
  uint64_t newest_position_ = 0;  // the newest raw id, reduced to the cycle
  uint64_t newest_ = 0;
  uint64_t recent_ = 0;  // bit b: newest_ - b was seen (b < 64)
  uint64_t gaps_ = 0;
};

}  // namespace lfslam
