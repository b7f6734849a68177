// SPDX-License-Identifier: GPL-3.0-or-later
// Matching rules (see synchronizer.h): a camera's frame goes to seq = unwrapped id + offset. The
// offset is learned from two frames whose ids, trigger hypotheses (from the camera clock once it
// is known, else from host arrival) and camera time differences agree, and it is checked on every
// frame against the camera time stamp and causality (no frame arrives before its trigger). A frame
// that contradicts its camera's offset is never placed by id: the camera is re-armed instead.
//
// Callbacks: snapshots are queued in seq order under the mutex and handed to the callback by one
// thread at a time with the mutex released, so the callback may call back into the synchronizer
// (stats(), onFrame(), ...); a nested call only queues, the outer delivery loop hands it over.
#include "drivers/synchronizer.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <utility>

#include "drivers/frame_id_counter.h"

namespace lfslam {
namespace {

// Triggers remembered after their snapshot was emitted, to tell late frames from wrong offsets.
constexpr size_t kTriggerHistory = 256;
// Frames a camera holds while its offset is being learned, and frames held for triggers not yet
// seen (a frame can overtake its trigger event across threads).
constexpr size_t kLearningHold = 8;
// Agreeing frames needed to arm: two at first; three to replace an offset that held before (two
// frames that are both late and stamped a period off look exactly like an id jump).
constexpr int kFramesToArm = 2;
constexpr int kFramesToChangeOffset = 3;
constexpr size_t kParkedHold = 4;
// Consecutive out-of-tolerance time stamps after which the camera clock offset is distrusted
// (the camera's clock was reset) and the camera re-armed from host arrival times.
constexpr int kTimestampErrorsBeforeRearm = 5;
// The learned clock offset follows drift with this gain per good frame (1/8: ~8 frames lag).
constexpr int64_t kClockGainDivisor = 8;

int64_t absDiff(int64_t a, int64_t b) { return a > b ? a - b : b - a; }

}  // namespace

struct Synchronizer::Impl {
  // A raw frame with its unwrapped id.
  struct Held {
    RawFrame raw;
    uint64_t unwrapped = 0;
  };

  struct Slot {
    bool filled = false;
    bool came_too_late = false;  // a frame arrived, but after the deadline
    Frame frame;
  };

  struct Pending {
    int64_t trigger_time_ns = 0;
    int64_t late_after_ns = 0;
    int64_t deadline_ns = 0;
    int filled = 0;
    std::vector<Slot> slots;
  };

  struct Camera {
    FrameIdCounter ids{65536, true, 0};  // replaced in the constructor
    // seq = unwrapped + offset, valid while armed.
    bool armed = false;
    bool had_offset = false;  // armed before: `offset` is the last one that held
    int64_t offset = 0;
    // camera_time - trigger_time, valid while clock_known.
    bool clock_known = false;
    int64_t clock_offset_ns = 0;
    int timestamp_errors = 0;
    bool have_matched = false;
    uint64_t newest_matched_seq = 0;  // newest seq a frame of this camera was placed in
    std::vector<Held> learning;       // frames held while not armed, in arrival order
    std::vector<Held> parked;         // armed, but the id maps to a trigger not seen yet
  };

  Impl(SynchronizerOptions opts, SnapshotCallback callback)
      : options(opts), on_snapshot(std::move(callback)) {
    if (options.cameras < 1)
      throw std::invalid_argument("SynchronizerOptions.cameras must be >= 1");
    if (options.period_ns <= 0)
      throw std::invalid_argument("SynchronizerOptions.period_ns must be > 0");
    if (!(options.deadline_periods > 0) || !(options.late_after_periods >= 0))
      throw std::invalid_argument("SynchronizerOptions deadline/late periods must be positive");
    if (options.timestamp_tolerance_ns < 0)
      throw std::invalid_argument("SynchronizerOptions.timestamp_tolerance_ns must be >= 0");
    deadline_ns = std::llround(options.deadline_periods * static_cast<double>(options.period_ns));
    late_after_ns =
        std::llround(options.late_after_periods * static_cast<double>(options.period_ns));
    // An overtaken frame is at most a deadline's worth of ids (plus two) older than the newest.
    const uint64_t reorder_window =
        std::min<uint64_t>(static_cast<uint64_t>(std::ceil(options.deadline_periods)) + 2, 63);
    // The counter checks id_modulus (0: 32-bit ids) and throws std::invalid_argument.
    const FrameIdCounter fresh(options.id_modulus, options.id_skips_zero, reorder_window);
    cameras.resize(static_cast<size_t>(options.cameras));
    for (Camera& cam : cameras) cam.ids = fresh;
  }

  // ---- Trigger lookups ----------------------------------------------------------------------

  const TriggerEvent* triggerBySeq(int64_t seq) const {
    if (history.empty() || seq < static_cast<int64_t>(history.front().seq) ||
        seq > static_cast<int64_t>(history.back().seq))
      return nullptr;
    auto it = std::lower_bound(history.begin(), history.end(), static_cast<uint64_t>(seq),
                               [](const TriggerEvent& e, uint64_t s) { return e.seq < s; });
    return it != history.end() && it->seq == static_cast<uint64_t>(seq) ? &*it : nullptr;
  }

  const TriggerEvent* nearestTriggerByTime(int64_t time_ns) const {
    if (history.empty()) return nullptr;
    auto it = std::lower_bound(history.begin(), history.end(), time_ns,
                               [](const TriggerEvent& e, int64_t t) { return e.time_ns < t; });
    if (it == history.end()) return &history.back();
    if (it == history.begin()) return &*it;
    auto before = std::prev(it);
    return absDiff(time_ns, before->time_ns) <= absDiff(it->time_ns, time_ns) ? &*before : &*it;
  }

  // The trigger a frame's camera time stamp fits within tolerance, if the clock offset is known.
  const TriggerEvent* triggerByCameraTime(const Camera& cam, const RawFrame& raw) const {
    if (!cam.clock_known) return nullptr;
    const int64_t estimate = raw.camera_time_ns - cam.clock_offset_ns;
    const TriggerEvent* t = nearestTriggerByTime(estimate);
    if (t && absDiff(estimate, t->time_ns) <= options.timestamp_tolerance_ns) return t;
    return nullptr;
  }

  // The newest trigger at or before the host arrival time, not older than the deadline.
  const TriggerEvent* triggerByArrival(const RawFrame& raw) const {
    auto it = std::upper_bound(history.begin(), history.end(), raw.host_time_ns,
                               [](int64_t t, const TriggerEvent& e) { return t < e.time_ns; });
    if (it == history.begin()) return nullptr;
    const TriggerEvent& t = *std::prev(it);
    return raw.host_time_ns - t.time_ns <= deadline_ns ? &t : nullptr;
  }

  // ---- Frames -------------------------------------------------------------------------------

  void onFrame(RawFrame&& raw) {
    if (raw.camera < 0 || raw.camera >= options.cameras) {
      ++stats.frames_unmatched;
      return;
    }
    Camera& cam = cameras[static_cast<size_t>(raw.camera)];
    const std::optional<uint64_t> unwrapped = cam.ids.unwrap(raw.frame_id);
    if (!unwrapped) {
      ++stats.frames_unmatched;
      return;
    }
    process(cam, Held{std::move(raw), *unwrapped}, /*replay=*/false);
  }

  void process(Camera& cam, Held&& held, bool replay) {
    if (!cam.armed) {
      learn(cam, std::move(held));
      return;
    }
    const RawFrame& raw = held.raw;
    const int64_t seq = static_cast<int64_t>(held.unwrapped) + cam.offset;
    const TriggerEvent* by_id = triggerBySeq(seq);
    const bool good_status = raw.status == BufferStatus::kSuccess;

    // A frame whose stamp fits another trigger exactly: the offset is wrong by whole periods.
    if (good_status) {
      const TriggerEvent* by_time = triggerByCameraTime(cam, raw);
      if (by_time && static_cast<int64_t>(by_time->seq) != seq) {
        rearmOrDrop(cam, std::move(held), /*keep_clock=*/true, replay);
        return;
      }
    }

    if (!by_id) {
      const bool future = history.empty() || seq > static_cast<int64_t>(history.back().seq);
      if (future && !replay) {
        if (cam.parked.size() >= kParkedHold) {
          cam.parked.erase(cam.parked.begin());
          ++stats.frames_unmatched;
        }
        cam.parked.push_back(std::move(held));
      } else if (seq >= 0 && static_cast<uint64_t>(seq) < emitted_below) {
        ++stats.frames_after_deadline;  // older than the remembered triggers
      } else {
        ++stats.frames_unmatched;
      }
      return;
    }

    // Causality: a frame cannot arrive before its trigger; id and clock offset are both off.
    if (raw.host_time_ns < by_id->time_ns) {
      if (good_status) {
        rearmOrDrop(cam, std::move(held), /*keep_clock=*/false, replay);
      } else {
        ++stats.frames_unmatched;
      }
      return;
    }

    FrameProblem problem = FrameProblem::kOk;
    if (cam.clock_known) {
      const int64_t error = raw.camera_time_ns - cam.clock_offset_ns - by_id->time_ns;
      // Beyond a quarter period the stamp could as well be another trigger's: not attributable.
      if (absDiff(error, 0) * 4 >= options.period_ns) {
        ++stats.frames_unmatched;
        if (good_status) countTimestampError(cam);
        return;
      }
      if (good_status) {
        if (absDiff(error, 0) > options.timestamp_tolerance_ns) {
          problem = FrameProblem::kTimestamp;
        } else {
          cam.clock_offset_ns += error / kClockGainDivisor;
          cam.timestamp_errors = 0;
        }
      }
    }
    if (!good_status) problem = FrameProblem::kBadStatus;
    place(cam, by_id->seq, std::move(held), problem);
    if (problem == FrameProblem::kTimestamp) countTimestampError(cam);
  }

  void countTimestampError(Camera& cam) {
    if (++cam.timestamp_errors < kTimestampErrorsBeforeRearm) return;
    disarm(cam, /*keep_clock=*/false);
  }

  void disarm(Camera& cam, bool keep_clock) {
    ++stats.rearms;
    cam.armed = false;
    cam.timestamp_errors = 0;
    if (!keep_clock) cam.clock_known = false;
    // Parked frames were mapped with the offset now in doubt: learn from them too.
    std::vector<Held> parked = std::move(cam.parked);
    cam.parked.clear();
    for (Held& h : parked) process(cam, std::move(h), /*replay=*/true);
  }

  void rearmOrDrop(Camera& cam, Held&& held, bool keep_clock, bool replay) {
    // While replaying frames that confirmed an offset, a contradicting frame is an outlier.
    if (replay) {
      ++stats.frames_unmatched;
      return;
    }
    disarm(cam, keep_clock);
    // Usually this learns; if the parked frames already confirmed a new offset, it is checked
    // against that one (as a replay: no second re-arm).
    process(cam, std::move(held), /*replay=*/true);
  }

  void place(Camera& cam, uint64_t seq, Held&& held, FrameProblem problem) {
    if (seq < emitted_below) {
      ++stats.frames_after_deadline;
      return;
    }
    auto it = open.find(seq);
    if (it == open.end()) {  // a trigger whose snapshot was never opened
      ++stats.frames_unmatched;
      return;
    }
    Pending& pending = it->second;
    Slot& slot = pending.slots[static_cast<size_t>(held.raw.camera)];
    if (held.raw.host_time_ns > pending.deadline_ns) {
      slot.came_too_late = true;
      ++stats.frames_after_deadline;
      return;
    }
    if (slot.filled) {  // a second frame for the same trigger
      ++stats.frames_unmatched;
      return;
    }
    if (problem == FrameProblem::kOk && held.raw.host_time_ns > pending.late_after_ns)
      problem = FrameProblem::kLate;
    slot.filled = true;
    slot.frame.camera = held.raw.camera;
    slot.frame.frame_id = held.unwrapped;
    slot.frame.camera_time_ns = held.raw.camera_time_ns;
    slot.frame.host_time_ns = held.raw.host_time_ns;
    slot.frame.problem = problem;
    slot.frame.buffer_status = static_cast<uint8_t>(held.raw.status);
    slot.frame.image = std::move(held.raw.image);
    slot.frame.truth_mask = std::move(held.raw.truth_mask);
    ++pending.filled;
    if (!cam.have_matched || seq > cam.newest_matched_seq) cam.newest_matched_seq = seq;
    cam.have_matched = true;
  }

  // ---- Learning the id offset ---------------------------------------------------------------

  // The trigger a frame belongs to by its host arrival, before its camera's offset is known. With
  // a known camera clock the time stamp must say the same: a late frame (host arrival points to a
  // newer trigger) or a skewed one (its stamp fits another trigger) is no evidence, even in pairs.
  const TriggerEvent* hypothesis(const Camera& cam, const RawFrame& raw) const {
    const TriggerEvent* by_arrival = triggerByArrival(raw);
    if (!by_arrival || !cam.clock_known) return by_arrival;
    return triggerByCameraTime(cam, raw) == by_arrival ? by_arrival : nullptr;
  }

  void learn(Camera& cam, Held&& held) {
    if (cam.learning.size() >= kLearningHold) {
      cam.learning.erase(cam.learning.begin());
      ++stats.frames_unmatched;
      // No two frames agreed with the known clock: it was reset too; learn from arrival alone.
      cam.clock_known = false;
    }
    cam.learning.push_back(std::move(held));
    const Held& newest = cam.learning.back();
    if (newest.raw.status != BufferStatus::kSuccess) return;
    const TriggerEvent* t_newest = hypothesis(cam, newest.raw);
    if (!t_newest) return;

    for (size_t i = cam.learning.size() - 1; i-- > 0;) {
      const Held& other = cam.learning[i];
      if (other.raw.status != BufferStatus::kSuccess) continue;
      const TriggerEvent* t_other = hypothesis(cam, other.raw);
      if (!t_other || !consistent(newest, *t_newest, other, *t_other)) continue;
      const int64_t offset =
          static_cast<int64_t>(t_newest->seq) - static_cast<int64_t>(newest.unwrapped);
      const int needed =
          cam.had_offset && offset != cam.offset ? kFramesToChangeOffset : kFramesToArm;
      if (agreeing(cam, newest, *t_newest, offset) < needed || !causal(cam, offset)) continue;
      arm(cam, offset, newest.raw.camera_time_ns - t_newest->time_ns);
      return;
    }
  }

  // Two frames fit one offset: their ids step like their triggers, and so do their time stamps.
  bool consistent(const Held& a, const TriggerEvent& t_a, const Held& b,
                  const TriggerEvent& t_b) const {
    const int64_t id_step = static_cast<int64_t>(a.unwrapped) - static_cast<int64_t>(b.unwrapped);
    const int64_t seq_step = static_cast<int64_t>(t_a.seq) - static_cast<int64_t>(t_b.seq);
    if (id_step != seq_step || id_step == 0) return false;
    const int64_t camera_step = a.raw.camera_time_ns - b.raw.camera_time_ns;
    return absDiff(camera_step, t_a.time_ns - t_b.time_ns) <= options.timestamp_tolerance_ns;
  }

  // How many held frames (`newest` included) fit `offset` and `newest`'s time stamps.
  int agreeing(const Camera& cam, const Held& newest, const TriggerEvent& t_newest,
               int64_t offset) const {
    int count = 0;
    for (const Held& h : cam.learning) {
      if (h.raw.status != BufferStatus::kSuccess) continue;
      const TriggerEvent* t = hypothesis(cam, h.raw);
      if (!t || static_cast<int64_t>(h.unwrapped) + offset != static_cast<int64_t>(t->seq))
        continue;
      if (&h == &newest || consistent(newest, t_newest, h, *t)) ++count;
    }
    return count;
  }

  // True when no held good frame would have arrived before its trigger under `offset`.
  bool causal(const Camera& cam, int64_t offset) const {
    for (const Held& h : cam.learning) {
      if (h.raw.status != BufferStatus::kSuccess) continue;
      const int64_t seq = static_cast<int64_t>(h.unwrapped) + offset;
      if (!history.empty() && seq > static_cast<int64_t>(history.back().seq)) return false;
      const TriggerEvent* t = triggerBySeq(seq);
      if (t && h.raw.host_time_ns < t->time_ns) return false;
    }
    return true;
  }

  void arm(Camera& cam, int64_t offset, int64_t clock_offset_ns) {
    cam.armed = true;
    cam.had_offset = true;
    cam.offset = offset;
    cam.clock_known = true;
    cam.clock_offset_ns = clock_offset_ns;
    cam.timestamp_errors = 0;
    std::vector<Held> held = std::move(cam.learning);
    cam.learning.clear();
    for (Held& h : held) process(cam, std::move(h), /*replay=*/true);
  }

  // ---- Triggers and emission ----------------------------------------------------------------

  void onTrigger(const TriggerEvent& event) {
    if (!history.empty() &&
        (event.seq <= history.back().seq || event.time_ns < history.back().time_ns)) {
      ++stats.triggers_ignored;
      return;
    }
    ++stats.triggers;
    history.push_back(event);
    if (history.size() > kTriggerHistory) history.pop_front();
    Pending& pending = open[event.seq];
    pending.trigger_time_ns = event.time_ns;
    pending.late_after_ns = event.time_ns + late_after_ns;
    pending.deadline_ns = event.time_ns + deadline_ns;
    pending.slots.resize(static_cast<size_t>(options.cameras));
    // Frames that overtook this trigger.
    for (Camera& cam : cameras) {
      if (cam.parked.empty()) continue;
      std::vector<Held> parked = std::move(cam.parked);
      cam.parked.clear();
      for (Held& h : parked) process(cam, std::move(h), /*replay=*/false);
    }
  }

  void expireParked(int64_t now_ns) {
    for (Camera& cam : cameras) {
      const size_t before = cam.parked.size();
      std::erase_if(cam.parked,
                    [&](const Held& h) { return h.raw.host_time_ns + deadline_ns < now_ns; });
      stats.frames_unmatched += before - cam.parked.size();
    }
  }

  // Queues the snapshots that are due, in seq order: complete ones, and with `now_ns` those
  // whose deadline passed; `all` queues every open one.
  void collect(std::optional<int64_t> now_ns, bool all) {
    while (!open.empty()) {
      auto it = open.begin();
      const Pending& pending = it->second;
      const bool due =
          all || pending.filled == options.cameras || (now_ns && *now_ns >= pending.deadline_ns);
      if (!due) break;
      outgoing.push_back(finish(it->first, it->second));
      emitted_below = it->first + 1;
      open.erase(it);
    }
  }

  Snapshot finish(uint64_t seq, Pending& pending) {
    Snapshot snapshot;
    snapshot.seq = seq;
    snapshot.trigger_time_ns = pending.trigger_time_ns;
    snapshot.frames.resize(pending.slots.size());
    for (size_t k = 0; k < pending.slots.size(); ++k) {
      Slot& slot = pending.slots[k];
      Frame& frame = snapshot.frames[k];
      if (slot.filled) {
        frame = std::move(slot.frame);
      } else {
        const Camera& cam = cameras[k];
        frame.camera = static_cast<int>(k);
        // A newer frame arrived and this one was not even late: the camera skipped this id.
        const bool skipped =
            !slot.came_too_late && cam.have_matched && cam.newest_matched_seq > seq;
        frame.problem = skipped ? FrameProblem::kIdGap : FrameProblem::kMissing;
        if (cam.armed && static_cast<int64_t>(seq) - cam.offset >= 0)
          frame.frame_id = static_cast<uint64_t>(static_cast<int64_t>(seq) - cam.offset);
      }
      ++stats.problems[static_cast<size_t>(frame.problem)];
    }
    ++stats.snapshots;
    if (snapshot.complete()) ++stats.complete;
    return snapshot;
  }

  // Hands queued snapshots to the callback with the mutex released (see the file comment).
  void deliver(std::unique_lock<std::mutex>& lock) {
    if (delivering || outgoing.empty()) return;
    delivering = true;
    while (!outgoing.empty()) {
      Snapshot snapshot = std::move(outgoing.front());
      outgoing.pop_front();
      lock.unlock();
      try {
        if (on_snapshot) on_snapshot(std::move(snapshot));
      } catch (...) {
        lock.lock();
        delivering = false;
        throw;
      }
      lock.lock();
    }
    delivering = false;
  }

  const SynchronizerOptions options;
  const SnapshotCallback on_snapshot;
  int64_t deadline_ns = 0;
  int64_t late_after_ns = 0;

  std::mutex mutex;
  std::vector<Camera> cameras;
  std::deque<TriggerEvent> history;  // recent triggers, increasing seq and time
  std::map<uint64_t, Pending> open;  // snapshots not yet emitted
  uint64_t emitted_below = 0;        // every seq below has been emitted (or never opened)
  std::deque<Snapshot> outgoing;     // emitted, not yet handed to the callback
  bool delivering = false;
  SynchronizerStats stats;
};

Synchronizer::Synchronizer(SynchronizerOptions options, SnapshotCallback on_snapshot)
    : impl_(std::make_unique<Impl>(options, std::move(on_snapshot))) {}

Synchronizer::~Synchronizer() = default;

void Synchronizer::onTrigger(const TriggerEvent& event) {
  std::unique_lock lock(impl_->mutex);
  impl_->onTrigger(event);
  impl_->collect(std::nullopt, false);
  impl_->deliver(lock);
}

void Synchronizer::onFrame(RawFrame&& frame) {
  std::unique_lock lock(impl_->mutex);
  impl_->onFrame(std::move(frame));
  impl_->collect(std::nullopt, false);
  impl_->deliver(lock);
}

void Synchronizer::advanceTo(int64_t now_ns) {
  std::unique_lock lock(impl_->mutex);
  impl_->expireParked(now_ns);
  impl_->collect(now_ns, false);
  impl_->deliver(lock);
}

void Synchronizer::flush() {
  std::unique_lock lock(impl_->mutex);
  impl_->collect(std::nullopt, true);
  impl_->deliver(lock);
}

void Synchronizer::rearm(int camera) {
  std::unique_lock lock(impl_->mutex);
  if (camera < 0 || camera >= impl_->options.cameras) return;
  Impl::Camera& cam = impl_->cameras[static_cast<size_t>(camera)];
  impl_->disarm(cam, /*keep_clock=*/false);
  cam.had_offset = false;  // told that it restarted: a new offset needs no extra proof
  impl_->collect(std::nullopt, false);
  impl_->deliver(lock);
}

SynchronizerStats Synchronizer::stats() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->stats;
}

}  // namespace lfslam
