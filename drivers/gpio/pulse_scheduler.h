// SPDX-License-Identifier: GPL-3.0-or-later
// Trigger pulse timing, apart from any hardware: a clock (CLOCK_MONOTONIC or a virtual one for
// tests), an output line, and the scheduler that pulses the line on absolute deadlines.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>

#include "drivers/trigger.h"

namespace lfslam {

/// What the scheduler reads the time from and sleeps on.
class Clock {
 public:
  virtual ~Clock() = default;
  /// Now, ns.
  virtual int64_t now() = 0;
  /// Returns at `deadline_ns` or later (immediately when it has passed).
  virtual void sleepUntil(int64_t deadline_ns) = 0;
};

/// CLOCK_MONOTONIC, sleeping with clock_nanosleep(TIMER_ABSTIME): absolute deadlines, so neither
/// wake-up latency nor signals shift later ones.
class MonotonicClock : public Clock {
 public:
  int64_t now() override;
  void sleepUntil(int64_t deadline_ns) override;
};

/// Time that moves only when someone sleeps or advance()s it: deterministic tests.
class VirtualClock : public Clock {
 public:
  /// Extra lateness of a wake-up from sleepUntil(deadline_ns) (a busy or preempted host); it
  /// may also call stop() on a scheduler. Runs in the sleeping thread.
  using WakeHook = std::function<int64_t(int64_t deadline_ns)>;

  explicit VirtualClock(int64_t start_ns = 0) : now_ns_(start_ns) {}
  int64_t now() override { return now_ns_.load(std::memory_order_acquire); }
  /// Jumps to `deadline_ns` (never backwards) plus what the wake hook returns.
  void sleepUntil(int64_t deadline_ns) override;
  /// Moves time forward by `ns`: a stall (a slow callback, a thread that did not run).
  void advance(int64_t ns) { now_ns_.fetch_add(ns, std::memory_order_acq_rel); }
  /// Sets the wake hook; call before the clock is shared with another thread.
  void setWakeHook(WakeHook hook) { wake_hook_ = std::move(hook); }
  /// sleepUntil() calls so far.
  uint64_t sleeps() const { return sleeps_.load(std::memory_order_relaxed); }

 private:
  std::atomic<int64_t> now_ns_;
  std::atomic<uint64_t> sleeps_{0};
  WakeHook wake_hook_;
};

/// A digital output, in logical terms: set(true) is the active level (the line's polarity, e.g.
/// active-low, is the backend's business).
class OutputLine {
 public:
  virtual ~OutputLine() = default;
  /// Drives the line active (true) or inactive (false); throws on a hardware error.
  virtual void set(bool active) = 0;
};

/// How the scheduler pulses.
struct PulseSchedulerOptions {
  int64_t period_ns = 100000000;     ///< Rising edge to rising edge, ns (from the rate).
  int64_t pulse_width_ns = 1000000;  ///< How long the line stays active, ns; < period_ns.
  int64_t stop_poll_ns = 10000000;   ///< Longest single sleep, so that stop() is seen in time.
};

/// Pulses an OutputLine: pulse n is due at t0 + n * period, t0 being the time run() starts (the
/// phase is anchored at arming; deadlines are absolute, so nothing drifts). Each pulse: raise the
/// line, hold it pulse_width (an absolute deadline from the rising edge), lower it, then report
/// (seq, time of the rising edge). When the next deadline has already passed (a slow callback, a
/// stalled thread) or a wake-up comes half a period late, the missed pulses are skipped and
/// counted as overruns: the next pulse goes out on the grid, never in a burst. seq counts the
/// pulses that went out, so it matches the cameras' frame counters.
class PulseScheduler {
 public:
  /// `clock` and `line` must outlive the scheduler. Throws std::invalid_argument unless
  /// 0 < pulse_width_ns < period_ns and stop_poll_ns > 0.
  PulseScheduler(Clock& clock, OutputLine& line, PulseSchedulerOptions options);
  /// Pulses until stop(), calling `on_pulse` after each pulse from this thread. Leaves the line
  /// inactive when it returns or throws (an exception of the line or the callback propagates).
  void run(const Trigger::Callback& on_pulse);
  /// Makes run() return within stop_poll_ns; from any thread, the callback or a wake hook.
  void stop() { stop_requested_.store(true, std::memory_order_release); }
  /// Pulses sent since construction.
  uint64_t pulses() const { return pulses_.load(std::memory_order_relaxed); }
  /// Pulses skipped because their deadline had passed.
  uint64_t overruns() const { return overruns_.load(std::memory_order_relaxed); }
  /// The latest a rising edge came after its deadline, ns (wake-up latency).
  int64_t maxLatenessNs() const { return max_lateness_ns_.load(std::memory_order_relaxed); }

 private:
  // Sleeps until `deadline_ns` in slices of at most stop_poll_ns; false when stop() came first.
  bool sleepUntilUnlessStopped(int64_t deadline_ns);

  Clock& clock_;
  OutputLine& line_;
  const PulseSchedulerOptions options_;
  std::atomic<bool> stop_requested_{false};
  std::atomic<uint64_t> pulses_{0};
  std::atomic<uint64_t> overruns_{0};
  std::atomic<int64_t> max_lateness_ns_{0};
};

}  // namespace lfslam
