// SPDX-License-Identifier: GPL-3.0-or-later
// Frames + trigger events -> snapshots: every snapshot holds the frames of exactly one trigger,
// and says which cameras are missing, late, bad, skipped or off in time.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "drivers/camera_array.h"
#include "drivers/trigger.h"
#include "pipeline/core/snapshot.h"

namespace lfslam {

/// How frames are matched to triggers (docs/trigger.md).
struct SynchronizerOptions {
  int cameras = 5;                  ///< K.
  int64_t period_ns = 100000000;    ///< Nominal trigger period, ns.
  double late_after_periods = 0.5;  ///< A frame arriving later than this after its trigger is late.
  double deadline_periods = 2.0;    ///< A snapshot is emitted at trigger + this at the latest.
  int64_t timestamp_tolerance_ns = 2000000;  ///< Allowed deviation of a camera time stamp from its
                                             ///< trigger time, after the per-camera clock offset.
  uint32_t id_modulus = 65536;               ///< Raw frame ids count modulo this (GigE: 16 bits).
  bool id_skips_zero = true;  ///< Ids wrap from modulus-1 to 1 (GigE Vision), not to 0.
};

/// Counters of the synchronizer; problems counted per affected snapshot and camera.
struct SynchronizerStats {
  uint64_t triggers = 0;                                ///< Trigger events seen.
  uint64_t snapshots = 0;                               ///< Snapshots emitted.
  uint64_t complete = 0;                                ///< Of those, complete.
  std::array<uint64_t, kFrameProblemCount> problems{};  ///< Frames with each FrameProblem.
  uint64_t frames_after_deadline = 0;  ///< Frames that came after their snapshot was emitted.
  uint64_t frames_unmatched = 0;       ///< Frames that matched no trigger (dropped).
  uint64_t rearms = 0;                 ///< Times a camera's id offset had to be learned again.
  uint64_t triggers_ignored = 0;       ///< Trigger events whose seq or time did not increase.
};

/// Matches each camera's frames to trigger sequence numbers through a per-camera offset learned
/// from time stamps at arming (any first id is fine: FLIR cameras keep counting across
/// acquisitions), unwraps ids, checks time stamps against the trigger times, and emits the
/// snapshots in trigger order. A changed offset (restart) is accepted on three agreeing frames,
/// the first one on two; the first is ambiguous only when a camera's first two frames both arrive
/// a whole period late (until its next on-time frame re-arms it). A transfer that always
/// outlasts the period is outside the contract: learned from arrival, the offset is then one
/// trigger off on every frame, undetectably (docs/bringup.md). Thread-safe: frames and triggers
/// may come from any thread. The callback runs without the internal mutex held, one call at a time
/// and in seq order, on whichever thread emitted (or is already delivering); it may call back into
/// the synchronizer.
class Synchronizer {
 public:
  using SnapshotCallback = std::function<void(Snapshot&&)>;
  Synchronizer(SynchronizerOptions options, SnapshotCallback on_snapshot);
  ~Synchronizer();

  /// A trigger pulse: opens the snapshot for its seq.
  void onTrigger(const TriggerEvent& event);
  /// A camera frame.
  void onFrame(RawFrame&& frame);
  /// Emits every open snapshot whose deadline is at or before `now_ns` (host or virtual clock).
  void advanceTo(int64_t now_ns);
  /// Emits every open snapshot now (at shutdown).
  void flush();
  /// Forgets camera `camera`'s id offset (it restarted): it is learned again from time stamps.
  void rearm(int camera);
  SynchronizerStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lfslam
