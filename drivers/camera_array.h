// SPDX-License-Identifier: GPL-3.0-or-later
// The camera array interface: K cameras that deliver frames with ids, time stamps and status.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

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
};

}  // namespace lfslam
