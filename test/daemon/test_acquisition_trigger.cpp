// SPDX-License-Identifier: GPL-3.0-or-later
// The trigger sources as lfslamd's acquisition drives them (daemon/triggers/acquisition_trigger.h):
// the simulated clock's pulses, frames and end, the factory's refusals, and a GPIO source without
// a chip. The Aravis sources run end to end in test_daemon_gige.py.
#include "daemon/triggers/acquisition_trigger.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

#include "drivers/fake/simulated_array.h"
#include "drivers/synchronizer.h"

namespace lfslam {
namespace {

struct Log {
  std::vector<std::string> lines;
  std::function<void(const char*, const std::string&)> sink() {
    return [this](const char*, const std::string& text) { lines.push_back(text); };
  }
};

DaemonOptions simulatedOptions(bool realtime, double rate_hz) {
  DaemonOptions o;
  o.trigger.source = "fake";
  o.trigger.realtime = realtime;
  o.trigger.rate_hz = rate_hz;
  return o;
}

SimulatedArrayOptions taggedArray() {
  SimulatedArrayOptions a;
  a.render = false;
  a.tag_frames = true;
  return a;
}

// The daemon's wiring in small: pulses open snapshots, frames go through route(), the source
// says when the run is over.
struct Rig {
  explicit Rig(const DaemonOptions& options)
      : options_(options),
        array(nullptr, taggedArray()),
        sync(syncOptions(options), [this](Snapshot&& s) { snapshots.push_back(std::move(s)); }) {
    TriggerSetup setup;
    setup.options = &options_;
    setup.cameras = &array;
    setup.log = log.sink();
    trigger = makeAcquisitionTrigger(setup);
  }
  static SynchronizerOptions syncOptions(const DaemonOptions& o) {
    SynchronizerOptions so;
    so.period_ns = static_cast<int64_t>(1e9 / o.trigger.rate_hz);
    so.late_after_periods = 0.8;  // the simulated transfer, 8-12 ms, fits at 40 Hz
    return so;
  }
  // Runs `pulses` pulses (the handler refuses the next one), then settles.
  void run(int pulses) {
    trigger->armBeforeCameras(
        [this, pulses](const TriggerEvent& e) {
          if (static_cast<int>(e.seq) >= pulses) return false;
          sync.onTrigger(e);
          array.onTrigger(e);
          sync.advanceTo(e.time_ns);
          return true;
        },
        [this](RawFrame&& f) { sync.onFrame(std::move(f)); });
    array.start([this](RawFrame&& f) { trigger->route(std::move(f)); });
    trigger->start();
    while (trigger->step()) ++steps;
    const int64_t end = trigger->now() + 4 * Rig::syncOptions(options_).period_ns;
    trigger->settle(end);
    sync.advanceTo(end);
    sync.flush();
    trigger->stop();
    array.stop();
  }
  DaemonOptions options_;
  Log log;
  SimulatedArray array;
  Synchronizer sync;
  std::vector<Snapshot> snapshots;
  std::unique_ptr<AcquisitionTrigger> trigger;
  int steps = 0;
};

TEST(AcquisitionTrigger, SimulatedClockRunsUntilTheHandlerStopsAndEveryFrameArrives) {
  Rig rig(simulatedOptions(/*realtime=*/false, 10));
  rig.run(12);
  EXPECT_EQ(rig.steps, 12);
  ASSERT_EQ(rig.snapshots.size(), 12u);
  for (const Snapshot& s : rig.snapshots) {
    EXPECT_TRUE(s.complete()) << "snapshot " << s.seq;
    for (const Frame& f : s.frames) EXPECT_EQ(SimulatedArray::frameTag(f.image), s.seq);
  }
  EXPECT_EQ(rig.trigger->name(), "fake:virtual");
  EXPECT_EQ(rig.trigger->overruns(), 0u);
  EXPECT_EQ(rig.trigger->failure(), "");
  EXPECT_EQ(rig.trigger->summary(), "") << "unpaced: no pulse is ever late";
  EXPECT_FALSE(rig.trigger->onRealTime()) << "unpaced: its publisher may wait, never drop";
}

TEST(AcquisitionTrigger, SimulatedClockPacedOnTheWallClockSaysHowManyPulsesFiredLate) {
  Rig rig(simulatedOptions(/*realtime=*/true, 40));
  rig.run(5);
  ASSERT_EQ(rig.snapshots.size(), 5u);
  for (const Snapshot& s : rig.snapshots) EXPECT_TRUE(s.complete()) << "snapshot " << s.seq;
  EXPECT_NE(rig.trigger->summary().find("pulses fired late"), std::string::npos);
  EXPECT_TRUE(rig.trigger->onRealTime());
}

TEST(AcquisitionTrigger, TheFactoryRefusesASourceWithoutItsCameras) {
  Log log;
  for (const char* source : {"fake", "software", "free_run", "lidar"}) {
    DaemonOptions o;
    o.trigger.source = source;
    TriggerSetup setup;
    setup.options = &o;
    setup.log = log.sink();
    EXPECT_THROW(makeAcquisitionTrigger(setup), std::invalid_argument) << source;
  }
  TriggerSetup none;
  EXPECT_THROW(makeAcquisitionTrigger(none), std::invalid_argument);
  // The sources that drive Aravis cameras refuse the simulated array, whatever holds it.
  SimulatedArray array(nullptr, taggedArray());
  for (const char* source : {"software", "free_run"}) {
    DaemonOptions o;
    o.trigger.source = source;
    TriggerSetup setup;
    setup.options = &o;
    setup.cameras = &array;
    setup.log = log.sink();
    EXPECT_THROW(makeAcquisitionTrigger(setup), std::invalid_argument) << source;
  }
}

TEST(AcquisitionTrigger, AGpioSourceWithoutItsChipFailsWhenMadeNamingIt) {
  DaemonOptions o;
  o.trigger.source = "gpio";
  o.trigger.gpio.chip = "lfslam-no-such-chip";
  o.trigger.gpio.line_offset = 17;
  Log log;
  TriggerSetup setup;
  setup.options = &o;
  setup.log = log.sink();
  try {
    makeAcquisitionTrigger(setup);
    FAIL() << "made a GPIO source on a chip that does not exist";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("lfslam-no-such-chip"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lfslam
