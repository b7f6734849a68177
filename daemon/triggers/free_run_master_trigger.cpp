// SPDX-License-Identifier: GPL-3.0-or-later
// trigger.source free_run: the master runs on its own frame rate and its frames are the pulses.
// Its events are handled on the master's stream thread, before the master's frame goes on to
// the synchronizer (the frame must find its trigger already open); the acquisition thread only
// releases the frames held for a pulse that did not come.
#include <atomic>
#include <stdexcept>
#include <thread>

#include <systemd/sd-daemon.h>

#include "daemon/triggers/trigger_sources.h"
#include "drivers/aravis/aravis_array.h"
#include "drivers/free_run_trigger.h"
#include "pipeline/core/clock.h"

namespace lfslam {
namespace {

class FreeRunMasterTrigger final : public AcquisitionTrigger {
 public:
  FreeRunMasterTrigger(FreeRunTriggerOptions options, const TriggerSetup& setup)
      : free_run_(options),
        master_(options.master),
        rate_hz_(setup.options->trigger.rate_hz),
        log_(setup.log) {}

  // Before the cameras, so that the master's first frames already make pulses.
  void armBeforeCameras(PulseHandler on_pulse, FrameSink sink) override {
    AcquisitionTrigger::armBeforeCameras(std::move(on_pulse), std::move(sink));
    free_run_.start(rate_hz_, [this](const TriggerEvent& e) {
      if (!done_ && !on_pulse_(e)) done_ = true;
    });
    log_(SD_INFO, "trigger: " + free_run_.name() + ", its frames are the triggers");
  }
  void route(RawFrame&& frame) override { free_run_.route(std::move(frame), sink_); }
  void start() override {}

  bool step() override {
    if (done_) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    free_run_.release(monotonicNs(), sink_);
    return true;
  }

  void stop() override { free_run_.stop(); }
  // A reopened master counts its frames anew.
  void onReconnected(int camera) override {
    if (camera == master_) free_run_.rearm();
  }
  std::string name() const override { return free_run_.name(); }
  uint64_t overruns() const override { return free_run_.overruns(); }

 private:
  FreeRunTrigger free_run_;
  const int master_;
  const double rate_hz_;
  const TriggerSetup::Log log_;
  std::atomic<bool> done_{false};  // the handler wanted no more pulses
};

}  // namespace

std::unique_ptr<AcquisitionTrigger> makeFreeRunMasterTrigger(const TriggerSetup& setup) {
  if (dynamic_cast<AravisCameraArray*>(setup.cameras) == nullptr)
    throw std::invalid_argument("trigger.source free_run: needs the Aravis cameras");
  FreeRunTriggerOptions fo = setup.options->trigger.free_run;
  fo.master = setup.options->driver.aravis.master;
  fo.master_name = setup.cameras->cameraName(fo.master);
  return std::make_unique<FreeRunMasterTrigger>(fo, setup);
}

}  // namespace lfslam
