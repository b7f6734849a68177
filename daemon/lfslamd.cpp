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
#include "pipeline/core/version.h"
#include "pipeline/segmentation/segmenter_factory.h"

namespace lfslam {
namespace {

constexpr const char* kUsage =
    R"(usage: lfslamd --config FILE [--set KEY=VALUE]... [--duration SECONDS] [--max-snapshots N]
       lfslamd --check-config FILE [--set KEY=VALUE]...
                                        validate a config and the files it names (the
                                        segmentation model, mask folders) and exit (0: good,
                                        2: bad)
       lfslamd --print-default-config   print a complete commented config
       lfslamd --version                print the version and the git description
  --set KEY=VALUE   override a key of the config file, e.g. --set segmentation.kind=dnn

Exit status:
  0  the run ended (its length, a replay's end, SIGTERM or SIGINT)
  1  a fault while running (the trigger line, a replay that cannot be read, no OpenCL
     device for backend opencl)
  2  a bad command line, config, calibration or model
)";

// A command-line number that must be finite and >= 0, parsed whole (no trailing text).
double nonNegative(const std::string& option, const std::string& text) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v) || v < 0)
    throw std::invalid_argument(option + ": expected a number >= 0, got '" + text + "'");
  return v;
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
  std::string config, check_config;
  std::vector<std::pair<std::string, std::string>> overrides;
  double duration = -1;
  long long max_snapshots = -1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* what) -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "lfslamd: " << a << " needs " << what << "\n" << kUsage;
        std::exit(2);
      }
      return argv[++i];
    };
    try {
      if (a == "--print-default-config") {
        std::cout << defaultDaemonConfig();
        return 0;
      } else if (a == "--check-config") {
        check_config = value("a file");
      } else if (a == "--set") {
        const std::string assignment = value("KEY=VALUE");
        const size_t eq = assignment.find('=');
        if (eq == std::string::npos || eq == 0)
          throw std::invalid_argument("--set " + assignment + ": expected KEY=VALUE");
        overrides.emplace_back(assignment.substr(0, eq), assignment.substr(eq + 1));
      } else if (a == "--config") {
        config = value("a file");
      } else if (a == "--duration") {
        duration = nonNegative(a, value("seconds"));
      } else if (a == "--max-snapshots") {
        const double n = nonNegative(a, value("a count"));
        if (n != static_cast<double>(static_cast<long long>(n)))
          throw std::invalid_argument(a + ": expected a whole number");
        max_snapshots = static_cast<long long>(n);
      } else if (a == "--version") {
        std::cout << versionLine("lfslamd") << "\n";
        return 0;
      } else if (a == "-h" || a == "--help") {
        std::cout << kUsage;
        return 0;
      } else {
        std::cerr << "lfslamd: unknown option '" << a << "'\n" << kUsage;
        return 2;
      }
    } catch (const ConfigError& e) {
      std::cerr << "lfslamd: " << e.what() << "\n";
      return 2;
    } catch (const std::invalid_argument& e) {
      std::cerr << "lfslamd: " << e.what() << "\n";
      return 2;
    }
  }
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
    std::cerr << "lfslamd: --config FILE is required\n" << kUsage;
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
