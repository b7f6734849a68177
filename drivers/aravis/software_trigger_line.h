// SPDX-License-Identifier: GPL-3.0-or-later
// trigger.source software: the pulse scheduler's "line" is a TriggerSoftware command (on the
// master, or on every camera of the aravis_fake profile; the array serialises it with a
// camera's reconnect()). A command that fails (a lost camera) is counted and reported when that
// starts, and pulsing goes on, so that the array comes back by itself; the pulse's snapshot then
// lacks those frames, which the synchronizer counts.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "drivers/aravis/aravis_array.h"
#include "drivers/gpio/pulse_scheduler.h"

namespace lfslam {

class SoftwareTriggerLine : public OutputLine {
 public:
  /// Called from the pulse thread when commands start failing (`failing`, the error) and when
  /// they are accepted again.
  using ChangeCallback = std::function<void(bool failing, const std::string& text)>;
  SoftwareTriggerLine(AravisCameraArray& array, ChangeCallback on_change)
      : array_(array), on_change_(std::move(on_change)) {}
  void set(bool active) override {
    if (!active) return;
    std::string error;
    const bool sent = array_.triggerSoftware(&error);
    if (!sent && !failing_ && on_change_) on_change_(true, "software trigger failed: " + error);
    if (sent && failing_ && on_change_)
      on_change_(false, "software trigger: commands accepted again");
    failing_ = !sent;
    if (!sent) ++failures_;
  }
  /// Commands that did not go out.
  uint64_t failures() const { return failures_.load(); }

 private:
  AravisCameraArray& array_;
  ChangeCallback on_change_;
  bool failing_ = false;  // the pulse thread only
  std::atomic<uint64_t> failures_{0};
};

}  // namespace lfslam
