// SPDX-License-Identifier: GPL-3.0-or-later
// The factory: trigger.source names one maker of the table; the options reader already
// refused any other name and any source that does not fit the driver.
#include <map>
#include <stdexcept>
#include <string>
#include <thread>

#include "daemon/triggers/trigger_sources.h"
#include "pipeline/core/clock.h"

namespace lfslam {

int64_t AcquisitionTrigger::now() const { return monotonicNs(); }

void AcquisitionTrigger::settle(int64_t until_ns) {
  std::this_thread::sleep_for(std::chrono::nanoseconds(until_ns - monotonicNs()));
}

std::unique_ptr<AcquisitionTrigger> makeAcquisitionTrigger(const TriggerSetup& setup) {
  using Maker = std::unique_ptr<AcquisitionTrigger> (*)(const TriggerSetup&);
  static const std::map<std::string, Maker> kSources = {
      {"fake", makeSimulatedClockTrigger},
      {"gpio", makeGpioLineTrigger},
      {"software", makeSoftwareLineTrigger},
      {"free_run", makeFreeRunMasterTrigger},
  };
  if (setup.options == nullptr || !setup.log)
    throw std::invalid_argument("makeAcquisitionTrigger: options and log are required");
  const auto maker = kSources.find(setup.options->trigger.source);
  if (maker == kSources.end())
    throw std::invalid_argument("trigger.source " + setup.options->trigger.source +
                                ": no such source");
  return maker->second(setup);
}

}  // namespace lfslam
