// SPDX-License-Identifier: GPL-3.0-or-later
#include "drivers/aravis/aravis_array.h"

#include <arv.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <stdexcept>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "drivers/frame_id_counter.h"
#include "pipeline/core/clock.h"

namespace lfslam {
namespace {

// GigE Vision ids: 16 bits, 0 skipped. A frame overtaken by up to 8 newer ones fills its gap
// instead of counting as a jump of a whole id cycle.
FrameIdCounter gigeIdCounter() { return FrameIdCounter(65536, true, 8); }

using Writes = std::vector<std::pair<std::string, std::string>>;

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", value);
  return text;
}

std::string takeMessage(GError* error) {
  std::string text = error != nullptr && error->message != nullptr ? error->message : "unknown";
  if (error != nullptr) g_error_free(error);
  return text;
}

const char* formatName(AravisPixelFormat format) {
  switch (format) {
    case AravisPixelFormat::kMono8:
      return "Mono8";
    case AravisPixelFormat::kBayerRG8:
      return "BayerRG8";
    case AravisPixelFormat::kRGB8:
      return "RGB8";
  }
  return "Mono8";
}

BufferStatus mapStatus(ArvBufferStatus status) {
  switch (status) {
    case ARV_BUFFER_STATUS_SUCCESS:
      return BufferStatus::kSuccess;
    case ARV_BUFFER_STATUS_MISSING_PACKETS:
      return BufferStatus::kMissingPackets;
    case ARV_BUFFER_STATUS_TIMEOUT:
      return BufferStatus::kTimeout;
    case ARV_BUFFER_STATUS_SIZE_MISMATCH:
      return BufferStatus::kSizeMismatch;
    case ARV_BUFFER_STATUS_ABORTED:
      return BufferStatus::kAborted;
    default:
      return BufferStatus::kOther;
  }
}

// The profile's writes for one camera, in an order the cameras accept (trigger settings are
// changed with TriggerMode Off, as SFNC cameras require).
Writes profileWrites(const AravisArrayOptions& o, bool master) {
  Writes w;
  // Binning first (it rescales the sensor), then the size, then the offsets (their maximum
  // depends on the size).
  auto roi = [&] {
    // Offsets left from an earlier configuration would cap the binning and the size.
    w.emplace_back("OffsetX", "0");
    w.emplace_back("OffsetY", "0");
    w.emplace_back("BinningHorizontal", std::to_string(o.binning));
    w.emplace_back("BinningVertical", std::to_string(o.binning));
    if (o.width > 0) w.emplace_back("Width", std::to_string(o.width));
    if (o.height > 0) w.emplace_back("Height", std::to_string(o.height));
    w.emplace_back("OffsetX", std::to_string(o.offset_x));
    w.emplace_back("OffsetY", std::to_string(o.offset_y));
  };
  const bool auto_exposure = master && o.exposure_mode == AravisExposureMode::kMasterAuto;
  switch (o.profile) {
    case AravisProfile::kRaw:
      break;
    case AravisProfile::kAravisFake: {
      w.emplace_back("PixelFormat", formatName(o.pixel_format));
      roi();
      w.emplace_back("ExposureTimeAbs", number(o.exposure_us));
      w.emplace_back("GainRaw", std::to_string(std::lround(o.gain_db)));
      w.emplace_back("TriggerSelector", "FrameStart");
      w.emplace_back("TriggerMode", "Off");
      // No trigger wire between fakes: every camera gets the master's trigger.
      const bool software = o.master_trigger == "Software";
      w.emplace_back("AcquisitionFrameRate",
                     number(software ? o.software_trigger_poll_hz : o.frame_rate_hz));
      if (o.master_trigger != "free_run") {
        // The fake's sources are Line0 and Software; nothing drives its Line0.
        w.emplace_back("TriggerSource", software ? "Software" : "Line0");
        w.emplace_back("TriggerMode", "On");
      }
      break;
    }
    case AravisProfile::kBlackflyS: {
      w.emplace_back("AcquisitionMode", "Continuous");
      w.emplace_back("PixelFormat", formatName(o.pixel_format));
      roi();
      w.emplace_back("ExposureMode", "Timed");
      if (auto_exposure) {
        // The start values; the master's auto loops take over from them.
        w.emplace_back("ExposureAuto", "Off");
        w.emplace_back("ExposureTime", number(o.exposure_us));
        w.emplace_back("ExposureAuto", "Continuous");
        w.emplace_back("GainAuto", "Off");
        w.emplace_back("Gain", number(o.gain_db));
        w.emplace_back("GainAuto", "Continuous");
      } else {
        w.emplace_back("ExposureAuto", "Off");
        w.emplace_back("ExposureTime", number(o.exposure_us));
        w.emplace_back("GainAuto", "Off");
        w.emplace_back("Gain", number(o.gain_db));
      }
      w.emplace_back("TriggerMode", "Off");
      w.emplace_back("TriggerSelector", "FrameStart");
      const bool free_run = master && o.master_trigger == "free_run";
      if (free_run) {
        w.emplace_back("AcquisitionFrameRateEnable", "true");
        w.emplace_back("AcquisitionFrameRate", number(o.frame_rate_hz));
      } else {
        w.emplace_back("AcquisitionFrameRateEnable", "false");
        const std::string source = master ? o.master_trigger : o.slave_trigger_line;
        if (!master) {
          w.emplace_back("LineSelector", o.slave_trigger_line);
          w.emplace_back("LineMode", "Input");
        }
        w.emplace_back("TriggerSource", source);
        if (source != "Software") w.emplace_back("TriggerActivation", "RisingEdge");
        // Without ReadOut overlap the camera ignores triggers during read-out: the rate halves.
        w.emplace_back("TriggerOverlap", "ReadOut");
        w.emplace_back("TriggerMode", "On");
      }
      if (master) {
        w.emplace_back("LineSelector", o.master_output_line);
        w.emplace_back("LineMode", "Output");
        w.emplace_back("LineSource", "ExposureActive");
      }
      break;
    }
  }
  return w;
}

}  // namespace

void setAravisFeature(ArvDevice* device, const std::string& camera, const std::string& feature,
                      const std::string& value) {
  ArvGcNode* node = arv_device_get_feature(device, feature.c_str());
  if (node == nullptr || !ARV_IS_GC_FEATURE_NODE(node))
    throw std::runtime_error("camera " + camera + ": no feature " + feature + " (to set to '" +
                             value + "')");
  GError* error = nullptr;
  if (ARV_IS_GC_COMMAND(node)) {
    arv_gc_command_execute(ARV_GC_COMMAND(node), &error);
  } else {
    arv_gc_feature_node_set_value_from_string(ARV_GC_FEATURE_NODE(node), value.c_str(), &error);
  }
  if (error != nullptr)
    throw std::runtime_error("camera " + camera + ": cannot set " + feature + " to '" + value +
                             "': " + takeMessage(error));
}

std::string getAravisFeature(ArvDevice* device, const std::string& camera,
                             const std::string& feature) {
  ArvGcNode* node = arv_device_get_feature(device, feature.c_str());
  if (node == nullptr || !ARV_IS_GC_FEATURE_NODE(node))
    throw std::runtime_error("camera " + camera + ": no feature " + feature);
  if (ARV_IS_GC_COMMAND(node)) return "(command)";
  GError* error = nullptr;
  const char* value = arv_gc_feature_node_get_value_as_string(ARV_GC_FEATURE_NODE(node), &error);
  if (error != nullptr)
    throw std::runtime_error("camera " + camera + ": cannot read " + feature + ": " +
                             takeMessage(error));
  return value != nullptr ? value : "";
}

namespace {

// Converts a complete buffer's image; empty (and `status` set) when it cannot. `allocated`: the
// buffer's size (Aravis reports only the received size, which fakes with a fill callback leave 0).
cv::Mat toImage(ArvBuffer* buffer, size_t allocated, BufferStatus* status) {
  const ArvPixelFormat format = arv_buffer_get_image_pixel_format(buffer);
  const int width = arv_buffer_get_image_width(buffer);
  const int height = arv_buffer_get_image_height(buffer);
  int channels = 1;
  int code = -1;  // cvtColor code; -1: copy
  switch (format) {
    case ARV_PIXEL_FORMAT_MONO_8:
      break;
    case ARV_PIXEL_FORMAT_BAYER_RG_8:
      code = cv::COLOR_BayerRGGB2BGR;
      break;
    case ARV_PIXEL_FORMAT_BAYER_BG_8:
      code = cv::COLOR_BayerBGGR2BGR;
      break;
    case ARV_PIXEL_FORMAT_BAYER_GR_8:
      code = cv::COLOR_BayerGRBG2BGR;
      break;
    case ARV_PIXEL_FORMAT_BAYER_GB_8:
      code = cv::COLOR_BayerGBRG2BGR;
      break;
    case ARV_PIXEL_FORMAT_RGB_8_PACKED:
      channels = 3;
      code = cv::COLOR_RGB2BGR;
      break;
    case ARV_PIXEL_FORMAT_BGR_8_PACKED:
      channels = 3;
      break;
    default:
      *status = BufferStatus::kOther;
      return {};
  }
  gint x_padding = 0, y_padding = 0;
  arv_buffer_get_image_padding(buffer, &x_padding, &y_padding);
  size_t image_size = 0, received = 0;
  const auto* image = static_cast<const uint8_t*>(arv_buffer_get_image_data(buffer, &image_size));
  const auto* data = static_cast<const uint8_t*>(arv_buffer_get_data(buffer, &received));
  const size_t step = static_cast<size_t>(width) * channels + std::max(0, x_padding);
  const size_t needed =
      step * static_cast<size_t>(std::max(0, height - 1)) + static_cast<size_t>(width) * channels;
  // Bounds against the allocation: a SUCCESS buffer holds the whole image.
  if (width <= 0 || height <= 0 || image == nullptr || data == nullptr || image < data ||
      static_cast<size_t>(image - data) + needed > allocated) {
    *status = BufferStatus::kSizeMismatch;
    return {};
  }
  const cv::Mat view(height, width, CV_8UC(channels), const_cast<uint8_t*>(image), step);
  cv::Mat out;
  if (code < 0) {
    out = view.clone();
  } else {
    cv::cvtColor(view, out, code);
  }
  return out;
}

}  // namespace

Writes aravisProfileWrites(const AravisArrayOptions& o, bool master) {
  return profileWrites(o, master);
}

uint32_t AravisCameraArray::gigeFrameId(uint64_t id) {
  if (id == 0) return 65535;  // a counter that starts at 0 then continues 1, 2, ...
  return static_cast<uint32_t>((id - 1) % 65535 + 1);
}

AravisProfile parseAravisProfile(const std::string& name) {
  if (name == "aravis_fake") return AravisProfile::kAravisFake;
  if (name == "blackfly_s") return AravisProfile::kBlackflyS;
  if (name == "raw") return AravisProfile::kRaw;
  throw std::invalid_argument("unknown profile '" + name + "' (aravis_fake, blackfly_s, raw)");
}

AravisPixelFormat parseAravisPixelFormat(const std::string& name) {
  if (name == "Mono8") return AravisPixelFormat::kMono8;
  if (name == "BayerRG8") return AravisPixelFormat::kBayerRG8;
  if (name == "RGB8") return AravisPixelFormat::kRGB8;
  throw std::invalid_argument("unknown pixel format '" + name + "' (Mono8, BayerRG8, RGB8)");
}

AravisExposureMode parseAravisExposureMode(const std::string& name) {
  if (name == "fixed") return AravisExposureMode::kFixed;
  if (name == "master_auto") return AravisExposureMode::kMasterAuto;
  throw std::invalid_argument("unknown exposure mode '" + name + "' (fixed, master_auto)");
}

struct AravisCameraArray::Impl {
  struct Camera {
    Impl* impl = nullptr;
    int index = 0;
    std::string name;
    ArvDevice* device = nullptr;
    ArvCamera* camera = nullptr;
    // Atomic: the stream thread reads it, and glib's futex mutexes are invisible to TSan.
    std::atomic<ArvStream*> stream{nullptr};  // set and cleared under Impl::stream_mutex
    gulong lost_handler = 0;
    size_t payload = 0;  // every stream buffer's size; set before the stream thread exists
    // Bumped (release) before each buffer goes to the stream, read (acquire) when the stream
    // thread starts one: it makes the hand-over through glib's queue visible to TSan.
    std::atomic<uint64_t> buffers_pushed{0};
    // Stream thread only.
    FrameIdCounter ids = gigeIdCounter();
    uint64_t gaps_before_reopen = 0;  // of the streams before this one
    // Read by stats() from any thread.
    std::atomic<uint64_t> frames{0};
    std::atomic<uint64_t> bad_frames{0};
    std::atomic<uint64_t> id_gaps{0};
    std::atomic<uint64_t> last_frame_id{0};
    std::atomic<uint64_t> incomplete_frames{0};
    std::atomic<uint64_t> timeouts{0};
    std::atomic<bool> control_lost{false};
    std::atomic<uint64_t> reconnects{0};
    std::atomic<int64_t> streaming_since_ns{0};
    std::atomic<int64_t> last_frame_host_ns{0};
    // master_trigger Software: a thread per camera executes TriggerSoftware, so that the cameras
    // are triggered at once and a dead one (GVCP retries take seconds) holds up no other.
    std::mutex device_mutex;  // held around `device` use by the trigger thread and reconnect()
    std::thread trigger_thread;
    std::mutex trigger_mutex;  // guards the four below
    std::condition_variable trigger_changed;
    bool trigger_pending = false;  // a TriggerSoftware to execute or in flight
    bool trigger_quit = false;
    std::string trigger_error;  // of the last one executed; "" when it succeeded
  };

  AravisArrayOptions options;
  std::vector<std::unique_ptr<Camera>> cameras;
  FrameCallback on_frame;
  std::atomic<bool> running{false};
  bool started = false;
  mutable std::mutex stream_mutex;

  static void onControlLost(ArvDevice* /*device*/, gpointer data) {
    auto* cam = static_cast<Camera*>(data);
    if (cam->control_lost.exchange(true)) return;
    if (cam->impl->options.on_camera_lost) cam->impl->options.on_camera_lost(cam->index);
  }

  // Runs on the camera's stream thread; only the push/pop family of Aravis is called here.
  static void onStream(void* data, ArvStreamCallbackType type, ArvBuffer* buffer) {
    auto* cam = static_cast<Camera*>(data);
    Impl* impl = cam->impl;
    if (type == ARV_STREAM_CALLBACK_TYPE_INIT) {
      if (impl->options.realtime_priority > 0)
        arv_make_thread_realtime(impl->options.realtime_priority);
      return;
    }
    if (type == ARV_STREAM_CALLBACK_TYPE_START_BUFFER) {
      cam->buffers_pushed.load(std::memory_order_acquire);
      return;
    }
    if (type != ARV_STREAM_CALLBACK_TYPE_BUFFER_DONE || buffer == nullptr) return;
    if (impl->running.load(std::memory_order_acquire)) impl->deliver(*cam, buffer);
    // This buffer reaches the output queue after the callback: recycle the ones before it.
    ArvStream* stream = cam->stream.load(std::memory_order_acquire);
    while (ArvBuffer* done = arv_stream_try_pop_buffer(stream))
      arv_stream_push_buffer(stream, done);
  }

  void deliver(Camera& cam, ArvBuffer* buffer) {
    RawFrame f;
    f.host_time_ns = monotonicNs();
    f.camera = cam.index;
    f.frame_id = gigeFrameId(arv_buffer_get_frame_id(buffer));
    f.camera_time_ns = static_cast<int64_t>(arv_buffer_get_timestamp(buffer));
    f.status = mapStatus(arv_buffer_get_status(buffer));
    if (f.status == BufferStatus::kSuccess) f.image = toImage(buffer, cam.payload, &f.status);
    cam.ids.unwrap(f.frame_id);
    cam.id_gaps.store(cam.gaps_before_reopen + cam.ids.gaps(), std::memory_order_relaxed);
    cam.last_frame_id.store(cam.ids.newest(), std::memory_order_relaxed);
    cam.frames.fetch_add(1, std::memory_order_relaxed);
    if (f.status != BufferStatus::kSuccess) cam.bad_frames.fetch_add(1, std::memory_order_relaxed);
    if (f.status == BufferStatus::kMissingPackets)
      cam.incomplete_frames.fetch_add(1, std::memory_order_relaxed);
    if (f.status == BufferStatus::kTimeout) cam.timeouts.fetch_add(1, std::memory_order_relaxed);
    cam.last_frame_host_ns.store(f.host_time_ns, std::memory_order_relaxed);
    on_frame(std::move(f));
  }

  // Opens and configures the camera; throws naming it. What it opened stays for close().
  void open(Camera& c) {
    const AravisArrayOptions& o = options;
    const std::string label = c.name + " (index " + std::to_string(c.index) + ")";
    std::string why;
    if (o.open_device) {
      c.device = o.open_device(c.index, c.name, &why);
    } else {
      GError* error = nullptr;
      if (c.name.rfind("fake:", 0) == 0) {
        c.device = arv_fake_device_new(c.name.substr(5).c_str(), &error);
      } else {
        c.device = arv_open_device(c.name.c_str(), &error);
      }
      if (c.device == nullptr) why = takeMessage(error);
    }
    if (c.device == nullptr) throw std::runtime_error("camera " + label + ": cannot open: " + why);
    GError* error = nullptr;
    c.camera = arv_camera_new_with_device(c.device, &error);
    if (c.camera == nullptr)
      throw std::runtime_error("camera " + label + ": not a GenICam camera: " + takeMessage(error));
    c.lost_handler = g_signal_connect(c.device, "control-lost", G_CALLBACK(onControlLost), &c);
    if (ARV_IS_GV_DEVICE(c.device)) {
      if (o.packet_size > 0) {
        arv_camera_gv_set_packet_size(c.camera, o.packet_size, &error);
      } else {
        arv_camera_gv_auto_packet_size(c.camera, &error);
      }
      if (error == nullptr && o.packet_delay_ns > 0)
        arv_camera_gv_set_packet_delay(c.camera, o.packet_delay_ns, &error);
      if (error != nullptr)
        throw std::runtime_error("camera " + label + ": packet size/delay: " + takeMessage(error));
    }
    // A value outside a feature's range (an offset beyond the sensor) is refused, not written.
    arv_device_set_range_check_policy(c.device, ARV_RANGE_CHECK_POLICY_ENABLE);
    for (const auto& [feature, value] : profileWrites(o, c.index == o.master))
      setAravisFeature(c.device, label, feature, value);
    for (const auto& [feature, value] : o.features)
      setAravisFeature(c.device, label, feature, value);
    const guint payload = arv_camera_get_payload(c.camera, &error);
    if (error != nullptr || payload == 0)
      throw std::runtime_error("camera " + label + ": no payload size: " +
                               (error != nullptr ? takeMessage(error) : std::string("0 bytes")));
  }

  void close(Camera& c) {
    if (c.lost_handler != 0) g_signal_handler_disconnect(c.device, c.lost_handler);
    c.lost_handler = 0;
    if (c.camera != nullptr) g_object_unref(c.camera);
    c.camera = nullptr;
    if (c.device != nullptr) g_object_unref(c.device);
    c.device = nullptr;
  }

  // Creates the camera's stream and gives it its buffers; throws naming the camera.
  void openStream(Camera& cam) {
    if (cam.camera == nullptr)
      throw std::runtime_error("camera " + cam.name + ": not connected (reconnect() failed)");
    GError* error = nullptr;
    // Before the stream thread exists. A reopened camera counts its ids afresh: the jump to its
    // new first id is no gap.
    cam.gaps_before_reopen += cam.ids.gaps();
    cam.ids = gigeIdCounter();
    const guint payload = arv_camera_get_payload(cam.camera, &error);
    cam.payload = payload;
    ArvStream* stream =
        error == nullptr ? arv_camera_create_stream(cam.camera, onStream, &cam, &error) : nullptr;
    if (stream == nullptr)
      throw std::runtime_error("camera " + cam.name +
                               ": cannot open a stream: " + takeMessage(error));
    if (ARV_IS_GV_STREAM(stream)) {
      const AravisArrayOptions& o = options;
      g_object_set(
          stream, "packet-resend",
          o.packet_resend ? ARV_GV_STREAM_PACKET_RESEND_ALWAYS : ARV_GV_STREAM_PACKET_RESEND_NEVER,
          "packet-timeout", static_cast<guint>(o.packet_timeout_us), "frame-retention",
          static_cast<guint>(o.frame_retention_us), nullptr);
      if (o.socket_buffer_bytes > 0) {
        g_object_set(stream, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_FIXED,
                     "socket-buffer-size", static_cast<gint>(o.socket_buffer_bytes), nullptr);
      } else {
        g_object_set(stream, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_AUTO, nullptr);
      }
    }
    {
      std::lock_guard lock(stream_mutex);
      cam.stream.store(stream, std::memory_order_release);
    }
    for (int b = 0; b < options.buffers; ++b) {
      ArvBuffer* buffer = arv_buffer_new(payload, nullptr);
      cam.buffers_pushed.fetch_add(1, std::memory_order_release);
      arv_stream_push_buffer(stream, buffer);
    }
  }

  static void startAcquisition(Camera& cam) {
    GError* error = nullptr;
    cam.last_frame_host_ns.store(0, std::memory_order_relaxed);
    cam.streaming_since_ns.store(monotonicNs(), std::memory_order_relaxed);
    arv_camera_start_acquisition(cam.camera, &error);
    if (error != nullptr)
      throw std::runtime_error("camera " + cam.name +
                               ": cannot start acquisition: " + takeMessage(error));
  }

  static void stopAcquisition(Camera& cam) {
    cam.streaming_since_ns.store(0, std::memory_order_relaxed);
    if (cam.camera == nullptr) return;
    GError* error = nullptr;
    arv_camera_stop_acquisition(cam.camera, &error);
    if (error != nullptr) g_error_free(error);  // a lost camera: nothing left to stop
  }

  // Finalizing a stream joins its thread: no callback of this camera runs after this.
  void closeStream(Camera& cam) {
    std::lock_guard lock(stream_mutex);
    ArvStream* stream = cam.stream.load();
    if (stream != nullptr) g_object_unref(stream);
    cam.stream.store(nullptr);
  }

  void stopAll() {
    running.store(false, std::memory_order_release);
    if (!started) return;
    started = false;
    // The master first, so that the slaves see no trigger they cannot complete.
    const int master = options.master;
    stopAcquisition(*cameras[static_cast<size_t>(master)]);
    for (auto& cam : cameras)
      if (cam->index != master) stopAcquisition(*cam);
    for (auto& cam : cameras) closeStream(*cam);
  }

  // Executes each requested TriggerSoftware on the camera (its own thread).
  static void triggerLoop(Camera* cam) {
    std::unique_lock lock(cam->trigger_mutex);
    for (;;) {
      cam->trigger_changed.wait(lock, [&] { return cam->trigger_pending || cam->trigger_quit; });
      if (cam->trigger_quit) return;
      lock.unlock();
      std::string why;
      {
        std::lock_guard device_lock(cam->device_mutex);
        GError* e = nullptr;
        if (cam->device == nullptr) {
          why = "camera " + cam->name + ": not connected";
        } else {
          arv_device_execute_command(cam->device, "TriggerSoftware", &e);
          if (e != nullptr) why = "camera " + cam->name + ": TriggerSoftware: " + takeMessage(e);
        }
      }
      lock.lock();
      cam->trigger_error = why;
      cam->trigger_pending = false;
      cam->trigger_changed.notify_all();
    }
  }

  void stopTriggerThreads() {
    for (auto& cam : cameras) {
      if (!cam->trigger_thread.joinable()) continue;
      {
        std::lock_guard lock(cam->trigger_mutex);
        cam->trigger_quit = true;
        cam->trigger_changed.notify_all();
      }
      cam->trigger_thread.join();
    }
  }

  ~Impl() {
    stopAll();
    stopTriggerThreads();
    for (auto& cam : cameras) close(*cam);
  }
};

AravisCameraArray::AravisCameraArray(AravisArrayOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.options = std::move(options);
  const AravisArrayOptions& o = m.options;
  const int k = static_cast<int>(o.cameras.size());
  if (k == 0) throw std::invalid_argument("aravis: no cameras");
  if (o.master < 0 || o.master >= k)
    throw std::invalid_argument("aravis: master " + std::to_string(o.master) +
                                " is not a camera index (0.." + std::to_string(k - 1) + ")");
  if (o.buffers < 2) throw std::invalid_argument("aravis: buffers must be at least 2");
  const std::string& trig = o.master_trigger;
  const bool line = trig.size() > 4 && trig.rfind("Line", 0) == 0 &&
                    trig.find_first_not_of("0123456789", 4) == std::string::npos;
  if (!line && trig != "Software" && trig != "free_run")
    throw std::invalid_argument("aravis: master_trigger '" + trig +
                                "': must be LineN, Software or free_run");
  if (!(o.software_trigger_poll_hz > 0))
    throw std::invalid_argument("aravis: software_trigger_poll_hz must be positive");
  if (o.packet_timeout_us < 0 || o.frame_retention_us < 0 || o.socket_buffer_bytes < 0)
    throw std::invalid_argument(
        "aravis: packet_timeout_us, frame_retention_us and socket_buffer_bytes must be >= 0");
  if (o.binning < 1) throw std::invalid_argument("aravis: binning must be at least 1");
  if (o.offset_x < 0 || o.offset_y < 0)
    throw std::invalid_argument("aravis: offset_x and offset_y must be >= 0");
  if (!(o.exposure_sync_period_s > 0))
    throw std::invalid_argument("aravis: exposure_sync_period_s must be positive");
  for (int i = 0; i < k; ++i) {
    auto cam = std::make_unique<Impl::Camera>();
    cam->impl = &m;
    cam->index = i;
    cam->name = o.cameras[static_cast<size_t>(i)];
    // Registered before it can fail, so that the destructor closes what open() got to.
    m.cameras.push_back(std::move(cam));
    m.open(*m.cameras.back());
  }
  if (o.master_trigger == "Software") {
    const bool every = o.profile == AravisProfile::kAravisFake;
    for (auto& cam : m.cameras)
      if (every || cam->index == o.master)
        cam->trigger_thread = std::thread(&Impl::triggerLoop, cam.get());
  }
}

AravisCameraArray::~AravisCameraArray() = default;

int AravisCameraArray::size() const { return static_cast<int>(impl_->cameras.size()); }

void AravisCameraArray::start(FrameCallback on_frame) {
  Impl& m = *impl_;
  if (m.started) throw std::logic_error("aravis: start() while running");
  m.on_frame = std::move(on_frame);
  m.started = true;
  try {
    for (auto& cam : m.cameras) m.openStream(*cam);
    m.running.store(true, std::memory_order_release);
    // Slaves first, the master last: every slave is waiting when the first pulse goes out.
    for (auto& cam : m.cameras)
      if (cam->index != m.options.master) Impl::startAcquisition(*cam);
    Impl::startAcquisition(*m.cameras[static_cast<size_t>(m.options.master)]);
  } catch (...) {
    m.stopAll();
    throw;
  }
}

void AravisCameraArray::stop() { impl_->stopAll(); }

bool AravisCameraArray::reconnect(int camera, std::string* error) {
  Impl& m = *impl_;
  Impl::Camera& c = *m.cameras.at(static_cast<size_t>(camera));
  if (m.started) {
    Impl::stopAcquisition(c);
    m.closeStream(c);
  }
  std::unique_lock device_lock(c.device_mutex);
  m.close(c);
  try {
    m.open(c);
    if (m.started) {
      m.openStream(c);
      Impl::startAcquisition(c);
    }
  } catch (const std::exception& e) {
    if (m.started) m.closeStream(c);
    m.close(c);
    if (error != nullptr) *error = e.what();
    return false;
  }
  c.control_lost.store(false);
  c.reconnects.fetch_add(1, std::memory_order_relaxed);
  return true;
}

std::string AravisCameraArray::cameraName(int camera) const {
  return impl_->cameras.at(static_cast<size_t>(camera))->name;
}

bool AravisCameraArray::lost(int camera) const {
  const auto& cam = impl_->cameras.at(static_cast<size_t>(camera));
  return cam->control_lost.load() || device(camera) == nullptr;
}

std::vector<CameraStats> AravisCameraArray::stats() const {
  std::vector<CameraStats> out;
  std::lock_guard lock(impl_->stream_mutex);
  for (const auto& cam : impl_->cameras) {
    CameraStats s;
    s.frames = cam->frames.load(std::memory_order_relaxed);
    s.bad_frames = cam->bad_frames.load(std::memory_order_relaxed);
    s.id_gaps = cam->id_gaps.load(std::memory_order_relaxed);
    s.last_frame_id = cam->last_frame_id.load(std::memory_order_relaxed);
    s.incomplete_frames = cam->incomplete_frames.load(std::memory_order_relaxed);
    s.timeouts = cam->timeouts.load(std::memory_order_relaxed);
    s.control_lost = cam->control_lost.load();
    s.reconnects = cam->reconnects.load(std::memory_order_relaxed);
    s.streaming_since_ns = cam->streaming_since_ns.load(std::memory_order_relaxed);
    s.last_frame_host_ns = cam->last_frame_host_ns.load(std::memory_order_relaxed);
    if (ArvStream* stream = cam->stream.load(); stream != nullptr) {
      // Plain counter reads of the stream thread's statistics.
      guint64 completed = 0, failures = 0, underruns = 0;
      arv_stream_get_statistics(stream, &completed, &failures, &underruns);
      s.completed = completed;
      s.failures = failures;
      s.underruns = underruns;
      if (ARV_IS_GV_STREAM(stream)) {
        guint64 resent = 0, missing = 0;
        arv_gv_stream_get_statistics(ARV_GV_STREAM(stream), &resent, &missing);
        s.resent_packets = resent;
        s.missing_packets = missing;
      }
    }
    out.push_back(s);
  }
  return out;
}

bool AravisCameraArray::triggerSoftware(std::string* error) {
  Impl& m = *impl_;
  bool ok = true;
  auto fail = [&](const std::string& why) {
    if (ok && error != nullptr) *error = why;
    ok = false;
  };
  if (m.options.master_trigger != "Software") {
    fail("aravis: triggerSoftware() needs master_trigger Software, not '" +
         m.options.master_trigger + "'");
    return false;
  }
  // Requested from every trigger thread at once, then awaited (bounded: a dead camera's GVCP
  // retries take seconds, and its request is then still in flight at the next call).
  std::vector<Impl::Camera*> asked;
  for (auto& cam : m.cameras) {
    if (!cam->trigger_thread.joinable()) continue;
    if (cam->control_lost.load()) {
      fail("camera " + cam->name + ": control lost, not triggered");
      continue;
    }
    std::lock_guard lock(cam->trigger_mutex);
    if (cam->trigger_pending) {
      fail("camera " + cam->name + ": the previous TriggerSoftware is still in flight");
      continue;
    }
    cam->trigger_pending = true;
    cam->trigger_changed.notify_all();
    asked.push_back(cam.get());
  }
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(200);
  for (Impl::Camera* cam : asked) {
    std::unique_lock lock(cam->trigger_mutex);
    if (!cam->trigger_changed.wait_until(lock, until, [&] { return !cam->trigger_pending; })) {
      fail("camera " + cam->name + ": TriggerSoftware not acknowledged within 200 ms");
    } else if (!cam->trigger_error.empty()) {
      fail(cam->trigger_error);
    }
  }
  return ok;
}

bool AravisCameraArray::syncExposure(std::string* error) {
  Impl& m = *impl_;
  bool ok = true;
  auto fail = [&](const std::string& why) {
    if (ok && error != nullptr) *error = why;
    ok = false;
  };
  const bool fake = m.options.profile == AravisProfile::kAravisFake;
  const char* exposure = fake ? "ExposureTimeAbs" : "ExposureTime";
  const char* gain = fake ? "GainRaw" : "Gain";
  Impl::Camera& master = *m.cameras[static_cast<size_t>(m.options.master)];
  const std::string master_label = master.name + " (index " + std::to_string(master.index) + ")";
  std::string exposure_value, gain_value;
  {
    std::lock_guard device_lock(master.device_mutex);
    if (master.device == nullptr || master.control_lost.load()) {
      fail("camera " + master_label + ": master not connected, exposure not synchronized");
      return false;
    }
    try {
      exposure_value = getAravisFeature(master.device, master_label, exposure);
      gain_value = getAravisFeature(master.device, master_label, gain);
    } catch (const std::exception& e) {
      fail(e.what());
      return false;
    }
  }
  for (auto& cam : m.cameras) {
    if (cam->index == master.index) continue;
    const std::string label = cam->name + " (index " + std::to_string(cam->index) + ")";
    std::lock_guard device_lock(cam->device_mutex);
    if (cam->device == nullptr || cam->control_lost.load()) {
      fail("camera " + label + ": not connected, exposure not synchronized");
      continue;
    }
    try {
      setAravisFeature(cam->device, label, exposure, exposure_value);
      setAravisFeature(cam->device, label, gain, gain_value);
    } catch (const std::exception& e) {
      fail(e.what());
    }
  }
  return ok;
}

std::vector<std::string> AravisCameraArray::silenceReport(int64_t now_ns,
                                                          int64_t silence_ns) const {
  std::vector<std::string> lines;
  const std::vector<CameraStats> all = stats();
  for (size_t i = 0; i < all.size(); ++i) {
    const int64_t silent = all[i].silentNs(now_ns);
    if (silent <= 0 || silent < silence_ns) continue;
    lines.push_back("camera " + impl_->cameras[i]->name + " (index " + std::to_string(i) +
                    "): no frame for " + std::to_string(silent / 1000000) + " ms");
  }
  return lines;
}

ArvDevice* AravisCameraArray::device(int camera) const {
  return impl_->cameras.at(static_cast<size_t>(camera))->device;
}

}  // namespace lfslam
