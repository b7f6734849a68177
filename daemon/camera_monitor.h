// SPDX-License-Identifier: GPL-3.0-or-later
// Per-camera liveness for health: frames counted as they arrive (any driver), silence and loss
// detected by the supervising thread, transport counters added from the Aravis array.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "drivers/aravis/aravis_array.h"
#include "drivers/camera_array.h"
#include "lfslam/camera_health_t.hpp"

namespace lfslam {

/// A camera's state as health reports it.
enum class CameraState : uint8_t {
  kOk,      ///< Frames arrive.
  kSilent,  ///< No frame for silent_after (no trigger reaching it, a stalled stream).
  kLost,    ///< Its control channel is lost (cable, power); reconnection is under way.
};

const char* toString(CameraState state);

/// onFrame() from the camera threads; update() and health() from the supervising thread.
class CameraMonitor {
 public:
  /// `silent_after_ns`: how long without a frame makes a camera silent.
  CameraMonitor(std::vector<std::string> names, int64_t silent_after_ns);
  /// A frame arrived now (host CLOCK_MONOTONIC `now_ns`).
  void onFrame(const RawFrame& frame, int64_t now_ns) {
    onFrame(frame.camera, frame.status == BufferStatus::kSuccess, now_ns);
  }
  /// Camera `camera`'s frame, good or not, arrived (or was replayed) now.
  void onFrame(int camera, bool good, int64_t now_ns);
  /// A loss of the camera's control channel (any thread).
  void onLost(int camera);
  /// Re-evaluates every state at `now_ns`; `lost[k]`: camera k's control is lost now (empty: none
  /// can be). Returns a log line per change ("camera X: silent, no frame for 1.2 s", ...).
  std::vector<std::string> update(int64_t now_ns, const std::vector<bool>& lost);
  /// A camera came back from a reconnection.
  void onReconnected(int camera);
  /// True when any camera is not ok (the daemon is degraded).
  bool degraded() const;
  /// The health entries at `now_ns`; `transport` (Aravis' counters) may be empty.
  std::vector<lfslam::camera_health_t> health(int64_t now_ns,
                                              const std::vector<CameraStats>& transport) const;
  int size() const { return static_cast<int>(cameras_.size()); }

 private:
  struct Camera {
    std::string name;
    std::atomic<uint64_t> frames{0}, bad_frames{0}, losses{0};
    std::atomic<int64_t> last_frame_ns{0};  // 0: none yet
    CameraState state = CameraState::kOk;   // supervising thread only
    uint64_t silences = 0, reconnects = 0;  // supervising thread only
  };
  const int64_t silent_after_ns_;
  int64_t started_ns_ = 0;  // the first update(): silence is counted from then
  std::vector<std::unique_ptr<Camera>> cameras_;
};

}  // namespace lfslam
