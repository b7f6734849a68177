// SPDX-License-Identifier: GPL-3.0-or-later
// The Aravis camera array over Aravis' in-process fake cameras (no network: the fakes are made
// directly and the GigE and USB3 interfaces are disabled, so nothing is enumerated): frames go
// through the real Aravis stream threads and callbacks, then through the Synchronizer, and every
// snapshot must hold the right camera's image of the right frame, across the 16-bit id wrap.
#include "drivers/aravis/aravis_array.h"

#include <arv.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "drivers/synchronizer.h"

namespace lfslam {
namespace {

constexpr int kCameras = 5;
constexpr int64_t kPeriod = 40000000;  // 25 Hz: the fakes start at id 65400, so ~5.4 s to wrap
constexpr int kWidth = 240, kHeight = 180;

int64_t nowNs(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

// Only the in-process fake interface; the array never enumerates, this is a second guard.
void fakeInterfaceOnly() {
  arv_disable_interface("GigEVision");
  arv_disable_interface("USB3Vision");
  arv_enable_interface("Fake");
}

ArvFakeCamera* fakeOf(AravisCameraArray& array, int camera) {
  return arv_fake_device_get_fake_camera(ARV_FAKE_DEVICE(array.device(camera)));
}

// The pixels to paint: the fake checked that the buffer holds its payload before calling the fill
// callback (arv_buffer_get_data's size is the received size, 0 until something sets it).
uint8_t* bufferData(ArvBuffer* buffer) {
  size_t received = 0;
  return static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &received)));
}

// The pixels of camera `camera`'s frame at period `n` (n: wall-clock period index, the fakes'
// "trigger"): a header with both and the lateness, then a pattern of both over the other pixels.
uint8_t patternAt(int x, int y, int camera, uint64_t n) {
  return static_cast<uint8_t>(x + 7 * y + 31 * camera + 13 * n);
}
constexpr int kHeader = 13;  // camera, n (8 bytes), lateness in us (4 bytes), little-endian
// The fakes stamp a frame when they fill it: a thread that woke this late after its period
// boundary (TSan, a loaded machine) carries a stamp that may fit the next trigger as well, and
// has likely skipped a boundary (its ids shift). Such frames are ambiguous, not checked.
constexpr int64_t kAmbiguousAfter = kPeriod / 5;

struct FillContext {
  int camera = 0;
};

void fillTagged(ArvBuffer* buffer, void* data, guint32, guint32, ArvPixelFormat) {
  const int camera = static_cast<FillContext*>(data)->camera;
  // The fakes stamp the frame (host real time) just before filling it, at a period boundary.
  const uint64_t n = arv_buffer_get_timestamp(buffer) / kPeriod;
  const int width = arv_buffer_get_image_width(buffer);
  const int height = arv_buffer_get_image_height(buffer);
  uint8_t* p = bufferData(buffer);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) p[y * width + x] = patternAt(x, y, camera, n);
  p[0] = static_cast<uint8_t>(camera);
  for (int b = 0; b < 8; ++b) p[1 + b] = static_cast<uint8_t>(n >> (8 * b));
  const auto late_us = static_cast<uint32_t>((arv_buffer_get_timestamp(buffer) % kPeriod) / 1000);
  for (int b = 0; b < 4; ++b) p[9 + b] = static_cast<uint8_t>(late_us >> (8 * b));
}

// How late after its period boundary the fake filled the frame, ns.
int64_t latenessOf(const cv::Mat& image) {
  uint32_t late_us = 0;
  for (int b = 0; b < 4; ++b)
    late_us |= static_cast<uint32_t>(image.ptr<uint8_t>(0)[9 + b]) << (8 * b);
  return static_cast<int64_t>(late_us) * 1000;
}

// "" when `image` is camera `camera`'s frame of period `n`, else what is wrong.
std::string checkTagged(const cv::Mat& image, int camera, uint64_t n) {
  if (image.type() != CV_8UC1 || image.cols != kWidth || image.rows != kHeight)
    return "wrong image type or size";
  const uint8_t* p = image.ptr<uint8_t>(0);
  uint64_t got_n = 0;
  for (int b = 0; b < 8; ++b) got_n |= static_cast<uint64_t>(p[1 + b]) << (8 * b);
  if (p[0] != camera || got_n != n)
    return "holds camera " + std::to_string(p[0]) + " frame " + std::to_string(got_n) +
           ", wanted camera " + std::to_string(camera) + " frame " + std::to_string(n);
  for (int y = 0; y < kHeight; ++y)
    for (int x = y == 0 ? kHeader : 0; x < kWidth; ++x)
      if (image.at<uint8_t>(y, x) != patternAt(x, y, camera, n))
        return "pixel (" + std::to_string(x) + "," + std::to_string(y) + ") is wrong";
  return "";
}

AravisArrayOptions fakeOptions(int cameras, const std::string& prefix) {
  AravisArrayOptions o;
  for (int i = 0; i < cameras; ++i) o.cameras.push_back("fake:" + prefix + std::to_string(i));
  o.master = cameras / 2;
  o.profile = AravisProfile::kAravisFake;
  o.master_trigger = "free_run";  // the in-process fakes ignore TriggerSoftware
  o.width = kWidth;
  o.height = kHeight;
  o.frame_rate_hz = 1e9 / static_cast<double>(kPeriod);
  o.buffers = 8;
  return o;
}

TEST(AravisArray, GigeFrameIdFoldsOntoSixteenBitsSkippingZero) {
  EXPECT_EQ(AravisCameraArray::gigeFrameId(1), 1u);
  EXPECT_EQ(AravisCameraArray::gigeFrameId(65400), 65400u);
  EXPECT_EQ(AravisCameraArray::gigeFrameId(65535), 65535u);
  EXPECT_EQ(AravisCameraArray::gigeFrameId(65536), 1u);  // 64-bit counters: 65535 -> 1
  EXPECT_EQ(AravisCameraArray::gigeFrameId(0), 65535u);  // a counter from 0: 0, 1, 2, ...
  EXPECT_EQ(AravisCameraArray::gigeFrameId(131070), 65535u);
  EXPECT_EQ(AravisCameraArray::gigeFrameId(131071), 1u);
}

TEST(AravisArray, FiveFakesGiveEverySnapshotTheRightViewOfTheRightFrameAcrossTheIdWrap) {
  fakeInterfaceOnly();
  AravisCameraArray array(fakeOptions(kCameras, "LF"));
  ASSERT_EQ(array.size(), kCameras);
  std::vector<FillContext> contexts(kCameras);
  for (int k = 0; k < kCameras; ++k) {
    contexts[static_cast<size_t>(k)].camera = k;
    arv_fake_camera_set_fill_pattern(fakeOf(array, k), fillTagged,
                                     &contexts[static_cast<size_t>(k)]);
  }

  SynchronizerOptions so;
  so.cameras = kCameras;
  so.period_ns = kPeriod;
  // Wide margins: the fakes' threads share two loaded cores; the check is content, not timing.
  so.late_after_periods = 5;
  so.deadline_periods = 10;
  so.timestamp_tolerance_ns = kPeriod * 4 / 10;
  std::mutex mutex;
  std::condition_variable changed;
  std::vector<Snapshot> snapshots;
  Synchronizer sync(so, [&](Snapshot&& s) {
    std::lock_guard lock(mutex);
    snapshots.push_back(std::move(s));
    changed.notify_all();
  });

  // Raw ids as the cameras sent them, to see every camera wrap.
  std::vector<uint32_t> last_raw(kCameras, 0);
  std::vector<int64_t> wrapped_at(kCameras, 0);  // host time of the frame after the wrap
  std::atomic<uint64_t> delivered{0};
  array.start([&](RawFrame&& f) {
    {
      std::lock_guard lock(mutex);
      const size_t k = static_cast<size_t>(f.camera);
      if (last_raw[k] > 60000 && f.frame_id < 1000 && wrapped_at[k] == 0)
        wrapped_at[k] = f.host_time_ns;
      last_raw[k] = f.frame_id;
    }
    ++delivered;
    sync.onFrame(std::move(f));
  });

  // The fakes fire on wall-clock multiples of the period: those boundaries are the triggers.
  const int64_t real_minus_mono = nowNs(CLOCK_REALTIME) - nowNs(CLOCK_MONOTONIC);
  const uint64_t n0 = static_cast<uint64_t>(nowNs(CLOCK_REALTIME) / kPeriod) + 2;
  std::atomic<bool> stop{false};
  std::thread trigger([&] {
    for (uint64_t n = n0; !stop; ++n) {
      // Announce each trigger a little before its boundary, as the GPIO trigger reports a pulse
      // before the frames it causes arrive.
      const int64_t wake = static_cast<int64_t>(n) * kPeriod - kPeriod / 10;
      const timespec at{static_cast<time_t>(wake / 1000000000),
                        static_cast<long>(wake % 1000000000)};
      clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, &at, nullptr);
      sync.onTrigger({n - n0, static_cast<int64_t>(n) * kPeriod - real_minus_mono});
      sync.advanceTo(nowNs(CLOCK_MONOTONIC));
    }
  });

  // Run until every camera wrapped and 30 complete snapshots followed the last wrap (about 7 s
  // unloaded); 90 s is only a guard against a dead stream.
  auto done = [&] {
    int64_t last_wrap = 0;
    for (int64_t t : wrapped_at) {
      if (t == 0) return false;
      last_wrap = std::max(last_wrap, t);
    }
    return std::count_if(snapshots.begin(), snapshots.end(), [&](const Snapshot& s) {
             return s.complete() && s.trigger_time_ns > last_wrap;
           }) >= 30;
  };
  bool finished = false;
  {
    std::unique_lock lock(mutex);
    finished = changed.wait_for(lock, std::chrono::seconds(90), done);
  }
  stop = true;
  trigger.join();
  const std::vector<CameraStats> stats = array.stats();
  array.stop();
  const uint64_t after_stop = delivered;
  std::this_thread::sleep_for(std::chrono::milliseconds(3 * kPeriod / 1000000));
  EXPECT_EQ(delivered, after_stop) << "frames delivered after stop()";
  sync.flush();

  const SynchronizerStats ss = sync.stats();
  std::lock_guard lock(mutex);
  ASSERT_TRUE(finished) << "the wrap not reached by all cameras or too few complete snapshots "
                        << "after it: " << ss.snapshots << " snapshots, " << ss.complete
                        << " complete, " << ss.frames_unmatched << " frames unmatched, "
                        << ss.rearms << " re-arms, " << delivered << " frames";
  int complete = 0, checked = 0, ambiguous = 0;
  for (const Snapshot& s : snapshots) {
    ASSERT_EQ(s.frames.size(), static_cast<size_t>(kCameras));
    complete += s.complete();
    for (int k = 0; k < kCameras; ++k) {
      const Frame& f = s.frames[static_cast<size_t>(k)];
      if (f.image.empty()) continue;
      if (f.image.total() > kHeader && latenessOf(f.image) > kAmbiguousAfter) {
        ++ambiguous;
        continue;
      }
      ++checked;
      const std::string wrong = checkTagged(f.image, k, n0 + s.seq);
      ASSERT_EQ(wrong, "") << "snapshot " << s.seq << " slot " << k << " (problem "
                           << toString(f.problem) << ", filled " << latenessOf(f.image) / 1000
                           << " us after its boundary, camera time - trigger time "
                           << (f.camera_time_ns - real_minus_mono - s.trigger_time_ns) / 1000
                           << " us)";
    }
  }
  EXPECT_GE(complete, 30);
  EXPECT_GT(checked, 30 * kCameras) << ambiguous << " ambiguous frames";
  for (int k = 0; k < kCameras; ++k) {
    const CameraStats& c = stats[static_cast<size_t>(k)];
    EXPECT_GT(c.last_frame_id, 65535u) << "camera " << k;  // unwrapped past the 16-bit wrap
    EXPECT_GT(c.frames, 150u) << "camera " << k;
    EXPECT_EQ(c.bad_frames, 0u) << "camera " << k;
    EXPECT_EQ(c.id_gaps, 0u) << "camera " << k;  // the fakes never skip an id
    EXPECT_GE(c.completed, c.frames) << "camera " << k;
    EXPECT_EQ(c.failures, 0u) << "camera " << k;
    EXPECT_FALSE(c.control_lost);
  }
}

// One fake camera's first frame in `format`, painted by `fill`.
cv::Mat firstFrame(AravisPixelFormat format, ArvFakeCameraFillPattern fill) {
  fakeInterfaceOnly();
  AravisArrayOptions o = fakeOptions(1, format == AravisPixelFormat::kRGB8 ? "RGB" : "BAYER");
  o.pixel_format = format;
  o.width = 64;
  o.height = 48;
  AravisCameraArray array(o);
  arv_fake_camera_set_fill_pattern(fakeOf(array, 0), fill, nullptr);
  std::mutex mutex;
  std::condition_variable got;
  cv::Mat image;
  array.start([&](RawFrame&& f) {
    std::lock_guard lock(mutex);
    if (image.empty() && f.status == BufferStatus::kSuccess) image = f.image;
    got.notify_all();
  });
  {
    std::unique_lock lock(mutex);
    got.wait_for(lock, std::chrono::seconds(30), [&] { return !image.empty(); });
  }
  array.stop();
  return image;
}

constexpr uint8_t kR = 200, kG = 120, kB = 40;

void fillBayerRG(ArvBuffer* buffer, void*, guint32, guint32, ArvPixelFormat format) {
  if (format != ARV_PIXEL_FORMAT_BAYER_RG_8) return;  // left black: the test fails
  const int width = arv_buffer_get_image_width(buffer);
  const int height = arv_buffer_get_image_height(buffer);
  uint8_t* p = bufferData(buffer);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)  // RG / GB
      p[y * width + x] = (y % 2 == 0) ? (x % 2 == 0 ? kR : kG) : (x % 2 == 0 ? kG : kB);
}

void fillRgb(ArvBuffer* buffer, void*, guint32, guint32, ArvPixelFormat format) {
  if (format != ARV_PIXEL_FORMAT_RGB_8_PACKED) return;
  const int n = arv_buffer_get_image_width(buffer) * arv_buffer_get_image_height(buffer);
  uint8_t* p = bufferData(buffer);
  for (int i = 0; i < n; ++i) {
    p[3 * i] = kR;
    p[3 * i + 1] = kG;
    p[3 * i + 2] = kB;
  }
}

TEST(AravisArray, BayerRG8IsDebayeredToBgr) {
  const cv::Mat image = firstFrame(AravisPixelFormat::kBayerRG8, fillBayerRG);
  ASSERT_EQ(image.type(), CV_8UC3);
  ASSERT_EQ(image.size(), cv::Size(64, 48));
  // A uniform colour: every interior pixel demosaics to it exactly.
  for (int y = 2; y < image.rows - 2; ++y)
    for (int x = 2; x < image.cols - 2; ++x)
      ASSERT_EQ(image.at<cv::Vec3b>(y, x), cv::Vec3b(kB, kG, kR)) << "at " << x << "," << y;
}

TEST(AravisArray, Rgb8IsReorderedToBgr) {
  const cv::Mat image = firstFrame(AravisPixelFormat::kRGB8, fillRgb);
  ASSERT_EQ(image.type(), CV_8UC3);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      ASSERT_EQ(image.at<cv::Vec3b>(y, x), cv::Vec3b(kB, kG, kR));
}

std::string constructionError(const AravisArrayOptions& o) {
  try {
    AravisCameraArray array(o);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(AravisArray, FeatureErrorsNameTheCameraTheFeatureAndTheValue) {
  fakeInterfaceOnly();
  AravisArrayOptions o = fakeOptions(2, "ERR");
  o.features = {{"NoSuchFeature", "17"}};
  std::string what = constructionError(o);
  EXPECT_NE(what.find("fake:ERR0"), std::string::npos) << what;
  EXPECT_NE(what.find("NoSuchFeature"), std::string::npos) << what;
  EXPECT_NE(what.find("17"), std::string::npos) << what;

  o.features = {{"PixelFormat", "Mono12p"}};  // not an entry of the fake's enumeration
  what = constructionError(o);
  EXPECT_NE(what.find("fake:ERR0"), std::string::npos) << what;
  EXPECT_NE(what.find("PixelFormat"), std::string::npos) << what;
  EXPECT_NE(what.find("Mono12p"), std::string::npos) << what;

  // A fake is no Blackfly S: the first SFNC feature it lacks is named.
  o.features.clear();
  o.profile = AravisProfile::kBlackflyS;
  what = constructionError(o);
  EXPECT_NE(what.find("fake:ERR0"), std::string::npos) << what;
  EXPECT_NE(what.find("no feature Exposure"), std::string::npos) << what;

  o.profile = AravisProfile::kAravisFake;
  o.open_device = [](int index, const std::string&, std::string* error) -> ArvDevice* {
    if (index == 1) {
      *error = "unplugged";
      return nullptr;
    }
    GError* e = nullptr;
    return arv_fake_device_new("ERRX", &e);
  };
  what = constructionError(o);
  EXPECT_NE(what.find("fake:ERR1"), std::string::npos) << what;
  EXPECT_NE(what.find("unplugged"), std::string::npos) << what;

  o.open_device = nullptr;
  o.master = 2;
  EXPECT_THROW(AravisCameraArray{o}, std::invalid_argument);
}

TEST(AravisArray, ControlLostIsReportedOncePerCamera) {
  fakeInterfaceOnly();
  AravisArrayOptions o = fakeOptions(3, "LOST");
  std::mutex mutex;
  std::vector<int> lost;
  o.on_camera_lost = [&](int camera) {
    std::lock_guard lock(mutex);
    lost.push_back(camera);
  };
  AravisCameraArray array(o);
  // What the GigE heartbeat thread emits when a camera stops answering.
  g_signal_emit_by_name(array.device(1), "control-lost");
  g_signal_emit_by_name(array.device(1), "control-lost");
  std::lock_guard lock(mutex);
  EXPECT_EQ(lost, std::vector<int>{1});
  const std::vector<CameraStats> stats = array.stats();
  EXPECT_FALSE(stats[0].control_lost);
  EXPECT_TRUE(stats[1].control_lost);
  EXPECT_FALSE(stats[2].control_lost);
}

// A lost camera is reopened by reconnect(): a fresh fake (its ids restart at 65400, as a power-
// cycled camera's would) whose frames reach the right slots again once the synchronizer has
// re-learned its offset. A failed attempt leaves it closed and the others streaming.
TEST(AravisArray, ReconnectReopensALostCameraAndItsFramesReturnToTheRightSlots) {
  fakeInterfaceOnly();
  constexpr int kK = 3;
  std::vector<FillContext> contexts(kK);
  for (int k = 0; k < kK; ++k) contexts[static_cast<size_t>(k)].camera = k;
  std::atomic<bool> unplugged{false};
  std::atomic<int> lost_calls{0};
  AravisArrayOptions o = fakeOptions(kK, "RC");
  o.open_device = [&](int index, const std::string& id, std::string* error) -> ArvDevice* {
    if (unplugged) {
      *error = "unplugged";
      return nullptr;
    }
    GError* e = nullptr;
    ArvDevice* device = arv_fake_device_new(id.substr(5).c_str(), &e);
    if (device == nullptr) {
      *error = e->message;
      g_error_free(e);
      return nullptr;
    }
    // Painted from its first frame on: reconnect() starts the stream before returning.
    arv_fake_camera_set_fill_pattern(arv_fake_device_get_fake_camera(ARV_FAKE_DEVICE(device)),
                                     fillTagged, &contexts[static_cast<size_t>(index)]);
    return device;
  };
  o.on_camera_lost = [&](int) { ++lost_calls; };
  AravisCameraArray array(o);

  SynchronizerOptions so;
  so.cameras = kK;
  so.period_ns = kPeriod;
  so.late_after_periods = 5;
  so.deadline_periods = 10;
  so.timestamp_tolerance_ns = kPeriod * 4 / 10;
  std::mutex mutex;
  std::condition_variable changed;
  std::vector<Snapshot> snapshots;
  Synchronizer sync(so, [&](Snapshot&& s) {
    std::lock_guard lock(mutex);
    snapshots.push_back(std::move(s));
    changed.notify_all();
  });
  array.start([&](RawFrame&& f) { sync.onFrame(std::move(f)); });
  const int64_t real_minus_mono = nowNs(CLOCK_REALTIME) - nowNs(CLOCK_MONOTONIC);
  const uint64_t n0 = static_cast<uint64_t>(nowNs(CLOCK_REALTIME) / kPeriod) + 2;
  std::atomic<bool> stop{false};
  std::thread trigger([&] {
    for (uint64_t n = n0; !stop; ++n) {
      const int64_t wake = static_cast<int64_t>(n) * kPeriod - kPeriod / 10;
      const timespec at{static_cast<time_t>(wake / 1000000000),
                        static_cast<long>(wake % 1000000000)};
      clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, &at, nullptr);
      sync.onTrigger({n - n0, static_cast<int64_t>(n) * kPeriod - real_minus_mono});
      sync.advanceTo(nowNs(CLOCK_MONOTONIC));
    }
  });
  // Waits (90 s: a guard only) for `count` complete snapshots triggered after `after_ns`.
  auto waitComplete = [&](int64_t after_ns, int count) {
    std::unique_lock lock(mutex);
    return changed.wait_for(lock, std::chrono::seconds(90), [&] {
      return std::count_if(snapshots.begin(), snapshots.end(), [&](const Snapshot& s) {
               return s.complete() && s.trigger_time_ns > after_ns;
             }) >= count;
    });
  };
  bool ok = waitComplete(0, 10);

  g_signal_emit_by_name(array.device(1), "control-lost");
  EXPECT_TRUE(array.stats()[1].control_lost);
  unplugged = true;
  std::string error;
  EXPECT_FALSE(array.reconnect(1, &error));
  EXPECT_NE(error.find("unplugged"), std::string::npos) << error;
  EXPECT_EQ(array.device(1), nullptr);
  unplugged = false;
  const int64_t reconnected_ns = nowNs(CLOCK_MONOTONIC);
  EXPECT_TRUE(array.reconnect(1, &error)) << error;
  ok = ok && waitComplete(reconnected_ns, 20);

  stop = true;
  trigger.join();
  const std::vector<CameraStats> stats = array.stats();
  array.stop();
  sync.flush();
  ASSERT_TRUE(ok) << "too few complete snapshots before or after the reconnect";
  EXPECT_EQ(lost_calls, 1);
  EXPECT_FALSE(stats[1].control_lost);
  EXPECT_EQ(stats[1].reconnects, 1u);
  EXPECT_EQ(stats[0].reconnects, 0u);
  std::lock_guard lock(mutex);
  int checked_after = 0;
  for (const Snapshot& s : snapshots) {
    for (int k = 0; k < kK; ++k) {
      const Frame& f = s.frames[static_cast<size_t>(k)];
      if (f.image.empty() || latenessOf(f.image) > kAmbiguousAfter) continue;
      if (k == 1 && s.trigger_time_ns > reconnected_ns) ++checked_after;
      ASSERT_EQ(checkTagged(f.image, k, n0 + s.seq), "") << "snapshot " << s.seq << " slot " << k;
    }
  }
  // How many snapshots follow the reconnect depends on the host's load (19-40 seen): enough to
  // show that its frames are back in the right slot.
  EXPECT_GE(checked_after, 10);
}

// Binning, then the size, then the offsets, on every camera: the frames have the configured size
// and every fake reads the values back.
TEST(AravisArray, BinningAndRegionAreWrittenOnEveryCameraAndFramesHaveTheirSize) {
  fakeInterfaceOnly();
  AravisArrayOptions o = fakeOptions(3, "ROI");
  o.binning = 2;
  o.width = 64;
  o.height = 48;
  o.offset_x = 16;
  o.offset_y = 8;
  // Binning, then the size, then the offsets (the last OffsetX/Y writes).
  const auto w = aravisProfileWrites(o, false);
  auto at = [&](const std::string& feature, const std::string& value) {
    const auto it = std::find(w.rbegin(), w.rend(), std::make_pair(feature, value));
    return it == w.rend() ? -1 : static_cast<int>(w.rend() - it - 1);
  };
  ASSERT_GE(at("BinningHorizontal", "2"), 0);
  EXPECT_LT(at("BinningVertical", "2"), at("Width", "64"));
  EXPECT_LT(at("Height", "48"), at("OffsetX", "16"));
  EXPECT_LT(at("Height", "48"), at("OffsetY", "8"));
  AravisCameraArray array(o);
  for (int k = 0; k < array.size(); ++k) {
    const std::string name = array.cameraName(k);
    EXPECT_EQ(getAravisFeature(array.device(k), name, "BinningHorizontal"), "2") << k;
    EXPECT_EQ(getAravisFeature(array.device(k), name, "BinningVertical"), "2") << k;
    EXPECT_EQ(getAravisFeature(array.device(k), name, "Width"), "64") << k;
    EXPECT_EQ(getAravisFeature(array.device(k), name, "Height"), "48") << k;
    EXPECT_EQ(getAravisFeature(array.device(k), name, "OffsetX"), "16") << k;
    EXPECT_EQ(getAravisFeature(array.device(k), name, "OffsetY"), "8") << k;
  }
  std::mutex mutex;
  std::condition_variable got;
  std::vector<cv::Mat> first(static_cast<size_t>(array.size()));
  array.start([&](RawFrame&& f) {
    std::lock_guard lock(mutex);
    cv::Mat& slot = first[static_cast<size_t>(f.camera)];
    if (slot.empty() && f.status == BufferStatus::kSuccess) slot = f.image;
    got.notify_all();
  });
  {
    std::unique_lock lock(mutex);
    got.wait_for(lock, std::chrono::seconds(30), [&] {
      return std::all_of(first.begin(), first.end(), [](const cv::Mat& m) { return !m.empty(); });
    });
  }
  array.stop();
  for (size_t k = 0; k < first.size(); ++k) {
    ASSERT_FALSE(first[k].empty()) << "camera " << k;
    EXPECT_EQ(first[k].size(), cv::Size(64, 48)) << "camera " << k;
  }
}

TEST(AravisArray, ARefusedRegionOrBinningNamesTheCameraTheFeatureAndTheValue) {
  fakeInterfaceOnly();
  AravisArrayOptions o = fakeOptions(2, "ROIERR");
  o.offset_x = 100000;  // beyond the fake's sensor
  std::string what = constructionError(o);
  EXPECT_NE(what.find("fake:ROIERR0"), std::string::npos) << what;
  EXPECT_NE(what.find("OffsetX"), std::string::npos) << what;
  EXPECT_NE(what.find("100000"), std::string::npos) << what;

  o.offset_x = 0;
  o.binning = 64;  // the fake bins at most 16
  what = constructionError(o);
  EXPECT_NE(what.find("fake:ROIERR0"), std::string::npos) << what;
  EXPECT_NE(what.find("BinningHorizontal"), std::string::npos) << what;
  EXPECT_NE(what.find("64"), std::string::npos) << what;

  o.binning = 0;
  EXPECT_THROW(AravisCameraArray{o}, std::invalid_argument);
  o.binning = 1;
  o.offset_y = -1;
  EXPECT_THROW(AravisCameraArray{o}, std::invalid_argument);
}

TEST(AravisArray, MasterAutoWritesAutoOnTheMasterOnly) {
  AravisArrayOptions o;
  o.profile = AravisProfile::kBlackflyS;
  o.exposure_mode = AravisExposureMode::kMasterAuto;
  auto has = [](const std::vector<std::pair<std::string, std::string>>& w, const char* f,
                const char* v) {
    return std::find(w.begin(), w.end(), std::make_pair(std::string(f), std::string(v))) != w.end();
  };
  const auto master = aravisProfileWrites(o, true);
  const auto slave = aravisProfileWrites(o, false);
  EXPECT_TRUE(has(master, "ExposureAuto", "Continuous"));
  EXPECT_TRUE(has(master, "GainAuto", "Continuous"));
  EXPECT_FALSE(has(slave, "ExposureAuto", "Continuous"));
  EXPECT_FALSE(has(slave, "GainAuto", "Continuous"));
  EXPECT_TRUE(has(slave, "ExposureAuto", "Off"));
  EXPECT_EQ(parseAravisExposureMode("master_auto"), AravisExposureMode::kMasterAuto);
  EXPECT_THROW(parseAravisExposureMode("auto"), std::invalid_argument);
}

// The fake has no ExposureAuto: its exposure is changed through its device, as an auto loop
// would, and syncExposure() (while the streams run) copies it and the gain to every slave.
TEST(AravisArray, SyncExposureCopiesTheMastersExposureAndGainToEverySlave) {
  fakeInterfaceOnly();
  AravisArrayOptions o = fakeOptions(3, "SYNC");
  o.exposure_mode = AravisExposureMode::kMasterAuto;
  AravisCameraArray array(o);
  std::atomic<int> frames{0};
  array.start([&](RawFrame&&) { frames.fetch_add(1); });
  const int master = o.master;
  setAravisFeature(array.device(master), "master", "ExposureTimeAbs", "12345");
  setAravisFeature(array.device(master), "master", "GainRaw", "7");
  const std::string exposure = getAravisFeature(array.device(master), "m", "ExposureTimeAbs");
  for (int k = 0; k < array.size(); ++k)
    if (k != master) {
      EXPECT_NE(getAravisFeature(array.device(k), "s", "ExposureTimeAbs"), exposure);
    }
  std::string error;
  EXPECT_TRUE(array.syncExposure(&error)) << error;
  for (int k = 0; k < array.size(); ++k) {
    EXPECT_EQ(getAravisFeature(array.device(k), "s", "ExposureTimeAbs"), exposure) << k;
    EXPECT_EQ(getAravisFeature(array.device(k), "s", "GainRaw"), "7") << k;
  }
  // A lost slave is skipped and reported; the others are still written.
  g_signal_emit_by_name(array.device(0), "control-lost");
  setAravisFeature(array.device(master), "master", "GainRaw", "3");
  EXPECT_FALSE(array.syncExposure(&error));
  EXPECT_NE(error.find("fake:SYNC0"), std::string::npos) << error;
  EXPECT_EQ(getAravisFeature(array.device(2), "s", "GainRaw"), "3");
  array.stop();
}

}  // namespace
}  // namespace lfslam
