// SPDX-License-Identifier: GPL-3.0-or-later
// The trigger sources behind makeAcquisitionTrigger(), one file each (daemon/triggers/).
#pragma once

#include <memory>

#include "daemon/triggers/acquisition_trigger.h"

namespace lfslam {

/// trigger.source fake: the simulated array's virtual clock, stepped by the acquisition thread.
std::unique_ptr<AcquisitionTrigger> makeSimulatedClockTrigger(const TriggerSetup& setup);
/// trigger.source gpio: a host GPIO line wired to the master's input line.
std::unique_ptr<AcquisitionTrigger> makeGpioLineTrigger(const TriggerSetup& setup);
/// trigger.source software: TriggerSoftware commands to the master on the same pulse schedule.
std::unique_ptr<AcquisitionTrigger> makeSoftwareLineTrigger(const TriggerSetup& setup);
/// trigger.source free_run: the free-running master's frames are the pulses.
std::unique_ptr<AcquisitionTrigger> makeFreeRunMasterTrigger(const TriggerSetup& setup);

}  // namespace lfslam
