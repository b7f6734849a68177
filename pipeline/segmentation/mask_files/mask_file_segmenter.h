// SPDX-License-Identifier: GPL-3.0-or-later
// The person masks a dataset folder carries (segmasks/camN/<sec>.<nsec>.bmp, 255 = dynamic; see
// docs/dataset.md), served as a Segmenter: the light-field authors' masks, or the simulator's
// when a simulated dataset is replayed.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/segmentation/segmenter.h"

namespace lfslam {

/// Serves segmasks/ of a dataset folder by time stamp. The folder is indexed once at
/// construction; mask files are read when a snapshot asks for them. Thread-safe (no state
/// changes after construction).
class MaskFileSegmenter : public Segmenter {
 public:
  /// Indexes `dataset_dir`/segmasks/cam0 .. camN-1. Throws DatasetError (a std::runtime_error)
  /// naming the folder or file and the reason when segmasks/ is missing or unreadable, a camera
  /// folder is missing (they must be cam0, cam1, ... without gaps), a .bmp name is not a time,
  /// two names give the same time, or the cameras do not all have masks for the same times.
  explicit MaskFileSegmenter(std::filesystem::path dataset_dir);

  /// Per frame: the mask of the frame's camera at snapshot.trigger_time_ns (exactly: the replay
  /// sets it from the dataset's time stamps), CV_8UC1 as stored (255 = dynamic), which
  /// staticMask takes as a probability scaled to 0..255; empty for a frame without an image.
  /// Throws SegmentationError naming the folder, time and camera when there is no mask for that
  /// time or camera, and naming the file when it cannot be decoded or its size differs from
  /// the frame's image (both sizes). Never answers "all static" for a mask it lacks.
  std::vector<cv::Mat> dynamicProbability(const Snapshot& snapshot) override;
  std::string name() const override { return "mask_files"; }

  /// Cameras found (segmasks/cam0 .. cam<cameras()-1>).
  int cameras() const { return static_cast<int>(files_.size()); }
  /// The indexed mask times, ns, ascending.
  const std::vector<int64_t>& timestampsNs() const { return times_; }

 private:
  std::filesystem::path masks_dir_;
  std::vector<int64_t> times_;                             // Ascending.
  std::vector<std::vector<std::filesystem::path>> files_;  // [camera][index in times_].
};

}  // namespace lfslam
