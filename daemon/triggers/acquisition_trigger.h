// SPDX-License-Identifier: GPL-3.0-or-later
// The trigger as lfslamd's acquisition drives it: one object per trigger.source that carries
// the source's behaviour (when its pulses come, how frames reach the synchronizer, what it adds
// to health), so that the daemon holds one and never asks which kind it is.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "daemon/daemon_options.h"
#include "drivers/camera_array.h"
#include "drivers/trigger.h"

namespace lfslam {

/// What a trigger source needs from the daemon when it is made.
struct TriggerSetup {
  const DaemonOptions* options = nullptr;
  /// The array: the sources that drive a particular driver's cameras (software and free_run:
  /// Aravis; fake: the simulated array) take it as theirs, and refuse any other.
  CameraArray* cameras = nullptr;
  /// The daemon's log: a syslog priority prefix (SD_INFO, ...) and a line.
  using Log = std::function<void(const char* priority, const std::string& text)>;
  Log log;
};

/// One trigger source, driven by the daemon's acquisition thread. Calls in this order:
/// armBeforeCameras(), the cameras start (route() on their stream threads), start(), step()
/// until it returns false, settle(), stop().
class AcquisitionTrigger {
 public:
  /// Handles a pulse (opens its snapshot); false: the run wants no more pulses.
  using PulseHandler = std::function<bool(const TriggerEvent&)>;
  using FrameSink = std::function<void(RawFrame&&)>;
  virtual ~AcquisitionTrigger() = default;

  /// Before the cameras start: `on_pulse` handles the pulses, `sink` takes the frames (the
  /// synchronizer). A free-running master's first frames already are pulses.
  virtual void armBeforeCameras(PulseHandler on_pulse, FrameSink sink) {
    on_pulse_ = std::move(on_pulse);
    sink_ = std::move(sink);
  }
  /// A camera's frame, on its stream thread, on its way to the sink (by default straight).
  virtual void route(RawFrame&& frame) { sink_(std::move(frame)); }
  /// After the cameras started: pulsing begins.
  virtual void start() = 0;
  /// The acquisition thread's step: the next pulse (if one came) to the handler, and what the
  /// source does between pulses. False: the run is over. Throws when the trigger line failed.
  virtual bool step() = 0;
  /// After the last step: lets the frames still in flight until `until_ns` (on now()'s clock)
  /// arrive (by default: waits until then; the cameras deliver on their own threads).
  virtual void settle(int64_t until_ns);
  /// Stops pulsing; no handler call after it returns.
  virtual void stop() = 0;

  /// Now on the pulses' clock (the simulated array's virtual clock, else CLOCK_MONOTONIC).
  virtual int64_t now() const;
  /// Camera `camera` was reopened after a loss.
  virtual void onReconnected(int /*camera*/) {}
  /// Why the trigger line failed ("" while it works): a hardware fault, the run exits 1.
  virtual std::string failure() const { return ""; }
  /// For health and messages: "fake:virtual", "gpio:gpiochip0/17", ...
  virtual std::string name() const = 0;
  /// Pulses the source could not send (deadline passed, a TriggerSoftware write failed, master
  /// frames lost).
  virtual uint64_t overruns() const = 0;
  /// Pulses the acquisition thread fell behind on and dropped.
  virtual uint64_t pulsesDropped() const { return 0; }
  /// False for a source that runs only as fast as the pipeline (a simulated clock not paced on
  /// the wall): whoever publishes for the acquisition may then wait rather than drop messages.
  virtual bool onRealTime() const { return true; }
  /// Extra summary lines ("" none), each ending in a newline.
  virtual std::string summary() const { return ""; }

 protected:
  PulseHandler on_pulse_;  // armBeforeCameras()'s
  FrameSink sink_;
};

/// The source `setup.options->trigger.source` names; opens hardware (a GPIO line) now, so that
/// a missing one fails the start (naming it). Throws std::invalid_argument for a source without
/// what it needs (no options or log, an unknown name, software or free_run on cameras other than
/// Aravis', fake on other than the simulated array: the options reader refuses such configs
/// first).
std::unique_ptr<AcquisitionTrigger> makeAcquisitionTrigger(const TriggerSetup& setup);

}  // namespace lfslam
