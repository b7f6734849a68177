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
#include "pipeline/core/version.h"
#include "pipeline/dataset/contact_sheet.h"
#include "pipeline/dataset/dataset.h"

namespace {

using lfslam::sim::Simulator;
using lfslam::sim::SimulatorOptions;
namespace fs = std::filesystem;

constexpr const char* kUsage = R"(usage:
  lfslam-sim simulate [--config FILE] [--preset NAME] [--snapshots N] [--seed S] [--threads N] --out DIR
      Renders a sequence and writes it as a dataset folder (docs/dataset.md); prints a summary.
  lfslam-sim sheet (--dataset DIR | [--config FILE] [--preset NAME]) --frame N --out FILE.png
      Draws the contact sheet of one snapshot: the views, masks, depth and true background.
  lfslam-sim coverage [--config FILE] [--preset NAME] [--snapshots N]
      Prints, per snapshot, the time and the share of the reference view covered by people.
Presets: A, B, C (growing dynamics), C_STOP (C, people stop in the way), CROWD (a group walking
ahead, over 60 % of the view), LOOP (a closed loop), STATIC (no people). Default: B.
)";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// --key value pairs after the command.
std::map<std::string, std::string> parseArgs(int argc, char** argv,
                                             const std::vector<std::string>& known) {
  std::map<std::string, std::string> args;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    bool ok = false;
    for (const auto& k : known) ok = ok || a == "--" + k;
    if (!ok) throw UsageError("unknown option '" + a + "'");
    if (i + 1 >= argc) throw UsageError(a + " needs a value");
    args[a.substr(2)] = argv[++i];
  }
  return args;
}

long toNumber(const std::map<std::string, std::string>& args, const std::string& key,
              long fallback) {
  auto it = args.find(key);
  if (it == args.end()) return fallback;
  try {
    size_t used = 0;
    const long v = std::stol(it->second, &used);
    if (used != it->second.size() || v < 0) throw std::invalid_argument("");
    return v;
  } catch (const std::exception&) {
    throw UsageError("--" + key + " needs a non-negative integer, got '" + it->second + "'");
  }
}

SimulatorOptions optionsFrom(const std::map<std::string, std::string>& args) {
  SimulatorOptions o;
  if (args.count("config")) {
    lfslam::ConfigReader cfg = lfslam::ConfigReader::loadFile(args.at("config"));
    o = lfslam::sim::readSimulatorOptions(cfg);
    if (args.count("preset")) throw UsageError("give --preset or a config's preset key, not both");
  } else {
    o = lfslam::sim::presetOptions(args.count("preset") ? args.at("preset") : "B");
  }
  o.path.snapshots = static_cast<int>(toNumber(args, "snapshots", o.path.snapshots));
  o.seed = static_cast<uint64_t>(toNumber(args, "seed", static_cast<long>(o.seed)));
  o.threads = static_cast<int>(toNumber(args, "threads", o.threads));
  if (o.threads > 0) cv::setNumThreads(o.threads);
  return o;
}

double seconds(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

int simulate(int argc, char** argv) {
  const auto args =
      parseArgs(argc, argv, {"config", "preset", "snapshots", "seed", "threads", "out"});
  if (!args.count("out")) throw UsageError("simulate needs --out DIR");
  const auto t0 = std::chrono::steady_clock::now();
  const Simulator sim(optionsFrom(args));
  const auto t1 = std::chrono::steady_clock::now();
  const fs::path out = args.at("out");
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

int sheet(int argc, char** argv) {
  const auto args =
      parseArgs(argc, argv, {"dataset", "config", "preset", "frame", "out", "threads", "seed"});
  if (!args.count("out")) throw UsageError("sheet needs --out FILE.png");
  const int frame = static_cast<int>(toNumber(args, "frame", 0));
  lfslam::GroundTruthSnapshot gt;
  std::string title;
  if (args.count("dataset")) {
    const lfslam::DatasetReader reader(args.at("dataset"));
    gt = reader.read(frame);
    title = args.at("dataset") + "  snapshot " + std::to_string(frame) +
            "  t=" + lfslam::secondsString(gt.snapshot.trigger_time_ns);
  } else {
    const Simulator sim(optionsFrom(args));
    gt = sim.render(frame);
    title = "preset " + sim.options().preset + "  snapshot " + std::to_string(frame) +
            "  t=" + std::to_string(sim.timeSeconds(frame)) + " s";
  }
  const cv::Mat img = lfslam::contactSheet(gt, title);
  if (!cv::imwrite(args.at("out"), img))
    throw std::runtime_error(args.at("out") + ": cannot write the image");
  std::printf("%s: %dx%d contact sheet of snapshot %d\n", args.at("out").c_str(), img.cols,
              img.rows, frame);
  return 0;
}

int coverage(int argc, char** argv) {
  const auto args = parseArgs(argc, argv, {"config", "preset", "snapshots", "seed", "threads"});
  const Simulator sim(optionsFrom(args));
  std::printf("# snapshot time_s coverage\n");
  for (int i = 0; i < sim.snapshotCount(); ++i) {
    std::printf("%d %.2f %.4f\n", i, sim.timeSeconds(i), sim.coverage(i));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 2 && std::string(argv[1]) == "--version") {
    std::cout << lfslam::versionLine("lfslam-sim") << "\n";
    return 0;
  }
  const std::string cmd = argc > 1 ? argv[1] : "";
  try {
    if (cmd == "simulate") return simulate(argc, argv);
    if (cmd == "sheet") return sheet(argc, argv);
    if (cmd == "coverage") return coverage(argc, argv);
    if (cmd == "-h" || cmd == "--help" || cmd == "help") {
      std::cout << kUsage;
      return 0;
    }
    throw UsageError(cmd.empty() ? "no command" : "unknown command '" + cmd + "'");
  } catch (const UsageError& e) {
    std::cerr << "lfslam-sim: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "lfslam-sim: " << e.what() << "\n";
    return 1;
  }
}
