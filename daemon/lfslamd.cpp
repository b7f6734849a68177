// SPDX-License-Identifier: GPL-3.0-or-later
// lfslamd: trigger -> cameras -> synchronizer -> ring buffer -> pipeline -> LCM, as a
// systemd-notify service. Threads: acquisition (trigger, cameras, synchronizer), pipeline
// worker, and the main thread (signals, health, systemd).
#include <signal.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "daemon/camera_monitor.h"
#include "daemon/daemon_options.h"
#include "daemon/latency_histogram.h"
#include "daemon/lcm_publisher.h"
#include "daemon/publish_queue.h"
#include "daemon/replay_source.h"
#include "drivers/aravis/aravis_array.h"
#include "drivers/fake/fake_trigger.h"
#include "drivers/fake/simulated_array.h"
#include "drivers/free_run_trigger.h"
#include "drivers/gpio/gpio_trigger.h"
#include "drivers/sim/simulator.h"
#include "drivers/synchronizer.h"
#include "pipeline/core/clock.h"
#include "pipeline/core/ring_buffer.h"
#include "pipeline/frontend/light_field_frontend.h"
#include "pipeline/segmentation/segmenter_factory.h"
#include "pipeline/snapshot/snapshot_pipeline.h"
#include "pipeline/tracking/rgbd_tracker.h"

namespace lfslam {
namespace {

using Clock = std::chrono::steady_clock;

constexpr const char* kUsage =
    R"(usage: lfslamd --config FILE [--set KEY=VALUE]... [--duration SECONDS] [--max-snapshots N]
       lfslamd --check-config FILE [--set KEY=VALUE]...
                                        validate a config and the files it names (the
                                        segmentation model, mask folders) and exit (0: good,
                                        2: bad)
       lfslamd --print-default-config   print a complete commented config
  --set KEY=VALUE   override a key of the config file, e.g. --set segmentation.kind=dnn
)";

// Log lines: journald reads the <N> priority prefix when stderr is not a terminal.
bool g_tty = false;
void logLine(const char* prio, const std::string& text) {
  if (g_tty) {
    std::fprintf(stderr, "\rlfslamd: %s\n", text.c_str());
  } else {
    std::fprintf(stderr, "%slfslamd: %s\n", prio, text.c_str());
  }
}

struct Counters {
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

sim::SimulatorOptions simulatorOptions(const DriverOptions& d) {
  if (!d.sim_config.empty()) {
    ConfigReader cfg = ConfigReader::loadFile(d.sim_config);
    return sim::readSimulatorOptions(cfg);
  }
  try {
    return sim::presetOptions(d.sim_preset);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(std::string("driver.sim_preset: ") + e.what());
  }
}

// driver.kind replay: why a recorded snapshot does not fit the calibration ("": it fits).
std::string snapshotMismatch(const Snapshot& s, const Calibration& calib) {
  if (static_cast<int>(s.frames.size()) != calib.size())
    return std::to_string(s.frames.size()) + " cameras, but the calibration has " +
           std::to_string(calib.size());
  auto size = [](const cv::Mat& m) {
    return std::to_string(m.cols) + "x" + std::to_string(m.rows);
  };
  for (const Frame& f : s.frames) {
    const cv::Size want = calib.camera(f.camera).resolution;
    if (!f.image.empty() && f.image.size() != want)
      return "camera " + std::to_string(f.camera) + "'s image is " + size(f.image) +
             ", but the calibration's is " + std::to_string(want.width) + "x" +
             std::to_string(want.height);
    if (!f.truth_mask.empty() && !f.image.empty() && f.truth_mask.size() != f.image.size())
      return "camera " + std::to_string(f.camera) + "'s mask is " + size(f.truth_mask) +
             ", its image " + size(f.image);
  }
  return "";
}

// Opens driver.replay.source and checks its first snapshot against the calibration (a dataset's
// own, else the simulator config's); throws ConfigError naming the config, the file and why.
std::unique_ptr<ReplaySource> openReplay(const DaemonOptions& o, const std::string& config_name,
                                         const Calibration& sim_calibration) {
  const ReplayOptions& r = o.driver.replay;
  const std::string channel = r.channel.empty() ? rawChannel(o.lcm) : r.channel;
  std::unique_ptr<ReplaySource> source;
  try {
    source = std::make_unique<ReplaySource>(r.source, channel);
  } catch (const ReplayError& e) {
    throw ConfigError(config_name + ": driver.replay.source: " + e.what());
  }
  const Calibration& calib = source->calibration() ? *source->calibration() : sim_calibration;
  const std::string bad = snapshotMismatch(source->first(), calib);
  if (!bad.empty())
    throw ConfigError(
        config_name + ": driver.replay.source: " + r.source + ": snapshot " +
        std::to_string(source->first().seq) + " has " + bad +
        (source->calibration() ? "" : " (the simulator config must be the recording's)"));
  return source;
}

// trigger.source software: the pulse scheduler's "line" is a TriggerSoftware command (on the
// master, or on every camera of the aravis_fake profile; the array serialises it with a
// camera's reconnect()). A command that fails (a lost camera) is counted and logged when that
// starts, and pulsing goes on, so that the array comes back by itself; the pulse's snapshot then
// lacks those frames, which the synchronizer counts.
class SoftwareTriggerLine : public OutputLine {
 public:
  explicit SoftwareTriggerLine(AravisCameraArray& array) : array_(array) {}
  void set(bool active) override {
    if (!active) return;
    std::string error;
    const bool sent = array_.triggerSoftware(&error);
    if (!sent && !failing_) logLine(SD_WARNING, "software trigger failed: " + error);
    if (sent && failing_) logLine(SD_NOTICE, "software trigger: commands accepted again");
    failing_ = !sent;
    if (!sent) ++failures_;
  }
  /// Commands that did not go out.
  uint64_t failures() const { return failures_.load(); }

 private:
  AravisCameraArray& array_;
  bool failing_ = false;  // the pulse thread only
  std::atomic<uint64_t> failures_{0};
};

class Daemon {
 public:
  Daemon(DaemonOptions options, const std::string& config_name)
      : options_(std::move(options)), config_name_(config_name) {
    // The cameras' calibration: the simulator's, the configured camchain (aravis, and replays
    // that name one), or a replayed dataset's own.
    if (options_.driver.kind == "aravis" || !options_.driver.calibration.empty()) {
      calibration_ = Calibration::loadKalibr(options_.driver.calibration);  // checked already
    } else {
      simulator_ = std::make_unique<sim::Simulator>(simulatorOptions(options_.driver));
      calibration_ = simulator_->calibration();
    }
    if (options_.driver.kind == "replay") {
      replay_ = openReplay(options_, config_name_, calibration_);
      // The recording's snapshots bypass the trigger: a robot's config replays as it is, without
      // opening its trigger line.
      options_.trigger.source = "fake";
    }
    const bool dataset = replay_ && replay_->calibration();
    if (dataset) calibration_ = *replay_->calibration();
    const Calibration& calib = calibration_;
    calib_ = &calibration_;
    reference_ = options_.pipeline.reference_camera >= 0 ? options_.pipeline.reference_camera
                 : dataset                               ? replay_->reference()
                 : simulator_                            ? simulator_->referenceCamera()
                                                         : calib.size() / 2;
    if (reference_ >= calib.size())
      throw ConfigError(
          config_name_ + ": pipeline.reference_camera: " + std::to_string(reference_) +
          " is not a camera of the array (" + std::to_string(calib.size()) + " cameras)");
    SnapshotPipelineOptions po;
    FrontEndOptions& fo = po.frontend;
    fo.depth = options_.depth;
    fo.backend =
        options_.pipeline.backend == "cpu" ? ComputeBackend::kCpu : ComputeBackend::kOpenCl;
    po.auto_backend = options_.pipeline.backend == "auto";
    fo.compute.device = options_.pipeline.device;
    fo.refocus = options_.pipeline.mode == "focal_plane" ? RefocusMode::kFocalPlane
                                                         : RefocusMode::kSeeThrough;
    fo.focal_depth_m = options_.pipeline.focal_depth_m;
    fo.visibility_test = options_.pipeline.visibility_test;
    fo.visibility_margin = static_cast<float>(options_.pipeline.visibility_margin);
    po.segmentation = options_.segmentation;
    po.tracking = options_.tracking.enabled;
    po.tracker = options_.tracking.tracker;
    // The daemon never asks for the whole trajectory: without it the tracker's memory is the
    // bounded map alone.
    po.tracker.keep_trajectory = false;
    // The memory needs the tracked poses.
    po.memory = options_.pipeline.memory && options_.tracking.enabled;
    po.memory_options.keyframe_interval_s = options_.pipeline.memory_keyframe_interval_s;
    po.memory_options.forget_lost_s = options_.pipeline.memory_forget_lost_s;
    po.memory_options.keyframes = options_.pipeline.memory_keyframes;
    pipeline_ = std::make_unique<SnapshotPipeline>(calib, reference_, po);
    if (options_.tracking.enabled) {
      openTum(options_.tracking.trajectory, "tracking.trajectory", trajectory_);
      openTum(options_.tracking.groundtruth, "tracking.groundtruth", groundtruth_);
    }
    logLine(SD_INFO, "pipeline: " + options_.pipeline.mode + " on " +
                         (po.auto_backend && pipeline_->backendChoice().empty()
                              ? "OpenCL (" + pipeline_->frontend().backendName() +
                                    ") or the CPU, the faster over the first snapshots"
                              : pipeline_->frontend().backendName()) +
                         ", segmentation " + pipeline_->segmenter().name());
    if (!pipeline_->backendChoice().empty())
      logLine(SD_INFO, "pipeline.backend auto: " + pipeline_->backendChoice());
    publisher_ = std::make_unique<LcmPublisher>(options_.lcm);
    // A replay waits for room and must lose nothing: first in, first out whatever the config.
    ring_ = std::make_unique<RingBuffer<Snapshot>>(
        options_.pipeline.queue_capacity,
        replay_ ? OverflowPolicy::kDropOldest : options_.pipeline.overflow);
    const int64_t period_ns = static_cast<int64_t>(1e9 / options_.trigger.rate_hz);
    SynchronizerOptions so;
    so.cameras = calib.size();
    so.period_ns = period_ns;
    so.late_after_periods = options_.sync.late_after_periods;
    so.deadline_periods = options_.sync.deadline_periods;
    so.timestamp_tolerance_ns = static_cast<int64_t>(options_.sync.timestamp_tolerance_ms * 1e6);
    // Called on a camera's stream thread: the status (and the raw frames, when recording) go
    // to the publishing thread, which shares the images; the snapshot goes on at once.
    sync_ = std::make_unique<Synchronizer>(so, [this](Snapshot&& s) {
      s.assembled_ns = monotonicNs();
      acquisition_publish_.post([this, copy = s] {
        publisher_->publishSnapshot(copy);
        if (options_.lcm.publish_raw) publisher_->publishRaw(copy);
      });
      ring_->push(std::move(s));
    });
    if (options_.driver.kind == "aravis") {
      makeAravisArray(calib.size(), period_ns);
    } else {
      SimulatedArrayOptions ao;
      ao.cameras = calib.size();
      ao.first_frame_id = options_.driver.first_frame_id;
      ao.seed = options_.driver.seed;
      ao.faults = options_.driver.faults;
      ao.render = simulator_ != nullptr;  // a replay with its own camchain has no simulator
      array_ = std::make_unique<SimulatedArray>(simulator_.get(), ao);
      std::vector<std::string> names;
      for (int k = 0; k < calib.size(); ++k) names.push_back(array_->cameraName(k));
      makeMonitor(std::move(names));
    }
    makeTrigger();
  }

  int run(std::atomic<bool>& stop_requested) {
    started_ = Clock::now();
    if (free_run_) {
      // Before the cameras, so that the master's first frames already make triggers.
      // Its events are handled in the master's stream thread, before the master's frame goes
      // to the synchronizer: the frame must find its trigger already open.
      free_run_->start(options_.trigger.rate_hz, [this](const TriggerEvent& e) {
        if (!triggers_done_ && !handleTrigger(e)) triggers_done_ = true;
      });
      logLine(SD_INFO, "trigger: " + free_run_->name() + ", its frames are the triggers");
    }
    camerasArray().start([this](RawFrame&& f) {
      monitor_->onFrame(f, monotonicNs());
      if (free_run_) {
        free_run_->route(std::move(f), [this](RawFrame&& g) { sync_->onFrame(std::move(g)); });
      } else {
        sync_->onFrame(std::move(f));
      }
    });
    if (pulse_) {
      // The pulse thread only queues; the cameras and the synchronizer run in acquire().
      pulse_->start(options_.trigger.rate_hz,
                    [this](const TriggerEvent& e) { trigger_events_.push(e); });
      if (!pulse_->priorityWarning().empty()) logLine(SD_WARNING, pulse_->priorityWarning());
      const std::string priority =
          pulse_->realtime()
              ? "SCHED_FIFO " + std::to_string(options_.trigger.gpio.realtime_priority)
              : "normal priority";
      char rate[32];
      std::snprintf(rate, sizeof rate, " at %g Hz, ", options_.trigger.rate_hz);
      logLine(SD_INFO, "trigger: " + pulse_->name() + rate + priority);
    } else if (fake_) {
      trigger_->start(options_.trigger.rate_hz, [](const TriggerEvent&) {});
    }
    if (replay_)
      logLine(SD_INFO, "replay: " + replay_->describe() + ", pace " + options_.driver.replay.pace);
    std::thread acquisition([&] { replay_ ? replayAll(stop_requested) : acquire(stop_requested); });
    std::thread worker([&] { process(); });
    superviseUntilDone(stop_requested);
    acquisition.join();
    worker.join();
    acquisition_publish_.finish();  // what acquisition made is sent before the last health
    trigger_->stop();
    if (aravis_) camera_stats_ = aravis_->stats();  // Aravis' counters go with the streams
    camerasArray().stop();
    // A last health message, so that a recording ends with the final counts.
    publisher_->publishHealth(
        health(std::chrono::duration<double>(Clock::now() - started_).count(), 0, 0, "stopped"));
    printSummary();
    // A trigger line that failed is a hardware fault: exit non-zero so that systemd restarts.
    return (pulse_ && !pulse_->error().empty()) || replay_failed_ ? 1 : 0;
  }

 private:
  void makeMonitor(std::vector<std::string> names) {
    // A trigger slower than 1 Hz must not make every camera "silent" between its frames.
    // A replay waits for the pipeline by design: no camera of it is ever "silent".
    const double silent_s =
        options_.driver.kind == "replay"
            ? 1e9
            : std::max(options_.sync.silent_after_s, 3.0 / options_.trigger.rate_hz);
    monitor_ =
        std::make_unique<CameraMonitor>(std::move(names), static_cast<int64_t>(silent_s * 1e9));
  }

  // The trigger.source: the fake virtual clock (driver sim), or for the cameras a GPIO line,
  // TriggerSoftware commands on the same pulse scheduler, or the free-running master's frames.
  void makeTrigger() {
    const TriggerOptions& t = options_.trigger;
    if (t.source == "gpio") {
      // Opens and holds the line now: a missing chip or a busy line fails the start.
      auto gpio = std::make_unique<GpioTrigger>(t.gpio);
      pulse_ = gpio.get();
      trigger_ = std::move(gpio);
    } else if (t.source == "software") {
      const int master = options_.driver.aravis.master;
      auto line = std::make_unique<SoftwareTriggerLine>(*aravis_);
      software_line_ = line.get();
      auto software = std::make_unique<GpioTrigger>(
          std::move(line), "software:" + aravis_->cameraName(master), t.gpio);
      pulse_ = software.get();
      trigger_ = std::move(software);
    } else if (t.source == "free_run") {
      FreeRunTriggerOptions fo = t.free_run;
      fo.master = options_.driver.aravis.master;
      fo.master_name = aravis_->cameraName(fo.master);
      auto free_run = std::make_unique<FreeRunTrigger>(fo);
      free_run_ = free_run.get();
      trigger_ = std::move(free_run);
    } else {
      FakeTriggerOptions to;
      to.virtual_clock = true;
      to.start_ns = monotonicNs();
      auto fake = std::make_unique<FakeTrigger>(to);
      fake_ = fake.get();
      trigger_ = std::move(fake);
    }
  }

  // driver.kind aravis: opens and configures the cameras now, so that a missing camera or a
  // feature it lacks fails the start.
  void makeAravisArray(int calibrated, int64_t period_ns) {
    AravisArrayOptions ao = options_.driver.aravis;
    if (static_cast<int>(ao.cameras.size()) != calibrated)
      throw ConfigError(config_name_ +
                        ": driver.aravis.cameras: " + std::to_string(ao.cameras.size()) +
                        " cameras, but the calibration has " + std::to_string(calibrated));
    ao.frame_rate_hz = 1e9 / static_cast<double>(period_ns);
    ao.on_camera_lost = [this, names = ao.cameras](int camera) {
      const std::string text = "camera " + names[static_cast<size_t>(camera)] + ": control lost";
      counters_.error(text);
      logLine(SD_ERR, text);
      monitor_->onLost(camera);
    };
    makeMonitor(ao.cameras);  // before the cameras, whose loss callback counts into it
    aravis_ = std::make_unique<AravisCameraArray>(ao);
    logLine(SD_INFO, "cameras: " + std::to_string(aravis_->size()) + " on Aravis, master " +
                         aravis_->cameraName(ao.master));
  }
  // Reopens lost cameras from the supervising thread (which owns the array), backing off from 1 s
  // to 30 s between failed attempts; the synchronizer re-learns a reopened camera's ids.
  void reconnectLostCameras(Clock::time_point now) {
    const std::vector<AravisCameraStats> stats = aravis_->stats();
    retries_.resize(stats.size());
    for (size_t i = 0; i < stats.size(); ++i) {
      Retry& r = retries_[i];
      const int camera = static_cast<int>(i);
      if (!stats[i].control_lost && aravis_->device(camera) != nullptr) {
        r = Retry{};
        continue;
      }
      if (now < r.next) continue;
      std::string error;
      if (aravis_->reconnect(camera, &error)) {
        sync_->rearm(camera);
        if (free_run_ && camera == options_.driver.aravis.master) free_run_->rearm();
        syncExposure(now, /*force=*/true);  // a reopened camera starts at exposure_us
        monitor_->onReconnected(camera);
        logLine(SD_NOTICE, "camera " + aravis_->cameraName(camera) + ": reconnected");
        r = Retry{};
      } else {
        logLine(SD_WARNING,
                error + " (next attempt in " + std::to_string(r.backoff.count()) + " s)");
        r.next = now + r.backoff;
        r.backoff = std::min(r.backoff * 2, std::chrono::seconds(30));
      }
    }
  }
  // driver.aravis.exposure_mode master_auto: the master exposes automatically and the slaves
  // get its exposure and gain every exposure_sync_period_s (supervising thread).
  void syncExposure(Clock::time_point now, bool force = false) {
    const AravisArrayOptions& a = options_.driver.aravis;
    if (a.exposure_mode != AravisExposureMode::kMasterAuto) return;
    if (!force && now < next_exposure_sync_) return;
    next_exposure_sync_ = now + std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(a.exposure_sync_period_s));
    std::string error;
    const bool synced = aravis_->syncExposure(&error);
    if (!synced && !exposure_sync_failing_)
      logLine(SD_WARNING, "exposure sync: " + error + " (retrying every period)");
    exposure_sync_failing_ = !synced;
  }

  CameraArray& camerasArray() {
    return aravis_ ? static_cast<CameraArray&>(*aravis_) : static_cast<CameraArray&>(*array_);
  }

  // One trigger event: counted, published and opened in the synchronizer; false (and nothing
  // done) once run.max_snapshots or run.duration_s is reached. Called by one thread only: the
  // acquisition thread, or with free_run the master camera's stream thread.
  bool handleTrigger(const TriggerEvent& e) {
    if (counters_.triggers == 0) first_trigger_ns_ = e.time_ns;
    const int64_t max = options_.run.max_snapshots;
    const double duration = options_.run.duration_s;
    if (max > 0 && static_cast<int64_t>(e.seq) >= max) return false;
    if (duration > 0 && (e.time_ns - first_trigger_ns_) >= duration * 1e9) return false;
    ++counters_.triggers;
    acquisition_publish_.post([this, e] { publisher_->publishTrigger(e); });
    // The cameras' rendering is the simulated exposure, not overhead: time the
    // synchronizer's share of the acquisition thread on its own.
    const int64_t t0 = monotonicNs();
    sync_->onTrigger(e);
    const int64_t t1 = monotonicNs();
    if (array_) array_->onTrigger(e);  // real cameras are wired to the trigger line
    const int64_t t2 = monotonicNs();
    sync_->advanceTo(e.time_ns);
    overhead_.sync_ns += (t1 - t0) + (monotonicNs() - t2);
    return true;
  }

  // Acquisition: step the trigger; the simulated cameras are wired to it; the synchronizer
  // assembles and emits snapshots into the ring buffer (which never blocks this thread).
  void acquire(std::atomic<bool>& stop_requested) {
    const int64_t period_ns = static_cast<int64_t>(1e9 / options_.trigger.rate_hz);
    try {
      while (!stop_requested) {
        TriggerEvent e;
        if (fake_) {
          // Paced on real time, a pulse the simulated cameras could not take on time fires
          // late, with the time it fired, as a hardware trigger's would: the trigger-to-publish
          // latency is then the real one, not one that grows with the simulator's lag.
          e = options_.trigger.realtime ? fake_->step(monotonicNs()) : fake_->step();
        } else if (free_run_) {
          // The master's stream thread handles its own events (see run()); wait for the end.
          if (triggers_done_) break;
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
          free_run_->release(monotonicNs(), [this](RawFrame&& g) { sync_->onFrame(std::move(g)); });
          continue;
        } else {
          const std::optional<TriggerEvent> next =
              trigger_events_.pop(std::chrono::milliseconds(100));
          if (!next) {
            if (pulse_ && !pulse_->error().empty()) throw std::runtime_error(pulse_->error());
            continue;
          }
          e = *next;
        }
        if (!handleTrigger(e)) break;
        if (fake_ && options_.trigger.realtime) {
          // Until the next pulse (its time is on CLOCK_MONOTONIC), the simulated frames are
          // delivered when they arrive (driver latency after their trigger), as real cameras'
          // are, not held until the next pulse.
          // Once this pulse's frames are out, the next pulse's images are rendered ahead.
          const int64_t next_ns = e.time_ns + period_ns;
          bool rendered_ahead = false;
          for (int64_t now = monotonicNs(); now < next_ns; now = monotonicNs()) {
            if (array_) array_->drain(now);
            if (array_ && !rendered_ahead && array_->framesInFlight() == 0) {
              array_->renderAhead(e.seq + 1);
              rendered_ahead = true;
              continue;
            }
            std::this_thread::sleep_for(
                std::chrono::nanoseconds(std::min<int64_t>(next_ns - now, kDeliveryPollNs)));
          }
        }
      }
      // Let every frame in flight arrive, then emit what is still open.
      const int64_t end = (fake_ ? fake_->now() : monotonicNs()) +
                          static_cast<int64_t>(options_.sync.deadline_periods * period_ns) +
                          period_ns;
      if (array_) {
        array_->drain(end);
      } else {
        std::this_thread::sleep_for(std::chrono::nanoseconds(end - monotonicNs()));
      }
      sync_->advanceTo(end);
      sync_->flush();
    } catch (const std::exception& e) {
      counters_.error(std::string("acquisition: ") + e.what());
      logLine(SD_ERR, std::string("acquisition failed: ") + e.what());
    }
    acquisition_done_ = true;
    ring_->close();
  }

  // driver.kind replay: the recording's snapshots into the ring buffer as they were recorded
  // (no trigger, cameras or synchronizer), waiting for room so that nothing drops, and with
  // pace original for the recorded spacing of their triggers. A snapshot that does not fit the
  // calibration is counted and skipped, like a malformed event.
  void replayAll(std::atomic<bool>& stop_requested) {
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
          std::this_thread::sleep_until(
              std::min(due, Clock::now() + std::chrono::milliseconds(50)));
        ++replayed;
        for (const Frame& f : s->frames)
          if (!f.image.empty()) monitor_->onFrame(f.camera, f.buffer_status == 0, monotonicNs());
        {
          std::lock_guard lock(replay_mutex_);
          ++replay_counts_.snapshots;
          if (s->complete()) ++replay_counts_.complete;
          for (const Frame& f : s->frames)
            ++replay_counts_.problems[static_cast<size_t>(f.problem)];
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

  void printReplaySummary() {
    const ReplayStats& rs = replay_->stats();
    std::printf("  replay              %s: %" PRIu64 " snapshots, %" PRIu64
                " events on other channels, malformed %" PRIu64
                "%s, not fitting the calibration "
                "%" PRIu64 "%s%s\n",
                replay_->describe().c_str(), rs.snapshots, rs.other_events, rs.malformed,
                rs.truncated ? " (truncated)" : "", static_cast<uint64_t>(replay_mismatched_),
                rs.last_problem.empty() ? "" : "; last: ", rs.last_problem.c_str());
  }

  // Pipeline worker: one snapshot at a time through the stages, then publish.
  void process() {
    while (true) {
      std::optional<Snapshot> s = ring_->pop(std::chrono::milliseconds(100));
      if (!s) {
        if (acquisition_done_ && ring_->stats().depth == 0) break;
        continue;
      }
      // After SIGTERM, queued snapshots are still processed while that fits the stop budget
      // (lfslamd promises to exit within 2 s); later ones are dropped and counted as drops.
      const int64_t stop_ns = stop_ns_.load();
      if (stop_ns > 0 && monotonicNs() - stop_ns > kStopBudgetNs) {
        ++counters_.dropped_at_stop;
        continue;
      }
      if (options_.pipeline.stall_after >= 0 &&
          counters_.processed >= static_cast<uint64_t>(options_.pipeline.stall_after)) {
        // Fault injection: hang like a wedged stage would, until asked to stop.
        while (!stalled_release_) std::this_thread::sleep_for(std::chrono::milliseconds(20));
        break;
      }
      try {
        processOne(*s);
      } catch (const std::exception& e) {
        counters_.error(std::string("pipeline: ") + e.what());
        logLine(SD_WARNING, "snapshot " + std::to_string(s->seq) + ": " + e.what());
      }
      ++counters_.processed;
    }
    ring_->close();  // a stalled worker left early: a waiting replay must not wait for it
    worker_done_ = true;
  }

  void processOne(const Snapshot& s) {
    const int64_t popped_ns = monotonicNs();
    const auto t0 = Clock::now();
    const SnapshotResult result = pipeline_->process(s);
    if (result.backend_chosen)
      logLine(SD_INFO, "pipeline.backend auto: " + pipeline_->backendChoice());
    const FrontEndOutput& out = result.frontend;
    const auto t3 = Clock::now();
    for (int i = 0; i < kFrontEndConditionCount; ++i)
      if (out.conditions & (1u << i)) ++counters_.conditions[static_cast<size_t>(i)];
    countMaskAgreement(s, result.dynamic_probability);
    if (out.conditions & kReferenceMissing) {
      // Nothing to show for this snapshot; counted above and in the health message.
    } else {
      if (options_.lcm.publish_reference) publisher_->publishImage("REFERENCE", out.reference, s);
      publisher_->publishImage("REFOCUSED", out.refocused, s);
      if (options_.lcm.publish_depth) publisher_->publishDepth("DEPTH", out.depth, s);
    }
    const auto t4 = Clock::now();
    if (result.tracked) track(result.tracking, s);
    auto ms = [](auto a, auto b) {
      return std::chrono::duration<double, std::milli>(b - a).count();
    };
    const FrontEndTimings& ft = out.timings;
    const SnapshotTimings& pt = result.timings;
    const double total = ms(t0, t4);  // the pipeline (tracking included) and publishing
    const double latency_ms = (monotonicNs() - s.trigger_time_ns) / 1e6;
    publisher_->publishTimings(s,
                               {{"gather", pt.gather},
                                {"segmentation", pt.segmentation},
                                {"memory", pt.memory},
                                {"undistort", ft.undistort},
                                {"masks", ft.masks},
                                {"descriptors", ft.descriptors},
                                {"support", ft.support},
                                {"prior", ft.prior},
                                {"dense", ft.dense},
                                {"postprocess", ft.postprocess},
                                {"refocus", ft.refocus},
                                {"publish", ms(t3, t4)},
                                {"tracking", pt.tracking}},
                               total, latency_ms);
    // The skeleton's own cost per snapshot, stages excluded: waiting in the ring buffer,
    // gathering, publishing (encode + send), and the synchronizer (timed in acquire()).
    const double stages_ms = pt.segmentation + pt.memory + ft.total() + pt.tracking;
    latency_.add(latency_ms);
    stages_.add(stages_ms);
    overhead_.queue_ns += s.assembled_ns > 0 ? popped_ns - s.assembled_ns : 0;
    overhead_.gather_publish_ns += static_cast<int64_t>((pt.gather + ms(t3, t4)) * 1e6);
    overhead_.stage_ns += static_cast<int64_t>(stages_ms * 1e6);
    const std::array<double, 8> stage = {
        pt.segmentation, ft.undistort + ft.masks, ft.descriptors, ft.support + ft.prior,
        ft.dense,        ft.postprocess,          ft.refocus,     pt.tracking};
    for (size_t i = 0; i < stage_ms_.size(); ++i) stage_ms_[i] += stage[i];
  }

  // The simulated array's frames carry the true people: how well the segmenter found them (all
  // views, its thresholded probabilities), for the summary and health.
  void countMaskAgreement(const Snapshot& s, const std::vector<cv::Mat>& probability) {
    for (size_t k = 0; k < s.frames.size() && k < probability.size(); ++k) {
      const Frame& f = s.frames[k];
      if (f.truth_mask.empty() || f.image.empty()) continue;
      const cv::Mat truth = f.truth_mask > 0;
      const cv::Mat& p = probability[k];
      const cv::Mat found = !p.empty() && p.size() == truth.size()
                                ? dynamicMask(p, options_.segmentation.threshold)
                                : cv::Mat::zeros(truth.size(), CV_8UC1);
      counters_.mask_intersection += static_cast<uint64_t>(cv::countNonZero(truth & found));
      counters_.mask_union += static_cast<uint64_t>(cv::countNonZero(truth | found));
    }
  }

  /// Mask IoU against the simulator's truth so far, per mille; -1 without truth.
  int64_t maskIouPermille() const {
    if (counters_.mask_union == 0) return -1;
    return static_cast<int64_t>(1000.0 * counters_.mask_intersection / counters_.mask_union);
  }

  static void openTum(const std::string& path, const std::string& key, std::ofstream& file) {
    if (path.empty()) return;
    file.open(path);
    if (!file) throw ConfigError(key + ": " + path + ": cannot write the file");
    file << "# lfslamd: reference camera to world, t tx ty tz qx qy qz qw\n"
         << std::fixed << std::setprecision(9);
  }

  // One TUM line, flushed so that a full disk shows now: a line that cannot be written is
  // counted and reported (once until writing works again); the poses still go out on LCM.
  void writeTum(std::ofstream& file, const std::string& key, const std::string& path,
                int64_t time_ns, const Eigen::Isometry3d& T) {
    if (!file.is_open()) return;
    const Eigen::Vector3d p = T.translation();
    const Eigen::Quaterniond q(T.rotation());
    errno = 0;
    file << time_ns * 1e-9 << ' ' << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << q.x() << ' '
         << q.y() << ' ' << q.z() << ' ' << q.w() << '\n'
         << std::flush;
    if (file) {
      if (tum_failing_) logLine(SD_NOTICE, key + ": " + path + ": writing again");
      tum_failing_ = false;
      return;
    }
    file.clear();
    ++counters_.tum_lines_lost;
    if (!tum_failing_) {
      const std::string text = key + ": " + path + ": write failed (" +
                               (errno ? std::strerror(errno) : "I/O error") +
                               "); lines are lost until it works again, poses still published";
      counters_.error(text);
      logLine(SD_ERR, text);
    }
    tum_failing_ = true;
  }

  // Worker thread: the pose of a snapshot, published and written; a lost one is counted and
  // published too (the motion model's prediction), so listeners see every snapshot.
  void track(const TrackingResult& t, const Snapshot& s) {
    ++counters_.tracking[static_cast<size_t>(t.state)];
    if (t.loop_detected) ++counters_.loops_detected;
    // From the result, not stats(): that would wait for the new keyframe's mapping, which runs
    // beside the next snapshot's front-end.
    counters_.keyframes_culled = static_cast<uint64_t>(t.keyframes_culled);
    counters_.map_keyframes = t.keyframes;
    counters_.map_points = t.map_points;
    if (t.loop_closed) {
      ++counters_.loops_closed;
      logLine(SD_INFO,
              "tracking: loop closed (in effect from snapshot " + std::to_string(s.seq) + ")");
    }
    Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
    if (last_pose_ns_ > 0 && s.trigger_time_ns > last_pose_ns_)
      velocity = (t.T_world_camera.translation() - last_pose_.translation()) /
                 ((s.trigger_time_ns - last_pose_ns_) * 1e-9);
    last_pose_ = t.T_world_camera;
    last_pose_ns_ = s.trigger_time_ns;
    publisher_->publishPose("POSE", t.T_world_camera, velocity, s);
    if (t.state == TrackingState::kLost) return;  // the file holds found poses only
    writeTum(trajectory_, "tracking.trajectory", options_.tracking.trajectory, s.trigger_time_ns,
             t.T_world_camera);
    if (groundtruth_.is_open() && simulator_) {
      const int index =
          static_cast<int>(s.seq % static_cast<uint64_t>(simulator_->snapshotCount()));
      writeTum(groundtruth_, "tracking.groundtruth", options_.tracking.groundtruth,
               s.trigger_time_ns, simulator_->cameraPose(index, reference_));
    }
  }

  lfslam::health_t health(double uptime_s, double pipeline_hz, double trigger_hz,
                          const std::string& state) {
    const SynchronizerStats ss = replay_ ? replayCounts() : sync_->stats();
    const RingBufferStats rs = ring_->stats();
    lfslam::health_t h{};
    h.utime = monotonicNs() / 1000;
    h.uptime_s = uptime_s;
    h.state = state;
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
    h.acquisition_messages_dropped = static_cast<int64_t>(acquisition_publish_.dropped());
    for (int i = 0; i < kFrontEndConditionCount; ++i) {
      h.condition.push_back(conditionName(i));
      h.condition_count.push_back(
          static_cast<int64_t>(counters_.conditions[static_cast<size_t>(i)]));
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
        h.condition_count.push_back(
            static_cast<int64_t>(counters_.tracking[static_cast<size_t>(t)]));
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
    if (software_line_) h.trigger_overruns += static_cast<int64_t>(software_line_->failures());
    h.cameras = monitor_->health(
        monotonicNs(), aravis_ && camera_stats_.empty() ? aravis_->stats() : camera_stats_);
    h.ncameras = static_cast<int32_t>(h.cameras.size());
    std::lock_guard lock(counters_.error_mutex);
    h.last_error = counters_.last_error;
    return h;
  }

  // Main thread: health, systemd READY/STATUS/WATCHDOG, progress, and the stop request.
  void superviseUntilDone(std::atomic<bool>& stop_requested) {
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
      if (aravis_ && !stop_requested) {
        reconnectLostCameras(now);
        syncExposure(now);
      }
      // Once acquisition has ended (run.max_snapshots, a replay's end) no camera is expected to
      // deliver: the last states stand.
      if (!stop_requested && !acquisition_done_) {
        std::vector<bool> lost;
        if (aravis_)
          for (const AravisCameraStats& c : aravis_->stats()) lost.push_back(c.control_lost);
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
        if (g_tty) std::fprintf(stderr, "\rlfslamd: %s   ", status);
      }
    }
    if (!stopping) sd_notify(0, "STOPPING=1");
  }

  void printSummary() {
    const lfslam::health_t h = health(0, 0, 0, "stopped");
    std::printf("lfslamd summary\n");
    std::printf("  triggers            %" PRId64 "\n", h.triggers);
    std::printf("  snapshots           %" PRId64 " (complete %" PRId64 ", incomplete %" PRId64
                ")\n",
                h.snapshots, h.complete, h.incomplete);
    for (int i = 0; i < h.ncauses; ++i)
      std::printf("    frames %-12s %" PRId64 "\n", h.cause[static_cast<size_t>(i)].c_str(),
                  h.cause_count[static_cast<size_t>(i)]);
    std::printf("  frames after deadline %" PRId64 "\n", h.frames_after_deadline);
    const SynchronizerStats ss = sync_->stats();
    std::printf("  frames unmatched    %" PRIu64
                " (no trigger fits them), cameras re-armed %" PRIu64 ", triggers ignored %" PRIu64
                "\n",
                ss.frames_unmatched, ss.rearms, ss.triggers_ignored);
    std::printf("  dropped (ring buffer) %" PRId64 " (of them at stop: %" PRIu64
                ", skipped for a newer snapshot: %" PRId64 ")\n",
                h.dropped_by_ring_buffer, counters_.dropped_at_stop.load(), h.skipped_for_newer);
    std::printf("  processed           %" PRId64 "\n", h.processed);
    for (int i = 0; i < h.nconditions; ++i)
      if (h.condition_count[static_cast<size_t>(i)] > 0)
        std::printf("    snapshots %-20s %" PRId64 "\n",
                    h.condition[static_cast<size_t>(i)].c_str(),
                    h.condition_count[static_cast<size_t>(i)]);
    std::printf("  errors              %" PRId64 "%s%s\n", h.errors,
                h.last_error.empty() ? "" : ", last: ", h.last_error.c_str());
    std::printf("  lcm send failures   %" PRIu64
                ", acquisition messages dropped (publishing behind) %" PRIu64 "\n",
                publisher_->failures(), acquisition_publish_.dropped());
    std::printf("  trigger             %s, overruns %" PRIu64
                ", pulses dropped (acquisition behind) %" PRIu64 "\n",
                h.trigger.c_str(), static_cast<uint64_t>(h.trigger_overruns),
                trigger_events_.stats().dropped);
    if (fake_ && options_.trigger.realtime)
      std::printf("    pulses fired late (the simulated cameras behind the trigger) %" PRIu64 "\n",
                  fake_->latePulses());
    if (replay_) printReplaySummary();
    for (const lfslam::camera_health_t& c : h.cameras) {
      std::printf("  camera %-12s %s, frames %" PRId64 " (bad %" PRId64 "), silent %" PRId64
                  "x, lost %" PRId64 "x, reconnected %" PRId64 "x",
                  c.name.c_str(), c.state.c_str(), c.frames, c.bad_frames, c.silences, c.losses,
                  c.reconnects);
      if (aravis_)
        std::printf(", id gaps %" PRId64 ", underruns %" PRId64 ", missing packets %" PRId64
                    ", resent %" PRId64 ", Aravis completed %" PRId64 " failed %" PRId64
                    " timeouts %" PRId64,
                    c.id_gaps, c.underruns, c.missing_packets, c.resent_packets,
                    c.completed_buffers, c.failed_buffers, c.timeouts);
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

  SynchronizerStats replayCounts() {
    std::lock_guard lock(replay_mutex_);
    return replay_counts_;
  }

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
  // shared with the ring buffer's snapshots. After publisher_, which its sends use.
  PublishQueue acquisition_publish_{kAcquisitionPublishCapacity};
  std::unique_ptr<RingBuffer<Snapshot>> ring_;
  std::unique_ptr<Synchronizer> sync_;
  std::unique_ptr<SimulatedArray> array_;  // driver.kind sim
  // Pulses waiting for the acquisition thread; full (acquisition far behind): the oldest go.
  // Declared before the trigger, whose pulse thread pushes into it until it is destroyed.
  RingBuffer<TriggerEvent> trigger_events_{64, OverflowPolicy::kDropOldest};
  std::unique_ptr<Trigger> trigger_;
  FakeTrigger* fake_ = nullptr;                   // source fake: acquire() steps its virtual clock
  GpioTrigger* pulse_ = nullptr;                  // source gpio or software: its pulse thread feeds
                                                  // trigger_events_
  FreeRunTrigger* free_run_ = nullptr;            // source free_run: the master's frames feed it
  SoftwareTriggerLine* software_line_ = nullptr;  // source software; owned by trigger_
  std::unique_ptr<CameraMonitor> monitor_;
  Counters counters_;
  // driver.kind aravis; after counters_, which its camera-lost callback uses until it is gone.
  std::unique_ptr<AravisCameraArray> aravis_;
  std::vector<AravisCameraStats> camera_stats_;  // at stop, for the summary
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
  int64_t first_trigger_ns_ = 0;  // handleTrigger()'s thread only
  std::atomic<bool> triggers_done_{false};
  std::atomic<int64_t> stop_ns_{0};  // when SIGTERM/SIGINT was seen; 0: running
  // New snapshots are started until this long after the stop request (one more may be running).
  static constexpr int64_t kStopBudgetNs = 1'000'000'000;
  // Acquisition messages that may wait for the publishing thread: 0.8 s of triggers and
  // statuses at 10 Hz; recording raw, the frames of at most 8 snapshots (47 MB in colour).
  static constexpr size_t kAcquisitionPublishCapacity = 16;
  // Paced simulated cameras: how often frames in flight are looked at between two pulses.
  static constexpr int64_t kDeliveryPollNs = 2'000'000;  // free_run: the last trigger was handled
  std::atomic<bool> acquisition_done_{false}, worker_done_{false}, stalled_release_{false};
};

// A command-line number that must be finite and >= 0, parsed whole (no trailing text).
double nonNegative(const std::string& option, const std::string& text) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v) || v < 0)
    throw std::invalid_argument(option + ": expected a number >= 0, got '" + text + "'");
  return v;
}

std::atomic<bool> g_stop{false};
void onSignal(int) { g_stop = true; }

DaemonOptions loadConfig(const std::string& file,
                         const std::vector<std::pair<std::string, std::string>>& overrides) {
  ConfigReader cfg = ConfigReader::loadFile(file);
  for (const auto& [key, value] : overrides) cfg.set(key, value);
  return readDaemonOptions(cfg);
}

}  // namespace
}  // namespace lfslam

int main(int argc, char** argv) {
  using namespace lfslam;
  g_tty = isatty(STDERR_FILENO);
  std::string config, check_config;
  std::vector<std::pair<std::string, std::string>> overrides;
  double duration = -1;
  long long max_snapshots = -1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* what) -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "lfslamd: " << a << " needs " << what << "\n" << kUsage;
        std::exit(2);
      }
      return argv[++i];
    };
    try {
      if (a == "--print-default-config") {
        std::cout << defaultDaemonConfig();
        return 0;
      } else if (a == "--check-config") {
        check_config = value("a file");
      } else if (a == "--set") {
        const std::string assignment = value("KEY=VALUE");
        const size_t eq = assignment.find('=');
        if (eq == std::string::npos || eq == 0)
          throw std::invalid_argument("--set " + assignment + ": expected KEY=VALUE");
        overrides.emplace_back(assignment.substr(0, eq), assignment.substr(eq + 1));
      } else if (a == "--config") {
        config = value("a file");
      } else if (a == "--duration") {
        duration = nonNegative(a, value("seconds"));
      } else if (a == "--max-snapshots") {
        const double n = nonNegative(a, value("a count"));
        if (n != static_cast<double>(static_cast<long long>(n)))
          throw std::invalid_argument(a + ": expected a whole number");
        max_snapshots = static_cast<long long>(n);
      } else if (a == "-h" || a == "--help") {
        std::cout << kUsage;
        return 0;
      } else {
        std::cerr << "lfslamd: unknown option '" << a << "'\n" << kUsage;
        return 2;
      }
    } catch (const ConfigError& e) {
      std::cerr << "lfslamd: " << e.what() << "\n";
      return 2;
    } catch (const std::invalid_argument& e) {
      std::cerr << "lfslamd: " << e.what() << "\n";
      return 2;
    }
  }
  if (!check_config.empty()) {
    try {
      const DaemonOptions options = loadConfig(check_config, overrides);
      // The segmenter loads and runs its model once: a bad model fails here, not at start.
      checkSegmenter(options.segmentation);
      // A replay's recording opens and its first snapshot fits the calibration.
      if (options.driver.kind == "replay")
        openReplay(options, check_config,
                   sim::Simulator(simulatorOptions(options.driver)).calibration());
      std::cout << "lfslamd: " << check_config << ": good\n";
      return 0;
    } catch (const std::exception& e) {
      std::cerr << "lfslamd: " << e.what() << "\n";
      return 2;
    }
  }
  if (config.empty()) {
    std::cerr << "lfslamd: --config FILE is required\n" << kUsage;
    return 2;
  }
  try {
    DaemonOptions options = loadConfig(config, overrides);
    if (duration >= 0) options.run.duration_s = duration;
    if (max_snapshots >= 0) options.run.max_snapshots = max_snapshots;
    struct sigaction sa {};
    sa.sa_handler = onSignal;
    sigaction(SIGTERM, &sa, nullptr);
    sigaction(SIGINT, &sa, nullptr);
    Daemon daemon(options, config);
    return daemon.run(g_stop);
  } catch (const ConfigError& e) {
    std::cerr << "lfslamd: " << e.what() << "\n";
    return 2;
  } catch (const SegmentationError& e) {
    std::cerr << "lfslamd: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "lfslamd: " << e.what() << "\n";
    return 1;
  }
}
