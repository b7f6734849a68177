// SPDX-License-Identifier: GPL-3.0-or-later
// trigger.source fake: the simulated array's pulses on a virtual clock that the acquisition
// thread steps, unpaced (as fast as the pipeline takes them) or paced on the wall clock.
#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <stdexcept>
#include <thread>

#include "daemon/triggers/trigger_sources.h"
#include "drivers/fake/fake_trigger.h"
#include "drivers/fake/simulated_array.h"
#include "pipeline/core/clock.h"

namespace lfslam {
namespace {

// How often a paced step looks for frames that have arrived between two pulses.
constexpr int64_t kDeliveryPollNs = 2'000'000;

class SimulatedClockTrigger final : public AcquisitionTrigger {
 public:
  SimulatedClockTrigger(SimulatedArray& array, const TriggerOptions& t)
      : array_(array),
        realtime_(t.realtime),
        rate_hz_(t.rate_hz),
        period_ns_(static_cast<int64_t>(1e9 / t.rate_hz)) {
    FakeTriggerOptions to;
    to.virtual_clock = true;
    to.start_ns = monotonicNs();
    fake_ = std::make_unique<FakeTrigger>(to);
  }

  void start() override {
    fake_->start(rate_hz_, [](const TriggerEvent&) {});
  }

  bool step() override {
    // Paced on real time, a pulse the simulated cameras could not take on time fires late,
    // with the time it fired, as a hardware trigger's would: the trigger-to-publish latency is
    // then the real one, not one that grows with the simulator's lag.
    const TriggerEvent e = realtime_ ? fake_->step(monotonicNs()) : fake_->step();
    // The frames that arrived before this pulse reach the synchronizer before it does (a late
    // pulse would otherwise close their snapshot first), as real cameras' frames do.
    array_.drain(e.time_ns);
    if (!on_pulse_(e)) return false;
    if (realtime_) deliverUntil(e.time_ns + period_ns_, e.seq + 1);
    return true;
  }

  void settle(int64_t until_ns) override { array_.drain(until_ns); }
  void stop() override { fake_->stop(); }
  int64_t now() const override { return fake_->now(); }
  bool onRealTime() const override { return realtime_; }
  std::string name() const override { return fake_->name(); }
  uint64_t overruns() const override { return fake_->overruns(); }

  std::string summary() const override {
    if (!realtime_) return "";
    char line[128];
    std::snprintf(line, sizeof line,
                  "    pulses fired late (the simulated cameras behind the trigger) %" PRIu64 "\n",
                  fake_->latePulses());
    return line;
  }

 private:
  // Paced: the frames arrive as their time comes, and once none is in flight the next pulse's
  // images are rendered, so that they arrive their transfer time after that pulse.
  void deliverUntil(int64_t next_ns, uint64_t next_seq) {
    bool rendered_ahead = false;
    for (int64_t now = monotonicNs(); now < next_ns; now = monotonicNs()) {
      array_.drain(now);
      if (!rendered_ahead && array_.framesInFlight() == 0) {
        array_.renderAhead(next_seq);
        rendered_ahead = true;
        continue;
      }
      std::this_thread::sleep_for(
          std::chrono::nanoseconds(std::min<int64_t>(next_ns - now, kDeliveryPollNs)));
    }
  }

  SimulatedArray& array_;
  const bool realtime_;
  const double rate_hz_;
  const int64_t period_ns_;
  std::unique_ptr<FakeTrigger> fake_;
};

}  // namespace

std::unique_ptr<AcquisitionTrigger> makeSimulatedClockTrigger(const TriggerSetup& setup) {
  auto* simulated = dynamic_cast<SimulatedArray*>(setup.cameras);
  if (simulated == nullptr)
    throw std::invalid_argument("trigger.source fake: needs the simulated array");
  return std::make_unique<SimulatedClockTrigger>(*simulated, setup.options->trigger);
}

}  // namespace lfslam
