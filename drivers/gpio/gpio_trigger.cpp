// SPDX-License-Identifier: GPL-3.0-or-later
#include "drivers/gpio/gpio_trigger.h"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <gpiod.hpp>
#include <stdexcept>
#include <system_error>
#include <utility>
#include <vector>

namespace lfslam {
namespace {

constexpr const char* kConsumer = "lfslamd";

// The trigger whose pulse thread this is (null elsewhere): stop() from inside the callback must
// not join its own thread.
thread_local const void* pulsing_for = nullptr;

std::string lineLabel(const GpioTriggerOptions& o) {
  return o.line_offset >= 0 ? std::to_string(o.line_offset) : "'" + o.line_name + "'";
}

// The chips this machine has, for a message about one it does not have.
std::string chipsHere() {
  std::vector<std::string> chips;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/dev", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("gpiochip", 0) == 0) chips.push_back(name);
  }
  if (chips.empty()) return "this machine has no /dev/gpiochip*";
  std::sort(chips.begin(), chips.end());
  std::string list;
  for (const std::string& c : chips) list += (list.empty() ? "" : ", ") + c;
  return "chips here: " + list;
}

std::string permissionReason() {
  return "permission denied (the daemon's user needs read-write access to the /dev/gpiochip*: "
         "its group, or DeviceAllow= in the unit)";
}

// A libgpiod 1.6 line, requested as an output for the object's whole life. Logical values: the
// kernel applies active-low.
class GpiodLine : public OutputLine {
 public:
  explicit GpiodLine(const GpioTriggerOptions& o) {
    const std::string what = "gpio trigger: chip '" + o.chip + "', line " + lineLabel(o) + ": ";
    try {
      chip_.open(o.chip, gpiod::chip::OPEN_LOOKUP);
    } catch (const std::system_error& e) {
      const int err = e.code().value();
      std::string reason;
      if (err == ENOENT || err == ENODEV) {
        reason = "no such chip (" + chipsHere() + ")";
      } else if (err == EACCES || err == EPERM) {
        reason = permissionReason();
      } else if (err == ENOTTY) {
        reason = "not a GPIO chip";
      } else {
        reason = e.code().message();
      }
      throw std::runtime_error(what + "cannot open the chip: " + reason);
    }
    try {
      if (o.line_offset >= 0) {
        const unsigned lines = chip_.num_lines();
        if (static_cast<unsigned>(o.line_offset) >= lines)
          throw std::runtime_error(what + "no such line: the chip has " + std::to_string(lines) +
                                   " lines (0.." + std::to_string(lines - 1) + ")");
        line_ = chip_.get_line(static_cast<unsigned>(o.line_offset));
      } else {
        try {
          line_ = chip_.find_line(o.line_name);
        } catch (const std::system_error& e) {
          if (e.code().value() != ENOENT) throw;
        }
        if (!line_)
          throw std::runtime_error(what + "no line of that name on the chip (gpioinfo " +
                                   chip_.name() + " lists them)");
      }
      if (line_.is_used())
        throw std::runtime_error(what + "busy: in use by '" + line_.consumer() + "'");
      gpiod::line_request request;
      request.consumer = kConsumer;
      request.request_type = gpiod::line_request::DIRECTION_OUTPUT;
      if (o.active_low) request.flags = gpiod::line_request::FLAG_ACTIVE_LOW;
      line_.request(request, 0);  // inactive from the first moment
    } catch (const std::system_error& e) {
      const int err = e.code().value();
      std::string reason = e.code().message();
      if (err == EBUSY) reason = "busy: in use by '" + line_.consumer() + "'";
      if (err == EACCES || err == EPERM) reason = permissionReason();
      throw std::runtime_error(what + "cannot request it as an output: " + reason);
    }
  }

  ~GpiodLine() override {
    try {
      line_.set_value(0);
      line_.release();
    } catch (const std::exception&) {  // the chip went away: nothing left to release
    }
  }

  void set(bool active) override { line_.set_value(active ? 1 : 0); }

 private:
  gpiod::chip chip_;
  gpiod::line line_;
};

// Throws std::invalid_argument for values no line could be pulsed with.
const GpioTriggerOptions& checked(const GpioTriggerOptions& o, bool needs_line) {
  if (needs_line && o.line_offset < 0 && o.line_name.empty())
    throw std::invalid_argument("gpio trigger: chip '" + o.chip +
                                "': no line given (an offset or a name)");
  if (o.pulse_width_us <= 0)
    throw std::invalid_argument("gpio trigger: pulse_width_us must be positive");
  if (o.realtime_priority < 0 || o.realtime_priority > 99)
    throw std::invalid_argument("gpio trigger: realtime_priority must be in [0, 99]");
  return o;
}

}  // namespace

GpioTrigger::GpioTrigger(GpioTriggerOptions options)
    : options_(checked(options, true)),
      name_(
          "gpio:" + options_.chip + "/" +
          (options_.line_offset >= 0 ? std::to_string(options_.line_offset) : options_.line_name)),
      line_(std::make_unique<GpiodLine>(options_)),
      own_clock_(std::make_unique<MonotonicClock>()),
      clock_(own_clock_.get()) {}

GpioTrigger::GpioTrigger(std::unique_ptr<OutputLine> line, std::string name,
                         GpioTriggerOptions options, Clock* clock)
    : options_(checked(options, false)),
      name_(std::move(name)),
      line_(std::move(line)),
      own_clock_(clock ? nullptr : std::make_unique<MonotonicClock>()),
      clock_(clock ? clock : own_clock_.get()) {}

GpioTrigger::~GpioTrigger() {
  stop();
  if (thread_.joinable()) thread_.join();
}

void GpioTrigger::start(double rate_hz, Callback on_pulse) {
  if (!(rate_hz > 0) || !std::isfinite(rate_hz))
    throw std::invalid_argument(name_ + ": rate_hz must be positive");
  stop();
  if (thread_.joinable()) thread_.join();  // a stop() from inside the callback left it running
  PulseSchedulerOptions so;
  so.period_ns = std::max<int64_t>(1, std::llround(1e9 / rate_hz));
  so.pulse_width_ns = int64_t{options_.pulse_width_us} * 1000;
  std::unique_ptr<PulseScheduler> scheduler;
  try {
    scheduler = std::make_unique<PulseScheduler>(*clock_, *line_, so);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(name_ + ": " + e.what());
  }
  PulseScheduler* const running = scheduler.get();
  {
    std::lock_guard lock(mutex_);
    if (scheduler_) {
      past_pulses_ += scheduler_->pulses();
      past_overruns_ += scheduler_->overruns();
      past_lateness_ns_ = std::max(past_lateness_ns_, scheduler_->maxLatenessNs());
    }
    scheduler_ = std::move(scheduler);
    error_.clear();
  }
  std::promise<void> started;
  std::future<void> settled = started.get_future();
  thread_ = std::thread([this, running, callback = std::move(on_pulse), &started] {
    pulsing_for = this;
    setPriority();
    started.set_value();  // `started` is not touched after this
    try {
      running->run(callback);
    } catch (const std::exception& e) {
      std::lock_guard lock(mutex_);
      error_ = name_ + ": pulsing stopped: " + e.what();
    }
  });
  settled.wait();
}

void GpioTrigger::setPriority() {
  std::string warning;
  bool realtime = false;
  if (options_.realtime_priority > 0) {
    sched_param param{};
    param.sched_priority =
        std::clamp(options_.realtime_priority, sched_get_priority_min(SCHED_FIFO),
                   sched_get_priority_max(SCHED_FIFO));
    const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
    realtime = err == 0;
    if (!realtime) {
      ++priority_fallbacks_;
      warning = name_ + ": SCHED_FIFO priority " + std::to_string(param.sched_priority) +
                " refused (" + std::strerror(err) +
                "): pulsing at normal priority, so a loaded host delays pulses and overruns "
                "them; allow it with LimitRTPRIO= in the unit or an rtprio limit";
    }
  }
  realtime_ = realtime;
  std::lock_guard lock(mutex_);
  priority_warning_ = warning;
}

void GpioTrigger::stop() {
  {
    std::lock_guard lock(mutex_);
    if (scheduler_) scheduler_->stop();
  }
  // From inside the callback: the loop ends after it returns; joined by the next start() or the
  // destructor.
  if (pulsing_for == this) return;
  if (thread_.joinable()) thread_.join();
}

uint64_t GpioTrigger::overruns() const {
  std::lock_guard lock(mutex_);
  return past_overruns_ + (scheduler_ ? scheduler_->overruns() : 0);
}

uint64_t GpioTrigger::pulses() const {
  std::lock_guard lock(mutex_);
  return past_pulses_ + (scheduler_ ? scheduler_->pulses() : 0);
}

int64_t GpioTrigger::maxLatenessNs() const {
  std::lock_guard lock(mutex_);
  return std::max(past_lateness_ns_, scheduler_ ? scheduler_->maxLatenessNs() : 0);
}

std::string GpioTrigger::name() const { return name_; }

std::string GpioTrigger::priorityWarning() const {
  std::lock_guard lock(mutex_);
  return priority_warning_;
}

std::string GpioTrigger::error() const {
  std::lock_guard lock(mutex_);
  return error_;
}

}  // namespace lfslam
