// SPDX-License-Identifier: GPL-3.0-or-later
// The GPIO trigger: its thread, stop, restart, errors and priority fallback over a fake line, the
// libgpiod backend's errors without hardware, and (skipped without /dev/gpiochip*) on a chip.
#include <linux/capability.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "drivers/gpio/gpio_trigger.h"

namespace lfslam {
namespace {

// Whether `text` contains `part`, showing the text when not.
::testing::AssertionResult contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << text << "' lacks '" << part << "'";
}

// Counts level changes; fails from the n-th set() on when asked.
class CountingLine : public OutputLine {
 public:
  void set(bool active) override {
    const int n = ++sets;
    if (fail_from > 0 && n >= fail_from) throw std::runtime_error("EIO from the line");
    level = active;
  }
  std::atomic<int> sets{0};
  std::atomic<bool> level{false};
  int fail_from = -1;
};

// Collects events from the pulse thread; waits (without a time limit: ctest's timeout is the
// limit) until some arrived.
struct Collector {
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<TriggerEvent> events;
  void add(const TriggerEvent& e) {
    std::lock_guard lock(mutex);
    events.push_back(e);
    cv.notify_all();
  }
  void waitFor(size_t n) {
    std::unique_lock lock(mutex);
    cv.wait(lock, [&] { return events.size() >= n; });
  }
  std::vector<TriggerEvent> copy() {
    std::lock_guard lock(mutex);
    return events;
  }
};

GpioTriggerOptions noRealtime() {
  GpioTriggerOptions o;
  o.realtime_priority = 0;  // a pulse thread on a virtual clock never sleeps: never SCHED_FIFO
  return o;
}

TEST(GpioTrigger, PulseThreadOnAVirtualClockFollowsTheGridUntilStop) {
  VirtualClock clock(1000);
  auto line = std::make_unique<CountingLine>();
  CountingLine* raw = line.get();
  GpioTrigger trigger(std::move(line), "gpio:test/0", noRealtime(), &clock);
  EXPECT_EQ(trigger.name(), "gpio:test/0");
  Collector seen;
  trigger.start(100, [&](const TriggerEvent& e) { seen.add(e); });
  EXPECT_FALSE(trigger.realtime());
  EXPECT_EQ(trigger.priorityFallbacks(), 0u);
  seen.waitFor(2000);
  trigger.stop();
  const std::vector<TriggerEvent> events = seen.copy();
  for (size_t i = 0; i < events.size(); ++i) {
    ASSERT_EQ(events[i].seq, i);
    ASSERT_EQ(events[i].time_ns, 1000 + static_cast<int64_t>(i) * 10000000);
  }
  EXPECT_EQ(trigger.pulses(), events.size()) << "a pulse after its callback or none";
  EXPECT_EQ(trigger.overruns(), 0u);
  EXPECT_FALSE(raw->level);
  const int sets = raw->sets;
  EXPECT_EQ(sets, static_cast<int>(2 * events.size()));
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(raw->sets, sets) << "pulses after stop() returned";
  EXPECT_EQ(seen.copy().size(), events.size()) << "callbacks after stop() returned";
}

TEST(GpioTrigger, StopFromTheCallbackAndRestartFromSeqZero) {
  VirtualClock clock(0);
  GpioTrigger trigger(std::make_unique<CountingLine>(), "gpio:test/1", noRealtime(), &clock);
  Collector first;
  trigger.start(50, [&](const TriggerEvent& e) {
    first.add(e);
    if (e.seq == 9) trigger.stop();
  });
  first.waitFor(10);
  Collector second;
  trigger.start(50, [&](const TriggerEvent& e) { second.add(e); });  // joins the first thread
  EXPECT_EQ(first.copy().size(), 10u);
  second.waitFor(5);
  trigger.stop();
  EXPECT_EQ(second.copy().front().seq, 0u);
  EXPECT_EQ(trigger.pulses(), 10u + second.copy().size()) << "totals over both starts";
}

TEST(GpioTrigger, ALineErrorEndsPulsingWithAnErrorAndTheLineLow) {
  VirtualClock clock(0);
  auto line = std::make_unique<CountingLine>();
  CountingLine* raw = line.get();
  raw->fail_from = 7;  // raising pulse 3 fails
  GpioTrigger trigger(std::move(line), "gpio:test/2", noRealtime(), &clock);
  EXPECT_EQ(trigger.error(), "");
  trigger.start(10, [](const TriggerEvent&) {});
  while (trigger.error().empty()) std::this_thread::yield();
  EXPECT_TRUE(contains(trigger.error(), "gpio:test/2"));
  EXPECT_TRUE(contains(trigger.error(), "EIO from the line"));
  trigger.stop();
  EXPECT_EQ(trigger.pulses(), 3u);
}

TEST(GpioTrigger, RejectsARateWhosePeriodIsNotLongerThanThePulse) {
  GpioTriggerOptions o = noRealtime();
  o.pulse_width_us = 5000;
  VirtualClock clock(0);
  GpioTrigger trigger(std::make_unique<CountingLine>(), "gpio:test/3", o, &clock);
  EXPECT_THROW(trigger.start(200, [](const TriggerEvent&) {}), std::invalid_argument);
  EXPECT_THROW(trigger.start(0, [](const TriggerEvent&) {}), std::invalid_argument);
  o.pulse_width_us = 0;
  EXPECT_THROW(GpioTrigger(std::make_unique<CountingLine>(), "x", o, &clock),
               std::invalid_argument);
}

// Drops CAP_SYS_NICE from this thread's effective set (threads it creates inherit that), so
// SCHED_FIFO is refused whatever user runs the test.
bool dropSysNice() {
  __user_cap_header_struct header{_LINUX_CAPABILITY_VERSION_3, 0};
  __user_cap_data_struct data[2]{};
  if (syscall(SYS_capget, &header, data) != 0) return false;
  data[CAP_SYS_NICE / 32].effective &= ~(1u << (CAP_SYS_NICE % 32));
  return syscall(SYS_capset, &header, data) == 0;
}

TEST(GpioTrigger, WithoutRealtimePermissionItWarnsCountsAndStillPulses) {
  rlimit rtprio{};
  ASSERT_EQ(getrlimit(RLIMIT_RTPRIO, &rtprio), 0);
  if (rtprio.rlim_cur != 0) {
    rlimit none = rtprio;
    none.rlim_cur = 0;  // lowering the soft limit is always allowed
    ASSERT_EQ(setrlimit(RLIMIT_RTPRIO, &none), 0);
  }
  bool dropped = false, realtime = true;
  uint64_t fallbacks = 0, pulses = 0;
  std::string warning;
  // In a thread of its own: the capability goes for that thread and the pulse thread only.
  std::thread unprivileged([&] {
    dropped = dropSysNice();
    if (!dropped) return;
    GpioTriggerOptions o;
    o.realtime_priority = 30;
    GpioTrigger trigger(std::make_unique<CountingLine>(), "gpio:test/4", o);  // real clock
    Collector seen;
    trigger.start(200, [&](const TriggerEvent& e) { seen.add(e); });
    realtime = trigger.realtime();
    fallbacks = trigger.priorityFallbacks();
    warning = trigger.priorityWarning();
    seen.waitFor(3);
    trigger.stop();
    pulses = trigger.pulses();
  });
  unprivileged.join();
  if (rtprio.rlim_cur != 0) setrlimit(RLIMIT_RTPRIO, &rtprio);
  ASSERT_TRUE(dropped) << "capset";
  EXPECT_FALSE(realtime);
  EXPECT_EQ(fallbacks, 1u);
  EXPECT_TRUE(contains(warning, "gpio:test/4"));
  EXPECT_TRUE(contains(warning, "SCHED_FIFO priority 30"));
  EXPECT_TRUE(contains(warning, "LimitRTPRIO"));
  EXPECT_GE(pulses, 3u);
}

TEST(GpioTrigger, GetsSchedFifoWhereItIsPermitted) {
  bool permitted = false;
  std::thread probe([&] {
    sched_param p{};
    p.sched_priority = 1;
    permitted = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) == 0;
  });
  probe.join();
  if (!permitted) GTEST_SKIP() << "this process may not use SCHED_FIFO (no CAP_SYS_NICE/rtprio)";
  GpioTriggerOptions o;
  o.realtime_priority = 10;
  GpioTrigger trigger(std::make_unique<CountingLine>(), "gpio:test/5", o);  // real clock
  Collector seen;
  int policy = -1;
  sched_param param{};
  trigger.start(200, [&](const TriggerEvent& e) {
    if (e.seq == 0) pthread_getschedparam(pthread_self(), &policy, &param);
    seen.add(e);
  });
  seen.waitFor(1);
  trigger.stop();
  EXPECT_TRUE(trigger.realtime());
  EXPECT_EQ(trigger.priorityWarning(), "");
  EXPECT_EQ(policy, SCHED_FIFO);
  EXPECT_EQ(param.sched_priority, 10);
}

// --- the libgpiod backend --------------------------------------------------------------------

std::string openError(const GpioTriggerOptions& o) {
  try {
    GpioTrigger trigger(o);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(GpioTriggerLibgpiod, AChipThatDoesNotExistIsNamedInTheError) {
  GpioTriggerOptions o;
  o.chip = "lfslam-no-such-chip";
  o.line_offset = 17;
  const std::string error = openError(o);
  EXPECT_TRUE(contains(error, "chip 'lfslam-no-such-chip'"));
  EXPECT_TRUE(contains(error, "line 17"));
  EXPECT_TRUE(contains(error, "no such chip"));
  o.line_offset = -1;
  o.line_name = "TRIG_OUT";
  EXPECT_TRUE(contains(openError(o), "line 'TRIG_OUT'"));
}

TEST(GpioTriggerLibgpiod, AFileThatIsNotAChipIsRejected) {
  GpioTriggerOptions o;
  o.chip = "/dev/null";
  o.line_offset = 0;
  const std::string error = openError(o);
  EXPECT_TRUE(contains(error, "chip '/dev/null'"));
  EXPECT_TRUE(contains(error, "cannot open the chip: not a GPIO chip"));
}

TEST(GpioTriggerLibgpiod, ALineMustBeGiven) {
  GpioTriggerOptions o;  // no offset, no name
  EXPECT_THROW(GpioTrigger{o}, std::invalid_argument);
}

// The first /dev/gpiochip*, or "" on a machine without GPIO (the development and CI machines).
std::string firstChip() {
  std::vector<std::string> chips;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/dev", ec))
    if (entry.path().filename().string().rfind("gpiochip", 0) == 0)
      chips.push_back(entry.path().string());
  std::sort(chips.begin(), chips.end());
  return chips.empty() ? "" : chips.front();
}

TEST(GpioTriggerLibgpiod, OnARealChipAMissingLineIsNamed) {
  const std::string chip = firstChip();
  if (chip.empty()) GTEST_SKIP() << "needs a /dev/gpiochip*; this machine has none";
  GpioTriggerOptions o;
  o.chip = chip;
  o.line_offset = 100000;
  std::string error = openError(o);
  EXPECT_TRUE(contains(error, "line 100000"));
  EXPECT_TRUE(contains(error, "no such line"));
  o.line_offset = -1;
  o.line_name = "lfslam-no-such-line";
  error = openError(o);
  EXPECT_TRUE(contains(error, "'lfslam-no-such-line'"));
  EXPECT_TRUE(contains(error, "no line of that name"));
}

// Drives a real line: only one named as free to toggle, LFSLAM_TEST_GPIO_LINE=CHIP:OFFSET.
TEST(GpioTriggerLibgpiod, OnARealLinePulsesAndHoldsItAgainstOthers) {
  const char* spec = std::getenv("LFSLAM_TEST_GPIO_LINE");
  if (firstChip().empty()) GTEST_SKIP() << "needs a /dev/gpiochip*; this machine has none";
  if (!spec || !std::strchr(spec, ':'))
    GTEST_SKIP() << "set LFSLAM_TEST_GPIO_LINE=CHIP:OFFSET to a line this test may toggle";
  const std::string s = spec;
  GpioTriggerOptions o;
  o.chip = s.substr(0, s.find(':'));
  o.line_offset = std::stoi(s.substr(s.find(':') + 1));
  o.pulse_width_us = 500;
  GpioTrigger trigger(o);
  const std::string busy = openError(o);  // the line stays requested for the trigger's life
  EXPECT_TRUE(contains(busy, "busy"));
  EXPECT_TRUE(contains(busy, "lfslamd"));
  Collector seen;
  trigger.start(100, [&](const TriggerEvent& e) { seen.add(e); });
  seen.waitFor(20);
  trigger.stop();
  const std::vector<TriggerEvent> events = seen.copy();
  for (size_t i = 0; i < events.size(); ++i) EXPECT_EQ(events[i].seq, i);
  EXPECT_EQ(trigger.error(), "");
}

}  // namespace
}  // namespace lfslam
