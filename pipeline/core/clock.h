// SPDX-License-Identifier: GPL-3.0-or-later
// The host clock lfslam stamps everything with.
#pragma once

#include <cstdint>
#include <ctime>

namespace lfslam {

/// CLOCK_MONOTONIC now, ns: immune to NTP and wall-clock jumps, and what systemd and the
/// trigger deadlines use.
inline int64_t monotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

}  // namespace lfslam
