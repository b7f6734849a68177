// SPDX-License-Identifier: GPL-3.0-or-later
// The simulated camera array: the scene simulator behind the CameraArray interface, with the
// clocks, frame ids and faults of real cameras.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "drivers/camera_array.h"
#include "drivers/trigger.h"

namespace lfslam {
namespace sim {
class Simulator;
}

/// Faults to inject into one camera. Probabilities are per frame, drawn from the array's seed.
struct CameraFaults {
  double drop = 0;                 ///< The frame is never delivered; its id is used up (an id gap).
  double late = 0;                 ///< The frame arrives `late_ns` later than usual.
  int64_t late_ns = 0;             ///< Extra delay of a late frame, ns.
  double bad_status = 0;           ///< The frame arrives with BufferStatus::kMissingPackets.
  double skew = 0;                 ///< The frame's camera time stamp is off by `skew_ns`.
  int64_t skew_ns = 0;             ///< Time stamp error of a skewed frame, ns.
  int64_t die_at_seq = -1;         ///< From this trigger on, the camera sends nothing (-1: never).
  int64_t restart_at_seq = -1;     ///< At this trigger the camera restarts (-1: never): it skips
                                   ///< the frame and its ids jump by restart_id_offset.
  uint32_t restart_id_offset = 0;  ///< Id jump at a restart.
};

struct SimulatedArrayOptions {
  int cameras = 5;                      ///< K (must match the simulator's array when rendering).
  uint32_t first_frame_id = 65400;      ///< Raw id of the first frame: near the 16-bit wrap, like
                                        ///< Aravis' fake cameras, so that wrapping is exercised.
  int64_t latency_ns = 8000000;         ///< Trigger to host arrival, plus camera_stagger_ns per
                                        ///< camera index.
  int64_t camera_stagger_ns = 1000000;  ///< Each camera's frame arrives this much after the last.
  double clock_drift_ppm = 20;          ///< Camera clocks run fast or slow by up to this.
  uint64_t seed = 1;                    ///< Camera clock offsets, drifts and fault draws.
  std::vector<CameraFaults> faults;     ///< Per camera; empty or shorter: no faults.
  bool render = true;                   ///< false: frames without pixels (for synchroniser tests).
  bool tag_frames = false;              ///< With render false: a 1x8 CV_8UC1 image holding the true
                                        ///< trigger seq instead of no pixels (see frameTag()).
  uint32_t id_modulus = 65536;          ///< Raw ids count modulo this (GigE: 16 bits).
  bool id_skips_zero = true;            ///< Ids wrap from modulus-1 to 1 (GigE Vision), not to 0.

  /// Trigger to the arrival of the last camera's frame (without injected lateness).
  int64_t slowestArrivalNs() const { return latency_ns + camera_stagger_ns * (cameras - 1); }
};

/// A fault the array injected, for tests to compare against what the synchroniser reports.
struct InjectedFault {
  enum class Kind : uint8_t {
    kDrop,       ///< Frame never delivered, id used up.
    kLate,       ///< Delivered late_ns later than usual.
    kBadStatus,  ///< Delivered with BufferStatus::kMissingPackets.
    kSkew,       ///< Camera time stamp off by skew_ns.
    kDead,       ///< Camera dead at this trigger (die_at_seq and after).
    kRestart,    ///< Camera restarted at this trigger: no frame, ids jump.
  };
  uint64_t seq = 0;  ///< Trigger seq.
  int camera = -1;
  Kind kind = Kind::kDrop;
};

/// Cameras that are "wired" to a trigger: onTrigger() is the trigger line. Frames of trigger
/// seq show the simulator's snapshot seq (looping over the sequence) and are delivered to the
/// frame callback in the caller's thread, in order of their host arrival time; frames whose
/// arrival lies in the future (late ones) are held until a later onTrigger() or drain() passes it.
/// Triggers before start() or after stop() are ignored; ids keep counting across acquisitions
/// (like FLIR cameras). The frame callback must not call back into the array.
class SimulatedArray : public CameraArray {
 public:
  /// `simulator` may be null when options.render is false.
  SimulatedArray(const sim::Simulator* simulator, SimulatedArrayOptions options);
  ~SimulatedArray() override;
  int size() const override;
  void start(FrameCallback on_frame) override;
  void stop() override;
  std::string cameraName(int camera) const override;
  /// cameraName() without an array: "sim-camK".
  static std::string nameOf(int camera);
  /// The trigger line: exposes all cameras for this pulse.
  void onTrigger(const TriggerEvent& event) override;
  /// Delivers every held frame whose arrival time is at or before `now_ns`.
  void drain(int64_t now_ns);
  /// Frames exposed and not yet delivered.
  size_t framesInFlight() const;
  /// Renders the images of trigger `seq` now, so that its onTrigger() finds them ready: a paced
  /// caller renders in the time between pulses and its frames then arrive `latency_ns` after
  /// their trigger, as real cameras', instead of after the rendering. Changes no pixel, id or
  /// fault; a no-op without rendering.
  void renderAhead(uint64_t seq);
  /// Every fault injected so far, in trigger order.
  std::vector<InjectedFault> injectedFaults() const;
  /// The true trigger seq of a frame made with tag_frames; nullopt for any other image.
  static std::optional<uint64_t> frameTag(const cv::Mat& image);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lfslam
