// SPDX-License-Identifier: GPL-3.0-or-later
#include "daemon/raw_snapshot.h"

#include <cstdint>
#include <cstring>

#include "drivers/camera_array.h"

namespace lfslam {
namespace {

constexpr int kMaxCameras = 64;  // the config's camera indices are 0..63

int32_t be32(const uint8_t* p) {
  return static_cast<int32_t>((uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) |
                              (uint32_t{p[2]} << 8) | uint32_t{p[3]});
}

// Walks the encoding of raw_snapshot_t (hash, 4 x int64, ncameras, then per frame the fixed
// fields, size + data, 3 x int32 + mask) and checks every count against the bytes left.
void checkLayout(const uint8_t* p, size_t size) {
  size_t pos = 0;
  auto need = [&](size_t n, const char* what) {
    if (size - pos < n)
      throw RawSnapshotError(std::string("truncated: ") + what + " at byte " + std::to_string(pos) +
                             " of " + std::to_string(size));
  };
  auto count = [&](const char* what) {
    need(4, what);
    const int32_t n = be32(p + pos);
    pos += 4;
    return n;
  };
  need(8, "the fingerprint");
  int64_t hash = 0;
  for (int i = 0; i < 8; ++i)
    hash = static_cast<int64_t>((static_cast<uint64_t>(hash) << 8) | p[i]);
  if (hash != lfslam::raw_snapshot_t::getHash())
    throw RawSnapshotError("not an lfslam.raw_snapshot_t (fingerprint differs)");
  pos = 8;
  need(32, "the times");
  pos += 32;
  const int32_t cameras = count("ncameras");
  if (cameras < 0 || cameras > kMaxCameras)
    throw RawSnapshotError("ncameras " + std::to_string(cameras) + " is not in [0, 64]");
  for (int k = 0; k < cameras; ++k) {
    need(42, "a frame's fields");
    pos += 42;
    const int32_t bytes = count("an image size");
    if (bytes < 0) throw RawSnapshotError("frame " + std::to_string(k) + ": negative image size");
    need(static_cast<size_t>(bytes), "an image");
    pos += static_cast<size_t>(bytes);
    need(8, "a mask's size");
    pos += 8;
    const int32_t mask = count("a mask size");
    if (mask < 0) throw RawSnapshotError("frame " + std::to_string(k) + ": negative mask size");
    need(static_cast<size_t>(mask), "a mask");
    pos += static_cast<size_t>(mask);
  }
  if (pos != size)
    throw RawSnapshotError(std::to_string(size - pos) + " bytes after the message's end");
}

cv::Mat toMat(int32_t width, int32_t height, int type, const std::vector<uint8_t>& bytes,
              const std::string& what) {
  if (width == 0 && height == 0 && bytes.empty()) return cv::Mat();
  const int channels = CV_MAT_CN(type);
  if (width <= 0 || height <= 0 || width > 65535 || height > 65535 ||
      static_cast<int64_t>(width) * height * channels != static_cast<int64_t>(bytes.size()))
    throw RawSnapshotError(what + ": " + std::to_string(width) + " x " + std::to_string(height) +
                           " x " + std::to_string(channels) + " does not match its " +
                           std::to_string(bytes.size()) + " bytes");
  cv::Mat m(height, width, type);
  std::memcpy(m.data, bytes.data(), bytes.size());
  return m;
}

void putMat(const cv::Mat& image, int32_t& width, int32_t& height, std::vector<uint8_t>& bytes) {
  width = image.cols;
  height = image.rows;
  if (image.empty()) {
    width = height = 0;
    bytes.clear();
    return;
  }
  const cv::Mat packed = image.isContinuous() ? image : image.clone();
  bytes.assign(packed.data, packed.data + packed.total() * packed.elemSize());
}

}  // namespace

lfslam::raw_snapshot_t toRawSnapshotMessage(const Snapshot& s) {
  lfslam::raw_snapshot_t msg{};
  msg.utime = s.epochUtime();
  msg.seq = static_cast<int64_t>(s.seq);
  msg.trigger_time_ns = s.trigger_time_ns;
  msg.assembled_ns = s.assembled_ns;
  for (const Frame& f : s.frames) {
    lfslam::raw_frame_t r{};
    r.camera = f.camera;
    r.frame_id = static_cast<int64_t>(f.frame_id);
    r.camera_time_ns = f.camera_time_ns;
    r.host_time_ns = f.host_time_ns;
    r.problem = static_cast<int8_t>(f.problem);
    r.buffer_status = static_cast<int8_t>(f.buffer_status);
    if (!f.image.empty()) {
      CV_Assert(f.image.type() == CV_8UC1 || f.image.type() == CV_8UC3);
      r.pixelformat = f.image.channels() == 1 ? int32_t{lfslam::raw_frame_t::PIXEL_FORMAT_GRAY}
                                              : int32_t{lfslam::raw_frame_t::PIXEL_FORMAT_BGR};
    }
    putMat(f.image, r.width, r.height, r.data);
    r.size = static_cast<int32_t>(r.data.size());
    if (!f.truth_mask.empty()) CV_Assert(f.truth_mask.type() == CV_8UC1);
    putMat(f.truth_mask, r.mask_width, r.mask_height, r.mask);
    r.mask_size = static_cast<int32_t>(r.mask.size());
    msg.frames.push_back(std::move(r));
  }
  msg.ncameras = static_cast<int32_t>(msg.frames.size());
  return msg;
}

Snapshot fromRawSnapshotMessage(const lfslam::raw_snapshot_t& msg) {
  if (msg.ncameras != static_cast<int32_t>(msg.frames.size()))
    throw RawSnapshotError("ncameras " + std::to_string(msg.ncameras) + " but " +
                           std::to_string(msg.frames.size()) + " frames");
  if (msg.seq < 0) throw RawSnapshotError("negative seq " + std::to_string(msg.seq));
  Snapshot s;
  s.seq = static_cast<uint64_t>(msg.seq);
  s.trigger_time_ns = msg.trigger_time_ns;
  s.assembled_ns = msg.assembled_ns;
  s.utime = msg.utime;  // a replay republishes the recording's times
  for (size_t k = 0; k < msg.frames.size(); ++k) {
    const lfslam::raw_frame_t& r = msg.frames[k];
    const std::string what = "camera " + std::to_string(k);
    if (r.camera != static_cast<int32_t>(k))
      throw RawSnapshotError("frame " + std::to_string(k) + " is camera " +
                             std::to_string(r.camera) + " (frames must be in array order)");
    if (r.problem < 0 || r.problem >= kFrameProblemCount)
      throw RawSnapshotError(what + ": problem " + std::to_string(r.problem) + " is unknown");
    if (r.buffer_status < 0 || r.buffer_status > static_cast<int>(BufferStatus::kOther))
      throw RawSnapshotError(what + ": buffer status " + std::to_string(r.buffer_status) +
                             " is unknown");
    if (r.size != static_cast<int32_t>(r.data.size()) ||
        r.mask_size != static_cast<int32_t>(r.mask.size()))
      throw RawSnapshotError(what + ": sizes do not match the data");
    Frame f;
    f.camera = r.camera;
    f.frame_id = static_cast<uint64_t>(r.frame_id);
    f.camera_time_ns = r.camera_time_ns;
    f.host_time_ns = r.host_time_ns;
    f.problem = static_cast<FrameProblem>(r.problem);
    f.buffer_status = static_cast<uint8_t>(r.buffer_status);
    int type = CV_8UC1;
    if (r.pixelformat == lfslam::raw_frame_t::PIXEL_FORMAT_BGR) {
      type = CV_8UC3;
    } else if (r.pixelformat != lfslam::raw_frame_t::PIXEL_FORMAT_GRAY &&
               !(r.width == 0 && r.height == 0 && r.data.empty())) {
      throw RawSnapshotError(what + ": pixel format " + std::to_string(r.pixelformat) +
                             " is neither GRAY nor BGR");
    }
    f.image = toMat(r.width, r.height, type, r.data, what + " image");
    f.truth_mask = toMat(r.mask_width, r.mask_height, CV_8UC1, r.mask, what + " mask");
    s.frames.push_back(std::move(f));
  }
  return s;
}

Snapshot decodeRawSnapshot(const void* data, size_t size) {
  if (size > static_cast<size_t>(INT32_MAX))
    throw RawSnapshotError("larger than an LCM message can be");
  checkLayout(static_cast<const uint8_t*>(data), size);
  lfslam::raw_snapshot_t msg;
  if (msg.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size))
    throw RawSnapshotError("LCM cannot decode it as lfslam.raw_snapshot_t");
  return fromRawSnapshotMessage(msg);
}

}  // namespace lfslam
