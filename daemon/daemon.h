// SPDX-License-Identifier: GPL-3.0-or-later
// lfslamd's engine: trigger -> cameras -> synchronizer -> ring buffer -> pipeline -> LCM, as a
// systemd-notify service. Threads: acquisition (trigger, cameras, synchronizer), the publishing
// thread for what acquisition makes, the pipeline worker, and the caller's (signals, health,
// systemd). Its parts: daemon.cpp (construction, run), daemon_acquisition.cpp (the trigger, the
// cameras and the replay), daemon_worker.cpp (the pipeline and its outputs), daemon_health.cpp
// (health, systemd supervision, the summary); lfslamd.cpp holds main().
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "daemon/camera_drivers.h"
#include "daemon/camera_monitor.h"
#include "daemon/daemon_options.h"
#include "daemon/latency_histogram.h"
#include "daemon/lcm_publisher.h"
#include "daemon/publish_queue.h"
#include "daemon/replay_source.h"
#include "daemon/triggers/acquisition_trigger.h"
#include "drivers/sim/simulator.h"
#include "drivers/synchronizer.h"
#include "pipeline/core/ring_buffer.h"
#include "pipeline/snapshot/snapshot_pipeline.h"

namespace lfslam {

/// One log line on stderr: journald reads the <N> priority prefix (`prio`, SD_INFO ...) when
/// stderr is not a terminal; on a terminal the prefix is left out.
void logLine(const char* prio, const std::string& text);
/// Whether stderr is a terminal (main() sets it once): the status line is shown there.
void setLogToTerminal(bool terminal);
bool logToTerminal();

/// The simulator's options for driver.kind sim: driver.sim_config's file, else the preset.
sim::SimulatorOptions simulatorOptions(const DriverOptions& d);
/// driver.kind replay: why a recorded snapshot does not fit the calibration ("": it fits).
std::string snapshotMismatch(const Snapshot& s, const Calibration& calib);
/// Opens driver.replay.source and checks its first snapshot against the calibration (a
/// dataset's own, else `sim_calibration`); throws ConfigError naming the config, the file and
/// why.
std::unique_ptr<ReplaySource> openReplay(const DaemonOptions& o, const std::string& config_name,
                                         const Calibration& sim_calibration);

/// What lfslamd counts for health and its summary (any thread).
struct DaemonCounters {
  std::atomic<uint64_t> triggers{0};
  std::atomic<uint64_t> processed{0};
  std::atomic<uint64_t> errors{0};
  std::atomic<uint64_t> tum_lines_lost{0};  // trajectory lines that could not be written
  std::atomic<uint64_t> mask_intersection{0}, mask_union{0};  // segmenter vs simulator, px
  std::atomic<uint64_t> dropped_at_stop{0};  // queued snapshots left after the stop budget
  std::array<std::atomic<uint64_t>, kFrontEndConditionCount> conditions{};  // snapshots with it
  std::array<std::atomic<uint64_t>, 4> tracking{};           // snapshots per TrackingState
  std::atomic<uint64_t> loops_detected{0}, loops_closed{0};  // the tracker's loop closure
  std::atomic<uint64_t> keyframes_culled{0};                 // the tracker's map bound
  std::atomic<int64_t> map_keyframes{0}, map_points{0};      // the map's size now
  std::mutex error_mutex;
  std::string last_error;
  void error(const std::string& text) {
    ++errors;
    std::lock_guard lock(error_mutex);
    last_error = text;
  }
};

/// The daemon: built from its options (throws ConfigError, SegmentationError, ... naming the
/// key), then run() until the stop request, the run's end or a fatal fault.
class Daemon {
 public:
  using Clock = std::chrono::steady_clock;

  Daemon(DaemonOptions options, const std::string& config_name);

  /// Runs until `stop_requested`, run.max_snapshots or run.duration_s, or a replay's end;
  /// prints the summary. 0, or 1 after a trigger-line or replay failure (systemd restarts).
  int run(std::atomic<bool>& stop_requested);

 private:
  void makeMonitor(std::vector<std::string> names);

  // Reopens lost cameras from the supervising thread (which owns the array), backing off from 1 s
  // to 30 s between failed attempts; the synchronizer re-learns a reopened camera's ids.
  void reconnectLostCameras(Clock::time_point now);
  // driver.aravis.exposure_mode master_auto: the master exposes automatically and the slaves
  // get its exposure and gain every exposure_sync_period_s (supervising thread; the array
  // does the writing).
  void syncExposure(Clock::time_point now, bool force = false);

  // One trigger event: counted, published, opened in the synchronizer and exposed by cameras
  // triggered in software; false (and nothing done) once run.max_snapshots or run.duration_s
  // is reached. Called by one thread only: the acquisition thread, or with free_run the master
  // camera's stream thread.
  bool handleTrigger(const TriggerEvent& e);

  // Acquisition: steps the trigger source; the synchronizer assembles and emits snapshots into
  // the ring buffer (which never blocks this thread).
  void acquire(std::atomic<bool>& stop_requested);

  // driver.kind replay: the recording's snapshots into the ring buffer as they were recorded
  // (no trigger, cameras or synchronizer), waiting for room so that nothing drops, and with
  // pace original for the recorded spacing of their triggers. A snapshot that does not fit the
  // calibration is counted and skipped, like a malformed event.
  void replayAll(std::atomic<bool>& stop_requested);

  void printReplaySummary();

  // Pipeline worker: one snapshot at a time through the stages, then publish.
  void process();

  void processOne(const Snapshot& s);

  // The simulated array's frames carry the true people: how well the segmenter found them (all
  // views, its thresholded probabilities), for the summary and health.
  void countMaskAgreement(const Snapshot& s, const std::vector<cv::Mat>& probability);

  /// Mask IoU against the simulator's truth so far, per mille; -1 without truth.
  int64_t maskIouPermille() const;

  static void openTum(const std::string& path, const std::string& key, std::ofstream& file);

  // One TUM line, flushed so that a full disk shows now: a line that cannot be written is
  // counted and reported (once until writing works again); the poses still go out on LCM.
  void writeTum(std::ofstream& file, const std::string& key, const std::string& path,
                int64_t time_ns, const Eigen::Isometry3d& T);

  // Worker thread: the pose of a snapshot, published and written; a lost one is counted and
  // published too (the motion model's prediction), so listeners see every snapshot.
  void track(const TrackingResult& t, const Snapshot& s);

  lfslam::health_t health(double uptime_s, double pipeline_hz, double trigger_hz,
                          const std::string& state);

  // Main thread: health, systemd READY/STATUS/WATCHDOG, progress, and the stop request.
  void superviseUntilDone(std::atomic<bool>& stop_requested);

  void printSummary();

  SynchronizerStats replayCounts();

  DaemonOptions options_;
  std::string config_name_;
  // driver.kind replay: the recording (acquisition thread), its snapshots' counts in the
  // synchronizer's terms (for health), and the ones that did not fit the calibration.
  std::unique_ptr<ReplaySource> replay_;
  std::mutex replay_mutex_;
  SynchronizerStats replay_counts_;
  std::atomic<uint64_t> replay_mismatched_{0};
  std::atomic<bool> replay_failed_{false};
  const Calibration* calib_ = nullptr;  // the array's: the simulator's or a dataset's
  int reference_ = 0;
  std::unique_ptr<sim::Simulator> simulator_;  // driver sim
  Calibration calibration_;
  std::unique_ptr<SnapshotPipeline> pipeline_;  // segmentation, front-end, tracker, memory
  // Per-stage sums (worker thread only) for the summary, in kStageNames order.
  static constexpr const char* kStageNames[8] = {"segmentation",  "undistort+masks", "descriptors",
                                                 "support+prior", "dense",           "postprocess",
                                                 "refocus",       "tracking"};
  std::array<double, 8> stage_ms_{};
  LatencyHistogram latency_, stages_;       // per processed snapshot: trigger to publish, stages
  std::ofstream trajectory_, groundtruth_;  // TUM files (worker thread only)
  bool tum_failing_ = false;                // worker thread only
  Eigen::Isometry3d last_pose_ = Eigen::Isometry3d::Identity();
  int64_t last_pose_ns_ = 0;
  std::unique_ptr<LcmPublisher> publisher_;
  // Trigger, status and raw messages from the acquisition side; the raw frames it holds are
  // shared with the ring buffer's snapshots. After publisher_, which its sends use. Made with
  // the trigger: a source not on real time (an unpaced simulation) waits for the publisher
  // rather than lose statuses.
  std::unique_ptr<PublishQueue> acquisition_publish_;
  std::unique_ptr<RingBuffer<Snapshot>> ring_;
  std::unique_ptr<Synchronizer> sync_;
  std::unique_ptr<CameraMonitor> monitor_;
  DaemonCounters counters_;
  // The driver.kind's cameras (camera_drivers.h); after counters_ and monitor_, which its
  // camera-lost callback uses until it is gone.
  std::unique_ptr<CameraArray> array_;
  // trigger.source: after the cameras, which its software line and free-running master use.
  std::unique_ptr<AcquisitionTrigger> trigger_;
  std::vector<CameraStats> camera_stats_;  // at stop, for the summary
  struct Retry {
    Clock::time_point next{};         // no attempt before this
    std::chrono::seconds backoff{1};  // wait after the next failed attempt
  };
  std::vector<Retry> retries_;              // per camera, supervising thread only
  Clock::time_point next_exposure_sync_{};  // supervising thread only
  bool exposure_sync_failing_ = false;
  Clock::time_point started_;
  // Accumulated per-snapshot costs for the summary; each written by one thread only and read
  // after both threads joined.
  struct Overhead {
    int64_t sync_ns = 0;            // acquisition thread
    int64_t queue_ns = 0;           // worker: synchronizer emission to pop
    int64_t gather_publish_ns = 0;  // worker
    int64_t stage_ns = 0;           // worker: segmentation + front-end
  } overhead_;
  int64_t first_trigger_ns_ = 0;     // handleTrigger()'s thread only
  std::atomic<int64_t> stop_ns_{0};  // when SIGTERM/SIGINT was seen; 0: running
  // New snapshots are started until this long after the stop request (one more may be running).
  static constexpr int64_t kStopBudgetNs = 1'000'000'000;
  // Acquisition messages that may wait for the publishing thread: 0.8 s of triggers and
  // statuses at 10 Hz; recording raw, the frames of at most 8 snapshots (47 MB in colour).
  static constexpr size_t kAcquisitionPublishCapacity = 16;
  std::atomic<bool> acquisition_done_{false}, worker_done_{false}, stalled_release_{false};
};

}  // namespace lfslam
