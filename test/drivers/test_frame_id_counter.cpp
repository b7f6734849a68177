// SPDX-License-Identifier: GPL-3.0-or-later
// Frame ids as the cameras send them (wrapping, skipping 0, overtaken, lost, restarted) -> one
// counter that never goes back, and the number of ids that never came.
#include "drivers/frame_id_counter.h"

#include <vector>

#include <gtest/gtest.h>

namespace lfslam {
namespace {

std::vector<std::optional<uint64_t>> feed(FrameIdCounter& counter, std::vector<uint32_t> ids) {
  std::vector<std::optional<uint64_t>> out;
  for (uint32_t id : ids) out.push_back(counter.unwrap(id));
  return out;
}

using Ids = std::vector<std::optional<uint64_t>>;

TEST(FrameIdCounter, GigeIdsWrapFrom65535To1WithoutAGap) {
  FrameIdCounter c(65536, true, 8);
  EXPECT_EQ(feed(c, {65534, 65535, 1, 2}), (Ids{65534, 65535, 65536, 65537}));
  EXPECT_EQ(c.gaps(), 0u);
  EXPECT_EQ(c.newest(), 65537u);
}

TEST(FrameIdCounter, IdsThatWrapToZero) {
  FrameIdCounter c(256, false, 4);
  EXPECT_EQ(feed(c, {254, 255, 0, 1}), (Ids{254, 255, 256, 257}));
  EXPECT_EQ(c.gaps(), 0u);
}

TEST(FrameIdCounter, LostIdsAreGaps) {
  FrameIdCounter c(65536, true, 8);
  EXPECT_EQ(feed(c, {10, 11, 14, 15}), (Ids{10, 11, 14, 15}));
  EXPECT_EQ(c.gaps(), 2u);
  feed(c, {65535 - 20});  // a jump forward across the wrap (a restart): counted as gaps too
  EXPECT_EQ(c.newest(), 15u + 65535u - 20u - 15u);
}

// 2 % packet loss on a GigE camera: a resent frame completes after newer ones.
TEST(FrameIdCounter, AnOvertakenFrameFillsItsGapInsteadOfCountingACycle) {
  FrameIdCounter c(65536, true, 8);
  EXPECT_EQ(feed(c, {100, 102, 103, 101, 104}), (Ids{100, 102, 103, 101, 104}));
  EXPECT_EQ(c.gaps(), 0u);
  EXPECT_EQ(c.newest(), 104u);
  // Across the wrap as well.
  FrameIdCounter w(65536, true, 8);
  EXPECT_EQ(feed(w, {65534, 1, 65535, 2}), (Ids{65534, 65536, 65535, 65537}));
  EXPECT_EQ(w.gaps(), 0u);
}

TEST(FrameIdCounter, RepeatedIdsGiveNothing) {
  FrameIdCounter c(65536, true, 8);
  EXPECT_EQ(feed(c, {7, 7, 9, 8, 8, 9}), (Ids{7, std::nullopt, 9, 8, std::nullopt, std::nullopt}));
  EXPECT_EQ(c.gaps(), 0u);
}

TEST(FrameIdCounter, AnIdOlderThanTheWindowCountsForward) {
  FrameIdCounter c(65536, true, 4);
  feed(c, {500, 501});
  // Five back is outside the window: a restart whose ids went back, not a late frame.
  EXPECT_EQ(c.unwrap(496), std::optional<uint64_t>(501u + 65535u - 5u));
  EXPECT_EQ(c.gaps(), 65535u - 5u - 1u);
}

TEST(FrameIdCounter, RejectsAModulusOrWindowItCannotHandle) {
  EXPECT_THROW(FrameIdCounter(8, true, 4), std::invalid_argument);
  EXPECT_THROW(FrameIdCounter(65536, true, 64), std::invalid_argument);
  EXPECT_NO_THROW(FrameIdCounter(0, false, 63));  // 32-bit ids
}

}  // namespace
}  // namespace lfslam
