// SPDX-License-Identifier: GPL-3.0-or-later
// Each random draw is a hash of (seed, camera, trigger seq, what): the faults of a trigger do not
// depend on how many triggers were seen before, so a test can reason about them one by one.
#include "drivers/fake/simulated_array.h"

#include <algorithm>
#include <cstring>
#include <functional>
#include <mutex>
#include <stdexcept>
#include <utility>

#include "drivers/sim/simulator.h"

namespace lfslam {
namespace {

uint64_t splitmix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// What a draw is for: keeps the draws of one camera and trigger independent.
enum class Draw : uint64_t { kClockOffset, kClockDrift, kDrop, kLate, kBadStatus, kSkew };

// Uniform in [0, 1).
double uniform(uint64_t seed, int camera, uint64_t seq, Draw what) {
  uint64_t h = splitmix64(seed);
  h = splitmix64(h ^ static_cast<uint64_t>(camera));
  h = splitmix64(h ^ seq);
  h = splitmix64(h ^ static_cast<uint64_t>(what));
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}

constexpr int64_t kMaxClockOffsetNs = 1000000000000;  // camera clocks start up to 1000 s apart
constexpr size_t kTagBytes = sizeof(uint64_t);

}  // namespace

struct SimulatedArray::Impl {
  struct CameraState {
    int64_t clock_offset_ns = 0;  // camera clock - host clock at the first trigger
    double drift = 0;             // relative rate error (ppm * 1e-6)
    uint32_t next_id = 0;
  };

  // A frame in flight to the host.
  struct InFlight {
    RawFrame frame;
    uint64_t seq = 0;
    bool operator>(const InFlight& o) const {
      if (frame.host_time_ns != o.frame.host_time_ns)
        return frame.host_time_ns > o.frame.host_time_ns;
      if (seq != o.seq) return seq > o.seq;
      return frame.camera > o.frame.camera;
    }
  };

  Impl(const sim::Simulator* sim, SimulatedArrayOptions opts)
      : simulator(sim), options(std::move(opts)) {
    if (options.cameras < 1) throw std::invalid_argument("SimulatedArray: cameras must be >= 1");
    if (options.id_modulus != 0 && options.id_modulus < 3)
      throw std::invalid_argument("SimulatedArray: id_modulus must be >= 3");
    if (options.render) {
      if (!simulator) throw std::invalid_argument("SimulatedArray: render needs a simulator");
      if (simulator->options().array.cameras != options.cameras)
        throw std::invalid_argument("SimulatedArray: cameras differs from the simulator's array");
      if (simulator->snapshotCount() <= 0)
        throw std::invalid_argument("SimulatedArray: the simulator has no snapshots");
    }
    cameras.resize(static_cast<size_t>(options.cameras));
    for (int k = 0; k < options.cameras; ++k) {
      CameraState& cam = cameras[static_cast<size_t>(k)];
      cam.clock_offset_ns = static_cast<int64_t>(uniform(options.seed, k, 0, Draw::kClockOffset) *
                                                 static_cast<double>(kMaxClockOffsetNs));
      cam.drift =
          (2 * uniform(options.seed, k, 0, Draw::kClockDrift) - 1) * options.clock_drift_ppm * 1e-6;
      cam.next_id = wrapId(options.first_frame_id);
    }
  }

  uint64_t modulus() const {
    return options.id_modulus == 0 ? (uint64_t{1} << 32) : options.id_modulus;
  }

  uint32_t wrapId(uint64_t id) const {
    const uint64_t m = modulus();
    if (id < m) return static_cast<uint32_t>(id);
    return static_cast<uint32_t>(options.id_skips_zero ? (id - 1) % (m - 1) + 1 : id % m);
  }

  // The id `steps` after `id`, wrapping like the camera does.
  uint32_t advanceId(uint32_t id, uint64_t steps) const {
    if (steps == 0) return id;
    const uint64_t m = modulus();
    if (!options.id_skips_zero) return static_cast<uint32_t>((id + steps) % m);
    uint64_t from = id;
    if (from == 0) {  // a camera that started at 0 goes on to 1
      from = 1;
      --steps;
    }
    return static_cast<uint32_t>((from - 1 + steps) % (m - 1) + 1);
  }

  int64_t cameraTime(const CameraState& cam, int64_t host_ns) const {
    const int64_t since_origin = host_ns - clock_origin_ns;
    return host_ns + cam.clock_offset_ns +
           static_cast<int64_t>(static_cast<double>(since_origin) * cam.drift);
  }

  void record(uint64_t seq, int camera, InjectedFault::Kind kind) {
    injected.push_back(InjectedFault{seq, camera, kind});
  }

  static cv::Mat tagImage(uint64_t seq) {
    cv::Mat tag(1, static_cast<int>(kTagBytes), CV_8UC1);
    std::memcpy(tag.data, &seq, kTagBytes);
    return tag;
  }

  // Exposes every camera for one pulse; frames go in flight. Caller holds state_mutex.
  void expose(const TriggerEvent& event) {
    if (!have_origin) {
      clock_origin_ns = event.time_ns;
      have_origin = true;
    }
    static const CameraFaults kNoFaults;
    std::vector<cv::Mat> images, masks;
    for (int k = 0; k < options.cameras; ++k) {
      const auto K = static_cast<size_t>(k);
      const CameraFaults& faults = K < options.faults.size() ? options.faults[K] : kNoFaults;
      CameraState& cam = cameras[K];
      const auto seq = event.seq;
      if (faults.die_at_seq >= 0 && seq >= static_cast<uint64_t>(faults.die_at_seq)) {
        record(seq, k, InjectedFault::Kind::kDead);
        continue;
      }
      if (faults.restart_at_seq >= 0 && seq == static_cast<uint64_t>(faults.restart_at_seq)) {
        // Rebooting: no exposure (no id used), and the counter comes back elsewhere.
        cam.next_id = advanceId(cam.next_id, faults.restart_id_offset);
        record(seq, k, InjectedFault::Kind::kRestart);
        continue;
      }
      const uint32_t id = cam.next_id;
      cam.next_id = advanceId(id, 1);
      if (uniform(options.seed, k, seq, Draw::kDrop) < faults.drop) {
        record(seq, k, InjectedFault::Kind::kDrop);
        continue;
      }
      InFlight f;
      f.seq = seq;
      f.frame.camera = k;
      f.frame.frame_id = id;
      f.frame.camera_time_ns = cameraTime(cam, event.time_ns);
      f.frame.host_time_ns = event.time_ns + options.latency_ns + options.camera_stagger_ns * k;
      if (uniform(options.seed, k, seq, Draw::kLate) < faults.late) {
        f.frame.host_time_ns += faults.late_ns;
        record(seq, k, InjectedFault::Kind::kLate);
      }
      if (uniform(options.seed, k, seq, Draw::kBadStatus) < faults.bad_status) {
        f.frame.status = BufferStatus::kMissingPackets;
        record(seq, k, InjectedFault::Kind::kBadStatus);
      }
      if (uniform(options.seed, k, seq, Draw::kSkew) < faults.skew) {
        f.frame.camera_time_ns += faults.skew_ns;
        record(seq, k, InjectedFault::Kind::kSkew);
      }
      if (options.render) {
        if (images.empty()) {
          if (ahead && ahead->seq == seq) {
            images = std::move(ahead->images);
            masks = std::move(ahead->masks);
          } else {
            renderImages(seq, images, masks);
          }
          ahead.reset();
        }
        f.frame.image = images[K];
        f.frame.truth_mask = masks[K];
      } else if (options.tag_frames) {
        f.frame.image = tagImage(seq);
      }
      in_flight.push_back(std::move(f));
      std::push_heap(in_flight.begin(), in_flight.end(), std::greater<>());
    }
  }

  // The simulator's snapshot for trigger `seq` (the sequence loops).
  void renderImages(uint64_t seq, std::vector<cv::Mat>& images, std::vector<cv::Mat>& masks) const {
    const int index = static_cast<int>(seq % static_cast<uint64_t>(simulator->snapshotCount()));
    GroundTruthSnapshot truth = simulator->render(index);
    images.clear();
    for (Frame& rendered : truth.snapshot.frames) images.push_back(std::move(rendered.image));
    masks = std::move(truth.masks);
  }

  // Removes the frames that have arrived by `now_ns`, in arrival order. Caller holds state_mutex.
  std::vector<RawFrame> arrived(int64_t now_ns) {
    std::vector<RawFrame> frames;
    while (!in_flight.empty() && in_flight.front().frame.host_time_ns <= now_ns) {
      std::pop_heap(in_flight.begin(), in_flight.end(), std::greater<>());
      frames.push_back(std::move(in_flight.back().frame));
      in_flight.pop_back();
    }
    return frames;
  }

  const sim::Simulator* simulator;
  const SimulatedArrayOptions options;
  // Lock order: delivery_mutex, then state_mutex. delivery_mutex is held while the callback runs
  // (so that stop() can wait for it and deliveries stay in arrival order); state_mutex is not.
  std::mutex delivery_mutex;
  mutable std::mutex state_mutex;
  FrameCallback callback;
  bool running = false;
  bool have_origin = false;
  int64_t clock_origin_ns = 0;
  std::vector<CameraState> cameras;
  std::vector<InFlight> in_flight;  // min-heap on arrival time
  struct Rendered {
    uint64_t seq = 0;
    std::vector<cv::Mat> images, masks;
  };
  std::optional<Rendered> ahead;  // renderAhead()'s, until its trigger comes
  std::vector<InjectedFault> injected;
};

SimulatedArray::SimulatedArray(const sim::Simulator* simulator, SimulatedArrayOptions options)
    : impl_(std::make_unique<Impl>(simulator, std::move(options))) {}

SimulatedArray::~SimulatedArray() { stop(); }

int SimulatedArray::size() const { return impl_->options.cameras; }

void SimulatedArray::start(FrameCallback on_frame) {
  std::lock_guard delivery(impl_->delivery_mutex);
  std::lock_guard state(impl_->state_mutex);
  impl_->callback = std::move(on_frame);
  impl_->running = true;
}

void SimulatedArray::stop() {
  std::lock_guard delivery(impl_->delivery_mutex);
  std::lock_guard state(impl_->state_mutex);
  impl_->running = false;
  impl_->callback = nullptr;
  impl_->in_flight.clear();  // acquisition aborted: frames in flight are lost
}

std::string SimulatedArray::cameraName(int camera) const { return nameOf(camera); }

std::string SimulatedArray::nameOf(int camera) { return "sim-cam" + std::to_string(camera); }

void SimulatedArray::onTrigger(const TriggerEvent& event) {
  std::lock_guard delivery(impl_->delivery_mutex);
  std::vector<RawFrame> frames;
  {
    std::lock_guard state(impl_->state_mutex);
    if (!impl_->running) return;
    impl_->expose(event);
    frames = impl_->arrived(event.time_ns);
  }
  for (RawFrame& f : frames) impl_->callback(std::move(f));
}

void SimulatedArray::drain(int64_t now_ns) {
  std::lock_guard delivery(impl_->delivery_mutex);
  std::vector<RawFrame> frames;
  {
    std::lock_guard state(impl_->state_mutex);
    if (!impl_->running) return;
    frames = impl_->arrived(now_ns);
  }
  for (RawFrame& f : frames) impl_->callback(std::move(f));
}

size_t SimulatedArray::framesInFlight() const {
  std::lock_guard state(impl_->state_mutex);
  return impl_->in_flight.size();
}

void SimulatedArray::renderAhead(uint64_t seq) {
  if (!impl_->options.render) return;
  {
    std::lock_guard state(impl_->state_mutex);
    if (impl_->ahead && impl_->ahead->seq == seq) return;
  }
  Impl::Rendered r;  // outside the lock: a delivery must not wait for the rendering
  r.seq = seq;
  impl_->renderImages(seq, r.images, r.masks);
  std::lock_guard state(impl_->state_mutex);
  impl_->ahead = std::move(r);
}

std::vector<InjectedFault> SimulatedArray::injectedFaults() const {
  std::lock_guard state(impl_->state_mutex);
  return impl_->injected;
}

std::optional<uint64_t> SimulatedArray::frameTag(const cv::Mat& image) {
  if (image.type() != CV_8UC1 || image.rows != 1 || image.cols != static_cast<int>(kTagBytes) ||
      !image.isContinuous())
    return std::nullopt;
  uint64_t seq = 0;
  std::memcpy(&seq, image.data, kTagBytes);
  return seq;
}

}  // namespace lfslam
