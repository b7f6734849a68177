// SPDX-License-Identifier: GPL-3.0-or-later
// The GPIO trigger's pulse scheduler on a virtual clock with a fake line: the grid, the pulse
// width, no drift, overruns skipped and counted without bursts, stop.
#include <cstdint>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "drivers/gpio/pulse_scheduler.h"

namespace lfslam {
namespace {

constexpr int64_t kMs = 1000000;

// Records every level change with the clock's time; can stall the clock or fail on demand.
class FakeLine : public OutputLine {
 public:
  struct Edge {
    int64_t time_ns;
    bool active;
  };
  explicit FakeLine(VirtualClock& clock) : clock_(clock) {}
  void set(bool active) override {
    ++sets_;
    if (fail_at_set_ > 0 && sets_ == fail_at_set_) throw std::runtime_error("line ioctl failed");
    edges.push_back({clock_.now(), active});
    if (active && ++rises_ == stall_at_rise_) clock_.advance(stall_ns_);
  }
  // The rise-th set(true) (1-based) takes `ns` (a hung ioctl).
  void stallAtRise(int rise, int64_t ns) { stall_at_rise_ = rise, stall_ns_ = ns; }
  // The n-th set() (1-based) throws.
  void failAtSet(int n) { fail_at_set_ = n; }
  bool level() const { return !edges.empty() && edges.back().active; }
  std::vector<Edge> edges;

 private:
  VirtualClock& clock_;
  int sets_ = 0, rises_ = 0, stall_at_rise_ = -1, fail_at_set_ = -1;
  int64_t stall_ns_ = 0;
};

std::vector<int64_t> risingEdges(const FakeLine& line) {
  std::vector<int64_t> rises;
  for (const FakeLine::Edge& e : line.edges)
    if (e.active) rises.push_back(e.time_ns);
  return rises;
}

// Runs `scheduler` until `count` pulses went out; `each` runs in the callback first.
std::vector<TriggerEvent> runFor(PulseScheduler& scheduler, size_t count,
                                 const std::function<void(const TriggerEvent&)>& each = {}) {
  std::vector<TriggerEvent> events;
  scheduler.run([&](const TriggerEvent& e) {
    if (each) each(e);
    events.push_back(e);
    if (events.size() >= count) scheduler.stop();
  });
  return events;
}

TEST(PulseScheduler, PulsesOnTheGridWithTheConfiguredWidth) {
  constexpr int64_t kStart = 5000;
  VirtualClock clock(kStart);
  FakeLine line(clock);
  PulseScheduler scheduler(clock, line, {20 * kMs, 1 * kMs, 10 * kMs});  // 50 Hz, 1 ms
  const std::vector<TriggerEvent> events = runFor(scheduler, 100);
  ASSERT_EQ(events.size(), 100u);
  ASSERT_EQ(line.edges.size(), 200u);
  for (size_t i = 0; i < events.size(); ++i) {
    const int64_t due = kStart + static_cast<int64_t>(i) * 20 * kMs;
    EXPECT_EQ(events[i].seq, i);
    EXPECT_EQ(events[i].time_ns, due);  // the rising edge, exactly on the grid
    EXPECT_TRUE(line.edges[2 * i].active);
    EXPECT_EQ(line.edges[2 * i].time_ns, due);
    EXPECT_FALSE(line.edges[2 * i + 1].active);
    EXPECT_EQ(line.edges[2 * i + 1].time_ns, due + 1 * kMs);
  }
  EXPECT_FALSE(line.level());
  EXPECT_EQ(scheduler.pulses(), 100u);
  EXPECT_EQ(scheduler.overruns(), 0u);
  EXPECT_EQ(scheduler.maxLatenessNs(), 0);
}

TEST(PulseScheduler, NoDriftOver10000PulsesDespiteLateWakeupsAndSlowCallbacks) {
  constexpr int64_t kPeriod = 33333333;  // 30 Hz: not a round number of ns
  constexpr int64_t kWidth = 2 * kMs;
  constexpr int64_t kMaxLate = 200000;  // every wake-up up to 0.2 ms late
  VirtualClock clock(0);
  uint64_t state = 12345;
  auto draw = [&state](int64_t below) {  // a fixed LCG: the same "jitter" on every run
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<int64_t>((state >> 33) % static_cast<uint64_t>(below));
  };
  clock.setWakeHook([&](int64_t) { return draw(kMaxLate + 1); });
  FakeLine line(clock);
  PulseScheduler scheduler(clock, line, {kPeriod, kWidth, 10 * kMs});
  // A subscriber that takes up to 5 ms: a scheduler that slept a period from its last pulse
  // would drift by seconds over 10000 pulses.
  const std::vector<TriggerEvent> events =
      runFor(scheduler, 10000, [&](const TriggerEvent&) { clock.advance(draw(5 * kMs)); });
  ASSERT_EQ(events.size(), 10000u);
  const std::vector<int64_t> rises = risingEdges(line);
  ASSERT_EQ(rises.size(), 10000u);
  for (size_t i = 0; i < rises.size(); ++i) {
    const int64_t due = static_cast<int64_t>(i) * kPeriod;
    ASSERT_GE(rises[i], due) << "pulse " << i << " early";
    ASSERT_LE(rises[i], due + kMaxLate) << "pulse " << i << " drifted";
    ASSERT_EQ(events[i].time_ns, rises[i]);
    const int64_t width = line.edges[2 * i + 1].time_ns - rises[i];
    ASSERT_GE(width, kWidth);
    ASSERT_LE(width, kWidth + kMaxLate);
  }
  EXPECT_EQ(scheduler.overruns(), 0u);
  EXPECT_GT(scheduler.maxLatenessNs(), 0);
  EXPECT_LE(scheduler.maxLatenessNs(), kMaxLate);
}

TEST(PulseScheduler, AStallOfThreeAndAHalfPeriodsSkipsExactlyTheMissedPulses) {
  constexpr int64_t kPeriod = 100 * kMs;  // 10 Hz
  VirtualClock clock(0);
  FakeLine line(clock);
  PulseScheduler scheduler(clock, line, {kPeriod, 1 * kMs, 10 * kMs});
  // The callback of pulse 4 stalls 3.5 periods: the deadlines 5, 6 and 7 pass unsent.
  const std::vector<TriggerEvent> events = runFor(scheduler, 10, [&](const TriggerEvent& e) {
    if (e.seq == 4) clock.advance(kPeriod * 7 / 2);
  });
  ASSERT_EQ(events.size(), 10u);
  const std::vector<int64_t> expected_slots = {0, 1, 2, 3, 4, 8, 9, 10, 11, 12};
  for (size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].seq, i) << "seq counts the pulses that went out";
    EXPECT_EQ(events[i].time_ns, expected_slots[i] * kPeriod) << "pulse " << i;
  }
  EXPECT_EQ(scheduler.overruns(), 3u);
  EXPECT_EQ(scheduler.pulses(), 10u);
  // No burst: rising edges are never closer than a period.
  const std::vector<int64_t> rises = risingEdges(line);
  ASSERT_EQ(rises.size(), 10u);
  for (size_t i = 1; i < rises.size(); ++i) EXPECT_GE(rises[i] - rises[i - 1], kPeriod);
  EXPECT_FALSE(line.level());
}

TEST(PulseScheduler, AHungLineWriteSkipsTheSlotsItCovered) {
  constexpr int64_t kPeriod = 100 * kMs;
  VirtualClock clock(0);
  FakeLine line(clock);
  line.stallAtRise(3, kPeriod * 7 / 2);  // raising pulse 2 takes 3.5 periods
  PulseScheduler scheduler(clock, line, {kPeriod, 1 * kMs, 10 * kMs});
  const std::vector<TriggerEvent> events = runFor(scheduler, 5);
  ASSERT_EQ(events.size(), 5u);
  EXPECT_EQ(events[2].time_ns, 2 * kPeriod);  // the edge was started on time
  EXPECT_EQ(events[3].time_ns, 6 * kPeriod);  // slots 3, 4, 5 passed while it hung
  EXPECT_EQ(events[4].time_ns, 7 * kPeriod);
  EXPECT_EQ(scheduler.overruns(), 3u);
}

TEST(PulseScheduler, AWakeupHalfAPeriodLateDropsThatPulse) {
  constexpr int64_t kPeriod = 100 * kMs;
  VirtualClock clock(0);
  // The sleep towards pulse 3's deadline wakes 0.7 periods late (a preempted thread); a wake-up
  // 0.4 periods late (pulse 5) still sends, late.
  clock.setWakeHook([&](int64_t deadline) -> int64_t {
    if (deadline == 3 * kPeriod) return kPeriod * 7 / 10;
    if (deadline == 5 * kPeriod) return kPeriod * 4 / 10;
    return 0;
  });
  FakeLine line(clock);
  PulseScheduler scheduler(clock, line, {kPeriod, 1 * kMs, 200 * kMs});
  const std::vector<TriggerEvent> events = runFor(scheduler, 6);
  ASSERT_EQ(events.size(), 6u);
  const std::vector<int64_t> expected = {
      0, kPeriod, 2 * kPeriod, 4 * kPeriod, 5 * kPeriod + kPeriod * 4 / 10, 6 * kPeriod};
  for (size_t i = 0; i < events.size(); ++i) EXPECT_EQ(events[i].time_ns, expected[i]) << i;
  EXPECT_EQ(scheduler.overruns(), 1u);
  EXPECT_EQ(scheduler.maxLatenessNs(), kPeriod * 4 / 10);
}

TEST(PulseScheduler, StopEndsALongWaitWithinOnePollSlice) {
  constexpr int64_t kPeriod = 10000 * kMs;  // 0.1 Hz
  constexpr int64_t kPoll = 10 * kMs;
  VirtualClock clock(0);
  PulseScheduler* to_stop = nullptr;
  int64_t stopped_at = -1;
  clock.setWakeHook([&](int64_t) -> int64_t {
    if (stopped_at < 0 && clock.now() >= 1000 * kMs) {
      stopped_at = clock.now();
      to_stop->stop();  // from another thread in real use; here in the middle of the sleep
    }
    return 0;
  });
  FakeLine line(clock);
  PulseScheduler scheduler(clock, line, {kPeriod, 1 * kMs, kPoll});
  to_stop = &scheduler;
  std::vector<TriggerEvent> events;
  scheduler.run([&](const TriggerEvent& e) { events.push_back(e); });
  ASSERT_GE(stopped_at, 0);
  EXPECT_LE(clock.now() - stopped_at, kPoll);
  EXPECT_LT(clock.now(), kPeriod) << "waited for the next deadline instead of stopping";
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(line.edges.size(), 2u);
  EXPECT_FALSE(line.level());
}

TEST(PulseScheduler, StopDuringAPulseLowersTheLineAndReportsIt) {
  constexpr int64_t kPeriod = 10000 * kMs;
  constexpr int64_t kPoll = 10 * kMs;
  VirtualClock clock(0);
  PulseScheduler* to_stop = nullptr;
  clock.setWakeHook([&](int64_t) -> int64_t {
    if (clock.now() >= 100 * kMs) to_stop->stop();
    return 0;
  });
  FakeLine line(clock);
  PulseScheduler scheduler(clock, line, {kPeriod, 5000 * kMs, kPoll});  // a 5 s pulse
  to_stop = &scheduler;
  std::vector<TriggerEvent> events;
  scheduler.run([&](const TriggerEvent& e) { events.push_back(e); });
  ASSERT_EQ(events.size(), 1u);  // its rising edge went out
  ASSERT_EQ(line.edges.size(), 2u);
  EXPECT_FALSE(line.level());
  EXPECT_LE(line.edges[1].time_ns, 100 * kMs + kPoll);
}

TEST(PulseScheduler, StopBeforeRunSendsNothing) {
  VirtualClock clock(0);
  FakeLine line(clock);
  PulseScheduler scheduler(clock, line, {kMs * 100, kMs, kMs * 10});
  scheduler.stop();
  int calls = 0;
  scheduler.run([&](const TriggerEvent&) { ++calls; });
  EXPECT_EQ(calls, 0);
  EXPECT_TRUE(line.edges.empty());
}

TEST(PulseScheduler, AFailingLineOrCallbackPropagatesWithTheLineLow) {
  {
    VirtualClock clock(0);
    FakeLine line(clock);
    line.failAtSet(4);  // lowering pulse 1 fails
    PulseScheduler scheduler(clock, line, {kMs * 100, kMs, kMs * 10});
    EXPECT_THROW(scheduler.run({}), std::runtime_error);
    EXPECT_FALSE(line.level()) << "the guard lowers the line after the failed write";
    EXPECT_EQ(scheduler.pulses(), 1u);
  }
  {
    VirtualClock clock(0);
    FakeLine line(clock);
    PulseScheduler scheduler(clock, line, {kMs * 100, kMs, kMs * 10});
    EXPECT_THROW(scheduler.run([](const TriggerEvent& e) {
      if (e.seq == 2) throw std::runtime_error("subscriber failed");
    }),
                 std::runtime_error);
    EXPECT_FALSE(line.level());
    EXPECT_EQ(line.edges.size(), 6u);
  }
}

TEST(PulseScheduler, RejectsAPulseThatDoesNotFitThePeriod) {
  VirtualClock clock(0);
  FakeLine line(clock);
  EXPECT_THROW(PulseScheduler(clock, line, {kMs, kMs, kMs}), std::invalid_argument);
  EXPECT_THROW(PulseScheduler(clock, line, {kMs, 0, kMs}), std::invalid_argument);
  EXPECT_THROW(PulseScheduler(clock, line, {kMs * 2, kMs, 0}), std::invalid_argument);
  EXPECT_NO_THROW(PulseScheduler(clock, line, {kMs * 2, kMs, kMs}));
}

TEST(MonotonicClock, SleepsUntilAnAbsoluteDeadline) {
  MonotonicClock clock;
  const int64_t deadline = clock.now() + 2 * kMs;
  clock.sleepUntil(deadline);
  EXPECT_GE(clock.now(), deadline);  // never early; how late is the host's business
  const int64_t before = clock.now();
  clock.sleepUntil(before - 1000 * kMs);  // a passed deadline returns at once
  EXPECT_GE(clock.now(), before);
}

}  // namespace
}  // namespace lfslam
