// SPDX-License-Identifier: GPL-3.0-or-later
#include "daemon/latency_histogram.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace lfslam {

LatencyHistogram::LatencyHistogram(int max_ms) {
  if (max_ms < 1) throw std::invalid_argument("LatencyHistogram: max_ms must be >= 1");
  bins_.assign(static_cast<size_t>(max_ms) + 1, 0);
}

void LatencyHistogram::add(double ms) {
  const double clamped = std::isfinite(ms) ? std::clamp(ms, 0.0, double(bins_.size() - 1)) : 0.0;
  std::lock_guard lock(mutex_);
  ++bins_[static_cast<size_t>(clamped)];
  ++count_;
}

uint64_t LatencyHistogram::count() const {
  std::lock_guard lock(mutex_);
  return count_;
}

double LatencyHistogram::percentile(double q) const {
  std::lock_guard lock(mutex_);
  if (count_ == 0) return -1;
  // The rank of the time asked for, 1-based: the median of 3 is the 2nd.
  const uint64_t rank =
      std::max<uint64_t>(1, static_cast<uint64_t>(std::ceil(std::clamp(q, 0.0, 1.0) * count_)));
  uint64_t seen = 0;
  for (size_t b = 0; b < bins_.size(); ++b) {
    seen += bins_[b];
    if (seen >= rank) return static_cast<double>(b) + 0.5;
  }
  return static_cast<double>(bins_.size()) - 0.5;
}

}  // namespace lfslam
