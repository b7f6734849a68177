// SPDX-License-Identifier: GPL-3.0-or-later
// Acquisition: the trigger, the cameras (and their reconnection and exposure), the replay.
#include "daemon/daemon.h"

#include <systemd/sd-daemon.h>

#include <algorithm>
#include <thread>

#include "pipeline/core/clock.h"

namespace lfslam {

void Daemon::reconnectLostCameras(Clock::time_point now) {
  retries_.resize(static_cast<size_t>(array_->size()));
  for (size_t i = 0; i < retries_.size(); ++i) {
    Retry& r = retries_[i];
    const int camera = static_cast<int>(i);
    if (!array_->lost(camera)) {
      r = Retry{};
      continue;
    }
    if (now < r.next) continue;
    std::string error;
    if (array_->reconnect(camera, &error)) {
      sync_->rearm(camera);
      trigger_->onReconnected(camera);
      syncExposure(now, /*force=*/true);  // a reopened camera starts at exposure_us
      monitor_->onReconnected(camera);
      logLine(SD_NOTICE, "camera " + array_->cameraName(camera) + ": reconnected");
      r = Retry{};
    } else {
      logLine(SD_WARNING, error + " (next attempt in " + std::to_string(r.backoff.count()) + " s)");
      r.next = now + r.backoff;
      r.backoff = std::min(r.backoff * 2, std::chrono::seconds(30));
    }
  }
}

void Daemon::syncExposure(Clock::time_point now, bool force) {
  const AravisArrayOptions& a = options_.driver.aravis;
  if (a.exposure_mode != AravisExposureMode::kMasterAuto) return;
  if (!force && now < next_exposure_sync_) return;
  next_exposure_sync_ = now + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(a.exposure_sync_period_s));
  std::string error;
  const bool synced = array_->syncExposure(&error);
  if (!synced && !exposure_sync_failing_)
    logLine(SD_WARNING, "exposure sync: " + error + " (retrying every period)");
  exposure_sync_failing_ = !synced;
}

bool Daemon::handleTrigger(const TriggerEvent& e) {
  if (counters_.triggers == 0) first_trigger_ns_ = e.time_ns;
  const int64_t max = options_.run.max_snapshots;
  const double duration = options_.run.duration_s;
  if (max > 0 && static_cast<int64_t>(e.seq) >= max) return false;
  if (duration > 0 && (e.time_ns - first_trigger_ns_) >= duration * 1e9) return false;
  ++counters_.triggers;
  acquisition_publish_->post([this, e] { publisher_->publishTrigger(e); });
  // The cameras' rendering is the simulated exposure, not overhead: time the
  // synchronizer's share of the acquisition thread on its own.
  const int64_t t0 = monotonicNs();
  sync_->onTrigger(e);
  const int64_t t1 = monotonicNs();
  array_->onTrigger(e);  // the simulated cameras expose; real ones are wired to the line
  const int64_t t2 = monotonicNs();
  sync_->advanceTo(e.time_ns);
  overhead_.sync_ns += (t1 - t0) + (monotonicNs() - t2);
  return true;
}

void Daemon::acquire(std::atomic<bool>& stop_requested) {
  const int64_t period_ns = static_cast<int64_t>(1e9 / options_.trigger.rate_hz);
  try {
    while (!stop_requested && trigger_->step()) {
    }
    // Let every frame in flight arrive, then emit what is still open.
    const int64_t end = trigger_->now() +
                        static_cast<int64_t>(options_.sync.deadline_periods * period_ns) +
                        period_ns;
    trigger_->settle(end);
    sync_->advanceTo(end);
    sync_->flush();
  } catch (const std::exception& e) {
    counters_.error(std::string("acquisition: ") + e.what());
    logLine(SD_ERR, std::string("acquisition failed: ") + e.what());
  }
  acquisition_done_ = true;
  ring_->close();
}

void Daemon::replayAll(std::atomic<bool>& stop_requested) {
  const int64_t max = options_.run.max_snapshots;
  const double duration = options_.run.duration_s;
  const bool paced = options_.driver.replay.pace == "original";
  const auto wall_start = Clock::now();
  int64_t first_ns = 0, replayed = 0;
  try {
    while (!stop_requested && (max <= 0 || replayed < max)) {
      std::optional<Snapshot> s = replay_->next();
      if (!s) break;
      if (replayed == 0) first_ns = s->trigger_time_ns;
      if (duration > 0 && (s->trigger_time_ns - first_ns) >= duration * 1e9) break;
      const std::string bad = snapshotMismatch(*s, *calib_);
      if (!bad.empty()) {
        ++replay_mismatched_;
        counters_.error("replay: snapshot " + std::to_string(s->seq) + " has " + bad);
        continue;
      }
      const auto due = wall_start + std::chrono::nanoseconds(s->trigger_time_ns - first_ns);
      while (paced && !stop_requested && Clock::now() < due)
        std::this_thread::sleep_until(std::min(due, Clock::now() + std::chrono::milliseconds(50)));
      ++replayed;
      for (const Frame& f : s->frames)
        if (!f.image.empty()) monitor_->onFrame(f.camera, f.buffer_status == 0, monotonicNs());
      {
        std::lock_guard lock(replay_mutex_);
        ++replay_counts_.snapshots;
        if (s->complete()) ++replay_counts_.complete;
        for (const Frame& f : s->frames) ++replay_counts_.problems[static_cast<size_t>(f.problem)];
      }
      s->assembled_ns = monotonicNs();  // into the ring buffer now (the recorded time is gone)
      publisher_->publishSnapshot(*s);
      if (options_.lcm.publish_raw) publisher_->publishRaw(*s);
      ring_->pushWait(std::move(*s));
    }
    const ReplayStats& rs = replay_->stats();
    if (rs.malformed > 0) {
      counters_.errors += rs.malformed - 1;
      counters_.error("replay: " + rs.last_problem);
      logLine(SD_WARNING, "replay: " + std::to_string(rs.malformed) +
                              " malformed event(s) skipped; last: " + rs.last_problem);
    }
  } catch (const std::exception& e) {
    counters_.error(std::string("replay: ") + e.what());
    logLine(SD_ERR, std::string("replay failed: ") + e.what());
    replay_failed_ = true;
  }
  acquisition_done_ = true;
  ring_->close();
}
}  // namespace lfslam
