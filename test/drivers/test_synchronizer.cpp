// SPDX-License-Identifier: GPL-3.0-or-later
// Every snapshot must hold the frames of exactly one trigger, whatever the cameras do: any first
// id, id wrap, drops, late frames, bad buffers, skewed clocks, dead and restarting cameras.
#include "drivers/synchronizer.h"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "drivers/fake/fake_trigger.h"
#include "drivers/fake/simulated_array.h"

namespace lfslam {
namespace {

constexpr int64_t kPeriod = 100000000;  // 10 Hz
constexpr int kCameras = 5;
using Kind = InjectedFault::Kind;

SynchronizerOptions syncOptions() {
  SynchronizerOptions o;
  o.cameras = kCameras;
  o.period_ns = kPeriod;
  return o;
}

SimulatedArrayOptions arrayOptions(uint64_t seed = 1) {
  SimulatedArrayOptions o;
  o.cameras = kCameras;
  o.render = false;
  o.tag_frames = true;
  o.seed = seed;
  return o;
}

struct RunResult {
  std::vector<Snapshot> snapshots;
  SynchronizerStats stats;
  std::vector<InjectedFault> injected;
  int triggers = 0;
};

// Trigger -> array -> synchronizer on a virtual clock; the clock is advanced in quarter periods
// between pulses so that frames arrive in between, as on the real system.
RunResult run(const SimulatedArrayOptions& array_options, int triggers,
              const SynchronizerOptions& sync_options = syncOptions()) {
  RunResult result;
  result.triggers = triggers;
  FakeTrigger trigger(FakeTriggerOptions{true, 5000000000});
  SimulatedArray array(nullptr, array_options);
  Synchronizer sync(sync_options, [&](Snapshot&& s) { result.snapshots.push_back(std::move(s)); });
  array.start([&](RawFrame&& f) { sync.onFrame(std::move(f)); });
  trigger.start(1e9 / static_cast<double>(sync_options.period_ns), [&](const TriggerEvent& e) {
    sync.onTrigger(e);
    array.onTrigger(e);
    sync.advanceTo(e.time_ns);
  });
  auto advance = [&](int64_t t) {
    array.drain(t);
    sync.advanceTo(t);
  };
  const int64_t quarter = sync_options.period_ns / 4;
  for (int i = 0; i < triggers; ++i) {
    const TriggerEvent e = trigger.step();
    for (int q = 1; q < 4; ++q) advance(e.time_ns + q * quarter);
  }
  for (int q = 4; q < 16; ++q) advance(trigger.now() + q * quarter);
  sync.flush();
  result.stats = sync.stats();
  result.injected = array.injectedFaults();
  return result;
}

// In order, exactly once, one frame per camera, and every frame with pixels is of its trigger.
void expectWellFormed(const RunResult& r) {
  ASSERT_EQ(r.snapshots.size(), static_cast<size_t>(r.triggers));
  EXPECT_EQ(r.stats.snapshots, static_cast<uint64_t>(r.triggers));
  EXPECT_EQ(r.stats.triggers, static_cast<uint64_t>(r.triggers));
  size_t misassembled = 0;
  std::array<uint64_t, kFrameProblemCount> problems{};
  uint64_t complete = 0;
  std::vector<std::optional<uint64_t>> last_id(kCameras);
  for (size_t i = 0; i < r.snapshots.size(); ++i) {
    const Snapshot& s = r.snapshots[i];
    ASSERT_EQ(s.seq, i) << "out of order or repeated";
    ASSERT_EQ(s.frames.size(), static_cast<size_t>(kCameras));
    for (int k = 0; k < kCameras; ++k) {
      const Frame& f = s.frames[static_cast<size_t>(k)];
      EXPECT_EQ(f.camera, k);
      ++problems[static_cast<size_t>(f.problem)];
      if (f.image.empty()) continue;
      const std::optional<uint64_t> truth = SimulatedArray::frameTag(f.image);
      ASSERT_TRUE(truth.has_value());
      if (*truth != s.seq) {
        ++misassembled;
        ADD_FAILURE() << "camera " << k << " frame of trigger " << *truth << " in snapshot "
                      << s.seq;
      }
      if (last_id[static_cast<size_t>(k)]) {
        EXPECT_GT(f.frame_id, *last_id[static_cast<size_t>(k)]);
      }
      last_id[static_cast<size_t>(k)] = f.frame_id;
    }
    if (s.complete()) ++complete;
  }
  EXPECT_EQ(misassembled, 0u);
  EXPECT_EQ(r.stats.problems, problems);
  EXPECT_EQ(r.stats.complete, complete);
}

// The problem each camera's frame of each trigger must have, from the injected faults.
std::map<std::pair<uint64_t, int>, std::set<FrameProblem>> expectedProblems(
    const RunResult& r, const SimulatedArrayOptions& o) {
  std::map<std::pair<uint64_t, int>, std::set<Kind>> faults;
  for (const InjectedFault& f : r.injected) faults[{f.seq, f.camera}].insert(f.kind);
  std::map<std::pair<uint64_t, int>, std::set<FrameProblem>> expected;
  for (uint64_t seq = 0; seq < static_cast<uint64_t>(r.triggers); ++seq) {
    for (int k = 0; k < kCameras; ++k) {
      std::set<FrameProblem>& allowed = expected[{seq, k}];
      const std::set<Kind>& kinds = faults[{seq, k}];
      const auto has = [&](Kind kind) { return kinds.count(kind) > 0; };
      const CameraFaults cf = static_cast<size_t>(k) < o.faults.size()
                                  ? o.faults[static_cast<size_t>(k)]
                                  : CameraFaults{};
      const bool too_late = has(Kind::kLate) && cf.late_ns >= 2 * kPeriod - o.latency_ns;
      if (has(Kind::kDead)) {
        allowed = {FrameProblem::kMissing};
      } else if (has(Kind::kDrop) || has(Kind::kRestart)) {
        // An id gap once the camera's next frame is in by the deadline, else just missing.
        allowed = {FrameProblem::kIdGap};
        if (has(Kind::kRestart) || !faults[{seq + 1, k}].empty())
          allowed.insert(FrameProblem::kMissing);
      } else if (too_late) {
        allowed = {FrameProblem::kMissing, FrameProblem::kIdGap};
      } else if (has(Kind::kBadStatus)) {
        allowed = {FrameProblem::kBadStatus};
      } else if (has(Kind::kSkew)) {
        allowed = {FrameProblem::kTimestamp};
      } else if (has(Kind::kLate)) {
        allowed = {FrameProblem::kLate};
      } else {
        allowed = {FrameProblem::kOk};
      }
      // Arming takes two good frames: a fault in one of the first two leaves the first missing.
      if (seq < 2 && (!faults[{0, k}].empty() || !faults[{1, k}].empty()))
        allowed.insert(FrameProblem::kMissing);
      // A new offset after a restart takes three frames: the first is past its deadline by then.
      if (seq > 0 && faults[{seq - 1, k}].count(Kind::kRestart))
        allowed.insert(FrameProblem::kMissing);
    }
  }
  return expected;
}

void expectProblemsAsInjected(const RunResult& r, const SimulatedArrayOptions& o) {
  const auto expected = expectedProblems(r, o);
  int mismatches = 0;
  for (const Snapshot& s : r.snapshots)
    for (const Frame& f : s.frames) {
      const std::set<FrameProblem>& allowed = expected.at({s.seq, f.camera});
      if (allowed.count(f.problem) == 0 && ++mismatches <= 10)
        ADD_FAILURE() << "seq " << s.seq << " camera " << f.camera << ": " << toString(f.problem)
                      << ", expected " << toString(*allowed.begin());
    }
  EXPECT_EQ(mismatches, 0);
}

uint64_t countInjected(const RunResult& r, Kind kind, int camera = -1) {
  uint64_t n = 0;
  for (const InjectedFault& f : r.injected)
    n += f.kind == kind && (camera < 0 || f.camera == camera);
  return n;
}

uint64_t countProblem(const RunResult& r, FrameProblem problem, int camera) {
  uint64_t n = 0;
  for (const Snapshot& s : r.snapshots)
    n += s.frames[static_cast<size_t>(camera)].problem == problem;
  return n;
}

TEST(Synchronizer, NoFaultsGivesCompleteSnapshotsAcrossTheIdWrap) {
  const SimulatedArrayOptions o = arrayOptions();  // first id 65400: wraps after 135 frames
  const RunResult r = run(o, 5000);
  expectWellFormed(r);
  EXPECT_EQ(r.stats.complete, 5000u);
  EXPECT_EQ(r.stats.rearms, 0u);
  EXPECT_EQ(r.stats.frames_unmatched, 0u);
  EXPECT_EQ(r.stats.frames_after_deadline, 0u);
  for (const Snapshot& s : r.snapshots)
    for (const Frame& f : s.frames) ASSERT_EQ(f.frame_id, 65400 + s.seq);  // unwrapped, monotonic
}

TEST(Synchronizer, AnyFirstIdWorks) {
  for (uint32_t first : {0u, 1u, 12345u, 65534u, 65535u}) {
    SCOPED_TRACE(first);
    SimulatedArrayOptions o = arrayOptions();
    o.first_frame_id = first;
    const RunResult r = run(o, 300);
    expectWellFormed(r);
    EXPECT_EQ(r.stats.complete, 300u);
    // Consecutive unwrapped ids, whatever the start and however often the raw id wraps.
    for (size_t i = 1; i < r.snapshots.size(); ++i)
      ASSERT_EQ(r.snapshots[i].frames[2].frame_id, r.snapshots[i - 1].frames[2].frame_id + 1);
  }
}

TEST(Synchronizer, IdsThatWrapToZeroWork) {
  SimulatedArrayOptions o = arrayOptions();
  o.id_modulus = 256;
  o.id_skips_zero = false;
  o.first_frame_id = 200;
  SynchronizerOptions so = syncOptions();
  so.id_modulus = 256;
  so.id_skips_zero = false;
  const RunResult r = run(o, 1000, so);
  expectWellFormed(r);
  EXPECT_EQ(r.stats.complete, 1000u);
  EXPECT_EQ(r.snapshots.back().frames[0].frame_id, 200u + 999u);
}

TEST(Synchronizer, WrongIdWrapIsCaughtByTheTimeStampsNotMisassembled) {
  // The cameras skip zero, the synchronizer is told they do not: every wrap shifts the ids by one.
  SimulatedArrayOptions o = arrayOptions();
  o.id_modulus = 256;
  o.first_frame_id = 250;
  SynchronizerOptions so = syncOptions();
  so.id_modulus = 256;
  so.id_skips_zero = false;
  const RunResult r = run(o, 1000, so);
  expectWellFormed(r);
  EXPECT_GE(r.stats.rearms, 3u);  // one per wrap
}

struct FaultCase {
  const char* name;
  CameraFaults faults;
  Kind kind;
  FrameProblem problem;
};

void PrintTo(const FaultCase& c, std::ostream* os) { *os << c.name; }

class SingleFault : public ::testing::TestWithParam<FaultCase> {};

TEST_P(SingleFault, ShowsUpAsItsProblemForTheAffectedCameraOnly) {
  const FaultCase& c = GetParam();
  constexpr int kFaulty = 3;
  SimulatedArrayOptions o = arrayOptions(7);
  o.faults.resize(kCameras);
  o.faults[kFaulty] = c.faults;
  const RunResult r = run(o, 3000);
  expectWellFormed(r);
  expectProblemsAsInjected(r, o);
  const uint64_t injected = countInjected(r, c.kind, kFaulty);
  ASSERT_GT(injected, 0u);
  EXPECT_EQ(countInjected(r, c.kind), injected);
  // Every other camera is perfect.
  for (int k = 0; k < kCameras; ++k)
    if (k != kFaulty) {
      EXPECT_EQ(countProblem(r, FrameProblem::kOk, k), 3000u) << k;
    }
  // The counts match what was injected, up to arming (two frames) in the first snapshots; a drop
  // right before another fault is kMissing rather than kIdGap (no later id by the deadline).
  const uint64_t not_ok = 3000 - countProblem(r, FrameProblem::kOk, kFaulty);
  EXPECT_LE(not_ok, injected);
  EXPECT_GE(not_ok + 2, injected);
  const uint64_t seen = countProblem(r, c.problem, kFaulty);
  EXPECT_GE(seen * 10, injected * 8);
  EXPECT_EQ(r.stats.problems[static_cast<size_t>(c.problem)], seen);
  EXPECT_EQ(r.stats.rearms, 0u);
}

CameraFaults fault(double CameraFaults::*probability, double p) {
  CameraFaults f;
  f.*probability = p;
  f.late_ns = kPeriod * 13 / 10;  // overtaken by the next frame, but before the deadline
  f.skew_ns = 5000000;            // 5 ms: beyond the 2 ms tolerance, far from another trigger
  return f;
}

INSTANTIATE_TEST_SUITE_P(
    Faults, SingleFault,
    ::testing::Values(
        FaultCase{"drop", fault(&CameraFaults::drop, 0.05), Kind::kDrop, FrameProblem::kIdGap},
        FaultCase{"late", fault(&CameraFaults::late, 0.05), Kind::kLate, FrameProblem::kLate},
        FaultCase{"bad_status", fault(&CameraFaults::bad_status, 0.05), Kind::kBadStatus,
                  FrameProblem::kBadStatus},
        FaultCase{"skew", fault(&CameraFaults::skew, 0.05), Kind::kSkew, FrameProblem::kTimestamp}),
    [](const ::testing::TestParamInfo<FaultCase>& info) { return std::string(info.param.name); });

TEST(Synchronizer, DeadCameraIsMissingFromThenOn) {
  SimulatedArrayOptions o = arrayOptions();
  o.faults.resize(kCameras);
  o.faults[1].die_at_seq = 400;
  const RunResult r = run(o, 1000);
  expectWellFormed(r);
  expectProblemsAsInjected(r, o);
  EXPECT_EQ(countProblem(r, FrameProblem::kMissing, 1), 600u);
  EXPECT_EQ(r.stats.problems[static_cast<size_t>(FrameProblem::kMissing)], 600u);
  EXPECT_EQ(r.stats.complete, 400u);
}

TEST(Synchronizer, RestartWithAnIdJumpIsRearmedFromTheTimeStamps) {
  // 0: ids go on as if nothing happened (off by one trigger); 1: looks like a drop; 1000: a jump;
  // 65000: backwards by 535 after the wrap.
  for (uint32_t jump : {0u, 1u, 1000u, 65000u}) {
    SCOPED_TRACE(jump);
    SimulatedArrayOptions o = arrayOptions();
    o.faults.resize(kCameras);
    o.faults[4].restart_at_seq = 500;
    o.faults[4].restart_id_offset = jump;
    const RunResult r = run(o, 1000);
    expectWellFormed(r);
    expectProblemsAsInjected(r, o);
    // The restart's trigger lacks camera 4, and unless the ids look like a plain drop, so does the
    // next one: a changed offset is confirmed by three frames.
    EXPECT_EQ(r.stats.complete, jump == 1 ? 999u : 998u);
    EXPECT_EQ(r.stats.rearms, jump == 1 ? 0u : 1u);
    EXPECT_EQ(r.snapshots[502].frames[4].problem, FrameProblem::kOk);
  }
}

TEST(Synchronizer, FramesAfterTheDeadlineAreCountedAndNeverEnterANewerSnapshot) {
  SimulatedArrayOptions o = arrayOptions(3);
  o.faults.resize(kCameras);
  o.faults[0].late = 0.1;
  o.faults[0].late_ns = kPeriod * 5 / 2;  // arrives when trigger seq+2 is open
  const RunResult r = run(o, 2000);
  expectWellFormed(r);
  expectProblemsAsInjected(r, o);
  const uint64_t late = countInjected(r, Kind::kLate);
  ASSERT_GT(late, 50u);
  EXPECT_EQ(r.stats.frames_after_deadline + 2 >= late, true);
  EXPECT_LE(r.stats.frames_after_deadline, late);
  EXPECT_EQ(r.stats.rearms, 0u);
}

TEST(Synchronizer, MixedFaultsNeverMisassemble) {
  for (uint64_t seed : {11u, 12u, 13u}) {
    SCOPED_TRACE(seed);
    SimulatedArrayOptions o = arrayOptions(seed);
    o.first_frame_id = static_cast<uint32_t>(seed * 7919 % 65536);
    o.faults.resize(kCameras);
    for (int k = 0; k < kCameras; ++k) {
      CameraFaults& f = o.faults[static_cast<size_t>(k)];
      f.drop = 0.03;
      f.late = 0.03;
      f.late_ns = kPeriod * (k + 2) / 3;  // 0.67 to 2 periods
      f.bad_status = 0.03;
      f.skew = 0.03;
      f.skew_ns = k % 2 ? 5000000 : -kPeriod;  // off by a few ms, or by exactly one trigger
    }
    o.faults[2].restart_at_seq = 1200;
    o.faults[2].restart_id_offset = 4242;
    o.faults[3].restart_at_seq = 2500;
    o.faults[4].die_at_seq = 3500;
    const RunResult r = run(o, 4000);
    expectWellFormed(r);
    EXPECT_GE(r.stats.rearms, 2u);
    EXPECT_GT(r.stats.complete, 1000u);
  }
}

// The contract's edge: a transfer (8 ms, +1 ms per camera) just inside the period (13 ms, 77 Hz)
// and the late window. Beyond the period a camera's first frames would be taken for the next
// trigger's (the daemon refuses such a config for the simulated array, test_daemon.py).
TEST(Synchronizer, TransferJustInsideThePeriodIsPlacedByItsTrigger) {
  SynchronizerOptions so = syncOptions();
  so.period_ns = 13000000;
  so.late_after_periods = 0.95;
  const SimulatedArrayOptions o = arrayOptions();
  ASSERT_LT(o.slowestArrivalNs(), so.period_ns * 95 / 100);
  const RunResult r = run(o, 400, so);
  expectWellFormed(r);
  EXPECT_EQ(r.stats.complete, 400u);
  EXPECT_EQ(r.stats.rearms, 0u);
}

TEST(Synchronizer, HarshFaultsOverManySeedsNeverMisassemble) {
  const int seeds =
      std::getenv("LFSLAM_STRESS_SEEDS") ? std::atoi(std::getenv("LFSLAM_STRESS_SEEDS")) : 20;
  uint64_t rearms = 0;
  for (int seed = 100; seed < 100 + seeds; ++seed) {
    SCOPED_TRACE(seed);
    SimulatedArrayOptions o = arrayOptions(static_cast<uint64_t>(seed));
    o.first_frame_id = static_cast<uint32_t>(seed * 104729 % 65536);
    o.faults.resize(kCameras);
    for (int k = 0; k < kCameras; ++k) {
      CameraFaults& f = o.faults[static_cast<size_t>(k)];
      f.drop = 0.08;
      f.late = 0.08;
      // Late, but not so late that arrival alone points at the next trigger: a camera whose first
      // two frames both are that late is ambiguous before its clock is known (see synchronizer.h).
      f.late_ns = kPeriod * (30 + 12 * k) / 100;
      f.bad_status = 0.08;
      f.skew = 0.08;
      f.skew_ns = (k % 2 ? 1 : -1) * kPeriod * (k + 1) / 2;  // whole and half periods
      f.restart_at_seq = 300 + 150 * k;
      f.restart_id_offset = static_cast<uint32_t>(seed * k);
    }
    const RunResult r = run(o, 1500);
    expectWellFormed(r);
    rearms += r.stats.rearms;
    if (HasFailure()) break;
  }
  EXPECT_GT(rearms, 0u);
}

// ---- Hand-made frames -----------------------------------------------------------------------

RawFrame rawFrame(int camera, uint32_t id, int64_t camera_time, int64_t host_time, uint64_t seq) {
  RawFrame f;
  f.camera = camera;
  f.frame_id = id;
  f.camera_time_ns = camera_time;
  f.host_time_ns = host_time;
  f.image = cv::Mat(1, 8, CV_8UC1);
  std::memcpy(f.image.data, &seq, sizeof seq);
  return f;
}

// One camera fed by hand, the snapshots it emits collected in `out`.
struct OneCamera {
  std::vector<Snapshot> out;
  Synchronizer sync;
  OneCamera()
      : sync(
            [] {
              SynchronizerOptions o = syncOptions();
              o.cameras = 1;
              return o;
            }(),
            [this](Snapshot&& s) { out.push_back(std::move(s)); }) {}
};

TEST(Synchronizer, CompleteSnapshotWaitsForTheOlderOne) {
  SynchronizerOptions so = syncOptions();
  so.cameras = 2;
  std::vector<Snapshot> out;
  Synchronizer sync(so, [&](Snapshot&& s) { out.push_back(std::move(s)); });
  const int64_t t0 = 1000000000, clock = 777;
  auto T = [&](uint64_t s) { return t0 + static_cast<int64_t>(s) * kPeriod; };
  for (uint64_t s = 0; s < 2; ++s) {  // arm both cameras
    sync.onTrigger({s, T(s)});
    for (int k = 0; k < 2; ++k) sync.onFrame(rawFrame(k, 10 + s, T(s) + clock, T(s) + 5000000, s));
  }
  ASSERT_EQ(out.size(), 2u);
  sync.onTrigger({2, T(2)});
  sync.onTrigger({3, T(3)});
  sync.onFrame(rawFrame(0, 12, T(2) + clock, T(3) + 1000000, 2));  // camera 0 of trigger 2 (late)
  sync.onFrame(rawFrame(0, 13, T(3) + clock, T(3) + 5000000, 3));
  sync.onFrame(rawFrame(1, 13, T(3) + clock, T(3) + 5000000, 3));  // 3 complete, 2 lacks camera 1
  EXPECT_EQ(out.size(), 2u);
  sync.advanceTo(T(2) + 2 * kPeriod);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[2].seq, 2u);
  EXPECT_EQ(out[2].frames[0].problem, FrameProblem::kLate);
  EXPECT_EQ(out[2].frames[1].problem, FrameProblem::kIdGap);  // camera 1's id 12 was skipped
  EXPECT_EQ(out[3].seq, 3u);
  EXPECT_TRUE(out[3].complete());
  // A frame of trigger 2 now: after its deadline, and not in snapshot 4 either.
  sync.onTrigger({4, T(4)});
  sync.onFrame(rawFrame(1, 12, T(2) + clock, T(4) + 1000000, 2));
  sync.flush();
  ASSERT_EQ(out.size(), 5u);
  EXPECT_EQ(out[4].frames[1].problem, FrameProblem::kMissing);
  EXPECT_TRUE(out[4].frames[1].image.empty());
  EXPECT_EQ(sync.stats().frames_after_deadline, 1u);
}

TEST(Synchronizer, StaleFramesFromAnEarlierAcquisitionAreNotMatched) {
  OneCamera one;
  auto& [out, sync] = one;
  const int64_t t0 = 1000000000;
  sync.onFrame(rawFrame(0, 500, 42, t0 - 3 * kPeriod, 999));  // before any trigger
  for (uint64_t s = 0; s < 5; ++s) {
    const int64_t t = t0 + static_cast<int64_t>(s) * kPeriod;
    sync.onTrigger({s, t});
    sync.onFrame(rawFrame(0, 501 + s, t + 12345, t + 9000000, s));
  }
  sync.flush();
  ASSERT_EQ(out.size(), 5u);
  for (const Snapshot& s : out) {
    ASSERT_FALSE(s.frames[0].image.empty()) << s.seq;
    EXPECT_EQ(*SimulatedArray::frameTag(s.frames[0].image), s.seq);
  }
  EXPECT_EQ(sync.stats().frames_unmatched + sync.stats().frames_after_deadline, 1u);
}

TEST(Synchronizer, ExplicitRearmRelearnsAndTheCallbackMayCallBack) {
  SynchronizerOptions so = syncOptions();
  so.cameras = 1;
  std::vector<Snapshot> out;
  std::unique_ptr<Synchronizer> sync;
  sync = std::make_unique<Synchronizer>(so, [&](Snapshot&& s) {
    (void)sync->stats();  // re-entrant: must not deadlock
    sync->advanceTo(0);
    out.push_back(std::move(s));
  });
  const int64_t t0 = 1000000000;
  for (uint64_t s = 0; s < 10; ++s) {
    const int64_t t = t0 + static_cast<int64_t>(s) * kPeriod;
    if (s == 5) sync->rearm(0);
    sync->onTrigger({s, t});
    const uint32_t id = static_cast<uint32_t>(s < 5 ? 100 + s : 9000 + s);  // new ids after rearm
    sync->onFrame(rawFrame(0, id, t + 1, t + 9000000, s));
  }
  sync->flush();
  ASSERT_EQ(out.size(), 10u);
  EXPECT_EQ(sync->stats().rearms, 1u);
  for (const Snapshot& s : out)
    if (!s.frames[0].image.empty()) {
      EXPECT_EQ(*SimulatedArray::frameTag(s.frames[0].image), s.seq);
    }
  // Re-learning waits for a second frame; the first is still placed, its snapshot being open.
  EXPECT_EQ(out[5].frames[0].problem, FrameProblem::kOk);
  EXPECT_EQ(out[9].frames[0].problem, FrameProblem::kOk);
}

// A camera whose first two frames both arrive a whole period late looks like one whose ids and
// clock are both a trigger ahead (synchronizer.h). Its first on-time frame would then arrive
// before the trigger it maps to: that must re-arm it, not put each frame in the next snapshot.
TEST(Synchronizer, AFrameBeforeItsTriggerReArmsTheCamera) {
  OneCamera one;
  auto& [out, sync] = one;
  const int64_t t0 = 1000000000, clock = 4242, latency = 8000000;
  auto T = [&](uint64_t s) { return t0 + static_cast<int64_t>(s) * kPeriod; };
  auto frame = [&](uint64_t s, int64_t delay) {
    return rawFrame(0, static_cast<uint32_t>(300 + s), T(s) + clock, T(s) + delay, s);
  };
  sync.onTrigger({0, T(0)});
  sync.onTrigger({1, T(1)});
  sync.onFrame(frame(0, kPeriod + latency));  // late by a whole period
  sync.onTrigger({2, T(2)});
  sync.onFrame(frame(1, kPeriod + latency));  // so is the second
  for (uint64_t s = 2; s < 12; ++s) {
    if (s > 2) sync.onTrigger({s, T(s)});
    sync.onFrame(frame(s, latency));  // on time from here on
    sync.advanceTo(T(s) + latency + 1);
  }
  sync.flush();
  ASSERT_EQ(out.size(), 12u);
  // Snapshots 0 to 2 are ambiguous (the late frames fit the next trigger); once the first on-time
  // frame has been seen to come before its trigger, each frame is in its own snapshot.
  for (uint64_t s = 3; s < 12; ++s) {
    SCOPED_TRACE(s);
    ASSERT_FALSE(out[s].frames[0].image.empty());
    EXPECT_EQ(*SimulatedArray::frameTag(out[s].frames[0].image), s);
  }
  EXPECT_GE(sync.stats().rearms, 1u);
}

// A stamp within the tolerance (2 ms) is on time; beyond it the frame is placed but flagged as a
// time stamp problem; more than a quarter period off it could as well be a neighbour's: dropped.
TEST(Synchronizer, StampErrorsAreFlaggedAndBeyondAQuarterPeriodNotAttributed) {
  struct Case {
    double off_periods;
    std::optional<FrameProblem> problem;  // none: not placed
  };
  for (const Case c : {Case{0.01, FrameProblem::kOk}, Case{0.03, FrameProblem::kTimestamp},
                       Case{0.2, FrameProblem::kTimestamp}, Case{0.3, std::nullopt}}) {
    SCOPED_TRACE(c.off_periods);
    OneCamera one;
    auto& [out, sync] = one;
    const int64_t t0 = 1000000000, clock = 4242, latency = 8000000;
    const int64_t off = std::llround(c.off_periods * kPeriod);
    for (uint64_t s = 0; s < 4; ++s) {
      const int64_t t = t0 + static_cast<int64_t>(s) * kPeriod;
      sync.onTrigger({s, t});
      const int64_t stamp = t + clock + (s == 2 ? off : 0);
      sync.onFrame(rawFrame(0, static_cast<uint32_t>(70 + s), stamp, t + latency, s));
    }
    sync.flush();
    ASSERT_EQ(out.size(), 4u);
    const Frame& skewed = out[2].frames[0];
    if (c.problem) {
      EXPECT_EQ(skewed.problem, *c.problem);
      EXPECT_FALSE(skewed.image.empty());
      EXPECT_EQ(sync.stats().frames_unmatched, 0u);
    } else {
      EXPECT_TRUE(skewed.image.empty());
      EXPECT_EQ(sync.stats().frames_unmatched, 1u);
    }
    EXPECT_EQ(out[3].frames[0].problem, FrameProblem::kOk);
    EXPECT_EQ(sync.stats().rearms, 0u);
  }
}

// A trigger event delivered twice (a re-sent event, a bouncing line) is one trigger.
TEST(Synchronizer, ARepeatedTriggerIsIgnored) {
  OneCamera one;
  auto& [out, sync] = one;
  const int64_t t0 = 1000000000, latency = 8000000;
  for (uint64_t s = 0; s < 5; ++s) {
    const int64_t t = t0 + static_cast<int64_t>(s) * kPeriod;
    sync.onTrigger({s, t});
    if (s == 2) sync.onTrigger({s, t + 1000});
    sync.onFrame(rawFrame(0, static_cast<uint32_t>(40 + s), t + 99, t + latency, s));
  }
  sync.flush();
  ASSERT_EQ(out.size(), 5u);
  EXPECT_EQ(sync.stats().triggers, 5u);
  EXPECT_EQ(sync.stats().triggers_ignored, 1u);
  for (const Snapshot& s : out) EXPECT_EQ(s.frames[0].problem, FrameProblem::kOk) << s.seq;
}

// Without a deadline tick in between (a busy deadline thread), a frame that arrives after its
// snapshot's deadline is still not placed: the snapshot's promise is about time, not about ticks.
TEST(Synchronizer, AFrameAfterTheDeadlineIsNotPlacedEvenBeforeTheTick) {
  OneCamera one;
  auto& [out, sync] = one;
  const int64_t t0 = 1000000000, latency = 8000000;
  auto T = [&](uint64_t s) { return t0 + static_cast<int64_t>(s) * kPeriod; };
  for (uint64_t s = 0; s < 2; ++s) {  // arm
    sync.onTrigger({s, T(s)});
    sync.onFrame(rawFrame(0, static_cast<uint32_t>(40 + s), T(s) + 99, T(s) + latency, s));
  }
  sync.onTrigger({2, T(2)});
  sync.onFrame(rawFrame(0, 42, T(2) + 99, T(2) + 2 * kPeriod + latency, 2));  // past T(2) + 2 p
  sync.flush();
  ASSERT_EQ(out.size(), 3u);
  EXPECT_TRUE(out[2].frames[0].image.empty());
  EXPECT_EQ(sync.stats().frames_after_deadline, 1u);
}

// Frames from one thread per camera, triggers from a real-clock trigger thread, deadlines from a
// third: the structure must hold whatever the interleaving (run under ThreadSanitizer too).
TEST(Synchronizer, ThreadedFeedKeepsOrderAndAssembly) {
  constexpr int kTriggers = 400;
  SynchronizerOptions so = syncOptions();
  so.period_ns = 2000000;  // 500 Hz of virtual time; wall time does not matter
  std::mutex out_mutex;
  std::vector<Snapshot> out;
  Synchronizer sync(so, [&](Snapshot&& s) {
    (void)sync.stats();
    std::lock_guard lock(out_mutex);
    out.push_back(std::move(s));
  });
  const int64_t t0 = 1000000000;
  std::atomic<int> triggered{0};
  std::thread trigger_thread([&] {
    for (uint64_t s = 0; s < kTriggers; ++s) {
      sync.onTrigger({s, t0 + static_cast<int64_t>(s) * so.period_ns});
      triggered.store(static_cast<int>(s) + 1, std::memory_order_release);
      std::this_thread::yield();
    }
  });
  std::vector<std::thread> cameras;
  for (int k = 0; k < kCameras; ++k)
    cameras.emplace_back([&, k] {
      for (uint64_t s = 0; s < kTriggers; ++s) {
        while (triggered.load(std::memory_order_acquire) <= static_cast<int>(s))
          std::this_thread::yield();
        const int64_t t = t0 + static_cast<int64_t>(s) * so.period_ns;
        sync.onFrame(rawFrame(k, static_cast<uint32_t>((30000 + 9000 * k + s) % 65535 + 1),
                              t + 1000 * k, t + 100000, s));
      }
    });
  std::thread deadline_thread([&] {
    while (triggered.load(std::memory_order_acquire) < kTriggers) {
      sync.advanceTo(t0 + (triggered.load() - 3) * so.period_ns);
      std::this_thread::yield();
    }
  });
  trigger_thread.join();
  for (std::thread& t : cameras) t.join();
  deadline_thread.join();
  sync.flush();
  std::lock_guard lock(out_mutex);
  ASSERT_EQ(out.size(), static_cast<size_t>(kTriggers));
  for (size_t i = 0; i < out.size(); ++i) {
    ASSERT_EQ(out[i].seq, i);
    for (const Frame& f : out[i].frames)
      if (!f.image.empty()) {
        ASSERT_EQ(*SimulatedArray::frameTag(f.image), i);
      }
  }
}

}  // namespace
}  // namespace lfslam
