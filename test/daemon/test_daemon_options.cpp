// SPDX-License-Identifier: GPL-3.0-or-later
// lfslamd's config: an accepted value must reach its field, in its unit. The rejections are tested
// end to end (test_daemon.py); these are the conversions and copies a wrong line would break
// silently: milliseconds to nanoseconds, the Aravis camera settings, the trigger's line.
#include "daemon/daemon_options.h"

#include <string>

#include <gtest/gtest.h>

namespace lfslam {
namespace {

DaemonOptions read(const std::string& yaml) {
  ConfigReader config = ConfigReader::parse(yaml, "test.yaml");
  return readDaemonOptions(config);
}

const std::string kCalibration = std::string(LFSLAM_TEST_DATA) + "/calibration/radtan5.yaml";

TEST(DaemonOptions, TheDefaultConfigGivesTheDefaultOptions) {
  const DaemonOptions parsed = read(defaultDaemonConfig());
  const DaemonOptions defaults;
  EXPECT_EQ(parsed.driver.kind, defaults.driver.kind);
  EXPECT_EQ(parsed.trigger.rate_hz, defaults.trigger.rate_hz);
  EXPECT_EQ(parsed.sync.timestamp_tolerance_ms, defaults.sync.timestamp_tolerance_ms);
  EXPECT_EQ(parsed.trigger.free_run.margin_ns, defaults.trigger.free_run.margin_ns);
  EXPECT_EQ(parsed.driver.aravis.exposure_us, defaults.driver.aravis.exposure_us);
  EXPECT_EQ(parsed.driver.aravis.packet_size, defaults.driver.aravis.packet_size);
  EXPECT_EQ(parsed.driver.aravis.binning, defaults.driver.aravis.binning);
  EXPECT_EQ(parsed.pipeline.queue_capacity, defaults.pipeline.queue_capacity);
  EXPECT_EQ(parsed.pipeline.overflow, defaults.pipeline.overflow);
  EXPECT_EQ(parsed.segmentation.kind, defaults.segmentation.kind);
  EXPECT_EQ(parsed.lcm.url, defaults.lcm.url);
}

TEST(DaemonOptions, FaultTimesInMillisecondsBecomeNanoseconds) {
  const DaemonOptions o = read(
      "driver:\n"
      "  seed: 9\n"
      "  first_frame_id: 123\n"
      "  faults:\n"
      "    - {camera: 2, drop: 0.25, late: 0.5, late_ms: 80, bad_status: 0.125, skew: 0.75,\n"
      "       skew_ms: -2.5, die_at_seq: 40, restart_at_seq: 30, restart_id_offset: 1000}\n");
  EXPECT_EQ(o.driver.seed, 9u);
  EXPECT_EQ(o.driver.first_frame_id, 123u);
  ASSERT_EQ(o.driver.faults.size(), 3u);  // cameras 0 and 1 without faults
  EXPECT_EQ(o.driver.faults[0].late_ns, 0);
  const CameraFaults& f = o.driver.faults[2];
  EXPECT_EQ(f.drop, 0.25);
  EXPECT_EQ(f.late, 0.5);
  EXPECT_EQ(f.late_ns, 80000000);
  EXPECT_EQ(f.bad_status, 0.125);
  EXPECT_EQ(f.skew, 0.75);
  EXPECT_EQ(f.skew_ns, -2500000);
  EXPECT_EQ(f.die_at_seq, 40);
  EXPECT_EQ(f.restart_at_seq, 30);
  EXPECT_EQ(f.restart_id_offset, 1000u);
  // Keys left out of an entry keep the defaults of CameraFaults.
  const DaemonOptions sparse = read("driver: {faults: [{camera: 0, late: 0.5}]}\n");
  EXPECT_EQ(sparse.driver.faults.at(0).late_ns, 0);
  EXPECT_EQ(sparse.driver.faults.at(0).skew_ns, 0);
  EXPECT_EQ(sparse.driver.faults.at(0).die_at_seq, -1);
}

TEST(DaemonOptions, AnyTriggerLineNumberAndNamedErrors) {
  const std::string cameras =
      "driver:\n  kind: aravis\n  calibration: " + kCalibration +
      "\n  aravis:\n    cameras: [{id: fake:A}, {id: fake:B}, {id: fake:C}, {id: fake:D}, "
      "{id: fake:E}]\n";
  for (const char* line : {"Line0", "Line9", "Line12"}) {
    const DaemonOptions o = read(cameras + "    master_trigger: " + line +
                                 "\ntrigger: {source: gpio, gpio: {line: 3}}\n");
    EXPECT_EQ(o.driver.aravis.master_trigger, line);
  }
  try {
    read("driver:\n  kind: aravis\n  calibration: " + kCalibration +
         "\n  aravis: {cameras: [{id: ''}]}\ntrigger: {source: gpio, gpio: {line: 3}}\n");
    ADD_FAILURE() << "an empty camera id was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("driver.aravis.cameras[0].id: must name the camera"),
              std::string::npos)
        << e.what();
  }
}

TEST(DaemonOptions, AravisCameraSettingsReachTheDriver) {
  const DaemonOptions o = read(
      "driver:\n"
      "  kind: aravis\n"
      "  calibration: " +
      kCalibration +
      "\n"
      "  aravis:\n"
      "    cameras: [{id: fake:A}, {id: fake:B}, {id: fake:C}, {id: fake:D}, {id: fake:E}]\n"
      "    master: 2\n"
      "    profile: raw\n"
      "    master_trigger: Line1\n"
      "    master_output_line: Line4\n"
      "    slave_trigger_line: Line5\n"
      "    pixel_format: BayerRG8\n"
      "    width: 720\n"
      "    height: 540\n"
      "    offset_x: 16\n"
      "    offset_y: 8\n"
      "    binning: 2\n"
      "    exposure_mode: master_auto\n"
      "    exposure_sync_period_s: 0.5\n"
      "    exposure_us: 1234.5\n"
      "    gain_db: 6.5\n"
      "    buffers: 12\n"
      "    packet_size: 8228\n"
      "    packet_delay_ns: 2500\n"
      "    packet_resend: false\n"
      "    packet_timeout_us: 3000\n"
      "    frame_retention_us: 50000\n"
      "    socket_buffer_bytes: 4194304\n"
      "    realtime_priority: 20\n"
      "    features: [{name: AcquisitionFrameRateEnable, value: 'true'}]\n"
      "trigger: {source: gpio, gpio: {chip: gpiochip1, line: 17, pulse_width_us: 500}}\n");
  const AravisArrayOptions& a = o.driver.aravis;
  EXPECT_EQ(a.cameras,
            (std::vector<std::string>{"fake:A", "fake:B", "fake:C", "fake:D", "fake:E"}));
  EXPECT_EQ(a.master, 2);
  EXPECT_EQ(a.profile, AravisProfile::kRaw);
  EXPECT_EQ(a.master_trigger, "Line1");
  EXPECT_EQ(a.master_output_line, "Line4");
  EXPECT_EQ(a.slave_trigger_line, "Line5");
  EXPECT_EQ(a.pixel_format, AravisPixelFormat::kBayerRG8);
  EXPECT_EQ(a.width, 720);
  EXPECT_EQ(a.height, 540);
  EXPECT_EQ(a.offset_x, 16);
  EXPECT_EQ(a.offset_y, 8);
  EXPECT_EQ(a.binning, 2);
  EXPECT_EQ(a.exposure_mode, AravisExposureMode::kMasterAuto);
  EXPECT_EQ(a.exposure_sync_period_s, 0.5);
  EXPECT_EQ(a.exposure_us, 1234.5);
  EXPECT_EQ(a.gain_db, 6.5);
  EXPECT_EQ(a.buffers, 12);
  EXPECT_EQ(a.packet_size, 8228);
  EXPECT_EQ(a.packet_delay_ns, 2500);
  EXPECT_FALSE(a.packet_resend);
  EXPECT_EQ(a.packet_timeout_us, 3000);
  EXPECT_EQ(a.frame_retention_us, 50000);
  EXPECT_EQ(a.socket_buffer_bytes, 4194304);
  EXPECT_EQ(a.realtime_priority, 20);
  ASSERT_EQ(a.features.size(), 1u);
  EXPECT_EQ(a.features[0],
            (std::pair<std::string, std::string>{"AcquisitionFrameRateEnable", "true"}));
  EXPECT_EQ(o.driver.calibration, kCalibration);
  EXPECT_EQ(o.trigger.source, "gpio");
  EXPECT_EQ(o.trigger.gpio.chip, "gpiochip1");
  EXPECT_EQ(o.trigger.gpio.line_offset, 17);
  EXPECT_EQ(o.trigger.gpio.pulse_width_us, 500);
}

TEST(DaemonOptions, TriggerSyncAndPipelineValuesInTheirUnits) {
  const DaemonOptions o = read(
      "trigger:\n"
      "  rate_hz: 20\n"
      "  realtime: false\n"
      "  free_run: {margin_ms: 7.5, clock_window: 32}\n"
      "  gpio: {line: MASTER_TRIG, active_low: true}\n"
      "sync: {late_after_periods: 0.25, deadline_periods: 3, timestamp_tolerance_ms: 1.5,\n"
      "       silent_after_s: 2.5}\n"
      "pipeline: {backend: cpu, queue_capacity: 2, overflow: drop_newest, reference_camera: 1,\n"
      "           memory_forget_lost_s: 0.25, memory_keyframes: 6}\n"
      "lcm: {url: 'memq://', jpeg_quality: 75, channel_prefix: ROBOT_, raw_channel: RAWS}\n"
      "run: {max_snapshots: 42, health_period_s: 0.5}\n");
  EXPECT_EQ(o.trigger.rate_hz, 20);
  EXPECT_FALSE(o.trigger.realtime);
  EXPECT_EQ(o.trigger.free_run.margin_ns, 7500000);
  EXPECT_EQ(o.trigger.free_run.clock_window, 32);
  EXPECT_EQ(o.trigger.gpio.line_offset, -1);  // a name, not an offset
  EXPECT_EQ(o.trigger.gpio.line_name, "MASTER_TRIG");
  EXPECT_TRUE(o.trigger.gpio.active_low);
  EXPECT_EQ(o.sync.late_after_periods, 0.25);
  EXPECT_EQ(o.sync.deadline_periods, 3);
  EXPECT_EQ(o.sync.timestamp_tolerance_ms, 1.5);
  EXPECT_EQ(o.sync.silent_after_s, 2.5);
  EXPECT_EQ(o.pipeline.backend, "cpu");
  EXPECT_EQ(o.pipeline.queue_capacity, 2u);
  EXPECT_EQ(o.pipeline.overflow, OverflowPolicy::kDropNewest);
  EXPECT_EQ(o.pipeline.reference_camera, 1);
  EXPECT_EQ(o.pipeline.memory_forget_lost_s, 0.25);
  EXPECT_EQ(o.pipeline.memory_keyframes, 6);
  EXPECT_EQ(o.lcm.url, "memq://");
  EXPECT_EQ(o.lcm.jpeg_quality, 75);
  EXPECT_EQ(rawChannel(o.lcm), "RAWS");
  EXPECT_EQ(o.run.max_snapshots, 42);
  EXPECT_EQ(o.run.health_period_s, 0.5);
}

}  // namespace
}  // namespace lfslam
