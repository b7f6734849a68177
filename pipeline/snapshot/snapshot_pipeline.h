// SPDX-License-Identifier: GPL-3.0-or-later
// One snapshot's way through the pipeline, in one place: segmentation (with what the static
// depth memory and the tracker know), the light-field front-end, the tracker, and the memory's
// update. lfslamd, bench_frontend and lfslam-track --segmentation fused hold one each, so a
// stage added here runs in all of them the same way (lfslam-track's other modes and
// bench_tracker still have loops of their own: issue 20).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "pipeline/core/calibration.h"
#include "pipeline/core/snapshot.h"
#include "pipeline/frontend/light_field_frontend.h"
#include "pipeline/frontend/static_depth_memory.h"
#include "pipeline/segmentation/segmenter.h"
#include "pipeline/tracking/rgbd_tracker.h"

namespace lfslam {

struct SnapshotPipelineOptions {
  FrontEndOptions frontend;  ///< Depth, masks and refocus (its mask_threshold and
                             ///< mask_dilation_px come from `segmentation`).
  /// Choose frontend.backend by measurement: the first snapshots alternate between OpenCL and
  /// the CPU (the same results: every kernel has a bit-exact CPU twin), then the faster one is
  /// kept. Without an OpenCL device the CPU is chosen at once.
  bool auto_backend = false;
  int auto_backend_trials = 3;       ///< Snapshots timed on each backend before choosing.
  SegmentationOptions segmentation;  ///< The segmenter (makeSegmenter) and its masks.
  bool tracking = true;              ///< Track the refocused image and its depth.
  TrackerOptions tracker;            ///< The tracker's options.
  bool memory = true;  ///< see_through: remember the static depth at the tracked (or given)
                       ///< poses (static_depth_memory.h).
  StaticDepthMemoryOptions memory_options;
};

/// Wall time of the pipeline's own stages, ms (the front-end's are in FrontEndOutput::timings).
struct SnapshotTimings {
  double gather = 0;        ///< Frames with a problem left out.
  double segmentation = 0;  ///< The segmenter, all views.
  double memory = 0;        ///< The memory's prediction.
  double tracking = 0;      ///< The tracker and the memory's update.
};

struct SnapshotResult {
  FrontEndOutput frontend;                   ///< Its conditions include kSegmentationNetworkOnly.
  std::vector<cv::Mat> dynamic_probability;  ///< What the segmenter gave, per view (raw).
  bool tracked = false;         ///< The tracker ran (tracking on, the reference present).
  bool backend_chosen = false;  ///< auto_backend decided with this snapshot (backendChoice()).
  TrackingResult tracking;      ///< When tracked.
  SnapshotTimings timings;
};

class SnapshotPipeline {
 public:
  /// `segmenter`: null makes options.segmentation's. Throws what the stages throw for bad
  /// options (ConfigError, std::invalid_argument, ComputeError, SegmentationError).
  SnapshotPipeline(const Calibration& calibration, int reference_camera,
                   SnapshotPipelineOptions options, std::unique_ptr<Segmenter> segmenter = nullptr);
  ~SnapshotPipeline();

  /// One snapshot, at its trigger time. A frame whose problem is not kOk is a missing view.
  /// `known_pose` (benchmarks with the simulator's poses): the memory takes it instead of the
  /// tracker's. Throws std::invalid_argument when the frames do not fit the calibration.
  SnapshotResult process(const Snapshot& snapshot, const Eigen::Isometry3d* known_pose = nullptr);

  /// The front-end in use (with auto_backend: the one being timed until the choice is made).
  const LightFieldFrontEnd& frontend() const { return *active_; }
  /// auto_backend: what was measured and chosen ("" until then, and without auto_backend).
  const std::string& backendChoice() const { return backend_choice_; }
  const Segmenter& segmenter() const { return *segmenter_; }
  /// Null without tracking / without the memory.
  RgbdTracker* tracker() { return tracker_.get(); }
  const StaticDepthMemory* memory() const { return memory_.get(); }
  const SnapshotPipelineOptions& options() const { return options_; }

 private:
  // auto_backend, still timing both (an OpenCL rival and no choice yet).
  bool choosingBackend() const { return opencl_ && backend_choice_.empty(); }
  LightFieldFrontEnd& nextFrontEnd();
  bool timeBackend(const LightFieldFrontEnd& used, double ms);

  SnapshotPipelineOptions options_;
  // frontend_ owns the geometry the segmenter and the memory read; with auto_backend it is the
  // CPU one and opencl_ its rival until the choice (then kept or dropped).
  std::unique_ptr<LightFieldFrontEnd> frontend_, opencl_;
  LightFieldFrontEnd* active_ = nullptr;
  std::vector<double> trial_ms_[2];  // auto_backend: per snapshot, [0] OpenCL, [1] CPU
  std::string backend_choice_;
  std::unique_ptr<Segmenter> segmenter_;
  std::unique_ptr<RgbdTracker> tracker_;
  std::unique_ptr<StaticDepthMemory> memory_;
};

/// The front-end's options as the segmentation's give them: threshold, dilation and the
/// cross-view completion.
void applySegmentationOptions(const SegmentationOptions& segmentation, FrontEndOptions& frontend);

}  // namespace lfslam
