// SPDX-License-Identifier: GPL-3.0-or-later
// A trigger without hardware: pulses on a virtual clock (deterministic, as fast as the caller
// steps it) or on real CLOCK_MONOTONIC deadlines from its own thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include "drivers/trigger.h"

namespace lfslam {

struct FakeTriggerOptions {
  bool virtual_clock = true;  ///< true: time advances only in step(); false: a real-time thread.
  int64_t start_ns = 0;       ///< Time of pulse 0 on the virtual clock, ns.
};

class FakeTrigger : public Trigger {
 public:
  explicit FakeTrigger(FakeTriggerOptions options);
  ~FakeTrigger() override;
  void start(double rate_hz, Callback on_pulse) override;
  void stop() override;
  uint64_t overruns() const override;
  std::string name() const override;
  /// Virtual clock only: fires the next pulse, one period after the last, and returns it. A
  /// caller that paces the clock on real time passes now as `not_before_ns`: a pulse more than
  /// half a period late then fires at that time (late), as a hardware trigger's would, so the
  /// clock never runs more than half a period behind the wall; less late is wake-up jitter and
  /// keeps the grid.
  TriggerEvent step(int64_t not_before_ns = std::numeric_limits<int64_t>::min());
  /// Virtual clock: pulses fired late (above).
  uint64_t latePulses() const;
  /// Virtual clock: the time of the last pulse; real clock: CLOCK_MONOTONIC now.
  int64_t now() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lfslam
