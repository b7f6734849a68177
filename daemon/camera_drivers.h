// SPDX-License-Identifier: GPL-3.0-or-later
// The camera drivers lfslamd runs, one entry per driver.kind in the table of camera_drivers.cpp:
// how the driver's cameras are named and how its array is made. The daemon holds what it makes
// as a CameraArray (drivers/camera_array.h: frames, counters, loss and reconnection, exposure)
// and never asks which kind it is.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "daemon/daemon_options.h"
#include "drivers/camera_array.h"
#include "drivers/fake/simulated_array.h"
#include "drivers/sim/simulator.h"

namespace lfslam {

/// What a driver needs from the daemon when its array is made.
struct CameraDriverSetup {
  const DaemonOptions* options = nullptr;
  std::string config_name;  ///< The config file, for messages.
  int cameras = 0;          ///< The calibration's cameras.
  int64_t period_ns = 0;    ///< The trigger period.
  sim::Simulator* simulator =
      nullptr;  ///< The scene (sim; a replay without a camchain of its own).
  /// A camera lost its control channel (from a driver thread, at any time once the array exists).
  std::function<void(int camera)> on_camera_lost;
  /// The daemon's log: a syslog priority prefix (SD_INFO, ...) and a line.
  std::function<void(const char* priority, const std::string& text)> log;
};

/// The cameras' names as health reports them, known before the array is made (its loss callback
/// counts into the health of that name). Throws std::invalid_argument for an unknown kind.
std::vector<std::string> cameraNames(const CameraDriverSetup& setup);

/// The array of `setup.options->driver.kind`. Real cameras are opened and configured now, so
/// that a missing camera or a feature it lacks fails the start (std::runtime_error naming the
/// camera); a config that cannot work throws ConfigError naming the config and the key.
std::unique_ptr<CameraArray> makeCameraArray(const CameraDriverSetup& setup);

/// driver.kind sim: throws ConfigError (trigger.rate_hz) when the simulated cameras' transfer
/// outlasts the late window or the period. The synchronizer places a camera's first frames by
/// the trigger before their arrival: a longer transfer would be taken for the next trigger's
/// frame (docs/bringup.md), a config that cannot work.
void checkSimulatedTransfer(const DaemonOptions& o, const SimulatedArrayOptions& array,
                            const std::string& config_name);

}  // namespace lfslam
