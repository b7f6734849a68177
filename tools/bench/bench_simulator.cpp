// SPDX-License-Identifier: GPL-3.0-or-later
// Prints how fast the simulator renders snapshots with all ground truth (K images, K depth maps,
// K masks, the true background and its depth), in memory, for one preset.
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include <opencv2/core/utility.hpp>

#include "drivers/sim/simulator.h"

int main(int argc, char** argv) {
  const std::string preset = argc > 1 ? argv[1] : "B";
  const int count = argc > 2 ? std::stoi(argv[2]) : 100;
  const int threads = argc > 3 ? std::stoi(argv[3]) : 0;
  if (threads > 0) cv::setNumThreads(threads);
  lfslam::sim::SimulatorOptions o = lfslam::sim::presetOptions(preset);
  const auto t0 = std::chrono::steady_clock::now();
  const lfslam::sim::Simulator sim(o);
  const auto t1 = std::chrono::steady_clock::now();
  const int n = std::min(count, sim.snapshotCount());
  // Spread the measured snapshots over the sequence, so that people are in view as often as in it.
  const int step = std::max(1, sim.snapshotCount() / n);
  double coverage = 0;
  const auto t2 = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) coverage += sim.render(i * step).coverage;
  const auto t3 = std::chrono::steady_clock::now();
  const double build_s = std::chrono::duration<double>(t1 - t0).count();
  const double render_s = std::chrono::duration<double>(t3 - t2).count();
  std::printf("bench_simulator: preset %s, %d cameras %dx%d, %d snapshots, %d threads (%u cores)\n",
              preset.c_str(), o.array.cameras, o.array.width, o.array.height, n,
              cv::getNumThreads(), std::thread::hardware_concurrency());
  std::printf("scene build        %.2f s\n", build_s);
  std::printf("mean coverage      %.1f %%\n", 100 * coverage / n);
  std::printf("render             %.1f ms/snapshot\n", 1e3 * render_s / n);
  std::printf("throughput         %.1f snapshots/s\n", n / render_s);
  return 0;
}
