// Small helpers the benchmark programs share: option lists, medians, and the most crowded
// snapshots of a simulated run.
#pragma once

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "drivers/sim/simulator.h"

namespace lfslam::bench {

/// "A,B,C" -> {"A", "B", "C"} (empty items dropped).
inline std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

/// The median (upper for even counts); NaN for none.
inline double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// (coverage, index) of the `count` most crowded snapshots among every second one: the hard
/// cases, the same ones in every benchmark.
inline std::vector<std::pair<double, int>> mostCrowded(const sim::Simulator& simulator, int count) {
  std::vector<std::pair<double, int>> by_coverage;
  for (int i = 0; i < simulator.snapshotCount(); i += 2)
    by_coverage.emplace_back(simulator.coverage(i), i);
  std::sort(by_coverage.rbegin(), by_coverage.rend());
  by_coverage.resize(std::min<size_t>(by_coverage.size(), static_cast<size_t>(count)));
  return by_coverage;
}

}  // namespace lfslam::bench
