// SPDX-License-Identifier: GPL-3.0-or-later
// The hardware-free drivers: a trigger on a virtual or real clock, and the simulated array with
// real cameras' ids, clocks and faults in front of the scene simulator.
#include <atomic>
#include <ctime>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "drivers/fake/fake_trigger.h"
#include "drivers/fake/simulated_array.h"
#include "drivers/sim/simulator.h"
#include "pipeline/core/clock.h"
#include "test/support/small_preset.h"

namespace lfslam {
namespace {

TEST(FakeTrigger, VirtualClockStepsOnePeriodAtATime) {
  FakeTrigger trigger(FakeTriggerOptions{true, 7000});
  std::vector<TriggerEvent> seen;
  EXPECT_THROW(trigger.step(), std::logic_error);
  trigger.start(20, [&](const TriggerEvent& e) { seen.push_back(e); });
  for (uint64_t i = 0; i < 5; ++i) {
    const TriggerEvent e = trigger.step();
    EXPECT_EQ(e.seq, i);
    EXPECT_EQ(e.time_ns, 7000 + static_cast<int64_t>(i) * 50000000);
    EXPECT_EQ(trigger.now(), e.time_ns);
  }
  ASSERT_EQ(seen.size(), 5u);  // synchronously, from step()
  EXPECT_EQ(seen[4].seq, 4u);
  EXPECT_EQ(trigger.overruns(), 0u);
  trigger.stop();
  EXPECT_THROW(trigger.step(), std::logic_error);
}

TEST(FakeTrigger, VirtualClockPacedOnTheWallNeverRunsBehindIt) {
  constexpr int64_t kPeriod = 100000000;  // 10 Hz
  FakeTrigger trigger(FakeTriggerOptions{true, 1000});
  trigger.start(10, [](const TriggerEvent&) {});
  EXPECT_EQ(trigger.step(0).time_ns, 1000);               // due, the wall behind it: on time
  EXPECT_EQ(trigger.step(1000).time_ns, 1000 + kPeriod);  // still on time
  // The caller was 0.35 s late: the pulse fires then, and the next is a period after it.
  EXPECT_EQ(trigger.step(1000 + 5 * kPeriod / 2 + kPeriod).time_ns, 1000 + 7 * kPeriod / 2);
  EXPECT_EQ(trigger.step().time_ns, 1000 + 9 * kPeriod / 2);
  // Up to half a period late is wake-up jitter: the pulse keeps its slot on the grid.
  EXPECT_EQ(trigger.step(1000 + 11 * kPeriod / 2 + kPeriod / 2).time_ns, 1000 + 11 * kPeriod / 2);
  EXPECT_EQ(trigger.latePulses(), 1u);
  EXPECT_EQ(trigger.overruns(), 0u);  // no pulse was skipped: seq counts every one
  EXPECT_EQ(trigger.step().seq, 5u);
}

TEST(FakeTrigger, RealClockPacesOnTheGridAndStopJoins) {
  constexpr int64_t kPeriod = 20000000;  // 50 Hz
  FakeTrigger trigger(FakeTriggerOptions{false, 0});
  EXPECT_THROW(trigger.step(), std::logic_error);
  std::mutex mutex;
  std::vector<TriggerEvent> seen;
  std::vector<int64_t> called_at;
  std::atomic<bool> after_stop{false};
  std::atomic<int> calls_after_stop{0};
  trigger.start(50, [&](const TriggerEvent& e) {
    if (after_stop) ++calls_after_stop;
    const int64_t now = monotonicNs();
    std::lock_guard lock(mutex);
    seen.push_back(e);
    called_at.push_back(now);
  });
  const int64_t started = monotonicNs();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // A loaded machine may not have run the thread yet: wait for a few pulses, without a bound on
  // how long that takes.
  while (true) {
    {
      std::lock_guard lock(mutex);
      if (seen.size() >= 3) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  trigger.stop();
  const int64_t stopped = monotonicNs();
  after_stop = true;
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(calls_after_stop.load(), 0);
  std::lock_guard lock(mutex);
  ASSERT_GE(seen.size(), 3u);
  EXPECT_LE(static_cast<int64_t>(seen.size()), (stopped - started) / kPeriod + 2);  // no burst
  for (size_t i = 0; i < seen.size(); ++i) {
    EXPECT_EQ(seen[i].seq, i);
    // On the period grid, never before its slot, never more than a few periods behind.
    EXPECT_EQ((seen[i].time_ns - seen[0].time_ns) % kPeriod, 0);
    EXPECT_GE(called_at[i], seen[i].time_ns);
    EXPECT_LT(called_at[i] - seen[i].time_ns, 5 * kPeriod);
    if (i > 0) {
      EXPECT_GT(seen[i].time_ns, seen[i - 1].time_ns);
      // Slots between two pulses were skipped as overruns.
      EXPECT_LE((seen[i].time_ns - seen[i - 1].time_ns) / kPeriod - 1,
                static_cast<int64_t>(trigger.overruns()));
    }
  }
  const int64_t slots = (seen.back().time_ns - seen.front().time_ns) / kPeriod + 1;
  // Every slot from the first pulse to the last went out or was counted as an overrun.
  EXPECT_GE(static_cast<uint64_t>(slots), seen.size());
  EXPECT_LE(static_cast<uint64_t>(slots), seen.size() + trigger.overruns());
  EXPECT_NEAR(static_cast<double>(trigger.now()), static_cast<double>(monotonicNs()), 1e9);
}

TEST(FakeTrigger, SlowCallbackCountsOverrunsInsteadOfBursting) {
  constexpr int64_t kPeriod = 5000000;  // 200 Hz with a callback that takes 3 periods
  FakeTrigger trigger(FakeTriggerOptions{false, 0});
  std::vector<TriggerEvent> seen;  // only the pacing thread touches it until stop()
  std::atomic<int> pulses{0};
  trigger.start(200, [&](const TriggerEvent& e) {
    seen.push_back(e);
    ++pulses;
    std::this_thread::sleep_for(std::chrono::nanoseconds(3 * kPeriod));
  });
  while (pulses.load() < 5) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  trigger.stop();
  ASSERT_GE(seen.size(), 2u);
  EXPECT_GT(trigger.overruns(), 0u);
  for (size_t i = 1; i < seen.size(); ++i) {
    EXPECT_EQ(seen[i].seq, seen[i - 1].seq + 1);
    EXPECT_GE(seen[i].time_ns - seen[i - 1].time_ns, 2 * kPeriod);  // skipped, not caught up
  }
}

TEST(FakeTrigger, StopFromTheCallbackEndsThePulses) {
  FakeTrigger trigger(FakeTriggerOptions{false, 0});
  std::atomic<int> calls{0};
  trigger.start(200, [&](const TriggerEvent&) {
    if (++calls == 3) trigger.stop();
  });
  while (calls.load() < 3) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(calls.load(), 3);
}

sim::SimulatorOptions smallSimulator() {
  sim::SimulatorOptions o = test_env::smallPreset("B", 180, 135, 222, 0.02);
  o.path.snapshots = 6;
  return o;
}

TEST(SimulatedArray, DeliversKRenderedFramesPerTriggerInArrivalOrderRenderedAheadOrNot) {
  const sim::Simulator simulator(smallSimulator());
  ASSERT_EQ(simulator.snapshotCount(), 6);
  SimulatedArrayOptions o;
  o.cameras = 5;
  o.first_frame_id = 65534;
  SimulatedArray array(&simulator, o);
  EXPECT_EQ(array.size(), 5);
  std::vector<RawFrame> frames;
  array.start([&](RawFrame&& f) { frames.push_back(std::move(f)); });
  constexpr int64_t kPeriod = 100000000, kStart = 3000000000;
  constexpr int kTriggers = 8;  // loops over the 6 snapshots
  for (uint64_t s = 0; s < kTriggers; ++s) {
    const int64_t t = kStart + static_cast<int64_t>(s) * kPeriod;
    // Rendered ahead (odd triggers), or ahead for a trigger that is not the next one (4: the
    // images of 7, which trigger 4 must not use): the frames must be the same as rendered late.
    if (s % 2 == 1) array.renderAhead(s);
    if (s == 4) array.renderAhead(7);
    array.onTrigger({s, t});
    EXPECT_EQ(frames.size(), 5 * s);  // this trigger's frames are still in flight
    EXPECT_EQ(array.framesInFlight(), 5u);
    array.drain(t + kPeriod / 2);
    ASSERT_EQ(frames.size(), 5 * (s + 1));
    EXPECT_EQ(array.framesInFlight(), 0u);
  }
  array.stop();
  const std::vector<uint32_t> expected_ids = {65534, 65535, 1, 2, 3, 4, 5, 6};
  for (uint64_t s = 0; s < kTriggers; ++s) {
    const GroundTruthSnapshot truth = simulator.render(static_cast<int>(s % 6));
    const int64_t t = kStart + static_cast<int64_t>(s) * kPeriod;
    for (int k = 0; k < 5; ++k) {
      const RawFrame& f = frames[5 * s + static_cast<size_t>(k)];
      EXPECT_EQ(f.camera, k);  // staggered arrival: camera order within a trigger
      EXPECT_EQ(f.frame_id, expected_ids[s]);
      EXPECT_EQ(f.status, BufferStatus::kSuccess);
      EXPECT_EQ(f.host_time_ns, t + o.latency_ns + 1000000 * k);
      ASSERT_EQ(f.image.type(), CV_8UC3);
      ASSERT_EQ(f.image.size(), cv::Size(180, 135));
      EXPECT_EQ(
          cv::norm(f.image, truth.snapshot.frames[static_cast<size_t>(k)].image, cv::NORM_INF), 0)
          << "trigger " << s << " camera " << k;
      // Camera clocks: an offset of up to 1000 s, drifting by at most 20 ppm.
      if (s > 0) {
        const int64_t step =
            f.camera_time_ns - frames[5 * (s - 1) + static_cast<size_t>(k)].camera_time_ns;
        EXPECT_NEAR(static_cast<double>(step), static_cast<double>(kPeriod), kPeriod * 21e-6);
      }
    }
  }
  // Different cameras, different clocks; one camera's images differ between snapshots.
  EXPECT_NE(frames[0].camera_time_ns, frames[1].camera_time_ns);
  EXPECT_GT(cv::norm(frames[0].image, frames[5].image, cv::NORM_L1), 0);
}

TEST(SimulatedArray, FaultsAreSeededAndDeterministic) {
  SimulatedArrayOptions o;
  o.cameras = 3;
  o.render = false;
  o.tag_frames = true;
  o.faults.resize(3);
  o.faults[1].drop = 0.2;
  o.faults[1].late = 0.2;
  o.faults[1].late_ns = 250000000;
  o.faults[2].bad_status = 0.2;
  o.faults[2].skew = 0.2;
  o.faults[2].skew_ns = 4000000;
  o.faults[0].die_at_seq = 50;
  auto collect = [](const SimulatedArrayOptions& options, std::vector<InjectedFault>* injected) {
    SimulatedArray array(nullptr, options);
    std::vector<RawFrame> frames;
    array.start([&](RawFrame&& f) { frames.push_back(std::move(f)); });
    for (uint64_t s = 0; s < 100; ++s) array.onTrigger({s, static_cast<int64_t>(s) * 100000000});
    array.drain(int64_t{1} << 40);
    *injected = array.injectedFaults();
    return frames;
  };
  std::vector<InjectedFault> a_faults, b_faults, c_faults;
  const std::vector<RawFrame> a = collect(o, &a_faults), b = collect(o, &b_faults);
  o.seed = 2;
  const std::vector<RawFrame> c = collect(o, &c_faults);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].frame_id, b[i].frame_id);
    EXPECT_EQ(a[i].camera_time_ns, b[i].camera_time_ns);
    EXPECT_EQ(a[i].host_time_ns, b[i].host_time_ns);
    EXPECT_EQ(a[i].status, b[i].status);
    if (i > 0) {
      EXPECT_GE(a[i].host_time_ns, a[i - 1].host_time_ns);  // arrival order
    }
  }
  ASSERT_EQ(a_faults.size(), b_faults.size());
  EXPECT_FALSE(c_faults.empty());
  bool differs = a_faults.size() != c_faults.size();
  for (size_t i = 0; !differs && i < a_faults.size(); ++i)
    differs = a_faults[i].seq != c_faults[i].seq || a_faults[i].kind != c_faults[i].kind;
  EXPECT_TRUE(differs);  // another seed draws other faults

  // What was injected is what the frames show.
  uint64_t dead = 0, dropped = 0, late = 0, bad = 0, skewed = 0;
  for (const InjectedFault& f : a_faults) {
    dead += f.kind == InjectedFault::Kind::kDead;
    dropped += f.kind == InjectedFault::Kind::kDrop;
    late += f.kind == InjectedFault::Kind::kLate;
    bad += f.kind == InjectedFault::Kind::kBadStatus;
    skewed += f.kind == InjectedFault::Kind::kSkew;
  }
  EXPECT_EQ(dead, 50u);
  EXPECT_GT(dropped, 5u);
  EXPECT_GT(late, 5u);
  EXPECT_GT(bad, 5u);
  EXPECT_GT(skewed, 5u);
  EXPECT_EQ(a.size(), 300 - dead - dropped);
  uint64_t bad_frames = 0, late_frames = 0;
  for (const RawFrame& f : a) {
    bad_frames += f.status != BufferStatus::kSuccess;
    const uint64_t seq = *SimulatedArray::frameTag(f.image);
    late_frames += f.host_time_ns - static_cast<int64_t>(seq) * 100000000 > 200000000;
  }
  EXPECT_EQ(bad_frames, bad);
  EXPECT_EQ(late_frames, late);
  // Camera 1's ids count on through its drops (a used-up id is a gap).
  std::vector<uint32_t> ids;
  for (const RawFrame& f : a)
    if (f.camera == 1) ids.push_back(f.frame_id);
  EXPECT_EQ(ids.size(), 100 - dropped);
}

TEST(SimulatedArray, RestartJumpsTheIdsAndStopEndsDelivery) {
  SimulatedArrayOptions o;
  o.cameras = 1;
  o.render = false;
  o.first_frame_id = 10;
  o.faults.resize(1);
  o.faults[0].restart_at_seq = 3;
  o.faults[0].restart_id_offset = 100;
  SimulatedArray array(nullptr, o);
  std::vector<RawFrame> frames;
  array.onTrigger({0, 0});  // not started: ignored
  array.start([&](RawFrame&& f) { frames.push_back(std::move(f)); });
  for (uint64_t s = 0; s < 6; ++s) array.onTrigger({s, static_cast<int64_t>(s + 1) * 100000000});
  array.drain(int64_t{1} << 40);
  ASSERT_EQ(frames.size(), 5u);
  EXPECT_EQ(frames[0].frame_id, 10u);
  EXPECT_EQ(frames[2].frame_id, 12u);
  EXPECT_EQ(frames[3].frame_id, 113u);  // the restart skipped trigger 3 and jumped by 100
  EXPECT_TRUE(frames[0].image.empty());
  array.stop();
  array.onTrigger({6, 700000000});
  array.drain(int64_t{1} << 40);
  EXPECT_EQ(frames.size(), 5u);
}

TEST(SimulatedArray, RenderNeedsAMatchingSimulator) {
  SimulatedArrayOptions o;
  EXPECT_THROW(SimulatedArray(nullptr, o), std::invalid_argument);
  const sim::Simulator simulator(smallSimulator());
  o.cameras = 3;
  EXPECT_THROW(SimulatedArray(&simulator, o), std::invalid_argument);
}

}  // namespace
}  // namespace lfslam
