// SPDX-License-Identifier: GPL-3.0-or-later
// lfslamd's configuration: YAML parsed into typed options with defaults.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "drivers/aravis/aravis_array.h"
#include "drivers/fake/simulated_array.h"
#include "drivers/free_run_trigger.h"
#include "drivers/gpio/gpio_trigger.h"
#include "pipeline/core/config_reader.h"
#include "pipeline/core/ring_buffer.h"
#include "pipeline/depth/depth_options.h"
#include "pipeline/segmentation/segmenter.h"
#include "pipeline/tracking/rgbd_tracker.h"

namespace lfslam {

/// driver.kind replay: snapshots from a recording instead of the trigger and the cameras.
struct ReplayOptions {
  std::string source;             ///< An LCM log with raw snapshots, or a dataset folder.
  std::string channel;            ///< The log's raw-snapshot channel; "": as lcm.raw_channel.
  std::string pace = "original";  ///< original: the recorded trigger spacing; fast: no waits.
};

/// Where snapshots come from.
struct DriverOptions {
  std::string kind = "sim";      ///< sim: the simulated array; aravis: GenICam cameras; replay: a
                                 ///< recording (driver.replay).
  std::string sim_preset = "B";  ///< Simulator preset when sim_config is empty.
  std::string
      sim_config;     ///< A simulator config file (drivers/sim/example.yaml); overrides the preset.
  uint64_t seed = 1;  ///< Camera clocks and fault draws of the simulated array.
  uint32_t first_frame_id = 65400;   ///< Raw id of each camera's first frame.
  std::vector<CameraFaults> faults;  ///< Per camera, for fault-injection runs.
  AravisArrayOptions aravis;         ///< kind aravis: the cameras (frame_rate_hz: trigger.rate_hz).
  ReplayOptions replay;              ///< kind replay: the recording and its pace.
  std::string calibration;  ///< kind aravis: the array's Kalibr camchain.yaml, in array order.
};

/// The trigger.
struct TriggerOptions {
  std::string source = "fake";  ///< fake: no hardware; gpio: a GPIO line to the master camera;
                                ///< software: TriggerSoftware commands; free_run: the master's
                                ///< own frames (driver aravis).
  double rate_hz = 10;          ///< Pulses per second.
  bool realtime = true;     ///< true: pace pulses on the wall clock; false: as fast as the pipeline
                            ///< keeps up (virtual clock; source fake only).
  GpioTriggerOptions gpio;  ///< source gpio: the chip, the line and the pulse.
  FreeRunTriggerOptions free_run;  ///< source free_run: clock mapping (master: driver.aravis).
};

/// Frame-to-trigger matching.
struct SyncOptions {
  double late_after_periods = 0.5;      ///< A frame later than this after its trigger is late.
  double deadline_periods = 2.0;        ///< A snapshot waits at most this long for its frames.
  double timestamp_tolerance_ms = 2.0;  ///< Allowed camera time stamp deviation.
  double silent_after_s = 1.0;  ///< A camera with no frame for this long is silent (health).
};

/// The processing pipeline.
struct PipelineOptions {
  std::string mode = "see_through";  ///< see_through: static background (the paper);
                                     ///< focal_plane: the classic synthetic-aperture average.
  std::string backend = "auto";      ///< auto (the faster, measured), opencl (PoCL or a GPU), cpu.
  std::string device = "auto";       ///< OpenCL device: auto, cpu, gpu or a name substring.
  double focal_depth_m = 3.0;        ///< Focal plane distance from the reference camera, m.
  bool visibility_test = true;       ///< see_through: drop the rays a nearer static object hides.
  double visibility_margin = 1.0;    ///< Disparity margin of that test, px.
  bool memory = true;  ///< see_through with tracking: remember the static depth of earlier
                       ///< snapshots at the tracked poses (static_depth_memory.h).
  double memory_keyframe_interval_s = 0.5;  ///< A remembered snapshot this often, s.
  double memory_forget_lost_s = 1.0;        ///< Lost this long: the memory is forgotten, s.
  int memory_keyframes = 4;                 ///< Remembered snapshots kept (the newest).
  int reference_camera = -1;                ///< -1: the centre camera.
  size_t queue_capacity = 4;                ///< Ring buffer between acquisition and the pipeline.
  /// What a full ring buffer drops and which snapshot the pipeline takes next; a replay waits for
  /// room (first in, first out) whatever this says.
  OverflowPolicy overflow = OverflowPolicy::kLatest;
  int stall_after =
      -1;  ///< Fault injection: the pipeline hangs after this many snapshots (-1: never).
};

/// LCM output.
struct LcmOptions {
  std::string url =
      "udpm://239.255.76.67:7667?ttl=0";  ///< LCM provider URL (ttl=0: this host only).
  std::string image_encoding = "jpeg";    ///< jpeg or raw (GRAY/RGB).
  int jpeg_quality = 90;                  ///< 1..100.
  std::string channel_prefix =
      "LFSLAM_";  ///< Channels: <prefix>REFERENCE, REFOCUSED, SNAPSHOT, TIMINGS, HEALTH, TRIGGER.
  bool publish_reference = true;             ///< Also publish the (undistorted) reference image.
  bool publish_depth = true;                 ///< Publish the static depth map (<prefix>DEPTH).
  std::string depth_encoding = "gray16_mm";  ///< gray16_mm (LE_GRAY16, mm) or float32 (m).
  bool publish_raw = false;  ///< Publish every snapshot's raw frames (lfslam.raw_snapshot_t).
  std::string raw_channel;   ///< Their channel; "": <prefix>RAW.
};

/// The raw-snapshot channel of `lcm`: raw_channel, or <prefix>RAW.
inline std::string rawChannel(const LcmOptions& lcm) {
  return lcm.raw_channel.empty() ? lcm.channel_prefix + "RAW" : lcm.raw_channel;
}

/// The tracker on the refocused image and its depth (pipeline/tracking).
struct TrackingOptions {
  bool enabled = true;      ///< Track, and publish a pose per snapshot.
  std::string trajectory;   ///< TUM file to write the poses to ("": none).
  std::string groundtruth;  ///< Simulated array only: TUM file of the true reference poses of
                            ///< the processed snapshots, for lfslam-eval ("": none).
  TrackerOptions tracker;   ///< Features, matching and keyframe settings.
};

/// How long to run (simulation runs).
struct RunOptions {
  double duration_s = 0;         ///< Stop after this much trigger time; 0: until a signal.
  int64_t max_snapshots = 0;     ///< Stop after this many triggers; 0: no limit.
  double health_period_s = 1.0;  ///< Health and STATUS period.
};

struct DaemonOptions {
  DriverOptions driver;
  TriggerOptions trigger;
  SyncOptions sync;
  PipelineOptions pipeline;
  /// Segmenter and static masks; the dilation defaults to the front-end's measured 3 px.
  SegmentationOptions segmentation = [] {
    SegmentationOptions s;
    s.dilation_px = 3;
    return s;
  }();
  DepthOptions depth;
  LcmOptions lcm;
  TrackingOptions tracking;
  RunOptions run;
};

/// Reads and validates a config (throws ConfigError with file, key and reason).
DaemonOptions readDaemonOptions(ConfigReader& config);
/// A complete, commented config with every key at its default.
std::string defaultDaemonConfig();

}  // namespace lfslam
