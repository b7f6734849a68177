// Frames and synchronised snapshots: what flows from the drivers into the pipeline.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace lfslam {

/// One camera's image of one trigger.
struct Frame {
  int camera = -1;             ///< Index in the array (calibration order).
  uint64_t frame_id = 0;       ///< The camera's own frame counter.
  int64_t camera_time_ns = 0;  ///< Exposure time stamp on the camera's clock, ns.
  int64_t host_time_ns = 0;    ///< Host CLOCK_MONOTONIC when the frame arrived, ns.
  cv::Mat image;               ///< 8-bit pixels: CV_8UC1 (mono) or CV_8UC3 (BGR).
};

/// The K frames of one trigger, in array order.
struct Snapshot {
  uint64_t seq = 0;  ///< Trigger sequence number.
  int64_t trigger_time_ns =
      0;  ///< Trigger time on the host's CLOCK_MONOTONIC (or a virtual clock), ns.
  std::vector<Frame> frames;  ///< One per camera, frames[k].camera == k.
};

}  // namespace lfslam
