// SPDX-License-Identifier: GPL-3.0-or-later
// The hardware trigger: a GPIO line (libgpiod 1.6) wired to the master camera's input line,
// pulsed by a PulseScheduler from a real-time thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "drivers/gpio/pulse_scheduler.h"
#include "drivers/trigger.h"

namespace lfslam {

/// Which line, and how to pulse it.
struct GpioTriggerOptions {
  std::string chip = "gpiochip0";  ///< Chip: name (gpiochip0), path, number or label.
  int line_offset = -1;            ///< Line offset on the chip; -1: look up line_name.
  std::string line_name;           ///< Line name (as gpioinfo shows it) when line_offset is -1.
  bool active_low = false;         ///< true: a pulse drives the line low (inverted wiring).
  int pulse_width_us = 1000;       ///< How long each pulse stays active, us.
  int realtime_priority = 50;      ///< SCHED_FIFO priority of the pulse thread, 1..99; 0: none.
};

/// A Trigger that pulses a GPIO line on CLOCK_MONOTONIC deadlines. The line is requested once,
/// as an output at its inactive level, for the trigger's whole life (consumer "lfslamd"), so no
/// other process can take it between runs. Events come from the pulse thread after each pulse.
class GpioTrigger : public Trigger {
 public:
  /// Opens the chip and requests the line. Throws std::runtime_error naming the chip, the line
  /// and the reason (no such chip or line, line busy and who holds it, permission).
  explicit GpioTrigger(GpioTriggerOptions options);
  /// Pulses `line` instead of a GPIO (tests, other line backends); `name` is what name() says;
  /// `clock` (null: CLOCK_MONOTONIC) must outlive the trigger.
  GpioTrigger(std::unique_ptr<OutputLine> line, std::string name, GpioTriggerOptions options,
              Clock* clock = nullptr);
  ~GpioTrigger() override;
  /// Throws std::invalid_argument for a rate that is not positive or whose period is not longer
  /// than the pulse width. Returns once the pulse thread runs and its priority is settled.
  void start(double rate_hz, Callback on_pulse) override;
  void stop() override;
  /// Over every start() so far.
  uint64_t overruns() const override;
  /// "gpio:CHIP/LINE", e.g. "gpio:gpiochip0/17".
  std::string name() const override;
  /// Pulses sent over every start() so far.
  uint64_t pulses() const;
  /// The latest a rising edge came after its deadline, ns, over every start().
  int64_t maxLatenessNs() const;
  /// Whether the pulse thread of the last start() runs with SCHED_FIFO.
  bool realtime() const { return realtime_.load(); }
  /// start()s whose thread fell back to normal priority (no RT permission).
  uint64_t priorityFallbacks() const { return priority_fallbacks_.load(); }
  /// Why the last start() runs at normal priority, for the log; "" when it does not.
  std::string priorityWarning() const;
  /// What ended the pulsing early (a failing line or callback); "" while nothing did.
  std::string error() const;

 private:
  // In the pulse thread: SCHED_FIFO when asked for and permitted, else a warning and a count.
  void setPriority();

  const GpioTriggerOptions options_;
  const std::string name_;
  std::unique_ptr<OutputLine> line_;
  std::unique_ptr<Clock> own_clock_;
  Clock* clock_;
  mutable std::mutex mutex_;                   // guards scheduler_, the totals and the strings
  std::unique_ptr<PulseScheduler> scheduler_;  // of the current or last start()
  uint64_t past_pulses_ = 0, past_overruns_ = 0;
  int64_t past_lateness_ns_ = 0;
  std::string priority_warning_, error_;
  std::atomic<bool> realtime_{false};
  std::atomic<uint64_t> priority_fallbacks_{0};
  std::thread thread_;
};

}  // namespace lfslam
