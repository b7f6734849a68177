// SPDX-License-Identifier: GPL-3.0-or-later
#include "drivers/free_run_trigger.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace lfslam {

FreeRunTrigger::FreeRunTrigger(FreeRunTriggerOptions options) : options_(std::move(options)) {
  if (options_.master < 0) throw std::invalid_argument("free_run trigger: master must be >= 0");
  if (options_.clock_window < 1)
    throw std::invalid_argument("free_run trigger: clock_window must be >= 1");
  if (options_.id_modulus < 3)
    throw std::invalid_argument("free_run trigger: id_modulus must be >= 3");
}

void FreeRunTrigger::start(double rate_hz, Callback on_pulse) {
  if (!(rate_hz > 0) || !std::isfinite(rate_hz))
    throw std::invalid_argument(name() + ": rate_hz must be positive");
  std::lock_guard lock(mutex_);
  period_ns_ = std::max<int64_t>(1, std::llround(1e9 / rate_hz));
  on_pulse_ = std::move(on_pulse);
  running_ = true;
}

void FreeRunTrigger::stop() {
  std::lock_guard lock(mutex_);
  running_ = false;
  on_pulse_ = nullptr;
}

uint64_t FreeRunTrigger::overruns() const {
  std::lock_guard lock(mutex_);
  return overruns_;
}

std::string FreeRunTrigger::name() const {
  return "free_run:" + (options_.master_name.empty() ? "camera " + std::to_string(options_.master)
                                                     : options_.master_name);
}

void FreeRunTrigger::rearm() {
  std::lock_guard lock(mutex_);
  have_id_ = false;
  latencies_.clear();  // a restarted camera's clock starts again
}

void FreeRunTrigger::onFrame(const RawFrame& frame) {
  if (frame.camera != options_.master) return;
  std::lock_guard lock(mutex_);
  if (!running_) return;
  // Ids skipping zero count 1..modulus-1: position id - 1 in a cycle of modulus - 1.
  const uint64_t cycle = options_.id_skips_zero ? options_.id_modulus - 1 : options_.id_modulus;
  if (options_.id_skips_zero && frame.frame_id == 0) return;  // not a valid GigE id
  const uint64_t position = (options_.id_skips_zero ? frame.frame_id - 1 : frame.frame_id) % cycle;

  const bool stamped = frame.status == BufferStatus::kSuccess && frame.camera_time_ns != 0;
  if (stamped) {
    latencies_.push_back(frame.host_time_ns - frame.camera_time_ns);
    if (latencies_.size() > static_cast<size_t>(options_.clock_window)) latencies_.pop_front();
  }
  int64_t time_ns = 0;
  if (stamped) {
    const int64_t fastest = *std::min_element(latencies_.begin(), latencies_.end());
    time_ns = frame.camera_time_ns + fastest - options_.margin_ns;
  }

  uint64_t seq = 0;
  if (!have_id_) {
    // The first frame, or the first after a restart: seq goes on by the time that passed.
    if (emitted_) {
      const int64_t at = stamped ? time_ns : frame.host_time_ns - options_.margin_ns;
      const int64_t periods = std::llround(static_cast<double>(at - last_time_ns_) / period_ns_);
      seq = last_seq_ + static_cast<uint64_t>(std::max<int64_t>(1, periods));
    }
    have_id_ = true;
  } else {
    const uint64_t forward = (position + cycle - last_raw_position_) % cycle;
    if (forward == 0 || forward > cycle / 2) return;  // a repeat, or an overtaken older frame
    overruns_ += forward - 1;
    seq = next_seq_ - 1 + forward;
  }
  last_raw_position_ = position;
  next_seq_ = seq + 1;
  if (!stamped) {
    time_ns = emitted_ ? last_time_ns_ + static_cast<int64_t>(seq - last_seq_) * period_ns_
                       : frame.host_time_ns - options_.margin_ns;
  }
  if (emitted_) {
    if (seq <= last_seq_) return;
    time_ns = std::max(time_ns, last_time_ns_ + 1);  // a faster transport seen only now
  }
  emitted_ = true;
  last_seq_ = seq;
  last_time_ns_ = time_ns;
  if (on_pulse_) on_pulse_(TriggerEvent{seq, time_ns});
}

}  // namespace lfslam

namespace lfslam {

void FreeRunTrigger::route(RawFrame&& frame, const FrameSink& sink) {
  std::lock_guard lock(route_mutex_);
  int64_t period_ns = 0;
  {
    std::lock_guard state(mutex_);
    period_ns = period_ns_;
  }
  if (frame.camera == options_.master) {
    last_master_arrival_ns_ = frame.host_time_ns;
    onFrame(frame);
    sink(std::move(frame));
    for (RawFrame& held : held_) sink(std::move(held));
    held_.clear();
    return;
  }
  if (last_master_arrival_ns_ != 0 &&
      frame.host_time_ns - last_master_arrival_ns_ < period_ns / 2) {
    sink(std::move(frame));
  } else {
    held_.push_back(std::move(frame));
  }
}

void FreeRunTrigger::release(int64_t now_ns, const FrameSink& sink) {
  std::lock_guard lock(route_mutex_);
  int64_t period_ns = 0;
  {
    std::lock_guard state(mutex_);
    period_ns = period_ns_;
  }
  std::vector<RawFrame> keep;
  for (RawFrame& f : held_) {
    if (f.host_time_ns < now_ns - period_ns / 2) {
      sink(std::move(f));
    } else {
      keep.push_back(std::move(f));
    }
  }
  held_ = std::move(keep);
}

}  // namespace lfslam
