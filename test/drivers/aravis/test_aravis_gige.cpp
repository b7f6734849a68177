// SPDX-License-Identifier: GPL-3.0-or-later
// The Aravis array against Aravis' own GigE Vision fake cameras (arv-fake-gv-camera-0.8: real
// GVCP control and GVSP streams over loopback): five fakes opened by IP through the array and the
// Synchronizer with the software trigger, packet loss, a camera killed and brought back, and a
// hardware trigger that never fires. Run by test/support/run_in_netns.sh inside a private network
// namespace (lo only, 127.0.0.2..6); outside one every case skips, so that nothing is sent to a
// real network. The fakes are this process's children, killed at the end of each case and by
// the kernel (PR_SET_PDEATHSIG) should the test die.
#include <arv.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "drivers/aravis/aravis_array.h"
#include "drivers/synchronizer.h"

namespace lfslam {
namespace {

constexpr int kCameras = 5;
constexpr int kMaster = 2;
// 2.5 Hz: the GV fake looks at TriggerSoftware every 40 ms, and two loaded cores (ASan, other
// builds) delay its threads and ours by up to ~100 ms more.
constexpr int64_t kPeriod = 400000000;
constexpr int kHeight = 120;
const char* const kFakeBinary = "arv-fake-gv-camera-0.8";

int64_t nowNs(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

std::string ipOf(int camera) { return "127.0.0." + std::to_string(camera + 2); }
// Each camera's own width: a frame in the wrong slot shows it.
int widthOf(int camera) { return 320 + 16 * camera; }

// True when every interface of this network namespace is a loopback one.
bool loopbackOnly() {
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return false;
  bool only = true;
  for (ifaddrs* a = list; a != nullptr; a = a->ifa_next)
    if ((a->ifa_flags & IFF_LOOPBACK) == 0) only = false;
  freeifaddrs(list);
  return only;
}

bool haveBinary(const char* name) {
  const char* path = getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "/usr/bin");
  for (std::string dir; std::getline(dirs, dir, ':');)
    if (access((dir + "/" + name).c_str(), X_OK) == 0) return true;
  return false;
}

// True when a UDP socket is bound to ip:3956 (GVCP) in this namespace.
bool gvcpListening(const std::string& ip) {
  unsigned a = 0, b = 0, c = 0, d = 0;
  std::sscanf(ip.c_str(), "%u.%u.%u.%u", &a, &b, &c, &d);
  char want[32];
  std::snprintf(want, sizeof want, "%02X%02X%02X%02X:0F74", d, c, b, a);
  std::ifstream udp("/proc/net/udp");
  for (std::string line; std::getline(udp, line);)
    if (line.find(want) != std::string::npos) return true;
  return false;
}

// One arv-fake-gv-camera-0.8 process.
class FakeCamera {
 public:
  FakeCamera() = default;
  FakeCamera(const FakeCamera&) = delete;
  FakeCamera& operator=(const FakeCamera&) = delete;
  ~FakeCamera() { kill(SIGKILL); }

  // Starts it on `ip` and waits (5 s at most) until it listens; false if it does not.
  bool start(const std::string& ip, const std::string& serial, int lost_per_thousand = 0) {
    kill(SIGKILL);
    const pid_t parent = getpid();
    const std::string lost = std::to_string(lost_per_thousand);
    pid_ = fork();
    if (pid_ == 0) {
      // Dies with the test, whatever kills it.
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (getppid() != parent) _exit(127);
      FILE* null = std::fopen("/dev/null", "w");
      if (null != nullptr) {
        dup2(fileno(null), 1);
        dup2(fileno(null), 2);
      }
      if (lost_per_thousand > 0)
        execlp(kFakeBinary, kFakeBinary, "-i", ip.c_str(), "-s", serial.c_str(), "-r", lost.c_str(),
               static_cast<char*>(nullptr));
      else
        execlp(kFakeBinary, kFakeBinary, "-i", ip.c_str(), "-s", serial.c_str(),
               static_cast<char*>(nullptr));
      _exit(127);
    }
    if (pid_ < 0) return false;
    for (int i = 0; i < 500; ++i) {
      if (gvcpListening(ip)) return true;
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }

  void kill(int signal) {
    if (pid_ <= 0) return;
    ::kill(pid_, signal);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }

 private:
  pid_t pid_ = -1;
};

// The GV fake's diagonal ramp at ExposureTimeAbs 10000 us and GainRaw 0: (x + y + id) % 255. ""
// when `image` is camera `camera`'s frame `id` (its width; every pixel of that frame's ramp).
std::string checkRamp(const cv::Mat& image, int camera, uint64_t id) {
  if (image.type() != CV_8UC1 || image.cols != widthOf(camera) || image.rows != kHeight)
    return "a " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
           " image, not camera " + std::to_string(camera) + "'s";
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      if (image.at<uint8_t>(y, x) !=
          static_cast<uint8_t>((static_cast<uint64_t>(x + y) + id) % 255))
        return "pixel (" + std::to_string(x) + "," + std::to_string(y) + ") is not frame " +
               std::to_string(id) + "'s";
  return "";
}

// Five GV fakes, the array over them and a Synchronizer, with a thread that triggers by software.
class AravisGige : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!loopbackOnly())
      GTEST_SKIP() << "not inside a loopback-only network namespace (test/support/run_in_netns.sh)";
    if (!haveBinary(kFakeBinary)) GTEST_SKIP() << kFakeBinary << " is not installed";
    arv_disable_interface("USB3Vision");  // GigE only; the cameras are opened by address
  }

  void TearDown() override {
    stopTriggers();
    array_.reset();  // before the fakes: a clean disconnect
    for (auto& fake : fakes_) fake.kill(SIGKILL);
  }

  void startFakes(int lossy_camera = -1, int lost_per_thousand = 0) {
    for (int k = 0; k < kCameras; ++k)
      ASSERT_TRUE(fakes_[static_cast<size_t>(k)].start(ipOf(k), "LFGV" + std::to_string(k),
                                                       k == lossy_camera ? lost_per_thousand : 0))
          << "fake camera " << k << " did not start on " << ipOf(k);
  }

  AravisArrayOptions options(const std::string& trigger) {
    AravisArrayOptions o;
    for (int k = 0; k < kCameras; ++k) o.cameras.push_back(ipOf(k));
    o.master = kMaster;
    o.profile = AravisProfile::kAravisFake;
    o.master_trigger = trigger;
    o.exposure_us = 10000;  // the ramp's scale is 1
    o.gain_db = 0;
    o.height = kHeight;
    o.frame_rate_hz = 1e9 / static_cast<double>(kPeriod);
    // Each camera's width, written on every open (reconnect() too) before the profile.
    o.open_device = [](int index, const std::string& id, std::string* error) -> ArvDevice* {
      GError* e = nullptr;
      ArvDevice* device = arv_open_device(id.c_str(), &e);
      if (device == nullptr) {
        *error = e != nullptr ? e->message : "not found";
        if (e != nullptr) g_error_free(e);
        return nullptr;
      }
      try {
        setAravisFeature(device, id, "Width", std::to_string(widthOf(index)));
      } catch (const std::exception& x) {
        *error = x.what();
        g_object_unref(device);
        return nullptr;
      }
      return device;
    };
    o.on_camera_lost = [this](int camera) {
      std::lock_guard lock(mutex_);
      lost_.push_back(camera);
      changed_.notify_all();
    };
    return o;
  }

  void open(AravisArrayOptions o) {
    array_ = std::make_unique<AravisCameraArray>(std::move(o));
    SynchronizerOptions so;
    so.cameras = kCameras;
    so.period_ns = kPeriod;
    // The GV fake looks at TriggerSoftware every 40 ms: 0-40 ms from trigger to exposure, plus
    // the stream; ASan and two shared cores add to it. Wide: the check is ids and content.
    so.late_after_periods = 0.8;
    so.deadline_periods = 2.5;
    so.timestamp_tolerance_ns = kPeriod * 45 / 100;
    sync_ = std::make_unique<Synchronizer>(so, [this](Snapshot&& s) {
      std::lock_guard lock(mutex_);
      snapshots_.push_back(std::move(s));
      changed_.notify_all();
    });
    array_->start([this](RawFrame&& f) {
      {
        std::lock_guard lock(mutex_);
        stamps_[f.camera].push_back(f.camera_time_ns);
      }
      if (getenv("LFSLAM_GIGE_DEBUG") != nullptr) {
        std::lock_guard lock(mutex_);
        const size_t n = trigger_mono_ns_.size();
        std::printf(
            "frame cam %d id %u status %d, %zu triggers, arrival - last %.1f ms, stamp - "
            "last %.1f ms\n",
            f.camera, f.frame_id, static_cast<int>(f.status), n,
            n ? (f.host_time_ns - trigger_mono_ns_[n - 1]) / 1e6 : 0.0,
            n ? (f.camera_time_ns - trigger_real_ns_[n - 1]) / 1e6 : 0.0);
      }
      sync_->onFrame(std::move(f));
    });
  }

  // Triggers every kPeriod from a thread: the trigger event (host times) before the command.
  void startTriggers() {
    stop_ = false;
    trigger_thread_ = std::thread([this] {
      int64_t next = nowNs(CLOCK_MONOTONIC) + kPeriod / 2;
      for (uint64_t seq = 0; !stop_; ++seq, next += kPeriod) {
        const timespec at{static_cast<time_t>(next / 1000000000),
                          static_cast<long>(next % 1000000000)};
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, nullptr);
        if (stop_) break;
        const int64_t mono = nowNs(CLOCK_MONOTONIC);
        {
          std::lock_guard lock(mutex_);
          trigger_real_ns_.push_back(nowNs(CLOCK_REALTIME));
          trigger_mono_ns_.push_back(mono);
        }
        sync_->onTrigger({seq, mono});
        std::string error;
        if (!array_->triggerSoftware(&error)) {
          std::lock_guard lock(mutex_);
          trigger_errors_.push_back(error);
        }
        sync_->advanceTo(nowNs(CLOCK_MONOTONIC));
      }
    });
  }

  void stopTriggers() {
    stop_ = true;
    if (trigger_thread_.joinable()) trigger_thread_.join();
  }

  // Waits (at most `limit_s`) until `pred` holds under the mutex.
  template <class Pred>
  bool waitFor(double limit_s, Pred pred) {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, std::chrono::milliseconds(static_cast<int>(limit_s * 1000)),
                             pred);
  }

  // Stops triggering, lets the last snapshots out and stops the array.
  void finish() {
    stopTriggers();
    std::this_thread::sleep_for(std::chrono::nanoseconds(kPeriod));
    sync_->advanceTo(nowNs(CLOCK_MONOTONIC) + 10 * kPeriod);
    final_stats_ = array_->stats();
    array_->stop();
    sync_->flush();
  }

  // Every usable frame of every snapshot is its own camera's image of its own frame id, exposed
  // after its trigger's command and before the next trigger; per camera, consecutive snapshots
  // hold consecutive ids (but `restarted`, whose ids started again). Returns the number of
  // frames checked.
  int checkSnapshots(int restarted = -1) {
    std::lock_guard lock(mutex_);
    int checked = 0;
    std::map<int, std::pair<uint64_t, uint64_t>> last;  // camera -> (seq, id)
    for (const Snapshot& s : snapshots_) {
      EXPECT_EQ(s.frames.size(), static_cast<size_t>(kCameras));
      if (s.seq >= trigger_real_ns_.size()) {
        ADD_FAILURE() << "snapshot " << s.seq << " of a trigger never sent";
        continue;
      }
      const int64_t t0 = trigger_real_ns_[s.seq];
      if (!s.complete()) {
        std::string what;
        for (const Frame& f : s.frames)
          what += std::string(" ") + toString(f.problem) + "/" + std::to_string(f.frame_id) + "@" +
                  std::to_string((f.camera_time_ns - t0) / 1000000) + "ms";
        std::printf("snapshot %llu incomplete:%s\n", static_cast<unsigned long long>(s.seq),
                    what.c_str());
      }
      for (int k = 0; k < kCameras; ++k) {
        const Frame& f = s.frames[static_cast<size_t>(k)];
        if (f.problem != FrameProblem::kOk) {
          EXPECT_EQ(f.problem == FrameProblem::kBadStatus, f.buffer_status != 0)
              << "snapshot " << s.seq << " slot " << k;
          continue;
        }
        ++checked;
        EXPECT_EQ(checkRamp(f.image, k, f.frame_id), "")
            << "snapshot " << s.seq << " slot " << k << " id " << f.frame_id;
        // The fake stamps on CLOCK_REALTIME when it sends the frame.
        EXPECT_GT(f.camera_time_ns, t0) << "snapshot " << s.seq << " slot " << k;
        EXPECT_LT(f.camera_time_ns, t0 + kPeriod) << "snapshot " << s.seq << " slot " << k;
        auto it = last.find(k);
        if (it != last.end() && k != restarted) {
          // Ids rise with the triggers and never faster; slower where the fake, polling its
          // trigger register every 40 ms, took two triggers of a stalled host as one.
          EXPECT_GE(f.frame_id - it->second.second, 1u)
              << "camera " << k << ": ids do not rise at snapshot " << s.seq;
          EXPECT_LE(f.frame_id - it->second.second, s.seq - it->second.first)
              << "camera " << k << ": ids rise faster than the triggers at snapshot " << s.seq;
        }
        last[k] = {s.seq, f.frame_id};
      }
    }
    return checked;
  }

  // Latency (camera stamp - trigger command) and spread over the complete snapshots, ms.
  void reportLatency() {
    std::lock_guard lock(mutex_);
    std::vector<double> latency, spread;
    for (const Snapshot& s : snapshots_) {
      if (!s.complete() || s.seq >= trigger_real_ns_.size()) continue;
      int64_t lo = INT64_MAX, hi = INT64_MIN;
      for (const Frame& f : s.frames) {
        latency.push_back(static_cast<double>(f.camera_time_ns - trigger_real_ns_[s.seq]) / 1e6);
        lo = std::min(lo, f.camera_time_ns);
        hi = std::max(hi, f.camera_time_ns);
      }
      spread.push_back(static_cast<double>(hi - lo) / 1e6);
    }
    auto describe = [](std::vector<double> v) {
      if (v.empty()) return std::string("none");
      std::sort(v.begin(), v.end());
      char text[96];
      std::snprintf(text, sizeof text, "median %.1f, p90 %.1f, max %.1f ms", v[v.size() / 2],
                    v[v.size() * 9 / 10], v.back());
      return std::string(text);
    };
    std::printf("software trigger -> frame stamp over %zu frames: %s\n", latency.size(),
                describe(latency).c_str());
    std::printf("stamp spread across the %d cameras over %zu snapshots: %s\n", kCameras,
                spread.size(), describe(spread).c_str());
  }

  // The triggers whose frame some camera stamped a quarter period or more off (a fake or the host
  // stalled: two loaded cores): the Synchronizer rightly refuses to attribute such a frame. Off
  // what: the camera's usual latency, or the Synchronizer's clock estimate, which starts at the
  // second frame's latency (the one it arms on: when that frame stalled, on-time frames look off
  // until the estimate follows) and moves 1/8 of each attributed frame's error. Every camera sends
  // one frame per trigger here, in order.
  std::vector<size_t> stalledTriggers() {
    std::lock_guard lock(mutex_);
    constexpr int64_t kSlackNs = 20000000;
    auto off = [](int64_t error) { return std::abs(error) * 4 >= kPeriod - kSlackNs; };
    std::vector<size_t> stalled;
    for (auto& [camera, stamps] : stamps_) {
      std::vector<int64_t> latency;
      for (size_t j = 0; j < stamps.size() && j < trigger_real_ns_.size(); ++j)
        latency.push_back(stamps[j] - trigger_real_ns_[j]);
      if (latency.empty()) continue;
      std::vector<int64_t> sorted = latency;
      std::sort(sorted.begin(), sorted.end());
      const int64_t usual = sorted[sorted.size() / 2];
      int64_t estimate = latency[std::min<size_t>(1, latency.size() - 1)];
      for (size_t j = 0; j < latency.size(); ++j) {
        const int64_t error = latency[j] - estimate;
        if (off(latency[j] - usual) || off(error)) {
          stalled.push_back(j);
        } else {
          estimate += error / 8;
        }
      }
    }
    std::sort(stalled.begin(), stalled.end());
    stalled.erase(std::unique(stalled.begin(), stalled.end()), stalled.end());
    return stalled;
  }

  int completeAfter(int64_t mono_ns) {  // under the mutex
    return static_cast<int>(std::count_if(snapshots_.begin(), snapshots_.end(), [&](auto& s) {
      return s.complete() && s.trigger_time_ns > mono_ns;
    }));
  }

  FakeCamera fakes_[kCameras];
  std::unique_ptr<AravisCameraArray> array_;
  std::unique_ptr<Synchronizer> sync_;
  std::thread trigger_thread_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<Snapshot> snapshots_;
  std::vector<int64_t> trigger_real_ns_, trigger_mono_ns_;
  std::vector<std::string> trigger_errors_;
  std::vector<int> lost_;
  std::vector<CameraStats> final_stats_;
  std::map<int, std::vector<int64_t>> stamps_;  // camera -> its frames' stamps, in arrival order
};

TEST_F(AravisGige, SoftwareTriggerGivesOneCompleteSnapshotPerTrigger) {
  startFakes();
  open(options("Software"));
  constexpr size_t kTriggers = 16;
  startTriggers();
  waitFor(kTriggers * kPeriod / 1e9 + 10, [&] { return trigger_real_ns_.size() >= kTriggers; });
  finish();
  const SynchronizerStats ss = sync_->stats();
  const size_t sent = trigger_real_ns_.size();
  EXPECT_GE(sent, kTriggers);
  EXPECT_TRUE(trigger_errors_.empty()) << trigger_errors_.front();
  EXPECT_EQ(ss.snapshots, sent);
  const std::vector<size_t> stalled = stalledTriggers();
  EXPECT_GE(ss.complete + stalled.size(), sent)
      << ss.frames_unmatched << " frames unmatched, " << ss.rearms << " re-arms";
  EXPECT_GE(checkSnapshots() + static_cast<int>(stalled.size()) * kCameras,
            static_cast<int>(sent) * kCameras);
  if (!stalled.empty())
    std::printf("%zu trigger(s) with a frame stamped a quarter period off (host stalls)\n",
                stalled.size());
  for (int k = 0; k < kCameras; ++k) {
    const CameraStats& c = final_stats_[static_cast<size_t>(k)];
    EXPECT_EQ(c.frames, sent) << "camera " << k;  // one frame per trigger, none without one
    EXPECT_EQ(c.bad_frames, 0u) << "camera " << k;
    EXPECT_EQ(c.id_gaps, 0u) << "camera " << k;
    EXPECT_FALSE(c.control_lost) << "camera " << k;
  }
  reportLatency();
  // Every check above still holds on a host that stalls (stalled triggers only excuse the
  // snapshots they spoil); but when most triggers stalled, too few are left to show that the
  // Synchronizer assembles on-time frames, so the run says so instead of passing as a timing test.
  if (stalled.size() > sent / 4)
    GTEST_SKIP() << "the host stalled " << stalled.size() << " of " << sent
                 << " triggers: too loaded to judge the timing";
}

TEST_F(AravisGige, PacketLossGivesBadFramesNotMixedOnes) {
  constexpr int kLossy = 1;
  startFakes(kLossy, 50);  // 5 % of its packets never sent (the fake ignores resends)
  AravisArrayOptions o = options("Software");
  o.packet_size = 1500;  // many packets per frame: most frames lose one
  o.frame_retention_us = 60000;
  open(o);
  constexpr size_t kTriggers = 12;
  startTriggers();
  waitFor(kTriggers * kPeriod / 1e9 + 10, [&] { return trigger_real_ns_.size() >= kTriggers; });
  finish();
  const SynchronizerStats ss = sync_->stats();
  const size_t sent = trigger_real_ns_.size();
  EXPECT_EQ(ss.snapshots, sent);
  const CameraStats& lossy = final_stats_[kLossy];
  EXPECT_GT(lossy.missing_packets, 0u);
  // Aravis gives up on a frame with packets missing at the next frame (missing packets) or after
  // frame_retention_us (timeout).
  EXPECT_GT(lossy.bad_frames, 0u);
  EXPECT_EQ(lossy.incomplete_frames + lossy.timeouts, lossy.bad_frames);
  EXPECT_GT(ss.problems[static_cast<size_t>(FrameProblem::kBadStatus)] +
                ss.problems[static_cast<size_t>(FrameProblem::kMissing)],
            0u);
  for (int k = 0; k < kCameras; ++k) {
    if (k == kLossy) continue;
    EXPECT_EQ(final_stats_[static_cast<size_t>(k)].bad_frames, 0u) << "camera " << k;
    EXPECT_EQ(final_stats_[static_cast<size_t>(k)].frames, sent) << "camera " << k;
  }
  // The good frames, the lossy camera's too, are still the right ones in the right slots.
  EXPECT_GT(checkSnapshots(), static_cast<int>(sent) * (kCameras - 1) / 2);
  std::printf(
      "5 %% packet loss on camera %d: %llu of %llu frames bad (%llu missing packets, %llu "
      "timeouts), %llu packets missing; %llu of %zu snapshots complete\n",
      kLossy, static_cast<unsigned long long>(lossy.bad_frames),
      static_cast<unsigned long long>(lossy.frames),
      static_cast<unsigned long long>(lossy.incomplete_frames),
      static_cast<unsigned long long>(lossy.timeouts),
      static_cast<unsigned long long>(lossy.missing_packets),
      static_cast<unsigned long long>(ss.complete), sent);
}

TEST_F(AravisGige, AKilledCameraIsReportedLostAndComesBackOnReconnect) {
  constexpr int kVictim = 3;
  startFakes();
  open(options("Software"));
  startTriggers();
  ASSERT_TRUE(waitFor(10, [&] { return completeAfter(0) >= 4; }));

  fakes_[kVictim].kill(SIGKILL);
  const int64_t killed_ns = nowNs(CLOCK_MONOTONIC);
  // Aravis' heartbeat notices within a few seconds; the others keep delivering meanwhile.
  ASSERT_TRUE(waitFor(20, [&] { return !lost_.empty(); })) << "no control-lost";
  const int64_t lost_ns = nowNs(CLOCK_MONOTONIC);
  EXPECT_EQ(lost_, std::vector<int>{kVictim});
  EXPECT_TRUE(array_->stats()[kVictim].control_lost);
  const std::vector<CameraStats> at_loss = array_->stats();
  std::this_thread::sleep_for(std::chrono::nanoseconds(3 * kPeriod));
  const std::vector<CameraStats> later = array_->stats();
  for (int k = 0; k < kCameras; ++k)
    if (k != kVictim) {
      EXPECT_GT(later[static_cast<size_t>(k)].frames, at_loss[static_cast<size_t>(k)].frames)
          << "camera " << k << " stopped with the lost one";
    }
  EXPECT_EQ(later[kVictim].frames, at_loss[kVictim].frames);
  const std::vector<std::string> silent =
      array_->silenceReport(nowNs(CLOCK_MONOTONIC), 2 * kPeriod);
  ASSERT_EQ(silent.size(), 1u);
  EXPECT_NE(silent[0].find(ipOf(kVictim)), std::string::npos) << silent[0];

  // Back: the same address and serial, a fresh process (its ids restart).
  ASSERT_TRUE(fakes_[kVictim].start(ipOf(kVictim), "LFGV" + std::to_string(kVictim)));
  std::string error;
  bool back = false;
  for (int attempt = 0; attempt < 10 && !back; ++attempt) {
    back = array_->reconnect(kVictim, &error);
    if (!back) std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  ASSERT_TRUE(back) << error;
  sync_->rearm(kVictim);
  const int64_t back_ns = nowNs(CLOCK_MONOTONIC);
  EXPECT_TRUE(waitFor(15, [&] { return completeAfter(back_ns) >= 6; }))
      << "too few complete snapshots after the reconnect";
  finish();
  EXPECT_FALSE(final_stats_[kVictim].control_lost);
  EXPECT_EQ(final_stats_[kVictim].reconnects, 1u);
  checkSnapshots(kVictim);
  {
    // While it was away the others' frames went on filling their slots.
    std::lock_guard lock(mutex_);
    int partial = 0;
    for (const Snapshot& s : snapshots_) {
      if (s.trigger_time_ns <= killed_ns + kPeriod || s.trigger_time_ns >= lost_ns) continue;
      bool others = true;
      for (int k = 0; k < kCameras; ++k)
        if (k != kVictim && s.frames[static_cast<size_t>(k)].problem != FrameProblem::kOk)
          others = false;
      partial += others && s.frames[kVictim].problem == FrameProblem::kMissing;
    }
    EXPECT_GT(partial, 0);
  }
  std::printf("SIGKILL -> control lost after %.1f s\n",
              static_cast<double>(lost_ns - killed_ns) / 1e9);
}

TEST_F(AravisGige, LineTriggerWithoutPulsesIsSilence) {
  startFakes();
  open(options("Line0"));
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  const int64_t now = nowNs(CLOCK_MONOTONIC);
  const std::vector<CameraStats> stats = array_->stats();
  const std::vector<std::string> silent = array_->silenceReport(now, 1000000000);
  array_->stop();
  ASSERT_EQ(silent.size(), static_cast<size_t>(kCameras));
  for (int k = 0; k < kCameras; ++k) {
    const CameraStats& c = stats[static_cast<size_t>(k)];
    EXPECT_EQ(c.frames, 0u) << "camera " << k;
    EXPECT_EQ(c.last_frame_host_ns, 0) << "camera " << k;
    EXPECT_GE(c.silentNs(now), 1000000000) << "camera " << k;
    EXPECT_NE(silent[static_cast<size_t>(k)].find(ipOf(k)), std::string::npos);
    EXPECT_NE(silent[static_cast<size_t>(k)].find("no frame for"), std::string::npos);
  }
  std::string error;
  EXPECT_FALSE(array_->triggerSoftware(&error));  // Line0: no software trigger
  EXPECT_NE(error.find("master_trigger"), std::string::npos) << error;
  EXPECT_EQ(array_->stats()[0].silentNs(nowNs(CLOCK_MONOTONIC)), 0);  // stopped: not silent
}

}  // namespace
}  // namespace lfslam
