// SPDX-License-Identifier: GPL-3.0-or-later
// Health, the systemd supervision (READY, STATUS, WATCHDOG, STOPPING) and the summary.
#include "daemon/daemon.h"
#include "pipeline/core/version.h"

#include <systemd/sd-daemon.h>

#include <algorithm>
#include <cinttypes>
#include <cstdio>

#include "pipeline/core/clock.h"

namespace lfslam {

void Daemon::printReplaySummary() {
  const ReplayStats& rs = replay_->stats();
  std::printf("  replay              %s: %" PRIu64 " snapshots, %" PRIu64
              " events on other channels, malformed %" PRIu64
              "%s, not fitting the calibration "
              "%" PRIu64 "%s%s\n",
              replay_->describe().c_str(), rs.snapshots, rs.other_events, rs.malformed,
              rs.truncated ? " (truncated)" : "", static_cast<uint64_t>(replay_mismatched_),
              rs.last_problem.empty() ? "" : "; last: ", rs.last_problem.c_str());
}

lfslam::health_t Daemon::health(double uptime_s, double pipeline_hz, double trigger_hz,
                                const std::string& state) {
  const SynchronizerStats ss = replay_ ? replayCounts() : sync_->stats();
  const RingBufferStats rs = ring_->stats();
  lfslam::health_t h{};
  h.utime = realtimeNs() / 1000;
  h.uptime_s = uptime_s;
  h.state = state;
  h.version = versionLine("lfslamd");
  h.triggers = static_cast<int64_t>(counters_.triggers);
  h.snapshots = static_cast<int64_t>(ss.snapshots);
  h.complete = static_cast<int64_t>(ss.complete);
  h.incomplete = static_cast<int64_t>(ss.snapshots - ss.complete);
  for (int p = 1; p < kFrameProblemCount; ++p) {
    h.cause.push_back(toString(static_cast<FrameProblem>(p)));
    h.cause_count.push_back(static_cast<int64_t>(ss.problems[static_cast<size_t>(p)]));
  }
  h.ncauses = static_cast<int32_t>(h.cause.size());
  h.frames_after_deadline = static_cast<int64_t>(ss.frames_after_deadline);
  h.dropped_by_ring_buffer = static_cast<int64_t>(rs.dropped + counters_.dropped_at_stop);
  h.skipped_for_newer = static_cast<int64_t>(rs.skipped);
  h.processed = static_cast<int64_t>(counters_.processed);
  h.queue_depth = static_cast<int32_t>(rs.depth);
  h.pipeline_hz = pipeline_hz;
  h.latency_p50_ms = latency_.percentile(0.5);
  h.latency_p95_ms = latency_.percentile(0.95);
  h.stages_p50_ms = stages_.percentile(0.5);
  h.trigger_hz = trigger_hz;
  h.errors = static_cast<int64_t>(counters_.errors);
  h.acquisition_messages_dropped = static_cast<int64_t>(acquisition_publish_->dropped());
  for (int i = 0; i < kFrontEndConditionCount; ++i) {
    h.condition.push_back(conditionName(i));
    h.condition_count.push_back(static_cast<int64_t>(counters_.conditions[static_cast<size_t>(i)]));
  }
  // The simulated array's true people against the segmenter's, all views, per mille.
  if (const int64_t iou = maskIouPermille(); iou >= 0) {
    h.condition.push_back("segmentation_mask_iou_permille");
    h.condition_count.push_back(iou);
  }
  if (options_.tracking.enabled) {
    for (TrackingState t : {TrackingState::kTracking, TrackingState::kRecovered,
                            TrackingState::kRelocalized, TrackingState::kLost}) {
      h.condition.push_back(std::string("tracking_") + toString(t));
      h.condition_count.push_back(static_cast<int64_t>(counters_.tracking[static_cast<size_t>(t)]));
    }
    h.condition.push_back("tracking_loops_detected");
    h.condition_count.push_back(static_cast<int64_t>(counters_.loops_detected));
    h.condition.push_back("tracking_loops_closed");
    h.condition_count.push_back(static_cast<int64_t>(counters_.loops_closed));
    h.condition.push_back("tracking_keyframes_culled");
    h.condition_count.push_back(static_cast<int64_t>(counters_.keyframes_culled));
    // Sizes, not counts: what the map holds now (bounded by tracking.max_keyframes).
    h.condition.push_back("tracking_map_keyframes");
    h.condition_count.push_back(counters_.map_keyframes);
    h.condition.push_back("tracking_map_points");
    h.condition_count.push_back(counters_.map_points);
  }
  if (trajectory_.is_open()) {
    h.condition.push_back("trajectory_lines_lost");
    h.condition_count.push_back(static_cast<int64_t>(counters_.tum_lines_lost));
  }
  h.nconditions = static_cast<int32_t>(h.condition.size());
  h.trigger = trigger_->name();
  h.trigger_overruns = static_cast<int64_t>(trigger_->overruns());
  h.cameras =
      monitor_->health(monotonicNs(), camera_stats_.empty() ? array_->stats() : camera_stats_);
  h.ncameras = static_cast<int32_t>(h.cameras.size());
  std::lock_guard lock(counters_.error_mutex);
  h.last_error = counters_.last_error;
  return h;
}

void Daemon::superviseUntilDone(std::atomic<bool>& stop_requested) {
  uint64_t watchdog_usec = 0;
  const bool watchdog = sd_watchdog_enabled(0, &watchdog_usec) > 0;
  const auto start = Clock::now();
  auto next_health = start;
  auto next_ping = start;
  uint64_t last_processed = 0, last_triggers = 0, pinged_at = 0;
  bool ready = false, stopping = false;
  auto last_health_time = start;
  while (!worker_done_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const auto now = Clock::now();
    if (!stop_requested) {
      reconnectLostCameras(now);
      syncExposure(now);
    }
    // Once acquisition has ended (run.max_snapshots, a replay's end) no camera is expected to
    // deliver: the last states stand.
    if (!stop_requested && !acquisition_done_) {
      std::vector<bool> lost;
      for (const CameraStats& c : array_->stats()) lost.push_back(c.control_lost);
      for (const std::string& change : monitor_->update(monotonicNs(), lost))
        logLine(change.find(": frames again") != std::string::npos ? SD_NOTICE : SD_WARNING,
                change);
    }
    const uint64_t processed = counters_.processed;
    if (!ready && processed > 0) {
      sd_notify(0, "READY=1");
      ready = true;
      logLine(SD_INFO, "streaming: first snapshot processed");
    }
    if (stop_requested && !stopping) {
      stopping = true;
      sd_notify(0, "STOPPING=1");
      logLine(SD_INFO, "stopping: finishing the snapshots in flight");
      stop_ns_ = monotonicNs();
      stalled_release_ = true;
    }
    // The watchdog is fed only when the pipeline made progress since the last ping, so a
    // wedged stage or camera thread gets the service restarted.
    if (watchdog && now >= next_ping) {
      next_ping = now + std::chrono::microseconds(watchdog_usec / 2);
      if (processed > pinged_at) {
        sd_notify(0, "WATCHDOG=1");
        pinged_at = processed;
      }
    }
    if (now >= next_health) {
      const double dt = std::chrono::duration<double>(now - last_health_time).count();
      const double pipeline_hz = dt > 0 ? (processed - last_processed) / dt : 0;
      const double trigger_hz = dt > 0 ? (counters_.triggers - last_triggers) / dt : 0;
      last_processed = processed;
      last_triggers = counters_.triggers;
      last_health_time = now;
      next_health = now + std::chrono::duration_cast<Clock::duration>(
                              std::chrono::duration<double>(options_.run.health_period_s));
      const lfslam::health_t h =
          health(std::chrono::duration<double>(now - start).count(), pipeline_hz, trigger_hz,
                 stopping               ? "stopping"
                 : monitor_->degraded() ? "degraded"
                 : ready                ? "running"
                                        : "starting");
      publisher_->publishHealth(h);
      char status[256];
      std::snprintf(status, sizeof status,
                    "snapshots %" PRId64 " (complete %" PRId64 ", incomplete %" PRId64
                    "), processed %" PRId64 ", dropped %" PRId64 ", %.1f Hz",
                    h.snapshots, h.complete, h.incomplete, h.processed, h.dropped_by_ring_buffer,
                    h.pipeline_hz);
      sd_notifyf(0, "STATUS=%s", status);
      if (logToTerminal()) std::fprintf(stderr, "\rlfslamd: %s   ", status);
    }
  }
  if (!stopping) sd_notify(0, "STOPPING=1");
}

void Daemon::printSummary() {
  const lfslam::health_t h = health(0, 0, 0, "stopped");
  std::printf("lfslamd summary\n");
  std::printf("  triggers            %" PRId64 "\n", h.triggers);
  std::printf("  snapshots           %" PRId64 " (complete %" PRId64 ", incomplete %" PRId64 ")\n",
              h.snapshots, h.complete, h.incomplete);
  for (int i = 0; i < h.ncauses; ++i)
    std::printf("    frames %-12s %" PRId64 "\n", h.cause[static_cast<size_t>(i)].c_str(),
                h.cause_count[static_cast<size_t>(i)]);
  std::printf("  frames after deadline %" PRId64 "\n", h.frames_after_deadline);
  const SynchronizerStats ss = sync_->stats();
  std::printf("  frames unmatched    %" PRIu64 " (no trigger fits them), cameras re-armed %" PRIu64
              ", triggers ignored %" PRIu64 "\n",
              ss.frames_unmatched, ss.rearms, ss.triggers_ignored);
  std::printf("  dropped (ring buffer) %" PRId64 " (of them at stop: %" PRIu64
              ", skipped for a newer snapshot: %" PRId64 ")\n",
              h.dropped_by_ring_buffer, counters_.dropped_at_stop.load(), h.skipped_for_newer);
  std::printf("  processed           %" PRId64 "\n", h.processed);
  for (int i = 0; i < h.nconditions; ++i)
    if (h.condition_count[static_cast<size_t>(i)] > 0)
      std::printf("    snapshots %-20s %" PRId64 "\n", h.condition[static_cast<size_t>(i)].c_str(),
                  h.condition_count[static_cast<size_t>(i)]);
  std::printf("  errors              %" PRId64 "%s%s\n", h.errors,
              h.last_error.empty() ? "" : ", last: ", h.last_error.c_str());
  std::printf("  lcm send failures   %" PRIu64
              ", acquisition messages dropped (publishing behind) %" PRIu64 "\n",
              publisher_->failures(), acquisition_publish_->dropped());
  std::printf("  trigger             %s, overruns %" PRIu64
              ", pulses dropped (acquisition behind) %" PRIu64 "\n",
              h.trigger.c_str(), static_cast<uint64_t>(h.trigger_overruns),
              trigger_->pulsesDropped());
  std::fputs(trigger_->summary().c_str(), stdout);
  if (replay_) printReplaySummary();
  for (const lfslam::camera_health_t& c : h.cameras) {
    std::printf("  camera %-12s %s, frames %" PRId64 " (bad %" PRId64 "), silent %" PRId64
                "x, lost %" PRId64 "x, reconnected %" PRId64 "x",
                c.name.c_str(), c.state.c_str(), c.frames, c.bad_frames, c.silences, c.losses,
                c.reconnects);
    if (array_->countsTransport())
      std::printf(", id gaps %" PRId64 ", underruns %" PRId64 ", missing packets %" PRId64
                  ", resent %" PRId64 ", Aravis completed %" PRId64 " failed %" PRId64
                  " timeouts %" PRId64,
                  c.id_gaps, c.underruns, c.missing_packets, c.resent_packets, c.completed_buffers,
                  c.failed_buffers, c.timeouts);
    std::printf("\n");
  }
  const double n = std::max<int64_t>(1, h.processed);
  const double wall_s = std::chrono::duration<double>(Clock::now() - started_).count();
  std::printf("  pipeline rate       %.1f snapshots/s over %.1f s%s\n", h.processed / wall_s,
              wall_s,
              options_.trigger.realtime ? " (paced by the trigger)" : " (as fast as it goes)");
  std::printf(
      "  per snapshot        stages %.2f ms; overhead: synchronizer %.3f ms, queue %.2f ms,"
      " gather+publish %.2f ms\n",
      overhead_.stage_ns / n / 1e6, overhead_.sync_ns / n / 1e6, overhead_.queue_ns / n / 1e6,
      overhead_.gather_publish_ns / n / 1e6);
  if (latency_.count() > 0)
    std::printf(
        "  latency             trigger to publish p50 %.0f ms, p95 %.0f ms; stages p50 "
        "%.0f ms (1 ms bins)\n",
        h.latency_p50_ms, h.latency_p95_ms, h.stages_p50_ms);
  std::printf("  stages (mean ms)   ");
  for (size_t i = 0; i < stage_ms_.size(); ++i)
    std::printf(" %s %.1f%s", kStageNames[i], stage_ms_[i] / n,
                i + 1 < stage_ms_.size() ? "," : "");
  std::printf(" (%s)\n", pipeline_->frontend().backendName().c_str());
}

SynchronizerStats Daemon::replayCounts() {
  std::lock_guard lock(replay_mutex_);
  return replay_counts_;
}
}  // namespace lfslam
