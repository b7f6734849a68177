// SPDX-License-Identifier: GPL-3.0-or-later
// The daemon's latency percentiles: exact to the 1 ms bin, bounded however long it runs.
#include "daemon/latency_histogram.h"

#include <limits>

#include <gtest/gtest.h>

namespace lfslam {
namespace {

TEST(LatencyHistogram, PercentilesAreTheBinOfTheRankedTime) {
  LatencyHistogram h(1000);
  EXPECT_EQ(h.percentile(0.5), -1);  // nothing yet
  for (double ms : {120.2, 101.7, 480.9, 130.0, 110.4}) h.add(ms);
  EXPECT_EQ(h.count(), 5u);
  EXPECT_DOUBLE_EQ(h.percentile(0.5), 120.5);   // the 3rd of 5: 120.2, in the 120 ms bin
  EXPECT_DOUBLE_EQ(h.percentile(0.95), 480.5);  // rank 5 of 5
  EXPECT_DOUBLE_EQ(h.percentile(0.0), 101.5);   // the smallest
  EXPECT_DOUBLE_EQ(h.percentile(0.2), 101.5);   // rank 1
  EXPECT_DOUBLE_EQ(h.percentile(0.21), 110.5);  // rank 2
}

TEST(LatencyHistogram, OutOfRangeTimesAreKeptAtTheEnds) {
  LatencyHistogram h(100);
  h.add(-5);  // a clock step
  h.add(std::numeric_limits<double>::quiet_NaN());
  h.add(5000);  // beyond the last bin
  EXPECT_EQ(h.count(), 3u);
  EXPECT_DOUBLE_EQ(h.percentile(0.5), 0.5);
  EXPECT_DOUBLE_EQ(h.percentile(1.0), 100.5);
  EXPECT_THROW(LatencyHistogram(0), std::invalid_argument);
}

}  // namespace
}  // namespace lfslam
