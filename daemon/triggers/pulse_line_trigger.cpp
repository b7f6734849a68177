// SPDX-License-Identifier: GPL-3.0-or-later
// trigger.source gpio and software: the pulse scheduler's thread drives a line (a host GPIO
// wired to the master's input, or TriggerSoftware commands) and only queues its pulses; the
// acquisition thread takes them from the queue.
#include <cstdio>
#include <optional>
#include <stdexcept>

#include <systemd/sd-daemon.h>

#include "daemon/triggers/trigger_sources.h"
#include "drivers/aravis/aravis_array.h"
#include "drivers/aravis/software_trigger_line.h"
#include "drivers/gpio/gpio_trigger.h"
#include "pipeline/core/ring_buffer.h"

namespace lfslam {
namespace {

class PulseLineTrigger final : public AcquisitionTrigger {
 public:
  // `software`: the line inside `pulse` when it is TriggerSoftware commands, else null.
  PulseLineTrigger(std::unique_ptr<GpioTrigger> pulse, const SoftwareTriggerLine* software,
                   const TriggerSetup& setup)
      : pulse_(std::move(pulse)),
        software_(software),
        options_(setup.options->trigger),
        log_(setup.log) {}

  ~PulseLineTrigger() override { pulse_->stop(); }

  void start() override {
    pulse_->start(options_.rate_hz, [this](const TriggerEvent& e) { events_.push(e); });
    if (!pulse_->priorityWarning().empty()) log_(SD_WARNING, pulse_->priorityWarning());
    const std::string priority =
        pulse_->realtime() ? "SCHED_FIFO " + std::to_string(options_.gpio.realtime_priority)
                           : "normal priority";
    char rate[32];
    std::snprintf(rate, sizeof rate, " at %g Hz, ", options_.rate_hz);
    log_(SD_INFO, "trigger: " + pulse_->name() + rate + priority);
  }

  bool step() override {
    const std::optional<TriggerEvent> next = events_.pop(std::chrono::milliseconds(100));
    if (next) return on_pulse_(*next);
    if (!pulse_->error().empty()) throw std::runtime_error(pulse_->error());
    return true;
  }

  void stop() override { pulse_->stop(); }
  std::string failure() const override { return pulse_->error(); }
  std::string name() const override { return pulse_->name(); }
  uint64_t overruns() const override {
    return pulse_->overruns() + (software_ != nullptr ? software_->failures() : 0);
  }
  uint64_t pulsesDropped() const override { return events_.stats().dropped; }

 private:
  // Pulses waiting for the acquisition thread; full (acquisition far behind): the oldest go.
  // Declared before the trigger, whose pulse thread pushes into it until it is stopped.
  RingBuffer<TriggerEvent> events_{64, OverflowPolicy::kDropOldest};
  std::unique_ptr<GpioTrigger> pulse_;
  const SoftwareTriggerLine* software_;
  const TriggerOptions options_;
  const TriggerSetup::Log log_;
};

}  // namespace

std::unique_ptr<AcquisitionTrigger> makeGpioLineTrigger(const TriggerSetup& setup) {
  // Opens and holds the line now: a missing chip or a busy line fails the start.
  return std::make_unique<PulseLineTrigger>(
      std::make_unique<GpioTrigger>(setup.options->trigger.gpio), nullptr, setup);
}

std::unique_ptr<AcquisitionTrigger> makeSoftwareLineTrigger(const TriggerSetup& setup) {
  auto* aravis = dynamic_cast<AravisCameraArray*>(setup.cameras);
  if (aravis == nullptr)
    throw std::invalid_argument("trigger.source software: needs the Aravis cameras");
  AravisCameraArray& cameras = *aravis;
  const int master = setup.options->driver.aravis.master;
  auto log = setup.log;
  auto line =
      std::make_unique<SoftwareTriggerLine>(cameras, [log](bool failing, const std::string& text) {
        log(failing ? SD_WARNING : SD_NOTICE, text);
      });
  const SoftwareTriggerLine* software = line.get();
  auto pulse = std::make_unique<GpioTrigger>(
      std::move(line), "software:" + cameras.cameraName(master), setup.options->trigger.gpio);
  return std::make_unique<PulseLineTrigger>(std::move(pulse), software, setup);
}

}  // namespace lfslam
