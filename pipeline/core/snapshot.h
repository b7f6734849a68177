// SPDX-License-Identifier: GPL-3.0-or-later
// Frames and synchronised snapshots: what flows from the drivers into the pipeline.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace lfslam {

/// Why a camera's frame is not usable in a snapshot (kOk: it is).
enum class FrameProblem : uint8_t {
  kOk = 0,       ///< The frame belongs to the trigger and is good.
  kMissing = 1,  ///< No frame of this camera arrived for the trigger before the deadline.
  kLate = 2,     ///< The frame arrived, but later than the late threshold after its trigger.
  kBadStatus =
      3,       ///< The camera delivered it with an error status (missing packets, timeout, ...).
  kIdGap = 4,  ///< The camera's frame ids skipped this trigger (a frame it never sent).
  kTimestamp = 5,  ///< Its camera time stamp does not fit the trigger time within tolerance.
};
inline constexpr int kFrameProblemCount = 6;

/// Stable lower-case name of a problem ("ok", "missing", "late", "bad_status", "id_gap",
/// "timestamp"), as counters and messages call it.
const char* toString(FrameProblem problem);

/// One camera's image of one trigger.
struct Frame {
  int camera = -1;             ///< Index in the array (calibration order).
  uint64_t frame_id = 0;       ///< The camera's frame counter, unwrapped (monotonic).
  int64_t camera_time_ns = 0;  ///< Exposure time stamp on the camera's clock, ns.
  int64_t host_time_ns = 0;    ///< Host CLOCK_MONOTONIC (or virtual clock) at arrival, ns.
  FrameProblem problem = FrameProblem::kOk;  ///< kOk, or why this frame is not usable.
  uint8_t buffer_status = 0;  ///< The driver's status of the buffer (drivers' BufferStatus;
                              ///< 0 = success), as delivered.
  cv::Mat image;              ///< 8-bit pixels: CV_8UC1 (mono) or CV_8UC3 (BGR); may be empty
                              ///< when the frame is missing.
  cv::Mat truth_mask;         ///< Simulated cameras only: CV_8UC1, 255 = person (ground truth).
};

/// The K frames of one trigger, in array order.
struct Snapshot {
  uint64_t seq = 0;             ///< Trigger sequence number.
  int64_t trigger_time_ns = 0;  ///< Trigger time: CLOCK_MONOTONIC (or a virtual clock), ns.
  int64_t assembled_ns = 0;     ///< CLOCK_MONOTONIC when it left the synchronizer (0: unset).
  int64_t utime = 0;  ///< The trigger time on the epoch, us (epochMicros when assembled, or as
                      ///< recorded): the utime of every message about this snapshot. 0: unset.
  std::vector<Frame> frames;  ///< One per camera, frames[k].camera == k.

  /// True when every camera's frame is there and good.
  bool complete() const;
  /// Bit (1 << problem) set for every problem of any frame; 0 when complete.
  uint32_t problems() const;
  /// utime, or when unset the trigger time moved onto the epoch now.
  int64_t epochUtime() const;
};

}  // namespace lfslam
