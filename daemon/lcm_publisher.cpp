// SPDX-License-Identifier: GPL-3.0-or-later
#include "daemon/lcm_publisher.h"

#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bot_core/pose_t.hpp"
#include "daemon/raw_snapshot.h"
#include "lfslam/snapshot_status_t.hpp"
#include "lfslam/stage_timings_t.hpp"
#include "lfslam/trigger_t.hpp"

namespace lfslam {
namespace {

// The message's BUFFER_* codes are BufferStatus's values.
static_assert(static_cast<int>(BufferStatus::kSuccess) ==
              lfslam::camera_frame_status_t::BUFFER_SUCCESS);
static_assert(static_cast<int>(BufferStatus::kMissingPackets) ==
              lfslam::camera_frame_status_t::BUFFER_MISSING_PACKETS);
static_assert(static_cast<int>(BufferStatus::kTimeout) ==
              lfslam::camera_frame_status_t::BUFFER_TIMEOUT);
static_assert(static_cast<int>(BufferStatus::kSizeMismatch) ==
              lfslam::camera_frame_status_t::BUFFER_SIZE_MISMATCH);
static_assert(static_cast<int>(BufferStatus::kAborted) ==
              lfslam::camera_frame_status_t::BUFFER_ABORTED);
static_assert(static_cast<int>(BufferStatus::kOther) ==
              lfslam::camera_frame_status_t::BUFFER_OTHER);

bot_core::image_metadata_t meta(const std::string& key, const std::string& value) {
  bot_core::image_metadata_t m;
  m.key = key;
  m.value.assign(value.begin(), value.end());
  m.n = static_cast<int32_t>(m.value.size());
  return m;
}

}  // namespace

bot_core::image_t toImageMessage(const cv::Mat& image, int64_t utime, const std::string& encoding,
                                 int jpeg_quality, uint64_t seq, int64_t trigger_time_ns) {
  bot_core::image_t msg{};
  msg.utime = utime;
  msg.width = image.cols;
  msg.height = image.rows;
  if (encoding == "jpeg") {
    std::vector<uchar> jpg;
    cv::imencode(".jpg", image, jpg, {cv::IMWRITE_JPEG_QUALITY, jpeg_quality});
    msg.pixelformat = bot_core::image_t::PIXEL_FORMAT_MJPEG;
    msg.row_stride = 0;
    msg.data.assign(jpg.begin(), jpg.end());
  } else {
    cv::Mat out;
    if (image.channels() == 3) {
      cv::cvtColor(image, out, cv::COLOR_BGR2RGB);
      msg.pixelformat = bot_core::image_t::PIXEL_FORMAT_RGB;
    } else {
      out = image.isContinuous() ? image : image.clone();
      msg.pixelformat = bot_core::image_t::PIXEL_FORMAT_GRAY;
    }
    msg.row_stride = static_cast<int32_t>(out.cols * out.elemSize());
    msg.data.assign(out.data, out.data + out.total() * out.elemSize());
  }
  msg.size = static_cast<int32_t>(msg.data.size());
  msg.metadata = {meta("seq", std::to_string(seq)),
                  meta("trigger_time_ns", std::to_string(trigger_time_ns))};
  msg.nmetadata = static_cast<int32_t>(msg.metadata.size());
  return msg;
}

lfslam::snapshot_status_t toStatusMessage(const Snapshot& s) {
  lfslam::snapshot_status_t msg{};
  msg.utime = s.epochUtime();
  msg.seq = static_cast<int64_t>(s.seq);
  msg.trigger_time_ns = s.trigger_time_ns;
  msg.complete = s.complete();
  msg.problems = static_cast<int32_t>(s.problems());
  for (const Frame& f : s.frames) {
    lfslam::camera_frame_status_t c{};
    c.camera = f.camera;
    c.frame_id = static_cast<int64_t>(f.frame_id);
    c.camera_time_ns = f.camera_time_ns;
    c.host_time_ns = f.host_time_ns;
    c.problem = static_cast<int8_t>(f.problem);
    c.buffer_status = static_cast<int8_t>(f.buffer_status);
    msg.cameras.push_back(c);
  }
  msg.ncameras = static_cast<int32_t>(msg.cameras.size());
  return msg;
}

LcmPublisher::LcmPublisher(const LcmOptions& options) : options_(options), lcm_(options.url) {
  if (!lcm_.good()) {
    throw std::runtime_error("lcm.url: cannot open LCM provider '" + options.url +
                             "' (udpm needs a multicast route; file:// needs a writable path)");
  }
}

template <typename T>
void LcmPublisher::publish(const std::string& channel, const T& msg) {
  std::lock_guard lock(mutex_);
  if (lcm_.publish(channel, &msg) != 0) ++failures_;
}

void LcmPublisher::publishTrigger(const TriggerEvent& e) {
  lfslam::trigger_t msg{};
  msg.seq = static_cast<int64_t>(e.seq);
  msg.time_ns = e.time_ns;
  publish(channel("TRIGGER"), msg);
}

void LcmPublisher::publishSnapshot(const Snapshot& s) {
  publish(channel("SNAPSHOT"), toStatusMessage(s));
}

void LcmPublisher::publishRaw(const Snapshot& s) {
  publish(rawChannel(options_), toRawSnapshotMessage(s));
}

void LcmPublisher::publishImage(const std::string& name, const cv::Mat& image, const Snapshot& s) {
  publish(channel(name), toImageMessage(image, s.epochUtime(), options_.image_encoding,
                                        options_.jpeg_quality, s.seq, s.trigger_time_ns));
}

bot_core::image_t toDepthMessage(const cv::Mat& depth_m, int64_t utime, const std::string& encoding,
                                 uint64_t seq, int64_t trigger_time_ns) {
  CV_Assert(depth_m.type() == CV_32FC1);
  bot_core::image_t msg{};
  msg.utime = utime;
  msg.width = depth_m.cols;
  msg.height = depth_m.rows;
  cv::Mat out;
  if (encoding == "float32") {
    out = depth_m.isContinuous() ? depth_m : depth_m.clone();
    msg.pixelformat = bot_core::image_t::PIXEL_FORMAT_FLOAT_GRAY32;
  } else {
    // Millimetres, rounded; saturates at 65.535 m; 0 stays "unknown". x86 and ARM are
    // little-endian, which LE_GRAY16 states.
    depth_m.convertTo(out, CV_16UC1, 1000.0);
    msg.pixelformat = bot_core::image_t::PIXEL_FORMAT_LE_GRAY16;
  }
  msg.row_stride = static_cast<int32_t>(out.cols * out.elemSize());
  msg.data.assign(out.data, out.data + out.total() * out.elemSize());
  msg.size = static_cast<int32_t>(msg.data.size());
  msg.metadata = {meta("seq", std::to_string(seq)),
                  meta("trigger_time_ns", std::to_string(trigger_time_ns)),
                  meta("unit", encoding == "float32" ? "m" : "mm")};
  msg.nmetadata = static_cast<int32_t>(msg.metadata.size());
  return msg;
}

void LcmPublisher::publishDepth(const std::string& name, const cv::Mat& depth_m,
                                const Snapshot& s) {
  publish(channel(name), toDepthMessage(depth_m, s.epochUtime(), options_.depth_encoding, s.seq,
                                        s.trigger_time_ns));
}

void LcmPublisher::publishTimings(const Snapshot& s,
                                  const std::vector<std::pair<std::string, double>>& stages,
                                  double total_ms, double latency_ms) {
  lfslam::stage_timings_t msg{};
  msg.utime = s.epochUtime();
  msg.seq = static_cast<int64_t>(s.seq);
  for (const auto& [name, ms] : stages) {
    msg.stage.push_back(name);
    msg.ms.push_back(ms);
  }
  msg.nstages = static_cast<int32_t>(msg.stage.size());
  msg.total_ms = total_ms;
  msg.latency_ms = latency_ms;
  publish(channel("TIMINGS"), msg);
}

void LcmPublisher::publishHealth(const lfslam::health_t& h) { publish(channel("HEALTH"), h); }

void LcmPublisher::publishPose(const std::string& name, const Eigen::Isometry3d& T,
                               const Eigen::Vector3d& velocity, const Snapshot& s) {
  bot_core::pose_t msg{};
  msg.utime = s.epochUtime();
  const Eigen::Vector3d p = T.translation();
  const Eigen::Quaterniond q(T.rotation());
  for (int i = 0; i < 3; ++i) {
    msg.pos[i] = p[i];
    msg.vel[i] = velocity[i];
  }
  msg.orientation[0] = q.w();
  msg.orientation[1] = q.x();
  msg.orientation[2] = q.y();
  msg.orientation[3] = q.z();
  publish(channel(name), msg);
}

uint64_t LcmPublisher::failures() const {
  std::lock_guard lock(mutex_);
  return failures_;
}

}  // namespace lfslam
