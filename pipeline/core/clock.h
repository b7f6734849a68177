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

/// CLOCK_REALTIME now, ns since the Unix epoch: it steps with NTP, so it only stamps what
/// other processes read (LCM's utime), never a deadline.
inline int64_t realtimeNs() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

/// A CLOCK_MONOTONIC time moved onto the epoch, microseconds: the bot_core convention for
/// `utime` that other processes on a robot's LCM bus (and lcm-logger's event stamps) follow.
/// The offset between the clocks is read now, so move a snapshot's time once
/// (Snapshot::utime) and stamp all its messages with that.
inline int64_t epochMicros(int64_t monotonic_ns) {
  const int64_t offset_ns = realtimeNs() - monotonicNs();
  return (monotonic_ns + offset_ns) / 1000;
}

}  // namespace lfslam
