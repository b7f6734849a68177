// SPDX-License-Identifier: GPL-3.0-or-later
// Real-clock pacing: pulse n is due at origin + n * period (absolute deadlines, so wake-up jitter
// never accumulates). A pulse whose slot has passed by a whole period is skipped and counted,
// never sent in a burst; seq counts the pulses that went out.
#include "drivers/fake/fake_trigger.h"
#include "pipeline/core/clock.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <ctime>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>

namespace lfslam {
namespace {

// Sleeps until `deadline_ns` on CLOCK_MONOTONIC, but at most `max_ns`, so that stop() is noticed.
void sleepUntil(int64_t deadline_ns, int64_t max_ns) {
  const int64_t wake_ns = std::min(deadline_ns, monotonicNs() + max_ns);
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(wake_ns / 1000000000);
  ts.tv_nsec = static_cast<long>(wake_ns % 1000000000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

// The trigger whose pacing thread this is (null elsewhere): lets stop() know it runs inside the
// callback without reading the std::thread object, which start() may still be assigning.
thread_local const void* pacing_for = nullptr;

// How long the pacing thread sleeps at most before looking at the stop flag.
constexpr int64_t kStopPollNs = 20000000;

}  // namespace

struct FakeTrigger::Impl {
  explicit Impl(FakeTriggerOptions opts) : options(opts), last_time_ns(opts.start_ns) {}

  void run() {
    pacing_for = this;
    const int64_t origin_ns = monotonicNs();
    uint64_t slot = 0;
    uint64_t seq = 0;
    while (!stop_requested.load(std::memory_order_acquire)) {
      const int64_t due_ns = origin_ns + static_cast<int64_t>(slot) * period_ns;
      const int64_t now_ns = monotonicNs();
      if (now_ns < due_ns) {
        sleepUntil(due_ns, kStopPollNs);
        continue;
      }
      // Late by a whole period or more: skip to the newest slot that is due.
      const uint64_t newest_due = static_cast<uint64_t>((now_ns - origin_ns) / period_ns);
      if (newest_due > slot) {
        overruns.fetch_add(newest_due - slot, std::memory_order_relaxed);
        slot = newest_due;
      }
      const TriggerEvent event{seq++, origin_ns + static_cast<int64_t>(slot) * period_ns};
      ++slot;
      callback(event);
    }
  }

  const FakeTriggerOptions options;
  int64_t period_ns = 0;
  Callback callback;
  std::atomic<uint64_t> overruns{0};
  std::atomic<bool> stop_requested{false};
  std::thread thread;
  std::atomic<bool> running{false};

  // Virtual clock.
  std::mutex virtual_mutex;  // guards the next pulse against concurrent step() calls
  uint64_t next_seq = 0;
  uint64_t late_pulses = 0;
  bool fired_any = false;
  int64_t last_time_ns;
};

FakeTrigger::FakeTrigger(FakeTriggerOptions options) : impl_(std::make_unique<Impl>(options)) {}

FakeTrigger::~FakeTrigger() { stop(); }

void FakeTrigger::start(double rate_hz, Callback on_pulse) {
  if (!(rate_hz > 0) || !std::isfinite(rate_hz))
    throw std::invalid_argument("FakeTrigger: rate_hz must be positive");
  stop();
  impl_->period_ns = std::max<int64_t>(1, std::llround(1e9 / rate_hz));
  impl_->callback = std::move(on_pulse);
  impl_->running = true;
  if (impl_->options.virtual_clock) {
    std::lock_guard lock(impl_->virtual_mutex);
    impl_->next_seq = 0;  // seq counts from arming; the virtual time keeps going forward
    return;
  }
  impl_->stop_requested.store(false, std::memory_order_release);
  impl_->thread = std::thread([this] { impl_->run(); });
}

void FakeTrigger::stop() {
  impl_->stop_requested.store(true, std::memory_order_release);
  impl_->running = false;
  // From inside the callback: the pacing loop ends after it returns; joined on the next start()
  // or in the destructor.
  if (pacing_for == impl_.get()) return;
  if (impl_->thread.joinable()) impl_->thread.join();
}

uint64_t FakeTrigger::overruns() const { return impl_->overruns.load(std::memory_order_relaxed); }

std::string FakeTrigger::name() const {
  return impl_->options.virtual_clock ? "fake:virtual" : "fake:realtime";
}

TriggerEvent FakeTrigger::step(int64_t not_before_ns) {
  if (!impl_->options.virtual_clock)
    throw std::logic_error("FakeTrigger::step needs the virtual clock");
  if (!impl_->running) throw std::logic_error("FakeTrigger::step before start()");
  TriggerEvent event;
  {
    std::lock_guard lock(impl_->virtual_mutex);
    event.seq = impl_->next_seq++;
    const int64_t due =
        impl_->fired_any ? impl_->last_time_ns + impl_->period_ns : impl_->options.start_ns;
    // Wake-up jitter (under half a period) keeps the grid; a caller further behind moves it.
    const bool late = not_before_ns > due && not_before_ns - due > impl_->period_ns / 2;
    event.time_ns = late ? not_before_ns : due;
    if (late) ++impl_->late_pulses;
    impl_->fired_any = true;
    impl_->last_time_ns = event.time_ns;
  }
  if (impl_->callback) impl_->callback(event);
  return event;
}

uint64_t FakeTrigger::latePulses() const {
  std::lock_guard lock(impl_->virtual_mutex);
  return impl_->late_pulses;
}

int64_t FakeTrigger::now() const {
  if (!impl_->options.virtual_clock) return monotonicNs();
  std::lock_guard lock(impl_->virtual_mutex);
  return impl_->last_time_ns;
}

}  // namespace lfslam
