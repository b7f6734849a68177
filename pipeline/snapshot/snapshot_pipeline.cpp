// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/snapshot/snapshot_pipeline.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <stdexcept>

#include "pipeline/compute/compute_context.h"
#include "pipeline/segmentation/segmenter_factory.h"

namespace lfslam {
namespace {

using Clock = std::chrono::steady_clock;

double ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace

void applySegmentationOptions(const SegmentationOptions& segmentation, FrontEndOptions& frontend) {
  frontend.mask_threshold = segmentation.threshold;
  frontend.mask_dilation_px = segmentation.dilation_px;
  frontend.completion.enabled = crossViewCompletion(segmentation);
}

SnapshotPipeline::SnapshotPipeline(const Calibration& calibration, int reference_camera,
                                   SnapshotPipelineOptions options,
                                   std::unique_ptr<Segmenter> segmenter)
    : options_(std::move(options)) {
  applySegmentationOptions(options_.segmentation, options_.frontend);
  const ArrayGeometry geometry(calibration, reference_camera);
  if (options_.auto_backend) {
    if (options_.auto_backend_trials < 1)
      throw std::invalid_argument("auto_backend_trials must be >= 1");
    FrontEndOptions cpu = options_.frontend, opencl = options_.frontend;
    cpu.backend = ComputeBackend::kCpu;
    opencl.backend = ComputeBackend::kOpenCl;
    frontend_ = std::make_unique<LightFieldFrontEnd>(geometry, cpu);
    try {
      opencl_ = std::make_unique<LightFieldFrontEnd>(geometry, opencl);
    } catch (const ComputeError& e) {
      backend_choice_ = std::string("cpu: no OpenCL device to measure (") + e.what() + ")";
    }
  } else {
    frontend_ = std::make_unique<LightFieldFrontEnd>(geometry, options_.frontend);
  }
  active_ = opencl_ ? opencl_.get() : frontend_.get();
  segmenter_ = segmenter ? std::move(segmenter)
                         : makeSegmenter(options_.segmentation, &frontend_->geometry());
  if (options_.tracking)
    // The front-end's images are pinhole with the reference camera's own matrix.
    tracker_ = std::make_unique<RgbdTracker>(calibration.camera(reference_camera).cameraMatrix(),
                                             options_.tracker);
  // Only the see-through pipeline fills from the memory, and it needs poses.
  if (options_.memory && options_.frontend.refocus == RefocusMode::kSeeThrough)
    memory_ = std::make_unique<StaticDepthMemory>(frontend_->geometry(), options_.memory_options);
}

SnapshotPipeline::~SnapshotPipeline() = default;

LightFieldFrontEnd& SnapshotPipeline::nextFrontEnd() {
  if (!choosingBackend()) return *active_;
  // Alternate, OpenCL first: both see the same minutes of a machine whose speed drifts.
  active_ = trial_ms_[0].size() <= trial_ms_[1].size() ? opencl_.get() : frontend_.get();
  return *active_;
}

bool SnapshotPipeline::timeBackend(const LightFieldFrontEnd& used, double ms) {
  if (!choosingBackend()) return false;
  const size_t n = static_cast<size_t>(options_.auto_backend_trials);
  trial_ms_[&used == opencl_.get() ? 0 : 1].push_back(ms);
  if (trial_ms_[0].size() < n || trial_ms_[1].size() < n) return false;
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  const double opencl_ms = median(trial_ms_[0]), cpu_ms = median(trial_ms_[1]);
  const bool keep_opencl = opencl_ms < cpu_ms;
  char text[256];
  std::snprintf(
      text, sizeof text, "%s: %s %.0f ms, cpu %.0f ms (front-end, median of %zu snapshots)",
      keep_opencl ? "opencl" : "cpu", opencl_->backendName().c_str(), opencl_ms, cpu_ms, n);
  backend_choice_ = text;
  if (keep_opencl) {
    active_ = opencl_.get();  // frontend_ stays: the segmenter and the memory use its geometry
  } else {
    active_ = frontend_.get();
    opencl_.reset();
  }
  return true;
}

SnapshotResult SnapshotPipeline::process(const Snapshot& snapshot,
                                         const Eigen::Isometry3d* known_pose) {
  SnapshotResult result;
  const double time_s = snapshot.trigger_time_ns * 1e-9;
  const auto t0 = Clock::now();
  // A frame with a problem is left out (empty): the stages count it as a missing view.
  Snapshot usable = snapshot;
  FrontEndInput input;
  for (Frame& f : usable.frames) {
    if (f.problem != FrameProblem::kOk) f.image = cv::Mat();
    input.images.push_back(f.image);
  }
  const auto t1 = Clock::now();
  // What the memory and the tracker know: the background at the predicted pose, and the
  // camera's rotation since the last snapshot.
  SegmentationContext context;
  Eigen::Isometry3d T_world_last, T_world_now;
  if (memory_ && memory_->predictedMotion(time_s, &T_world_last, &T_world_now)) {
    cv::Mat grey;
    memory_->predictInput(T_world_now, input, &grey);
    if (segmenter_->usesBackgroundGrey()) context.background_grey = grey;
    context.background_disparity = input.remembered_disparity;
    const Eigen::Matrix3d R = (T_world_now.inverse() * T_world_last).rotation();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) context.R_now_last(i, j) = R(i, j);
    context.continuous = true;
  }
  const auto t2 = Clock::now();
  input.dynamic_probability = segmenter_->segment(usable, context);
  result.dynamic_probability = input.dynamic_probability;
  const bool network_only = segmenter_->networkOnly();
  const auto t3 = Clock::now();
  LightFieldFrontEnd& frontend = nextFrontEnd();
  result.frontend = frontend.process(input);
  result.backend_chosen = timeBackend(frontend, result.frontend.timings.total());
  if (network_only) result.frontend.conditions |= kSegmentationNetworkOnly;
  const auto t4 = Clock::now();
  const FrontEndOutput& out = result.frontend;
  if (!(out.conditions & kReferenceMissing)) {
    // What the segmenter learns from the measured depth (something in front of the remembered
    // background) is not remembered as background. The tracker still gets those pixels: left out
    // of it they cost more trajectory error than they saved (docs/segmentation.md, 30 s runs).
    const cv::Mat in_front = segmenter_->observeStaticDepth(
        out.disparity,
        out.static_masks.at(static_cast<size_t>(frontend_->geometry().referenceView())));
    if (tracker_) {
      cv::Mat seen;
      if (!out.unseen.empty()) cv::bitwise_not(out.unseen, seen);
      result.tracking = tracker_->track(out.refocused, out.depth, seen, time_s);
      result.tracked = true;
    }
    if (memory_ && known_pose)
      memory_->update(out, *known_pose, time_s, false, in_front);
    else if (memory_ && result.tracked)
      memory_->update(out, result.tracking.T_world_camera, time_s,
                      result.tracking.state == TrackingState::kLost, in_front);
  }
  const auto t5 = Clock::now();
  result.timings = {ms(t0, t1), ms(t2, t3), ms(t1, t2), ms(t4, t5)};
  return result;
}

}  // namespace lfslam
