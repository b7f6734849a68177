// SPDX-License-Identifier: GPL-3.0-or-later
// The pipeline worker: snapshots through SnapshotPipeline, then published; poses and TUM files.
#include "daemon/daemon.h"

#include <systemd/sd-daemon.h>

#include <cerrno>
#include <cstring>
#include <iomanip>
#include <thread>

#include "pipeline/core/clock.h"

namespace lfslam {
void Daemon::process() {
  while (true) {
    std::optional<Snapshot> s = ring_->pop(std::chrono::milliseconds(100));
    if (!s) {
      if (acquisition_done_ && ring_->stats().depth == 0) break;
      continue;
    }
    // After SIGTERM, queued snapshots (with overflow latest: the newest) are still processed
    // while that fits the stop budget (lfslamd promises to exit within 2 s); later ones are
    // dropped and counted as drops.
    const int64_t stop_ns = stop_ns_.load();
    if (stop_ns > 0 && monotonicNs() - stop_ns > kStopBudgetNs) {
      ++counters_.dropped_at_stop;
      continue;
    }
    if (options_.pipeline.stall_after >= 0 &&
        counters_.processed >= static_cast<uint64_t>(options_.pipeline.stall_after)) {
      // Fault injection: hang like a wedged stage would, until asked to stop.
      while (!stalled_release_) std::this_thread::sleep_for(std::chrono::milliseconds(20));
      break;
    }
    try {
      processOne(*s);
    } catch (const std::exception& e) {
      counters_.error(std::string("pipeline: ") + e.what());
      logLine(SD_WARNING, "snapshot " + std::to_string(s->seq) + ": " + e.what());
    }
    ++counters_.processed;
  }
  ring_->close();  // a stalled worker left early: a waiting replay must not wait for it
  worker_done_ = true;
}

void Daemon::processOne(const Snapshot& s) {
  const int64_t popped_ns = monotonicNs();
  const auto t0 = Clock::now();
  const SnapshotResult result = pipeline_->process(s);
  if (result.backend_chosen)
    logLine(SD_INFO, "pipeline.backend auto: " + pipeline_->backendChoice());
  const FrontEndOutput& out = result.frontend;
  const auto t3 = Clock::now();
  for (int i = 0; i < kFrontEndConditionCount; ++i)
    if (out.conditions & (1u << i)) ++counters_.conditions[static_cast<size_t>(i)];
  countMaskAgreement(s, result.dynamic_probability);
  if (out.conditions & kReferenceMissing) {
    // Nothing to show for this snapshot; counted above and in the health message.
  } else {
    if (options_.lcm.publish_reference) publisher_->publishImage("REFERENCE", out.reference, s);
    publisher_->publishImage("REFOCUSED", out.refocused, s);
    if (options_.lcm.publish_depth) publisher_->publishDepth("DEPTH", seenDepth(out), s);
  }
  const auto t4 = Clock::now();
  if (result.tracked) track(result.tracking, s);
  auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  const FrontEndTimings& ft = out.timings;
  const SnapshotTimings& pt = result.timings;
  const double total = ms(t0, t4);  // the pipeline (tracking included) and publishing
  const double latency_ms = (monotonicNs() - s.trigger_time_ns) / 1e6;
  publisher_->publishTimings(s,
                             {{"gather", pt.gather},
                              {"segmentation", pt.segmentation},
                              {"memory", pt.memory},
                              {"undistort", ft.undistort},
                              {"masks", ft.masks},
                              {"descriptors", ft.descriptors},
                              {"support", ft.support},
                              {"prior", ft.prior},
                              {"dense", ft.dense},
                              {"postprocess", ft.postprocess},
                              {"refocus", ft.refocus},
                              {"publish", ms(t3, t4)},
                              {"tracking", pt.tracking}},
                             total, latency_ms);
  // The skeleton's own cost per snapshot, stages excluded: waiting in the ring buffer,
  // gathering, publishing (encode + send), and the synchronizer (timed in acquire()).
  const double stages_ms = pt.segmentation + pt.memory + ft.total() + pt.tracking;
  latency_.add(latency_ms);
  stages_.add(stages_ms);
  overhead_.queue_ns += s.assembled_ns > 0 ? popped_ns - s.assembled_ns : 0;
  overhead_.gather_publish_ns += static_cast<int64_t>((pt.gather + ms(t3, t4)) * 1e6);
  overhead_.stage_ns += static_cast<int64_t>(stages_ms * 1e6);
  const std::array<double, 8> stage = {
      pt.segmentation, ft.undistort + ft.masks, ft.descriptors, ft.support + ft.prior,
      ft.dense,        ft.postprocess,          ft.refocus,     pt.tracking};
  for (size_t i = 0; i < stage_ms_.size(); ++i) stage_ms_[i] += stage[i];
}

void Daemon::countMaskAgreement(const Snapshot& s, const std::vector<cv::Mat>& probability) {
  for (size_t k = 0; k < s.frames.size() && k < probability.size(); ++k) {
    const Frame& f = s.frames[k];
    if (f.truth_mask.empty() || f.image.empty()) continue;
    const cv::Mat truth = f.truth_mask > 0;
    const cv::Mat& p = probability[k];
    const cv::Mat found = !p.empty() && p.size() == truth.size()
                              ? dynamicMask(p, options_.segmentation.threshold)
                              : cv::Mat::zeros(truth.size(), CV_8UC1);
    counters_.mask_intersection += static_cast<uint64_t>(cv::countNonZero(truth & found));
    counters_.mask_union += static_cast<uint64_t>(cv::countNonZero(truth | found));
  }
}

int64_t Daemon::maskIouPermille() const {
  if (counters_.mask_union == 0) return -1;
  return static_cast<int64_t>(1000.0 * counters_.mask_intersection / counters_.mask_union);
}

void Daemon::openTum(const std::string& path, const std::string& key, std::ofstream& file) {
  if (path.empty()) return;
  file.open(path);
  if (!file) throw ConfigError(key + ": " + path + ": cannot write the file");
  file << "# lfslamd: reference camera to world, t tx ty tz qx qy qz qw\n"
       << std::fixed << std::setprecision(9);
}

void Daemon::writeTum(std::ofstream& file, const std::string& key, const std::string& path,
                      int64_t time_ns, const Eigen::Isometry3d& T) {
  if (!file.is_open()) return;
  const Eigen::Vector3d p = T.translation();
  const Eigen::Quaterniond q(T.rotation());
  errno = 0;
  file << time_ns * 1e-9 << ' ' << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << q.x() << ' '
       << q.y() << ' ' << q.z() << ' ' << q.w() << '\n'
       << std::flush;
  if (file) {
    if (tum_failing_) logLine(SD_NOTICE, key + ": " + path + ": writing again");
    tum_failing_ = false;
    return;
  }
  file.clear();
  ++counters_.tum_lines_lost;
  if (!tum_failing_) {
    const std::string text = key + ": " + path + ": write failed (" +
                             (errno ? std::strerror(errno) : "I/O error") +
                             "); lines are lost until it works again, poses still published";
    counters_.error(text);
    logLine(SD_ERR, text);
  }
  tum_failing_ = true;
}

void Daemon::track(const TrackingResult& t, const Snapshot& s) {
  ++counters_.tracking[static_cast<size_t>(t.state)];
  if (t.loop_detected) ++counters_.loops_detected;
  // From the result, not stats(): that would wait for the new keyframe's mapping, which runs
  // beside the next snapshot's front-end.
  counters_.keyframes_culled = static_cast<uint64_t>(t.keyframes_culled);
  counters_.map_keyframes = t.keyframes;
  counters_.map_points = t.map_points;
  if (t.loop_closed) {
    ++counters_.loops_closed;
    logLine(SD_INFO,
            "tracking: loop closed (in effect from snapshot " + std::to_string(s.seq) + ")");
  }
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  if (last_pose_ns_ > 0 && s.trigger_time_ns > last_pose_ns_)
    velocity = (t.T_world_camera.translation() - last_pose_.translation()) /
               ((s.trigger_time_ns - last_pose_ns_) * 1e-9);
  last_pose_ = t.T_world_camera;
  last_pose_ns_ = s.trigger_time_ns;
  publisher_->publishPose("POSE", t.T_world_camera, velocity, s);
  if (t.state == TrackingState::kLost) return;  // the file holds found poses only
  writeTum(trajectory_, "tracking.trajectory", options_.tracking.trajectory, s.trigger_time_ns,
           t.T_world_camera);
  if (groundtruth_.is_open() && simulator_) {
    const int index = static_cast<int>(s.seq % static_cast<uint64_t>(simulator_->snapshotCount()));
    writeTum(groundtruth_, "tracking.groundtruth", options_.tracking.groundtruth, s.trigger_time_ns,
             simulator_->cameraPose(index, reference_));
  }
}
}  // namespace lfslam
