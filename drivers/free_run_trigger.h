// SPDX-License-Identifier: GPL-3.0-or-later
// The trigger of a free-running master: no host pulse, so the master camera's own frames say
// when the array fired (rigs without the GPIO wire; Aravis' free-running fake cameras).
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "drivers/camera_array.h"
#include "drivers/trigger.h"

namespace lfslam {

/// How master frames become trigger events.
struct FreeRunTriggerOptions {
  int master = 0;               ///< Index of the free-running master camera.
  std::string master_name;      ///< For name(): "free_run:<master_name>".
  uint32_t id_modulus = 65536;  ///< The master's raw frame ids count modulo this (GigE: 16 bits).
  bool id_skips_zero = true;    ///< Ids wrap from modulus-1 to 1 (GigE Vision), not to 0.
  int clock_window = 64;        ///< Master frames over which the clock mapping is the minimum.
  int64_t margin_ns = 20'000'000;  ///< Trigger times are put this much before the master's earliest
                                   ///< arrival, so no slave frame arrives before its trigger.
};

/// Turns each master frame into a TriggerEvent. seq follows the master's frame counter (unwrapped,
/// from 0 at its first frame), so a frame the master lost is a skipped seq (an overrun), never a
/// shifted one. The time is the master's camera time stamp mapped onto the host clock by the lower
/// envelope of (arrival - stamp) over the last clock_window good frames - the transport's fastest
/// latency, which follows a drifting camera clock - minus margin_ns. Frames without a usable stamp
/// are placed one period per id after the previous event. Events are delivered from onFrame(),
/// i.e. from the camera's thread; a seq or time that would not increase is not emitted.
class FreeRunTrigger : public Trigger {
 public:
  explicit FreeRunTrigger(FreeRunTriggerOptions options);
  /// `rate_hz`: the master's nominal frame rate (spaces frames without a stamp).
  void start(double rate_hz, Callback on_pulse) override;
  void stop() override;
  /// Master frame ids skipped (frames the master never delivered).
  uint64_t overruns() const override;
  std::string name() const override;
  /// Every frame of the array goes through here; the master's make the events. Any thread.
  void onFrame(const RawFrame& frame);
  /// The master restarted (reconnect): its ids are learned again, seq continues after the last.
  void rearm();

  using FrameSink = std::function<void(RawFrame&&)>;
  /// Orders the array's frames for the synchronizer, which must see a trigger before the frames
  /// of it: a master frame makes its event (onFrame()) and goes to `sink`, then the slave frames
  /// held for it; a slave frame goes straight on within half a period after a master frame,
  /// else it is held until the next master frame (slaves exposed with the master may arrive
  /// first) or release(). Any thread.
  void route(RawFrame&& frame, const FrameSink& sink);
  /// Passes on the held frames that arrived before `now_ns` - half a period (the master's frame
  /// did not come).
  void release(int64_t now_ns, const FrameSink& sink);

 private:
  const FreeRunTriggerOptions options_;
  mutable std::mutex mutex_;
  Callback on_pulse_;
  int64_t period_ns_ = 100'000'000;
  bool running_ = false;
  bool have_id_ = false;
  uint64_t last_raw_position_ = 0;  // of the last master frame, in the id cycle
  uint64_t next_seq_ = 0;           // seq of the next frame in order
  bool emitted_ = false;
  uint64_t last_seq_ = 0;
  int64_t last_time_ns_ = 0;
  uint64_t overruns_ = 0;
  std::deque<int64_t> latencies_;  // arrival - stamp of the last good frames
  std::mutex route_mutex_;         // route() and release(): one frame at a time into the sink
  int64_t last_master_arrival_ns_ = 0;
  std::vector<RawFrame> held_;  // slave frames waiting for their master frame
};

}  // namespace lfslam
