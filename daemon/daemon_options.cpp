// SPDX-License-Identifier: GPL-3.0-or-later
#include "daemon/daemon_options.h"

#include "pipeline/core/calibration.h"

#include <cstdio>

namespace lfslam {
namespace {

// driver.aravis; `used`: driver.kind is aravis, so the cameras must be there.
void readAravisOptions(ConfigReader a, bool used, AravisArrayOptions& o) {
  for (ConfigReader& c : a.childList("cameras")) {
    std::string id;
    c.read("id", id);
    if (id.empty()) c.fail("id", "must name the camera: serial, user id, IP address or fake:NAME");
    o.cameras.push_back(id);
  }
  if (used && o.cameras.empty())
    a.fail("cameras", "driver.kind aravis needs the cameras, in array order: - {id: ...}");
  a.read("master", o.master, 0, 63);
  if (used && o.master >= static_cast<int>(o.cameras.size()))
    a.fail("master", std::to_string(o.master) + " is not an index of the " +
                         std::to_string(o.cameras.size()) + " cameras");
  std::string profile = "blackfly_s";
  a.readChoice("profile", profile, {"aravis_fake", "blackfly_s", "raw"});
  o.profile = parseAravisProfile(profile);
  a.read("master_trigger", o.master_trigger);
  const bool line = o.master_trigger.size() > 4 && o.master_trigger.rfind("Line", 0) == 0 &&
                    o.master_trigger.find_first_not_of("0123456789", 4) == std::string::npos;
  if (!line && o.master_trigger != "Software" && o.master_trigger != "free_run")
    a.fail("master_trigger", "'" + o.master_trigger + "': must be LineN, Software or free_run");
  a.read("master_output_line", o.master_output_line);
  a.read("slave_trigger_line", o.slave_trigger_line);
  std::string format = "Mono8";
  a.readChoice("pixel_format", format, {"Mono8", "BayerRG8", "RGB8"});
  o.pixel_format = parseAravisPixelFormat(format);
  a.read("width", o.width, 0, 65535);
  a.read("height", o.height, 0, 65535);
  a.read("offset_x", o.offset_x, 0, 65535);
  a.read("offset_y", o.offset_y, 0, 65535);
  a.read("binning", o.binning, 1, 16);
  std::string exposure_mode = "fixed";
  a.readChoice("exposure_mode", exposure_mode, {"fixed", "master_auto"});
  o.exposure_mode = parseAravisExposureMode(exposure_mode);
  a.read("exposure_sync_period_s", o.exposure_sync_period_s, 0.05, 3600.0);
  a.read("exposure_us", o.exposure_us, 1.0, 1e7);
  a.read("gain_db", o.gain_db, 0.0, 60.0);
  a.read("buffers", o.buffers, 2, 1024);
  a.read("packet_size", o.packet_size, 0, 65535);
  a.read("packet_delay_ns", o.packet_delay_ns, 0, 1000000000);
  a.read("packet_resend", o.packet_resend);
  a.read("packet_timeout_us", o.packet_timeout_us, 1, 10000000);
  a.read("frame_retention_us", o.frame_retention_us, 1, 100000000);
  a.read("socket_buffer_bytes", o.socket_buffer_bytes, 0, 1 << 30);
  a.read("software_trigger_poll_hz", o.software_trigger_poll_hz, 0.1, 1000.0);
  a.read("realtime_priority", o.realtime_priority, 0, 99);
  for (ConfigReader& f : a.childList("features")) {
    std::string name, value;
    f.read("name", name);
    f.read("value", value);
    if (name.empty()) f.fail("name", "must name a GenICam feature");
    o.features.emplace_back(name, value);
  }
}

// driver.replay; `used`: driver.kind is replay, so the source must be named. The source itself
// is opened by lfslamd (--check-config too), which knows the calibration it must fit.
void readReplayOptions(ConfigReader r, bool used, ReplayOptions& o) {
  r.read("source", o.source);
  if (used && o.source.empty())
    r.fail("source",
           "driver.kind replay needs the recording: an LCM log with raw snapshots "
           "(lcm.publish_raw) or a dataset folder");
  r.read("channel", o.channel);
  r.readChoice("pace", o.pace, {"original", "fast"});
}

// driver: the camera array, its faults, and (aravis) the calibration that must fit it.
void readDriverSection(ConfigReader& d, DaemonOptions& o) {
  d.readChoice("kind", o.driver.kind, {"sim", "aravis", "replay"});
  d.read("sim_preset", o.driver.sim_preset);
  d.read("sim_config", o.driver.sim_config);
  d.read("seed", o.driver.seed);
  uint64_t first_id = o.driver.first_frame_id;
  d.read("first_frame_id", first_id, uint64_t{1}, uint64_t{65535});
  o.driver.first_frame_id = static_cast<uint32_t>(first_id);
  for (ConfigReader& f : d.childList("faults")) {
    int camera = 0;
    f.read("camera", camera, 0, 63);
    CameraFaults faults;
    f.read("drop", faults.drop, 0.0, 1.0);
    f.read("late", faults.late, 0.0, 1.0);
    double late_ms = 0, skew_ms = 0;
    f.read("late_ms", late_ms, 0.0, 60000.0);
    f.read("bad_status", faults.bad_status, 0.0, 1.0);
    f.read("skew", faults.skew, 0.0, 1.0);
    f.read("skew_ms", skew_ms, -60000.0, 60000.0);
    f.read("die_at_seq", faults.die_at_seq, int64_t{-1}, int64_t{1} << 40);
    f.read("restart_at_seq", faults.restart_at_seq, int64_t{-1}, int64_t{1} << 40);
    uint64_t offset = 0;
    f.read("restart_id_offset", offset, uint64_t{0}, uint64_t{65535});
    faults.restart_id_offset = static_cast<uint32_t>(offset);
    faults.late_ns = static_cast<int64_t>(late_ms * 1e6);
    faults.skew_ns = static_cast<int64_t>(skew_ms * 1e6);
    if (o.driver.faults.size() <= static_cast<size_t>(camera))
      o.driver.faults.resize(static_cast<size_t>(camera) + 1);
    o.driver.faults[static_cast<size_t>(camera)] = faults;
  }
  readAravisOptions(d.child("aravis"), o.driver.kind == "aravis", o.driver.aravis);
  readReplayOptions(d.child("replay"), o.driver.kind == "replay", o.driver.replay);
  d.read("calibration", o.driver.calibration);
  if (o.driver.kind == "sim" && !o.driver.calibration.empty())
    d.fail("calibration",
           "the simulated array renders with its own calibration; this key is for "
           "driver.kind aravis or replay");
  if (o.driver.kind == "aravis") {
    if (o.driver.calibration.empty())
      d.fail("calibration",
             "driver.kind aravis needs the array's Kalibr camchain.yaml "
             "(docs/calibration.md)");
    Calibration calib;
    try {
      calib = Calibration::loadKalibr(o.driver.calibration);
    } catch (const std::exception& e) {
      d.fail("calibration", e.what());
    }
    if (calib.size() != static_cast<int>(o.driver.aravis.cameras.size()))
      d.fail("calibration", o.driver.calibration + " has " + std::to_string(calib.size()) +
                                " cameras, driver.aravis.cameras " +
                                std::to_string(o.driver.aravis.cameras.size()));
    const AravisArrayOptions& a = o.driver.aravis;
    for (int k = 0; k < calib.size(); ++k) {
      const cv::Size size = calib.camera(k).resolution;
      if ((a.width > 0 && a.width != size.width) || (a.height > 0 && a.height != size.height))
        d.fail("calibration", o.driver.calibration + ": camera " + std::to_string(k) + " is " +
                                  std::to_string(size.width) + "x" + std::to_string(size.height) +
                                  ", driver.aravis.width/height " + std::to_string(a.width) + "x" +
                                  std::to_string(a.height));
    }
  }
}

// trigger: the source must match the driver (and the master camera's trigger input).
void readTriggerSection(ConfigReader& t, DaemonOptions& o) {
  t.readChoice("source", o.trigger.source, {"fake", "gpio", "software", "free_run"});
  if (o.trigger.source != "fake" && o.trigger.source != "gpio" && o.driver.kind != "aravis")
    t.fail("source",
           o.trigger.source + " (the master camera triggers itself) needs driver: aravis");
  if (o.driver.kind == "aravis") {
    // The camera side of the trigger must match the host side, or nothing (or too much) fires.
    const std::string& mt = o.driver.aravis.master_trigger;
    const bool line = mt.rfind("Line", 0) == 0;
    if (o.trigger.source == "fake")
      t.fail("source", "fake: driver.kind aravis needs gpio, software or free_run");
    if ((o.trigger.source == "gpio" && !line) ||
        (o.trigger.source == "software" && mt != "Software") ||
        (o.trigger.source == "free_run" && mt != "free_run"))
      t.fail("source", o.trigger.source + " does not match driver.aravis.master_trigger '" + mt +
                           "' (gpio: LineN, software: Software, free_run: free_run)");
  }
  t.read("rate_hz", o.trigger.rate_hz, 0.1, 500.0);
  t.read("realtime", o.trigger.realtime);
  ConfigReader fr = t.child("free_run");
  double margin_ms = o.trigger.free_run.margin_ns / 1e6;
  fr.read("margin_ms", margin_ms, 0.0, 1000.0);
  o.trigger.free_run.margin_ns = static_cast<int64_t>(margin_ms * 1e6);
  fr.read("clock_window", o.trigger.free_run.clock_window, 1, 100000);
  ConfigReader g = t.child("gpio");
  GpioTriggerOptions& gpio = o.trigger.gpio;
  g.read("chip", gpio.chip);
  if (gpio.chip.empty())
    g.fail("chip", "must name a chip: gpiochip0, a /dev path, a number or a label");
  std::string line;
  g.read("line", line);
  // Digits: an offset on the chip; anything else: a line name.
  const bool negative = line.size() > 1 && line[0] == '-' &&
                        line.find_first_not_of("0123456789", 1) == std::string::npos;
  if (negative) g.fail("line", "an offset must be >= 0, got " + line);
  if (!line.empty() && line.find_first_not_of("0123456789") == std::string::npos) {
    if (line.size() > 6) g.fail("line", "offset " + line + " is out of range");
    gpio.line_offset = std::stoi(line);
  } else {
    gpio.line_name = line;
  }
  g.read("active_low", gpio.active_low);
  g.read("pulse_width_us", gpio.pulse_width_us, 1, 1000000);
  g.read("realtime_priority", gpio.realtime_priority, 0, 99);
  if (o.trigger.source == "gpio") {
    if (line.empty())
      g.fail("line", "source gpio needs the line wired to the master camera: its offset or name");
    const double period_us = 1e6 / o.trigger.rate_hz;
    if (gpio.pulse_width_us >= period_us) {
      char reason[96];
      std::snprintf(reason, sizeof reason,
                    "must be shorter than the trigger period (%.0f us at rate_hz %g)", period_us,
                    o.trigger.rate_hz);
      g.fail("pulse_width_us", reason);
    }
    if (!o.trigger.realtime)
      t.fail("realtime", "false needs source fake: a GPIO line pulses in real time");
  }
}

void readSyncSection(ConfigReader& s, DaemonOptions& o) {
  s.read("late_after_periods", o.sync.late_after_periods, 0.01, 100.0);
  s.read("deadline_periods", o.sync.deadline_periods, 0.02, 1000.0);
  s.read("timestamp_tolerance_ms", o.sync.timestamp_tolerance_ms, 0.001, 10000.0);
  s.read("silent_after_s", o.sync.silent_after_s, 0.01, 3600.0);
  if (o.sync.deadline_periods <= o.sync.late_after_periods)
    s.fail("deadline_periods", "must be greater than late_after_periods");
}

void readPipelineSection(ConfigReader& p, DaemonOptions& o) {
  p.readChoice("mode", o.pipeline.mode, {"see_through", "focal_plane"});
  p.readChoice("backend", o.pipeline.backend, {"auto", "opencl", "cpu"});
  p.read("device", o.pipeline.device);
  p.read("focal_depth_m", o.pipeline.focal_depth_m, 0.1, 1000.0);
  p.read("visibility_test", o.pipeline.visibility_test);
  p.read("visibility_margin", o.pipeline.visibility_margin, 0.0, 1000.0);
  p.read("memory", o.pipeline.memory);
  p.read("memory_keyframe_interval_s", o.pipeline.memory_keyframe_interval_s, 0.0, 3600.0);
  p.read("memory_forget_lost_s", o.pipeline.memory_forget_lost_s, 0.0, 3600.0);
  p.read("memory_keyframes", o.pipeline.memory_keyframes, 1, 64);
  p.read("reference_camera", o.pipeline.reference_camera, -1, 63);
  int capacity = static_cast<int>(o.pipeline.queue_capacity);
  p.read("queue_capacity", capacity, 1, 1024);
  o.pipeline.queue_capacity = static_cast<size_t>(capacity);
  const std::vector<std::pair<std::string, OverflowPolicy>> overflows = {
      {"latest", OverflowPolicy::kLatest},
      {"drop_oldest", OverflowPolicy::kDropOldest},
      {"drop_newest", OverflowPolicy::kDropNewest}};
  std::string overflow;
  std::vector<std::string> overflow_names;
  for (const auto& [name, policy] : overflows) {
    overflow_names.push_back(name);
    if (policy == o.pipeline.overflow) overflow = name;
  }
  p.readChoice("overflow", overflow, overflow_names);
  for (const auto& [name, policy] : overflows)
    if (name == overflow) o.pipeline.overflow = policy;
  p.read("stall_after", o.pipeline.stall_after, -1, 1 << 30);
}

// segmentation, with its dnn and fused sub-sections.
void readSegmentationSection(ConfigReader& seg, DaemonOptions& o) {
  seg.readChoice("kind", o.segmentation.kind,
                 {"ground_truth", "dnn", "fused", "mask_files", "none"});
  seg.read("threshold", o.segmentation.threshold, 0.001, 1.0);
  seg.read("dilation_px", o.segmentation.dilation_px, 0, 200);
  seg.read("mask_folder", o.segmentation.mask_folder);
  seg.readChoice("cross_view", o.segmentation.cross_view, {"auto", "on", "off"});
  if (o.segmentation.kind == "mask_files" && o.segmentation.mask_folder.empty())
    seg.fail("mask_folder", "kind mask_files needs a dataset folder with segmasks/");
  ConfigReader dnn = seg.child("dnn");
  DnnSegmenterOptions& net = o.segmentation.dnn;
  dnn.read("model", net.model);
  dnn.read("network_width", net.network_width, 32, 1024);
  dnn.read("network_height", net.network_height, 32, 1024);
  if (net.network_width % 16 != 0) dnn.fail("network_width", "must be a multiple of 16");
  if (net.network_height % 16 != 0) dnn.fail("network_height", "must be a multiple of 16");
  dnn.read("full_frame", net.full_frame);
  dnn.readChoice("detector", net.detector, {"hog", "none"});
  dnn.read("detector_scale", net.detector_scale, 0.1, 2.0);
  dnn.read("detector_threshold", net.detector_threshold, -10.0, 10.0);
  dnn.read("crop_margin", net.crop_margin, 0.0, 2.0);
  dnn.read("max_crops_per_view", net.max_crops_per_view, 0, 64);
  dnn.read("batch", net.batch);
  if (!net.full_frame && net.detector == "none")
    dnn.fail("full_frame", "false with detector none would segment nothing");
  ConfigReader fused = seg.child("fused");
  FusedSegmenterOptions& fu = o.segmentation.fused;
  fused.read("scale", fu.scale, 1, 8);
  fused.read("window_px", fu.window_px, 1, 31);
  if (fu.window_px % 2 == 0) fused.fail("window_px", "must be odd");
  fused.read("agree_grey", fu.agree_grey, 0.1, 255.0);
  fused.read("disagree_grey", fu.disagree_grey, 0.1, 255.0);
  if (fu.disagree_grey <= fu.agree_grey) fused.fail("disagree_grey", "must exceed agree_grey");
  fused.read("texture_grey", fu.texture_grey, 0.0, 128.0);
  fused.read("appearance", fu.appearance);
  fused.read("front_ratio", fu.front_ratio, 0.0, 100.0);
  if (fu.front_ratio > 0 && fu.front_ratio <= 1)
    fused.fail("front_ratio", "must exceed 1 (or be 0: off)");
  fused.read("close_px", fu.close_px, 0, 100);
  fused.read("min_region_px", fu.min_region_px, 0, 1000000);
  fused.read("carry", fu.carry);
  fused.read("carry_snapshots", fu.carry_snapshots, 1, 254);
  fused.read("veto", fu.veto);
  fused.read("veto_share", fu.veto_share, 0.0, 1.0);
}

void readLcmSection(ConfigReader& l, DaemonOptions& o) {
  l.read("url", o.lcm.url);
  if (o.lcm.url.find("://") == std::string::npos)
    l.fail("url",
           "expected PROVIDER://..., e.g. udpm://239.255.76.67:7667?ttl=0 or "
           "file:///tmp/run.lcmlog?mode=w");
  l.readChoice("image_encoding", o.lcm.image_encoding, {"jpeg", "raw"});
  l.read("jpeg_quality", o.lcm.jpeg_quality, 1, 100);
  l.read("channel_prefix", o.lcm.channel_prefix);
  l.read("publish_reference", o.lcm.publish_reference);
  l.read("publish_depth", o.lcm.publish_depth);
  l.readChoice("depth_encoding", o.lcm.depth_encoding, {"gray16_mm", "float32"});
  l.read("publish_raw", o.lcm.publish_raw);
  l.read("raw_channel", o.lcm.raw_channel);
}

void readTrackingSection(ConfigReader& tr, DaemonOptions& o) {
  tr.read("enabled", o.tracking.enabled);
  tr.read("trajectory", o.tracking.trajectory);
  tr.read("groundtruth", o.tracking.groundtruth);
  if (!o.tracking.groundtruth.empty() && o.driver.kind != "sim")
    tr.fail("groundtruth", "only the simulated array knows the true poses");
  TrackerOptions& to = o.tracking.tracker;
  tr.read("features", to.features, 100, 20000);
  tr.read("min_inliers", to.min_inliers, 6, 10000);
  tr.read("inlier_px", to.inlier_px, 0.1, 50.0);
  tr.read("local_keyframes", to.local_keyframes, 1, 100);
  tr.read("local_ba", to.local_ba);
  tr.read("loop_closure", to.loop_closure);
  tr.read("cull_revisits", to.cull_revisits);
  tr.read("max_keyframes", to.max_keyframes, 0, 1000000);
  const int window = to.local_ba_keyframes + 2 * to.local_keyframes + 2;
  if (to.max_keyframes != 0 && to.max_keyframes < window)
    tr.fail("max_keyframes", "must be 0 (no cap) or at least " + std::to_string(window) +
                                 " (the local window, 3 x local_keyframes, and two more)");
}

}  // namespace

DaemonOptions readDaemonOptions(ConfigReader& cfg) {
  DaemonOptions o;
  ConfigReader d = cfg.child("driver");
  readDriverSection(d, o);
  ConfigReader t = cfg.child("trigger");
  readTriggerSection(t, o);
  ConfigReader s = cfg.child("sync");
  readSyncSection(s, o);
  ConfigReader p = cfg.child("pipeline");
  readPipelineSection(p, o);
  ConfigReader seg = cfg.child("segmentation");
  readSegmentationSection(seg, o);
  ConfigReader depth = cfg.child("depth");
  o.depth = readDepthOptions(depth);
  ConfigReader l = cfg.child("lcm");
  readLcmSection(l, o);
  ConfigReader tr = cfg.child("tracking");
  readTrackingSection(tr, o);
  if (o.segmentation.kind == "fused" && !(o.tracking.enabled && o.pipeline.memory))
    seg.fail("kind",
             "fused needs tracking.enabled and pipeline.memory (its background comes "
             "from the static depth memory at the tracked poses)");
  ConfigReader r = cfg.child("run");
  r.read("duration_s", o.run.duration_s, 0.0, 1e9);
  r.read("max_snapshots", o.run.max_snapshots, int64_t{0}, int64_t{1} << 40);
  r.read("health_period_s", o.run.health_period_s, 0.05, 3600.0);
  cfg.finish();
  return o;
}

std::string defaultDaemonConfig() {
  return R"(# lfslamd configuration. Every key is shown with its default; keys left out keep it.
# Unknown keys, wrong types and out-of-range values are rejected with the file, key and reason.
driver:
  kind: sim                 # sim: the simulated camera array (drivers/sim); aravis: GenICam
                            #   cameras on Aravis 0.8 (docs/aravis.md; trigger.source gpio,
                            #   software or free_run); replay: a recording (driver.replay,
                            #   docs/daemon.md)
  calibration: ""           # kind aravis (and replay of its recordings): the array's Kalibr
                            #   camchain.yaml, cameras in array order (docs/calibration.md);
                            #   kind sim uses the simulator's
  sim_preset: B             # simulator preset when sim_config is empty: A, B, C, C_STOP,
                            #   CROWD, LOOP, STATIC (docs/simulator.md)
  sim_config: ""            # simulator config file (see drivers/sim/example.yaml)
  seed: 1                   # camera clocks and fault draws of the simulated array
  first_frame_id: 65400     # raw id of each camera's first frame (near the 16-bit wrap)
  faults: []                # fault injection, per camera, e.g.
  # - {camera: 1, drop: 0.01, late: 0.01, late_ms: 80, bad_status: 0.01, skew: 0.01, skew_ms: 5,
  #    die_at_seq: -1, restart_at_seq: -1, restart_id_offset: 0}
  aravis:                   # kind aravis (drivers/aravis)
    cameras: []             # in array order: - {id: 192.168.1.11} (IP address: no broadcast),
                            #   or a serial or user id (found by GigE discovery), or fake:NAME
    master: 0               # index of the master camera (the one the trigger line drives)
    profile: blackfly_s     # feature writes: blackfly_s, aravis_fake or raw (features only)
    master_trigger: Line0   # the master's trigger: LineN (trigger.source gpio), Software or
                            #   free_run (aravis_fake: every camera, they have no wire)
    master_output_line: Line2  # blackfly_s: master output wired to the slaves
    slave_trigger_line: Line3  # blackfly_s: the slaves' trigger input
    pixel_format: Mono8     # Mono8, BayerRG8 (debayered to BGR) or RGB8
    width: 0                # image size, px; 0: keep the camera's
    height: 0
    offset_x: 0             # ROI left edge on the (binned) sensor, px
    offset_y: 0             # ROI top edge on the (binned) sensor, px
    binning: 1              # binning, horizontal = vertical (written before the size)
    exposure_mode: fixed    # fixed: exposure_us/gain_db everywhere; master_auto: auto on the
                            #   master, copied to the slaves every exposure_sync_period_s
    exposure_sync_period_s: 1.0  # master_auto: how often the master's values are copied
    exposure_us: 5000       # fixed exposure, the same on every camera (master_auto: the start)
    gain_db: 0              # fixed gain, the same on every camera (master_auto: the start)
    buffers: 8              # stream buffers per camera
    packet_size: 0          # GigE packet size, bytes; 0: negotiate
    packet_delay_ns: 0      # GigE inter-packet delay (interleaves the cameras' streams)
    packet_resend: true     # GigE: ask the camera to resend missing packets
    packet_timeout_us: 20000   # GigE: wait this long for a missing packet before a resend
    frame_retention_us: 100000 # GigE: give up on an incomplete frame after this long
    socket_buffer_bytes: 0  # GigE stream socket receive buffer; 0: Aravis sizes it (the kernel
                            #   caps it at net.core.rmem_max, docs/bringup.md)
    software_trigger_poll_hz: 1000  # aravis_fake with Software: the AcquisitionFrameRate written
    realtime_priority: 0    # SCHED_FIFO priority of the stream threads; 0: normal
    features: []            # extra writes to every camera, in order: - {name: X, value: "Y"}
  replay:                   # kind replay: snapshots from a recording, into the ring buffer as
                            #   recorded (no trigger, cameras or synchronizer); exits 0 at its end
    source: ""              # an LCM log with raw snapshots (lcm.publish_raw; lcm-logger) or a
                            #   dataset folder (lfslam-sim's layout, pipeline/dataset)
    channel: ""             # the log's raw-snapshot channel; "": as lcm.raw_channel
    pace: original          # original: the recorded trigger spacing; fast: as fast as the
                            #   pipeline goes. Both wait for room in the ring buffer: nothing drops
trigger:
  source: fake              # fake: no hardware (driver sim); with driver aravis: gpio, a GPIO
                            #   line wired to the master camera's trigger input (docs/trigger.md);
                            #   software, TriggerSoftware commands over the camera link at rate_hz;
                            #   free_run, the master runs at rate_hz and its frames are the
                            #   triggers (driver.aravis.master_trigger must say the same)
  rate_hz: 10               # pulses per second
  realtime: true            # true: pulses paced on the wall clock; false: as fast as possible
                            #   (source fake only)
  gpio:                     # source gpio (libgpiod)
    chip: gpiochip0         # a chip name, /dev path, number or label (gpiodetect lists them)
    line: ""                # the line: its offset (a number) or its name (gpioinfo lists them)
    active_low: false       # true: a pulse drives the line low (an inverting driver stage)
    pulse_width_us: 1000    # how long each pulse stays active, us; shorter than the period
    realtime_priority: 50   # SCHED_FIFO priority of the pulse thread, 1..99 (within the unit's
                            #   LimitRTPRIO); 0: normal scheduling (also software's thread)
  free_run:                 # source free_run: trigger times from the master's frames
    margin_ms: 20.0         # trigger time = master stamp + fastest transport - this, so that no
                            #   camera's frame arrives before its trigger
                            #   (about one exposure plus one frame transfer)
    clock_window: 64        # master frames over which the fastest transport is taken
sync:
  late_after_periods: 0.5   # a frame later than this (trigger periods) is late
  deadline_periods: 2.0     # a snapshot waits at most this long for its frames
  timestamp_tolerance_ms: 2.0  # allowed camera time stamp deviation from the trigger
  silent_after_s: 1.0       # a camera with no frame for this long is "silent" in health
pipeline:
  mode: see_through         # see_through: static background behind the people (the paper);
                            # focal_plane: equal-weight synthetic aperture at a focal plane
  backend: auto             # auto: the first snapshots timed on OpenCL and on the CPU, the
                            #   faster kept (the CPU without an OpenCL device); opencl (PoCL
                            #   on the CPU, or a GPU) or cpu (the reference code)
  device: auto              # OpenCL device: auto (a GPU if any), cpu, gpu or a name substring
  focal_depth_m: 3.0        # focal plane of focal_plane mode, m from the reference camera
  visibility_test: true     # see_through: leave out the rays that a nearer static object hides
  visibility_margin: 1.0    #   from the view (a z-buffer per view), with this disparity margin, px
  memory: true              # see_through with tracking: the background that one other view sees
                            #   takes the depth remembered from earlier snapshots (tracked poses)
  memory_keyframe_interval_s: 0.5  # a snapshot is remembered this often, s
  memory_keyframes: 4       # remembered snapshots kept (the newest)
  memory_forget_lost_s: 1.0 # tracking lost this long: the memory is forgotten, s
  reference_camera: -1      # -1: the centre camera
  queue_capacity: 4         # snapshots between acquisition and the pipeline
  overflow: latest          # the pipeline behind the cameras: latest (process the newest
                            #   snapshot, skip the older ones), drop_oldest (first in, first
                            #   out; full: drop the oldest) or drop_newest; a replay waits
                            #   for room and loses nothing whatever this says
  stall_after: -1           # fault injection: hang the pipeline after N snapshots (-1: never)
segmentation:
  kind: ground_truth        # ground_truth: the simulator's person masks; dnn: the person
                            #   network (docs/segmentation.md); fused: the network, the
                            #   remembered background's geometry and the last snapshots' people
                            #   (needs tracking); mask_files; none: nothing dynamic
  threshold: 0.7            # dynamic probability >= threshold is dynamic
  dilation_px: 3            # grow the dynamic regions by this radius, px (docs/method.md)
  mask_folder: ""           # mask_files: a dataset folder with segmasks/camN/<sec>.<nsec>.bmp
  cross_view: auto          # carry each view's people into the others: on, off, auto (on for
                            #   dnn and mask_files, off for the simulator's exact masks)
  dnn:
    model: ""               # ONNX model; "": models/selfie_segmentation_landscape.onnx (tools/setup
                            #   makes it and the square selfie_segmentation.onnx, 256x256)
    network_width: 256      # the model's input, px: 256x144 landscape, 256x256 square
    network_height: 144
    full_frame: true        # the network on every whole frame
    detector: none          # hog: OpenCV's people detector too, and the network on crops around
                            #   its detections (people far away on real images; ~60 ms a view)
    detector_scale: 1.0     # HOG on the frame scaled by this: finds people taller than ~100/scale px
    detector_threshold: 0.3 # HOG SVM margin a detection needs
    crop_margin: 0.2        # crops are (1 + 2 x margin) x the person's box height
    max_crops_per_view: 4   # strongest detections used per view
    batch: true             # one network call per snapshot (false: one per input; same result)
  fused:                    # kind fused: the cues beside the network (docs/segmentation.md)
    scale: 2                # the cues work at 1/scale of the reference's resolution
    window_px: 5            # odd window of the grey differences, working px
    agree_grey: 10          # mean |grey difference| at or below which two views see one point
    disagree_grey: 22       # ... at or above which the reference sees something else
    texture_grey: 4         # mean |grey gradient| along the baseline a window needs to verify
    appearance: true        # compare the reference with the remembered background's grey
    front_ratio: 1.25       # measured disparity > this x remembered (+1 px): in front, not
                            #   remembered, not tracked, carried (0: off)
    close_px: 10            # the fused mask is closed by this radius, working px
    min_region_px: 60       # smaller fused regions are dropped, working px
    carry: true             # carry the people of earlier snapshots
    carry_snapshots: 3      # ... for at most this many snapshots without evidence
    veto: true              # verified background vetoes the geometric and carried cues,
    veto_share: 0.5         #   and a network region more than this share verified static
depth:                      # static-background depth (docs/method.md; ELAS names)
  disp_min: 0               # disparity range searched, px (generalized disparity,
  disp_max: 150             #   S / depth with S = f * nearest baseline)
  disp_step: 1              # spacing of the candidate disparities, px
  support_threshold: 0.85   # support points: max. best/second-best cost ratio
  support_texture: 10       # support points: min. descriptor texture
  candidate_stepsize: 5     # support points: grid step, px
  incon_window_size: 5      # consistency filter: window, grid cells
  incon_threshold: 5        # consistency filter: max. disparity difference, px
  incon_min_support: 8      # consistency filter: min. agreeing neighbours
  lr_threshold: 2           # left-right check: max. disparity difference, px
  support_from_other_views: true  # support points behind people, from the other views
  min_support_points: 3     # fewer: a coarse plane-sweep prior instead of the triangulation
  support_edge_threshold: 1 # near people, drop support points beside a disparity step > this, px
  support_border_cells: 0   # border points every N candidate cells besides the four corners
                            #   (0: the corners only, as libelas), the nearest point's disparity
  grid_size: 20             # prior: candidate grid cell, px
  beta: 0.001               # prior: data-term weight
  gamma: 3                  # prior: uniform part
  sigma: 1                  # prior: Gaussian width, px
  sradius: 2                # prior: candidates within max(ceil(sigma*sradius), 2) px
  match_texture: 1          # dense: min. texture of a static reference pixel
  cost: median              # dense: median (robust, measured better) or variance (the paper)
  occlusion: halves         # dense: halves (better of left and right views, robust at static
                            #   occlusions) or all rays
  sampling: nearest         # dense: nearest or bilinear descriptor reads
  subpixel: true            # dense: parabola refinement
  subsampling: true         # dense: match every 2nd pixel in u and v, interpolate the rest
  speckle_size: 200         # post: segments smaller than this (px) are removed
  speckle_sim_threshold: 1  # post: max. disparity step inside a segment, px
  ipol_gap_width: 30        # post: gaps up to this width (px) are interpolated
  filter_adaptive_mean: true  # post: adaptive mean filter
  filter_median: false      # post: 3x3 median filter
  edge_radius: 7            # post: window of the colour-guided vote that gives the pixels beside a
                            #   depth step the far side's disparity where their colour is the far
                            #   side's (against foreground fattening); 0: off
  edge_sigma: 10            # post: its colour difference of weight 1/e, grey levels
  single_ray_sigma: 20      # post: Gaussian (px) over which the dynamic pixels that one other
                            #   view sees take the prior corrected by the measured pixels'
                            #   residuals (they have no data term); 0: off
lcm:
  url: "udpm://239.255.76.67:7667?ttl=0"  # or file:///path/run.lcmlog?mode=w, memq://
  image_encoding: jpeg      # jpeg or raw
  jpeg_quality: 90          # 1..100
  channel_prefix: LFSLAM_   # channels: REFERENCE, REFOCUSED, DEPTH, SNAPSHOT, TIMINGS, HEALTH,
                            #   TRIGGER
  publish_reference: true   # also publish the undistorted reference image
  publish_depth: true       # publish the static depth map on DEPTH
  depth_encoding: gray16_mm # gray16_mm (LE_GRAY16, millimetres, 0 = unknown) or float32 (m)
  publish_raw: false        # publish every snapshot's raw frames (lfslam.raw_snapshot_t), for
                            #   recording and replay; 5 x 720x540 mono at 10 Hz: 19.4 MB/s
  raw_channel: ""           # their channel; "": <prefix>RAW
tracking:                   # the RGB-D tracker on the refocused image and depth (pipeline/tracking)
  enabled: true             # publish POSE (bot_core.pose_t) for every processed snapshot
  trajectory: ""            # TUM file of the poses ("": none); lfslam-eval compares two
  groundtruth: ""           # simulated array only: TUM file of the true poses ("": none)
  features: 1500            # ORB features per image
  min_inliers: 25           # fewer pose inliers: tracking is lost (relocalisation follows)
  inlier_px: 3.0            # reprojection error of an inlier, px
  local_keyframes: 6        # keyframes whose points are matched by projection
  local_ba: true            # bundle-adjust the local window at each new keyframe
  loop_closure: true        # detect revisited places and correct the trajectory (pose graph);
                            #   health counts tracking_loops_detected / _closed
  cull_revisits: true       # drop a keyframe made where an older one is (a revisited place)
  max_keyframes: 400        # cap on the map (0: none); beyond it the map is thinned where
                            #   densest. ~140 KB each: 400 keyframes ~ 60 MB
run:
  duration_s: 0             # stop after this much trigger time; 0: until SIGTERM/SIGINT
  max_snapshots: 0          # stop after this many triggers; 0: no limit
  health_period_s: 1.0      # health message and systemd STATUS period
)";
}

}  // namespace lfslam
