// SPDX-License-Identifier: GPL-3.0-or-later
#include "daemon/camera_monitor.h"

#include <cstdio>
#include <utility>

namespace lfslam {

const char* toString(CameraState state) {
  switch (state) {
    case CameraState::kOk:
      return "ok";
    case CameraState::kSilent:
      return "silent";
    case CameraState::kLost:
      return "lost";
  }
  return "?";
}

CameraMonitor::CameraMonitor(std::vector<std::string> names, int64_t silent_after_ns)
    : silent_after_ns_(silent_after_ns) {
  for (std::string& n : names) {
    cameras_.push_back(std::make_unique<Camera>());
    cameras_.back()->name = std::move(n);
  }
}

void CameraMonitor::onFrame(int camera, bool good, int64_t now_ns) {
  if (camera < 0 || camera >= size()) return;
  Camera& c = *cameras_[static_cast<size_t>(camera)];
  ++c.frames;
  if (!good) ++c.bad_frames;
  c.last_frame_ns.store(now_ns, std::memory_order_relaxed);
}

void CameraMonitor::onLost(int camera) {
  if (camera >= 0 && camera < size()) ++cameras_[static_cast<size_t>(camera)]->losses;
}

void CameraMonitor::onReconnected(int camera) {
  if (camera >= 0 && camera < size()) ++cameras_[static_cast<size_t>(camera)]->reconnects;
}

std::vector<std::string> CameraMonitor::update(int64_t now_ns, const std::vector<bool>& lost) {
  if (started_ns_ == 0) started_ns_ = now_ns;
  std::vector<std::string> changes;
  for (size_t k = 0; k < cameras_.size(); ++k) {
    Camera& c = *cameras_[k];
    const int64_t last = c.last_frame_ns.load(std::memory_order_relaxed);
    const int64_t quiet_ns = now_ns - (last > 0 ? last : started_ns_);
    CameraState next = CameraState::kOk;
    if (k < lost.size() && lost[k]) {
      next = CameraState::kLost;
    } else if (quiet_ns > silent_after_ns_) {
      next = CameraState::kSilent;
    }
    if (next == c.state) continue;
    char text[160];
    if (next == CameraState::kSilent) {
      ++c.silences;
      std::snprintf(text, sizeof text, "camera %s: silent, no frame for %.1f s%s", c.name.c_str(),
                    quiet_ns / 1e9, last > 0 ? "" : " since the start (is it triggered?)");
    } else if (next == CameraState::kLost) {
      std::snprintf(text, sizeof text, "camera %s: lost, reconnecting", c.name.c_str());
    } else {
      std::snprintf(text, sizeof text, "camera %s: frames again (was %s)", c.name.c_str(),
                    toString(c.state));
    }
    changes.emplace_back(text);
    c.state = next;
  }
  return changes;
}

bool CameraMonitor::degraded() const {
  for (const auto& c : cameras_)
    if (c->state != CameraState::kOk) return true;
  return false;
}

std::vector<lfslam::camera_health_t> CameraMonitor::health(
    int64_t now_ns, const std::vector<CameraStats>& transport) const {
  std::vector<lfslam::camera_health_t> out;
  for (size_t k = 0; k < cameras_.size(); ++k) {
    const Camera& c = *cameras_[k];
    lfslam::camera_health_t h{};
    h.name = c.name;
    h.state = toString(c.state);
    h.frames = static_cast<int64_t>(c.frames.load());
    h.bad_frames = static_cast<int64_t>(c.bad_frames.load());
    const int64_t last = c.last_frame_ns.load(std::memory_order_relaxed);
    h.last_frame_age_s = last > 0 ? (now_ns - last) / 1e9 : -1;
    h.silences = static_cast<int64_t>(c.silences);
    h.losses = static_cast<int64_t>(c.losses.load());
    h.reconnects = static_cast<int64_t>(c.reconnects);
    if (k < transport.size()) {
      const CameraStats& t = transport[k];
      h.id_gaps = static_cast<int64_t>(t.id_gaps);
      h.underruns = static_cast<int64_t>(t.underruns);
      h.missing_packets = static_cast<int64_t>(t.missing_packets);
      h.resent_packets = static_cast<int64_t>(t.resent_packets);
      h.completed_buffers = static_cast<int64_t>(t.completed);
      h.failed_buffers = static_cast<int64_t>(t.failures);
      h.timeouts = static_cast<int64_t>(t.timeouts);
    }
    out.push_back(std::move(h));
  }
  return out;
}

}  // namespace lfslam
