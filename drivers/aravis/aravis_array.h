// SPDX-License-Identifier: GPL-3.0-or-later
// The camera array on Aravis 0.8: K GenICam cameras (GigE Vision, USB3 Vision, or Aravis'
// in-process fakes), one master that the trigger drives and slaves wired to its output line.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "drivers/camera_array.h"

// Aravis' own typedef (G_DECLARE_DERIVABLE_TYPE), so that this header needs no glib.
typedef struct _ArvDevice ArvDevice;

namespace lfslam {

/// Which feature writes configure the cameras (docs/aravis.md, docs/bringup.md).
enum class AravisProfile : uint8_t {
  kAravisFake,  ///< Aravis' fake camera: ExposureTimeAbs, GainRaw; every camera triggered by
                ///< master_trigger (free_run at frame_rate_hz, Software, or Line0: nothing).
  kBlackflyS,   ///< FLIR Blackfly S: the master triggered by master_trigger, ExposureActive out
                ///< on master_output_line; slaves on slave_trigger_line, TriggerOverlap ReadOut.
  kRaw,         ///< Only `features`: the config carries every write.
};

/// The pixel format the cameras are set to. Frames are delivered as CV_8UC1 (Mono8) or
/// CV_8UC3 BGR (the others).
enum class AravisPixelFormat : uint8_t {
  kMono8,     ///< 8-bit grey.
  kBayerRG8,  ///< 8-bit RGGB mosaic, debayered to BGR on the host.
  kRGB8,      ///< 8-bit RGB, reordered to BGR.
};

/// How exposure and gain are set.
enum class AravisExposureMode : uint8_t {
  kFixed,       ///< exposure_us and gain_db on every camera, auto off.
  kMasterAuto,  ///< blackfly_s: ExposureAuto and GainAuto Continuous on the master, the slaves
                ///< fixed; syncExposure() copies the master's values to them (aravis_fake: the
                ///< fake has no auto, syncExposure() copies its ExposureTimeAbs and GainRaw).
};

/// The array's cameras and how to configure them.
struct AravisArrayOptions {
  /// In array order: serial, user id, IP address or Aravis device id; "fake:NAME" is an
  /// in-process fake camera with serial NAME (no network). Serials and user ids are looked up by
  /// GigE discovery (broadcast): production configs should use addresses.
  std::vector<std::string> cameras;
  int master = 0;                                     ///< Index of the master camera.
  AravisProfile profile = AravisProfile::kBlackflyS;  ///< Which feature writes to make.
  /// blackfly_s: the master's trigger: "LineN" (an input line driven by the host GPIO),
  /// "Software" (triggerSoftware()), or "free_run" (AcquisitionFrameRate). aravis_fake: the same
  /// on every camera (fakes have no trigger wire; "LineN" is the fake's Line0, which nothing
  /// drives: no frames).
  std::string master_trigger = "Line0";
  std::string master_output_line = "Line2";  ///< blackfly_s: the master's line wired to the slaves.
  std::string slave_trigger_line = "Line3";  ///< blackfly_s: the slaves' trigger input line.
  AravisPixelFormat pixel_format = AravisPixelFormat::kMono8;  ///< Not written by the raw profile.
  int width = 0;     ///< Image width, px; 0: leave the camera's.
  int height = 0;    ///< Image height, px; 0: leave the camera's.
  int offset_x = 0;  ///< ROI left edge on the (binned) sensor, px; written after width.
  int offset_y = 0;  ///< ROI top edge on the (binned) sensor, px; written after height.
  int binning = 1;   ///< Binning, horizontal = vertical; written before width/height.
  /// fixed: exposure_us/gain_db everywhere; master_auto: auto on the master, copied by
  /// syncExposure().
  AravisExposureMode exposure_mode = AravisExposureMode::kFixed;
  double exposure_sync_period_s = 1.0;  ///< master_auto: how often to call syncExposure(), s.
  double exposure_us = 5000;            ///< Fixed exposure, the same on every camera, us.
  double gain_db = 0;         ///< Fixed gain, the same on every camera, dB (the fake: GainRaw).
  double frame_rate_hz = 10;  ///< aravis_fake, and blackfly_s with master_trigger free_run.
  int buffers = 8;            ///< Stream buffers per camera.
  int packet_size = 0;        ///< GigE: packet size, bytes; 0: negotiate the largest that passes.
  int packet_delay_ns = 0;    ///< GigE: inter-packet delay, ns (interleaves the cameras' streams).
  bool packet_resend = true;  ///< GigE: ask the camera to resend missing packets.
  int packet_timeout_us = 20000;    ///< GigE: wait this long for a missing packet before a resend.
  int frame_retention_us = 100000;  ///< GigE: give up on an incomplete frame after this long.
  int socket_buffer_bytes = 0;      ///< GigE: stream socket receive buffer; 0: sized to the payload
                                    ///< by Aravis (the kernel caps either at net.core.rmem_max).
  /// aravis_fake with master_trigger Software: the AcquisitionFrameRate written, the rate at which
  /// a fake would look for TriggerSoftware (the 0.8 GV fake polls at a fixed 25 Hz regardless).
  double software_trigger_poll_hz = 1000;
  int realtime_priority = 0;  ///< SCHED_FIFO priority of the stream threads; 0: leave them.
  /// Written to every camera after the profile, in order: feature and value as GenICam strings
  /// (a command feature is executed; its value is ignored).
  std::vector<std::pair<std::string, std::string>> features;
  /// Opens camera `index` (tests, other transports); returns a new reference or null with
  /// `error` set. Empty: "fake:NAME" makes an in-process fake, anything else arv_open_device().
  std::function<ArvDevice*(int index, const std::string& id, std::string* error)> open_device;
  /// Called once per loss (from an Aravis thread) when a camera's control channel is lost.
  std::function<void(int camera)> on_camera_lost;
};

/// A camera's stream counters, for health.
/// Opens and configures every camera in the constructor (throws std::runtime_error naming the
/// camera, and the feature and value of a failed write); start() creates one stream per camera
/// whose thread converts each buffer into a RawFrame (raw 16-bit GigE-style id, camera time
/// stamp, host CLOCK_MONOTONIC arrival, status, image) and calls the consumer: from K threads at
/// once. Slaves start before the master and stop after it.
class AravisCameraArray : public CameraArray {
 public:
  explicit AravisCameraArray(AravisArrayOptions options);
  ~AravisCameraArray() override;
  int size() const override;
  /// Throws std::runtime_error if a stream or acquisition cannot start.
  void start(FrameCallback on_frame) override;
  void stop() override;
  std::string cameraName(int camera) const override;
  /// Counters per camera, the transport's included; safe from any thread.
  std::vector<CameraStats> stats() const override;
  bool countsTransport() const override { return true; }
  /// Control lost, or closed after a failed reconnect().
  bool lost(int camera) const override;
  /// master_trigger Software: executes TriggerSoftware on the master (blackfly_s, raw), or on
  /// every camera (aravis_fake), each from its own thread, and waits at most 200 ms for them;
  /// false with `error` set (the first failure; the other cameras are still triggered; a camera
  /// with control lost or a command still in flight is skipped). Call Synchronizer::onTrigger()
  /// with the host time just before it. Safe from one trigger thread, also during reconnect().
  bool triggerSoftware(std::string* error);
  /// Reads the master's current exposure time and gain (blackfly_s, raw: ExposureTime, Gain;
  /// aravis_fake: ExposureTimeAbs, GainRaw) and writes them to every slave, so that the array
  /// stays equal under the master's auto exposure (exposure_mode master_auto; it works in fixed
  /// mode too). false with `error` set (the first failure; the other slaves are still written; a
  /// camera with control lost or closed is skipped and reported). Each camera's device is used
  /// under the lock triggerSoftware() and reconnect() take: safe from the supervising thread
  /// while the streams run; call it every exposure_sync_period_s.
  bool syncExposure(std::string* error) override;
  /// Cameras that have been streaming without a frame for at least `silence_ns` at `now_ns`
  /// (CLOCK_MONOTONIC), one line each: "camera NAME (index K): no frame for N ms". A triggered
  /// array without pulses, a dead stream or a lost camera is silent. Safe from any thread.
  std::vector<std::string> silenceReport(int64_t now_ns, int64_t silence_ns) const;
  /// The camera's device (tests reach the fakes through it); owned by the array; null after a
  /// failed reconnect().
  ArvDevice* device(int camera) const;
  /// Closes camera `camera` and opens and configures it again (after its control was lost),
  /// restarting its stream if the array runs; then call Synchronizer::rearm(camera). false
  /// with `error` set when it cannot (the camera stays closed; call again later, backing off).
  /// Not concurrent with start(), stop() or itself: call from the thread that owns the array.
  bool reconnect(int camera, std::string* error) override;

  /// A frame id in the GigE convention the synchronizer expects (16 bits, 65535 -> 1): GigE ids
  /// pass unchanged, 64-bit ids (USB3, GigE Vision 2 extended ids) are folded onto it.
  static uint32_t gigeFrameId(uint64_t id);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The profile's feature writes for one camera (without `features`), in the order they are made.
std::vector<std::pair<std::string, std::string>> aravisProfileWrites(const AravisArrayOptions& o,
                                                                     bool master);
/// Writes one GenICam feature from its string form (a command is executed, `value` ignored);
/// throws std::runtime_error naming `camera`, the feature and the value.
void setAravisFeature(ArvDevice* device, const std::string& camera, const std::string& feature,
                      const std::string& value);
/// A feature's value as a string (a command: "(command)"); throws std::runtime_error naming
/// `camera` and the feature.
std::string getAravisFeature(ArvDevice* device, const std::string& camera,
                             const std::string& feature);

/// "aravis_fake", "blackfly_s", "raw" -> the profile; throws std::invalid_argument otherwise.
AravisProfile parseAravisProfile(const std::string& name);
/// "Mono8", "BayerRG8", "RGB8" -> the format; throws std::invalid_argument otherwise.
AravisPixelFormat parseAravisPixelFormat(const std::string& name);
/// "fixed", "master_auto" -> the mode; throws std::invalid_argument otherwise.
AravisExposureMode parseAravisExposureMode(const std::string& name);

}  // namespace lfslam
