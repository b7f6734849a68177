// SPDX-License-Identifier: GPL-3.0-or-later
#include "drivers/frame_id_counter.h"

#include <stdexcept>

namespace lfslam {

FrameIdCounter::FrameIdCounter(uint64_t modulus, bool skips_zero, uint64_t reorder_window)
    : cycle_((modulus == 0 ? uint64_t{1} << 32 : modulus) - (skips_zero ? 1 : 0)),
      reorder_window_(reorder_window) {
  if (cycle_ < 16)
    throw std::invalid_argument("frame id modulus too small: fewer than 16 ids a cycle");
  if (reorder_window_ > 63) throw std::invalid_argument("FrameIdCounter: reorder window > 63");
}

std::optional<uint64_t> FrameIdCounter::unwrap(uint32_t raw_id) {
  const uint64_t position = raw_id % cycle_;
  if (!seen_any_) {
    seen_any_ = true;
    newest_position_ = position;
    newest_ = raw_id;
    recent_ = 1;
    return newest_;
  }
  const uint64_t forward = (position + cycle_ - newest_position_) % cycle_;
  if (forward == 0) return std::nullopt;
  const uint64_t backward = cycle_ - forward;
  if (backward <= reorder_window_ && backward <= newest_) {
    const uint64_t bit = uint64_t{1} << backward;
    if (recent_ & bit) return std::nullopt;  // that late frame came already
    recent_ |= bit;
    if (gaps_ > 0) --gaps_;
    return newest_ - backward;
  }
  newest_ += forward;
  newest_position_ = position;
  recent_ = forward >= 64 ? 1 : (recent_ << forward) | 1;
  gaps_ += forward - 1;
  return newest_;
}

}  // namespace lfslam
