// SPDX-License-Identifier: GPL-3.0-or-later
// Prints how fast the simulator renders snapshots with all ground truth (K images, K depth maps,
// K masks, the true background and its depth), in memory, for one preset.
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include <opencv2/core/utility.hpp>

#include "drivers/sim/simulator.h"
#include "pipeline/core/command_line.h"

int main(int argc, char** argv) {
  auto app = lfslam::makeCommandLine(
      "bench_simulator", "How fast the simulator renders snapshots with all ground truth.",
      "  0  done\n  1  a failure\n  2  a bad command line or preset\n");
  std::string preset = "B";
  int count = 100, threads = 0;
  app->add_option("PRESET", preset, "the preset (default B)")
      ->check(lfslam::oneOf(lfslam::sim::presetNames()));
  app->add_option("SNAPSHOTS", count, "snapshots to render (default 100)")
      ->check(lfslam::positiveInteger());
  app->add_option("THREADS", threads, "render threads (0: all cores)")
      ->check(lfslam::nonNegativeInteger());
  if (const int status = lfslam::parseCommandLine(*app, argc, argv); status >= 0) return status;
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
