// SPDX-License-Identifier: GPL-3.0-or-later
// The trigger interface: something that fires the master camera at a rate and says when.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace lfslam {

/// One trigger pulse.
struct TriggerEvent {
  uint64_t seq = 0;     ///< Pulse number since arming, from 0.
  int64_t time_ns = 0;  ///< When the pulse went out: CLOCK_MONOTONIC, or the virtual clock.
};

/// A trigger source (GPIO line, software trigger, the fake one). Events are delivered from the
/// trigger's own thread, or from step() on a virtual clock.
class Trigger {
 public:
  using Callback = std::function<void(const TriggerEvent&)>;
  virtual ~Trigger() = default;
  /// Arms the trigger: pulses at `rate_hz` until stop(); every pulse calls `on_pulse`.
  virtual void start(double rate_hz, Callback on_pulse) = 0;
  /// Stops pulsing; no callback runs after it returns.
  virtual void stop() = 0;
  /// Pulses skipped because their deadline had passed (never sent in a burst).
  virtual uint64_t overruns() const = 0;
  /// For messages: "fake", "gpio:gpiochip0/17", ...
  virtual std::string name() const = 0;
};

}  // namespace lfslam
