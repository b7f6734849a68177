// SPDX-License-Identifier: GPL-3.0-or-later
// Small helpers the benchmark programs share: option lists, medians, and the most crowded
// snapshots of a simulated run.
#pragma once

#include <algorithm>
#include <cmath>
#include <ctime>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "drivers/sim/simulator.h"
#include "pipeline/core/command_line.h"

namespace lfslam::bench {

/// "A,B,C" -> {"A", "B", "C"} (empty items dropped).
inline std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

/// A comma-separated list (one item or more) whose every item is one of `choices`: the check of
/// --presets and --backends, whose bad item would otherwise surface as an exception mid-run.
inline CLI::Validator listOf(const std::vector<std::string>& choices) {
  return CLI::Validator(
      [choices](std::string& text) -> std::string {
        const std::vector<std::string> items = split(text);
        if (items.empty()) return "expected one or more of them, got '" + text + "'";
        for (std::string item : items)
          if (const std::string why = oneOf(choices)(item); !why.empty()) return why;
        return "";
      },
      "");
}

/// The median (upper for even counts); NaN for none.
inline double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// The mean; NaN for none.
inline double mean(const std::vector<double>& v) {
  if (v.empty()) return NAN;
  double sum = 0;
  for (double x : v) sum += x;
  return sum / static_cast<double>(v.size());
}

/// The q-quantile (0..1), nearest rank; NaN for none.
inline double percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t rank = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::min(v.size() - 1, rank > 0 ? rank - 1 : 0)];
}

/// CPU time of the whole process (all threads) so far, ms.
inline double processCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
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
