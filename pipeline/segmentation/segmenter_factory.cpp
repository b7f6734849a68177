// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/segmentation/segmenter_factory.h"

#include <stdexcept>

#include "pipeline/segmentation/dnn/dnn_segmenter.h"
#include "pipeline/segmentation/fused/fused_segmenter.h"
#include "pipeline/segmentation/mask_files/mask_file_segmenter.h"

namespace lfslam {
namespace {

// The simulator's exact person masks, carried by each frame (Frame::truth_mask).
class GroundTruthSegmenter : public Segmenter {
 public:
  std::vector<cv::Mat> dynamicProbability(const Snapshot& snapshot) override {
    std::vector<cv::Mat> out;
    for (const Frame& f : snapshot.frames) {
      if (f.image.empty()) {
        out.emplace_back();
        continue;
      }
      if (f.truth_mask.empty())
        throw std::runtime_error("segmentation ground_truth: camera " + std::to_string(f.camera) +
                                 " delivered no ground-truth mask (only the simulated array has "
                                 "them; use segmentation.kind: none or a real segmenter)");
      out.push_back(f.truth_mask);
    }
    return out;
  }
  std::string name() const override { return "ground_truth"; }
};

// Nothing is dynamic: the see-through stages degrade to multi-view stereo and plain images.
class NoSegmenter : public Segmenter {
 public:
  std::vector<cv::Mat> dynamicProbability(const Snapshot& snapshot) override {
    return std::vector<cv::Mat>(snapshot.frames.size());
  }
  std::string name() const override { return "none"; }
};

}  // namespace

std::unique_ptr<Segmenter> makeSegmenter(const SegmentationOptions& options,
                                         const ArrayGeometry* geometry) {
  if (options.kind == "fused") {
    if (geometry == nullptr)
      throw std::invalid_argument(
          "segmentation kind fused needs the array and the pipeline's history (lfslamd, "
          "lfslam-track, bench_frontend); a single snapshot uses dnn");
    return std::make_unique<FusedSegmenter>(*geometry, options.fused, options.threshold,
                                            std::make_unique<DnnSegmenter>(options.dnn));
  }
  if (options.kind == "ground_truth") return std::make_unique<GroundTruthSegmenter>();
  if (options.kind == "none") return std::make_unique<NoSegmenter>();
  if (options.kind == "dnn") return std::make_unique<DnnSegmenter>(options.dnn);
  if (options.kind == "mask_files") {
    if (options.mask_folder.empty())
      throw std::invalid_argument("segmentation kind mask_files needs segmentation.mask_folder");
    return std::make_unique<MaskFileSegmenter>(options.mask_folder);
  }
  throw std::invalid_argument("unknown segmentation kind \"" + options.kind +
                              "\" (ground_truth, dnn, fused, mask_files, none)");
}

void checkSegmenter(const SegmentationOptions& options) {
  // fused needs the array only for its geometry; what can be wrong in a config is its network.
  if (options.kind == "fused")
    DnnSegmenter{options.dnn};
  else
    makeSegmenter(options);
}

}  // namespace lfslam
