// SPDX-License-Identifier: GPL-3.0-or-later
#include "drivers/gpio/pulse_scheduler.h"

#include <algorithm>
#include <cerrno>
#include <ctime>
#include <stdexcept>

#include "pipeline/core/clock.h"

namespace lfslam {

int64_t MonotonicClock::now() { return monotonicNs(); }

void MonotonicClock::sleepUntil(int64_t deadline_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / 1000000000);
  ts.tv_nsec = static_cast<long>(deadline_ns % 1000000000);
  // Absolute: a signal that interrupts the sleep just resumes it against the same deadline.
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

void VirtualClock::sleepUntil(int64_t deadline_ns) {
  sleeps_.fetch_add(1, std::memory_order_relaxed);
  const int64_t late_ns = wake_hook_ ? std::max<int64_t>(0, wake_hook_(deadline_ns)) : 0;
  int64_t now = now_ns_.load(std::memory_order_acquire);
  while (!now_ns_.compare_exchange_weak(now, std::max(now, deadline_ns) + late_ns,
                                        std::memory_order_acq_rel)) {
  }
}

PulseScheduler::PulseScheduler(Clock& clock, OutputLine& line, PulseSchedulerOptions options)
    : clock_(clock), line_(line), options_(options) {
  if (options_.pulse_width_ns <= 0 || options_.pulse_width_ns >= options_.period_ns)
    throw std::invalid_argument("PulseScheduler: the pulse width (" +
                                std::to_string(options_.pulse_width_ns) +
                                " ns) must be positive and shorter than the period (" +
                                std::to_string(options_.period_ns) + " ns)");
  if (options_.stop_poll_ns <= 0)
    throw std::invalid_argument("PulseScheduler: stop_poll_ns must be positive");
}

bool PulseScheduler::sleepUntilUnlessStopped(int64_t deadline_ns) {
  while (!stop_requested_.load(std::memory_order_acquire)) {
    const int64_t now = clock_.now();
    if (now >= deadline_ns) return true;
    clock_.sleepUntil(std::min(deadline_ns, now + options_.stop_poll_ns));
  }
  return false;
}

void PulseScheduler::run(const Trigger::Callback& on_pulse) {
  // Whatever ends the loop (stop, a throwing line or callback), the line is left inactive.
  struct LowerOnExit {
    OutputLine& line;
    bool active = false;
    ~LowerOnExit() {
      if (!active) return;
      try {
        line.set(false);
      } catch (...) {  // already unwinding from the line's own error: nothing more to do
      }
    }
  } guard{line_};

  const int64_t period = options_.period_ns;
  const int64_t t0 = clock_.now();
  uint64_t slot = 0;  // index on the grid t0 + slot * period
  uint64_t seq = 0;   // pulses sent
  while (!stop_requested_.load(std::memory_order_acquire)) {
    int64_t due = t0 + static_cast<int64_t>(slot) * period;
    const int64_t now = clock_.now();
    if (slot > 0 && now > due) {
      // Too late for this slot: wait for the first deadline still ahead, never catch up.
      const uint64_t next = static_cast<uint64_t>((now - t0 + period - 1) / period);
      overruns_.fetch_add(next - slot, std::memory_order_relaxed);
      slot = next;
      due = t0 + static_cast<int64_t>(slot) * period;
    }
    if (!sleepUntilUnlessStopped(due)) break;
    const int64_t rise = clock_.now();
    if (rise - due > period / 2) {  // woke far too late: this slot is lost as well
      overruns_.fetch_add(1, std::memory_order_relaxed);
      ++slot;
      continue;
    }
    guard.active = true;
    line_.set(true);
    max_lateness_ns_.store(std::max(max_lateness_ns_.load(std::memory_order_relaxed), rise - due),
                           std::memory_order_relaxed);
    // Hold the full width unless stopping; the rising edge went out, so the pulse is reported.
    sleepUntilUnlessStopped(rise + options_.pulse_width_ns);
    line_.set(false);
    guard.active = false;
    pulses_.fetch_add(1, std::memory_order_relaxed);
    ++slot;
    if (on_pulse) on_pulse(TriggerEvent{seq++, rise});
  }
}

}  // namespace lfslam
