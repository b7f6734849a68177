// SPDX-License-Identifier: GPL-3.0-or-later
// The camera array interface: K cameras that deliver frames with ids, time stamps and status.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "drivers/trigger.h"

namespace lfslam {

/// The status a camera driver reports with a buffer (Aravis' ArvBufferStatus, reduced).
enum class BufferStatus : uint8_t {
  kSuccess,         ///< Complete and valid.
  kMissingPackets,  ///< Some packets never arrived.
  kTimeout,         ///< The frame timed out in the driver.
  kSizeMismatch,    ///< Payload size differs from what the camera announced.
  kAborted,         ///< Acquisition stopped while the frame was in flight.
  kOther,           ///< Any other error.
};

/// A frame as a camera delivers it, before synchronisation.
struct RawFrame {
  int camera = -1;             ///< Index in the array.
  uint32_t frame_id = 0;       ///< The camera's raw counter (GigE: 16 bits, skipping 0 on wrap).
  int64_t camera_time_ns = 0;  ///< The camera's own clock, ns.
  int64_t host_time_ns = 0;    ///< Host CLOCK_MONOTONIC (or virtual clock) at arrival, ns.
  BufferStatus status = BufferStatus::kSuccess;
  cv::Mat image;       ///< CV_8UC1 or CV_8UC3 (BGR).
  cv::Mat truth_mask;  ///< Simulated cameras only: CV_8UC1, 255 where a person is (the
                       ///< ground-truth segmenter's input); empty from real cameras.
};

/// What a driver counts per camera, for health and bring-up. Counters a driver does not keep stay
/// 0 (the simulated array keeps none: the daemon's own per-camera counts cover it).
struct CameraStats {
  uint64_t frames = 0;             ///< Frames delivered to the consumer (any status).
  uint64_t bad_frames = 0;         ///< Of those, with a status other than kSuccess.
  uint64_t id_gaps = 0;            ///< Frame ids never received (a late frame fills its gap).
  uint64_t last_frame_id = 0;      ///< The last frame id, unwrapped (64 bits, first one as sent).
  uint64_t completed = 0;          ///< Transport: buffers completed (Aravis).
  uint64_t failures = 0;           ///< Transport: buffers failed (Aravis).
  uint64_t underruns = 0;          ///< Transport: frames lost for want of a free buffer.
  uint64_t missing_packets = 0;    ///< GigE: packets never received.
  uint64_t resent_packets = 0;     ///< GigE: packets recovered by resend.
  uint64_t incomplete_frames = 0;  ///< Frames with status kMissingPackets.
  uint64_t timeouts = 0;           ///< Frames with status kTimeout.
  bool control_lost = false;       ///< The control channel was lost (cable, power, heartbeat).
  uint64_t reconnects = 0;         ///< Successful reconnect() calls.
  int64_t streaming_since_ns = 0;  ///< CLOCK_MONOTONIC when its acquisition (re)started; 0: none.
  int64_t last_frame_host_ns = 0;  ///< CLOCK_MONOTONIC arrival of its last frame; 0: none since.

  /// How long the camera has been streaming without a frame at `now_ns` (CLOCK_MONOTONIC): since
  /// its last frame, or since its acquisition started; 0 when it is not streaming.
  int64_t silentNs(int64_t now_ns) const;
};

/// K cameras. Frames are delivered from the driver's threads (or synchronously from the
/// simulated array), in any order across cameras.
class CameraArray {
 public:
  using FrameCallback = std::function<void(RawFrame&&)>;
  virtual ~CameraArray() = default;
  /// Number of cameras.
  virtual int size() const = 0;
  /// Starts streaming into `on_frame`.
  virtual void start(FrameCallback on_frame) = 0;
  /// Stops streaming; no callback runs after it returns.
  virtual void stop() = 0;
  /// For messages: the camera's serial, user id or address.
  virtual std::string cameraName(int camera) const = 0;
  /// A trigger pulse went out. Cameras wired to the trigger line ignore it (the default);
  /// simulated ones expose here.
  virtual void onTrigger(const TriggerEvent& /*event*/) {}

  // What a driver of real cameras adds; the defaults are those of cameras that cannot be lost.
  /// The driver's counters, one per camera (safe from any thread); empty when it keeps none.
  virtual std::vector<CameraStats> stats() const { return {}; }
  /// Whether the transport counters of stats() mean anything (packets, buffers): the summary
  /// prints them then.
  virtual bool countsTransport() const { return false; }
  /// Whether camera `camera` lost its control channel or is closed after a failed reconnect().
  virtual bool lost(int /*camera*/) const { return false; }
  /// Reopens a lost camera (and restarts its stream if the array runs); then call
  /// Synchronizer::rearm(camera). false with `error` set when it cannot: call again later. From
  /// the thread that owns the array.
  virtual bool reconnect(int camera, std::string* error);
  /// Writes the master's automatic exposure and gain to the other cameras, for a driver whose
  /// array is configured so (Aravis' exposure_mode master_auto); false with `error` set. The
  /// default has nothing to keep in step.
  virtual bool syncExposure(std::string* /*error*/) { return true; }
};

}  // namespace lfslam
