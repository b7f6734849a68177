// SPDX-License-Identifier: GPL-3.0-or-later
// lfslamd: the command line of the daemon (daemon/daemon.h).
#include <signal.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "daemon/daemon.h"
#include "pipeline/core/command_line.h"
#include "pipeline/core/version.h"
#include "pipeline/segmentation/segmenter_factory.h"

namespace lfslam {
namespace {

constexpr const char* kDescription =
    "The light-field SLAM front-end as a service: triggers and grabs the camera array, sees "
    "through the people and publishes refocused images, depth, poses and health on LCM. Runs "
    "with --config FILE; --check-config FILE validates a config and the files it names (the "
    "segmentation model, mask folders) and exits (0: good, 2: bad).";

constexpr const char* kExitCodes =
    "  0  the run ended (its length, a replay's end, SIGTERM or SIGINT)\n"
    "  1  a fault while running (the trigger line, a replay that cannot be read, no OpenCL\n"
    "     device for backend opencl)\n"
    "  2  a bad command line, config, calibration or model\n";

// --set KEY=VALUE: a key before the '='.
CLI::Validator keyValue() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        const size_t eq = text.find('=');
        if (eq != std::string::npos && eq > 0) return "";
        return "expected KEY=VALUE, got '" + text + "'";
      },
      "");
}

struct CommandLine {
  std::string config, check_config;
  std::vector<std::string> sets;
  bool print_default = false;
  double duration = -1;
  long long max_snapshots = -1;
};

void addOptions(CLI::App& app, CommandLine& c) {
  CLI::Option* config = app.add_option("--config", c.config, "the config to run");
  CLI::Option* check = app.add_option(
      "--check-config", c.check_config,
      "validate a config and the files it names (the segmentation model, mask folders), exit");
  CLI::Option* print = app.add_flag("--print-default-config", c.print_default,
                                    "print a complete commented config and exit");
  config->excludes(check)->excludes(print);
  check->excludes(print);
  app.add_option("--set", c.sets,
                 "override a key of the config file, e.g. --set segmentation.kind=dnn "
                 "(repeatable)")
      ->check(keyValue())
      ->type_name("KEY=VALUE");
  app.add_option("--duration", c.duration, "stop after this many seconds")
      ->check(nonNegativeNumber())
      ->type_name("SECONDS");
  app.add_option("--max-snapshots", c.max_snapshots, "stop after N snapshots")
      ->check(nonNegativeInteger())
      ->type_name("N");
}

std::atomic<bool> g_stop{false};
void onSignal(int) { g_stop = true; }

DaemonOptions loadConfig(const std::string& file,
                         const std::vector<std::pair<std::string, std::string>>& overrides) {
  ConfigReader cfg = ConfigReader::loadFile(file);
  for (const auto& [key, value] : overrides) cfg.set(key, value);
  return readDaemonOptions(cfg);
}

}  // namespace
}  // namespace lfslam

int main(int argc, char** argv) {
  using namespace lfslam;
  setLogToTerminal(isatty(STDERR_FILENO));
  auto app = makeCommandLine("lfslamd", kDescription, kExitCodes);
  CommandLine c;
  addOptions(*app, c);
  if (const int status = parseCommandLine(*app, argc, argv); status >= 0) return status;
  if (c.print_default) {
    std::cout << defaultDaemonConfig();
    return 0;
  }
  std::vector<std::pair<std::string, std::string>> overrides;
  for (const std::string& set : c.sets) {
    const size_t eq = set.find('=');
    overrides.emplace_back(set.substr(0, eq), set.substr(eq + 1));
  }
  const std::string& config = c.config;
  const std::string& check_config = c.check_config;
  const double duration = c.duration;
  const long long max_snapshots = c.max_snapshots;
  if (!check_config.empty()) {
    try {
      const DaemonOptions options = loadConfig(check_config, overrides);
      // The segmenter loads and runs its model once: a bad model fails here, not at start.
      checkSegmenter(options.segmentation);
      // The simulated cameras' transfer fits the trigger period.
      if (options.driver.kind == "sim") {
        SimulatedArrayOptions array;
        array.cameras = simulatorOptions(options.driver).array.cameras;
        checkSimulatedTransfer(options, array, check_config);
      }
      // A replay's recording opens and its first snapshot fits the calibration.
      if (options.driver.kind == "replay")
        openReplay(options, check_config,
                   sim::Simulator(simulatorOptions(options.driver)).calibration());
      std::cout << "lfslamd: " << check_config << ": good\n";
      return 0;
    } catch (const std::exception& e) {
      std::cerr << "lfslamd: " << e.what() << "\n";
      return 2;
    }
  }
  if (config.empty()) {
    std::cerr << "lfslamd: --config FILE is required\nRun lfslamd --help for the options.\n";
    return 2;
  }
  try {
    DaemonOptions options = loadConfig(config, overrides);
    if (duration >= 0) options.run.duration_s = duration;
    if (max_snapshots >= 0) options.run.max_snapshots = max_snapshots;
    struct sigaction sa {};
    sa.sa_handler = onSignal;
    sigaction(SIGTERM, &sa, nullptr);
    sigaction(SIGINT, &sa, nullptr);
    logLine(SD_INFO, versionLine("lfslamd") + ", config " + config);
    Daemon daemon(options, config);
    return daemon.run(g_stop);
  } catch (const ConfigError& e) {
    std::cerr << "lfslamd: " << e.what() << "\n";
    return 2;
  } catch (const SegmentationError& e) {
    std::cerr << "lfslamd: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "lfslamd: " << e.what() << "\n";
    return 1;
  }
}
