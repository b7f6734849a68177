// SPDX-License-Identifier: GPL-3.0-or-later
// Construction (calibration, pipeline, publisher, synchronizer, cameras, trigger) and run().
#include "daemon/daemon.h"

#include <systemd/sd-daemon.h>

#include <algorithm>
#include <cstdio>
#include <thread>

#include "pipeline/core/clock.h"

namespace lfslam {

namespace {
bool g_tty = false;
}  // namespace

void logLine(const char* prio, const std::string& text) {
  if (g_tty) {
    std::fprintf(stderr, "\rlfslamd: %s\n", text.c_str());
  } else {
    std::fprintf(stderr, "%slfslamd: %s\n", prio, text.c_str());
  }
}

void setLogToTerminal(bool terminal) { g_tty = terminal; }
bool logToTerminal() { return g_tty; }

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

Daemon::Daemon(DaemonOptions options, const std::string& config_name)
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
    throw ConfigError(config_name_ + ": pipeline.reference_camera: " + std::to_string(reference_) +
                      " is not a camera of the array (" + std::to_string(calib.size()) +
                      " cameras)");
  SnapshotPipelineOptions po;
  FrontEndOptions& fo = po.frontend;
  fo.depth = options_.depth;
  fo.backend = options_.pipeline.backend == "cpu" ? ComputeBackend::kCpu : ComputeBackend::kOpenCl;
  po.auto_backend = options_.pipeline.backend == "auto";
  fo.compute.device = options_.pipeline.device;
  fo.refocus =
      options_.pipeline.mode == "focal_plane" ? RefocusMode::kFocalPlane : RefocusMode::kSeeThrough;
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
  // to the publishing thread, which shares the images; the snapshot goes on at once. Without
  // recording the queued copy holds no pixels, so a publisher that falls behind keeps none
  // alive.
  sync_ = std::make_unique<Synchronizer>(so, [this](Snapshot&& s) {
    s.assembled_ns = monotonicNs();
    s.utime = epochMicros(s.trigger_time_ns);
    Snapshot copy = s;
    if (!options_.lcm.publish_raw) {
      for (Frame& f : copy.frames) {
        f.image.release();
        f.truth_mask.release();
      }
    }
    acquisition_publish_->post([this, copy = std::move(copy)] {
      publisher_->publishSnapshot(copy);
      if (options_.lcm.publish_raw) publisher_->publishRaw(copy);
    });
    ring_->push(std::move(s));
  });
  CameraDriverSetup cameras;
  cameras.options = &options_;
  cameras.config_name = config_name_;
  cameras.cameras = calib.size();
  cameras.period_ns = period_ns;
  cameras.simulator = simulator_.get();
  cameras.log = logLine;
  const std::vector<std::string> names = cameraNames(cameras);
  cameras.on_camera_lost = [this, names](int camera) {
    const std::string text = "camera " + names.at(static_cast<size_t>(camera)) + ": control lost";
    counters_.error(text);
    logLine(SD_ERR, text);
    monitor_->onLost(camera);
  };
  makeMonitor(names);  // before the cameras, whose loss callback counts into it
  array_ = makeCameraArray(cameras);
  TriggerSetup trigger;
  trigger.options = &options_;
  trigger.cameras = array_.get();
  trigger.log = logLine;
  trigger_ = makeAcquisitionTrigger(trigger);
  acquisition_publish_ =
      std::make_unique<PublishQueue>(kAcquisitionPublishCapacity, !trigger_->onRealTime());
}

int Daemon::run(std::atomic<bool>& stop_requested) {
  started_ = Clock::now();
  const AcquisitionTrigger::FrameSink to_synchronizer = [this](RawFrame&& f) {
    sync_->onFrame(std::move(f));
  };
  trigger_->armBeforeCameras([this](const TriggerEvent& e) { return handleTrigger(e); },
                             to_synchronizer);
  array_->start([this](RawFrame&& f) {
    monitor_->onFrame(f, monotonicNs());
    trigger_->route(std::move(f));
  });
  trigger_->start();
  if (replay_)
    logLine(SD_INFO, "replay: " + replay_->describe() + ", pace " + options_.driver.replay.pace);
  std::thread acquisition([&] { replay_ ? replayAll(stop_requested) : acquire(stop_requested); });
  std::thread worker([&] { process(); });
  superviseUntilDone(stop_requested);
  acquisition.join();
  worker.join();
  acquisition_publish_->finish();  // what acquisition made is sent before the last health
  trigger_->stop();
  camera_stats_ = array_->stats();  // a driver's counters may go with its streams
  array_->stop();
  // A last health message, so that a recording ends with the final counts.
  publisher_->publishHealth(
      health(std::chrono::duration<double>(Clock::now() - started_).count(), 0, 0, "stopped"));
  printSummary();
  // A trigger line that failed is a hardware fault: exit non-zero so that systemd restarts.
  return !trigger_->failure().empty() || replay_failed_ ? 1 : 0;
}

void Daemon::makeMonitor(std::vector<std::string> names) {
  // A trigger slower than 1 Hz must not make every camera "silent" between its frames.
  // A replay waits for the pipeline by design: no camera of it is ever "silent".
  const double silent_s =
      options_.driver.kind == "replay"
          ? 1e9
          : std::max(options_.sync.silent_after_s, 3.0 / options_.trigger.rate_hz);
  monitor_ =
      std::make_unique<CameraMonitor>(std::move(names), static_cast<int64_t>(silent_s * 1e9));
}

}  // namespace lfslam
