// SPDX-License-Identifier: GPL-3.0-or-later
// The drivers' table: driver.kind names one entry; the options reader already refused any other.
#include "daemon/camera_drivers.h"

#include <systemd/sd-daemon.h>

#include <cstdio>
#include <map>
#include <stdexcept>

#include "drivers/aravis/aravis_array.h"

namespace lfslam {

void checkSimulatedTransfer(const DaemonOptions& o, const SimulatedArrayOptions& array,
                            const std::string& config_name) {
  const double period_ms = 1e3 / o.trigger.rate_hz;
  const double late_ms = o.sync.late_after_periods * period_ms;
  const double transfer_ms = static_cast<double>(array.slowestArrivalNs()) / 1e6;
  if (transfer_ms < late_ms && transfer_ms < period_ms) return;
  char message[320];
  std::snprintf(message, sizeof message,
                "%.4g Hz leaves %.1f ms (sync.late_after_periods %.2g of the period) for the "
                "simulated cameras' transfer of up to %.1f ms: every frame would be late, and "
                "beyond a whole period it would be taken for the next trigger's; lower the rate%s",
                o.trigger.rate_hz, late_ms, o.sync.late_after_periods, transfer_ms,
                transfer_ms < period_ms ? " or raise sync.late_after_periods" : "");
  throw ConfigError(config_name + ": trigger.rate_hz: " + message);
}

namespace {

SimulatedArrayOptions simulatedOptions(const CameraDriverSetup& s) {
  SimulatedArrayOptions ao;
  ao.cameras = s.cameras;
  ao.first_frame_id = s.options->driver.first_frame_id;
  ao.seed = s.options->driver.seed;
  ao.faults = s.options->driver.faults;
  ao.render = s.simulator != nullptr;  // a replay with its own camchain has no simulator
  return ao;
}

std::vector<std::string> simulatedNames(const CameraDriverSetup& s) {
  std::vector<std::string> out;
  for (int k = 0; k < s.cameras; ++k) out.push_back(SimulatedArray::nameOf(k));
  return out;
}

// driver.kind sim: the simulator's scene behind the cameras, on the trigger's virtual clock.
std::unique_ptr<CameraArray> makeSimulated(const CameraDriverSetup& s) {
  const SimulatedArrayOptions ao = simulatedOptions(s);
  checkSimulatedTransfer(*s.options, ao, s.config_name);
  return std::make_unique<SimulatedArray>(s.simulator, ao);
}

// driver.kind replay: the recording's snapshots bypass the cameras; the simulated array only
// stands in for them (a fake trigger, names).
std::unique_ptr<CameraArray> makeReplayed(const CameraDriverSetup& s) {
  return std::make_unique<SimulatedArray>(s.simulator, simulatedOptions(s));
}

std::vector<std::string> aravisNames(const CameraDriverSetup& s) {
  return s.options->driver.aravis.cameras;
}

std::unique_ptr<CameraArray> makeAravis(const CameraDriverSetup& s) {
  AravisArrayOptions ao = s.options->driver.aravis;
  if (static_cast<int>(ao.cameras.size()) != s.cameras)
    throw ConfigError(s.config_name +
                      ": driver.aravis.cameras: " + std::to_string(ao.cameras.size()) +
                      " cameras, but the calibration has " + std::to_string(s.cameras));
  ao.frame_rate_hz = 1e9 / static_cast<double>(s.period_ns);
  ao.on_camera_lost = s.on_camera_lost;
  auto array = std::make_unique<AravisCameraArray>(ao);
  s.log(SD_INFO, "cameras: " + std::to_string(array->size()) + " on Aravis, master " +
                     array->cameraName(ao.master));
  return array;
}

struct Driver {
  std::vector<std::string> (*names)(const CameraDriverSetup&);
  std::unique_ptr<CameraArray> (*make)(const CameraDriverSetup&);
};

const Driver& driverOf(const CameraDriverSetup& s) {
  static const std::map<std::string, Driver> kDrivers = {
      {"sim", {simulatedNames, makeSimulated}},
      {"replay", {simulatedNames, makeReplayed}},
      {"aravis", {aravisNames, makeAravis}},
  };
  if (s.options == nullptr || !s.log)
    throw std::invalid_argument("makeCameraArray: options and log are required");
  const auto it = kDrivers.find(s.options->driver.kind);
  if (it == kDrivers.end())
    throw std::invalid_argument("driver.kind " + s.options->driver.kind + ": no such driver");
  return it->second;
}

}  // namespace

std::vector<std::string> cameraNames(const CameraDriverSetup& setup) {
  return driverOf(setup).names(setup);
}

std::unique_ptr<CameraArray> makeCameraArray(const CameraDriverSetup& setup) {
  return driverOf(setup).make(setup);
}

}  // namespace lfslam
