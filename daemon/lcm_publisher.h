// SPDX-License-Identifier: GPL-3.0-or-later
// Turns snapshots and results into LCM messages and publishes them, from any thread.
#pragma once

#include <mutex>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <lcm/lcm-cpp.hpp>
#include <opencv2/core.hpp>

#include "bot_core/image_t.hpp"
#include "daemon/daemon_options.h"
#include "drivers/synchronizer.h"
#include "lfslam/health_t.hpp"
#include "lfslam/snapshot_status_t.hpp"
#include "pipeline/core/snapshot.h"

namespace lfslam {

/// bot_core.image_t of an 8-bit image: GRAY or RGB raw, or JPEG (MJPEG), with seq and times in
/// the metadata.
bot_core::image_t toImageMessage(const cv::Mat& image, int64_t utime, const std::string& encoding,
                                 int jpeg_quality, uint64_t seq, int64_t trigger_time_ns);
/// bot_core.image_t of a CV_32FC1 depth map in metres: "gray16_mm" (LE_GRAY16, mm, 0 =
/// unknown) or "float32" (FLOAT_GRAY32, m); metadata seq, trigger_time_ns and unit.
bot_core::image_t toDepthMessage(const cv::Mat& depth_m, int64_t utime, const std::string& encoding,
                                 uint64_t seq, int64_t trigger_time_ns);
/// lfslam.snapshot_status_t of a snapshot.
lfslam::snapshot_status_t toStatusMessage(const Snapshot& snapshot);

class LcmPublisher {
 public:
  /// Throws std::runtime_error naming the URL when LCM cannot open it.
  explicit LcmPublisher(const LcmOptions& options);
  void publishTrigger(const TriggerEvent& event);
  void publishSnapshot(const Snapshot& snapshot);
  /// lfslam.raw_snapshot_t of the snapshot (its uncompressed frames) on rawChannel().
  void publishRaw(const Snapshot& snapshot);
  void publishImage(const std::string& channel, const cv::Mat& image, const Snapshot& snapshot);
  void publishDepth(const std::string& channel, const cv::Mat& depth_m, const Snapshot& snapshot);
  void publishTimings(const Snapshot& snapshot,
                      const std::vector<std::pair<std::string, double>>& stages, double total_ms,
                      double latency_ms);
  void publishHealth(const lfslam::health_t& health);
  /// bot_core.pose_t of the reference camera (camera to world), velocity from the last pose.
  void publishPose(const std::string& channel, const Eigen::Isometry3d& T_world_camera,
                   const Eigen::Vector3d& velocity, const Snapshot& snapshot);
  /// Messages that LCM failed to send.
  uint64_t failures() const;
  std::string channel(const std::string& name) const { return options_.channel_prefix + name; }

 private:
  template <typename T>
  void publish(const std::string& channel, const T& msg);
  LcmOptions options_;
  lcm::LCM lcm_;
  mutable std::mutex mutex_;
  uint64_t failures_ = 0;
};

}  // namespace lfslam
