// SPDX-License-Identifier: GPL-3.0-or-later
// Percentiles of per-snapshot times (trigger-to-publish latency, stage time) over a whole run in
// bounded memory: 1 ms bins, exact to the bin however long the daemon runs.
#pragma once

#include <cstdint>
#include <mutex>
#include <vector>

namespace lfslam {

/// add() from one thread (the pipeline worker), percentile() from any (health, summary).
class LatencyHistogram {
 public:
  /// Times up to `max_ms` get their own 1 ms bin; longer ones share the last.
  explicit LatencyHistogram(int max_ms = 60000);
  /// One time, ms; negative (a clock step) is taken as 0.
  void add(double ms);
  /// Times added.
  uint64_t count() const;
  /// The time below which a share `q` (0..1) of the times lie: the middle of its bin, ms;
  /// -1 when nothing was added. percentile(0.5) is the median.
  double percentile(double q) const;

 private:
  mutable std::mutex mutex_;
  std::vector<uint64_t> bins_;
  uint64_t count_ = 0;
};

}  // namespace lfslam
