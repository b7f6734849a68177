// SPDX-License-Identifier: GPL-3.0-or-later
// lfslam-sim: runs the light-field scene simulator, writes datasets, draws contact sheets.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "drivers/sim/simulator.h"
#include "pipeline/core/command_line.h"
#include "pipeline/dataset/contact_sheet.h"
#include "pipeline/dataset/dataset.h"

namespace {

using lfslam::sim::Simulator;
using lfslam::sim::SimulatorOptions;
namespace fs = std::filesystem;

constexpr const char* kPresets =
    "Presets: A, B, C (growing dynamics), C_STOP (C, people stop in the way), CROWD (a group\n"
    "walking ahead, over 60 % of the view), LOOP (a closed loop), STATIC (no people). Default: B.";

constexpr const char* kExitCodes =
    "  0  done\n"
    "  1  a file that cannot be read or written (config, dataset, image)\n"
    "  2  a bad command line\n";

// The command line of every command; which options a command takes is set where it is added.
struct Args {
  std::string config, preset, dataset, out;
  long snapshots = -1, seed = -1, threads = -1, frame = 0;
};

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The scene options: --config or --preset (default B), then the numbers given.
SimulatorOptions optionsFrom(const Args& args) {
  SimulatorOptions o;
  if (!args.config.empty()) {
    lfslam::ConfigReader cfg = lfslam::ConfigReader::loadFile(args.config);
    o = lfslam::sim::readSimulatorOptions(cfg);
    if (!args.preset.empty()) throw UsageError("give --preset or a config's preset key, not both");
  } else {
    o = lfslam::sim::presetOptions(args.preset.empty() ? "B" : args.preset);
  }
  if (args.snapshots >= 0) o.path.snapshots = static_cast<int>(args.snapshots);
  if (args.seed >= 0) o.seed = static_cast<uint64_t>(args.seed);
  if (args.threads >= 0) o.threads = static_cast<int>(args.threads);
  if (o.threads > 0) cv::setNumThreads(o.threads);
  return o;
}

double seconds(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

int simulate(const Args& args) {
  const auto t0 = std::chrono::steady_clock::now();
  const Simulator sim(optionsFrom(args));
  const auto t1 = std::chrono::steady_clock::now();
  const fs::path out = args.out;
  lfslam::DatasetWriter writer(
      out, sim.calibration(), sim.referenceCamera(),
      "lfslam-sim preset " + sim.options().preset + " seed " + std::to_string(sim.options().seed));
  double render_s = 0, write_s = 0, coverage_sum = 0, coverage_peak = 0;
  int peak_index = 0;
  const int n = sim.snapshotCount();
  for (int i = 0; i < n; ++i) {
    const auto a = std::chrono::steady_clock::now();
    const lfslam::GroundTruthSnapshot gt = sim.render(i);
    const auto b = std::chrono::steady_clock::now();
    writer.write(gt);
    const auto c = std::chrono::steady_clock::now();
    render_s += seconds(b - a);
    write_s += seconds(c - b);
    coverage_sum += gt.coverage;
    if (gt.coverage > coverage_peak) {
      coverage_peak = gt.coverage;
      peak_index = i;
    }
    if ((i + 1) % 50 == 0 || i + 1 == n)
      std::fprintf(stderr, "\rlfslam-sim: %d/%d snapshots", i + 1, n);
  }
  writer.finish();
  std::fprintf(stderr, "\n");
  uintmax_t bytes = 0;
  for (const auto& e : fs::recursive_directory_iterator(out))
    if (e.is_regular_file()) bytes += e.file_size();
  const auto& o = sim.options();
  std::printf("dataset          %s\n", out.c_str());
  std::printf("preset           %s (seed %llu)\n", o.preset.c_str(),
              static_cast<unsigned long long>(o.seed));
  std::printf("array            %d cameras %dx%d, baseline %.3f m, reference cam%d\n",
              o.array.cameras, o.array.width, o.array.height, o.array.baseline,
              sim.referenceCamera());
  std::printf("path             %.2f m%s at %.2f m/s, %.1f Hz\n", sim.trajectory().length(),
              o.path.closed ? " (closed loop)" : "", o.path.speed, o.path.rate_hz);
  std::printf("snapshots        %d (%.1f s)\n", n, n / o.path.rate_hz);
  std::printf(
      "people           %zu; coverage of the reference view: mean %.1f %%, peak %.1f %% (snapshot "
      "%d)\n",
      o.people.size(), 100 * coverage_sum / n, 100 * coverage_peak, peak_index);
  std::printf("scene build      %.2f s\n", seconds(t1 - t0));
  std::printf("render           %.1f ms/snapshot (%.1f snapshots/s)\n", 1e3 * render_s / n,
              n / render_s);
  std::printf("write            %.1f ms/snapshot\n", 1e3 * write_s / n);
  std::printf("size on disk     %.1f MB\n", bytes / 1e6);
  return 0;
}

int sheet(const Args& args) {
  const int frame = static_cast<int>(args.frame);
  lfslam::GroundTruthSnapshot gt;
  std::string title;
  if (!args.dataset.empty()) {
    const lfslam::DatasetReader reader(args.dataset);
    gt = reader.read(frame);
    title = args.dataset + "  snapshot " + std::to_string(frame) +
            "  t=" + lfslam::secondsString(gt.snapshot.trigger_time_ns);
  } else {
    const Simulator sim(optionsFrom(args));
    gt = sim.render(frame);
    title = "preset " + sim.options().preset + "  snapshot " + std::to_string(frame) +
            "  t=" + std::to_string(sim.timeSeconds(frame)) + " s";
  }
  const cv::Mat img = lfslam::contactSheet(gt, title);
  if (!cv::imwrite(args.out, img)) throw std::runtime_error(args.out + ": cannot write the image");
  std::printf("%s: %dx%d contact sheet of snapshot %d\n", args.out.c_str(), img.cols, img.rows,
              frame);
  return 0;
}

int coverage(const Args& args) {
  const Simulator sim(optionsFrom(args));
  std::printf("# snapshot time_s coverage\n");
  for (int i = 0; i < sim.snapshotCount(); ++i) {
    std::printf("%d %.2f %.4f\n", i, sim.timeSeconds(i), sim.coverage(i));
  }
  return 0;
}

// The scene's options, shared by the commands that render.
void addSceneOptions(CLI::App& cmd, Args& args, bool counts) {
  cmd.add_option("--config", args.config, "a simulator config (docs/simulator.md)");
  cmd.add_option("--preset", args.preset, "a preset scene (default B)")
      ->check(lfslam::oneOf(lfslam::sim::presetNames()));
  cmd.add_option("--seed", args.seed, "the people's and the noise's seed")
      ->check(lfslam::nonNegativeInteger());
  cmd.add_option("--threads", args.threads, "render threads (0: all cores)")
      ->check(lfslam::nonNegativeInteger());
  if (counts)
    cmd.add_option("--snapshots", args.snapshots, "snapshots to render")
        ->check(lfslam::nonNegativeInteger());
}

}  // namespace

int main(int argc, char** argv) {
  auto app = lfslam::makeCommandLine(
      "lfslam-sim", "Runs the light-field scene simulator, writes datasets, draws contact sheets.",
      kExitCodes);
  app->footer(std::string(kPresets) + "\n\n" + app->get_footer());
  app->require_subcommand(1);
  Args args;
  CLI::App* simulate_cmd = app->add_subcommand(
      "simulate",
      "Renders a sequence and writes it as a dataset folder (docs/dataset.md); prints a summary.");
  addSceneOptions(*simulate_cmd, args, true);
  simulate_cmd->add_option("--out", args.out, "the dataset folder")->required();
  CLI::App* sheet_cmd = app->add_subcommand(
      "sheet",
      "Draws the contact sheet of one snapshot: the views, masks, depth and true background.");
  addSceneOptions(*sheet_cmd, args, false);
  sheet_cmd->add_option("--dataset", args.dataset, "a dataset folder instead of a scene")
      ->excludes("--config")
      ->excludes("--preset");
  sheet_cmd->add_option("--frame", args.frame, "the snapshot")->check(lfslam::nonNegativeInteger());
  sheet_cmd->add_option("--out", args.out, "the PNG file")->required();
  CLI::App* coverage_cmd = app->add_subcommand(
      "coverage",
      "Prints, per snapshot, the time and the share of the reference view covered by people.");
  addSceneOptions(*coverage_cmd, args, true);
  if (const int status = lfslam::parseCommandLine(*app, argc, argv); status >= 0) return status;
  try {
    if (simulate_cmd->parsed()) return simulate(args);
    if (sheet_cmd->parsed()) return sheet(args);
    return coverage(args);
  } catch (const UsageError& e) {
    std::cerr << "lfslam-sim: " << e.what() << "\n";
    return lfslam::kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "lfslam-sim: " << e.what() << "\n";
    return 1;
  }
}
