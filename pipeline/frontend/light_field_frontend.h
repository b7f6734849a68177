// SPDX-License-Identifier: GPL-3.0-or-later
// The light-field front-end: from the K raw views of a snapshot and their dynamic probabilities to
// the static background's disparity and depth in the reference view and its see-through
// refocused image (the paper's section III). Stages: undistort, static masks, descriptors,
// support points, prior, dense MAP, post-processing, refocus; each on OpenCL or the CPU.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/compute/compute_context.h"
#include "pipeline/depth/array_geometry.h"
#include "pipeline/depth/depth_options.h"
#include "pipeline/depth/disparity_prior.h"
#include "pipeline/depth/support_points.h"
#include "pipeline/frontend/mask_completion.h"
#include "pipeline/refocus/focal_plane_refocus.h"
#include "pipeline/refocus/hole_fill.h"
#include "pipeline/segmentation/segmenter.h"

namespace lfslam {

/// Where the hot stages (descriptors, dense matching, refocus) run.
enum class ComputeBackend {
  kOpenCl,  ///< OpenCL kernels (PoCL on the CPU, or a GPU).
  kCpu,     ///< The CPU reference implementations.
};

/// How the output image is made.
enum class RefocusMode {
  kSeeThrough,  ///< Static rays at the estimated background depth (the paper's equation 2).
  kFocalPlane,  ///< Equal-weight average of all views at a fixed plane (the baseline).
};

struct FrontEndOptions {
  DepthOptions depth;           ///< Depth stage parameters.
  double mask_threshold = 0.7;  ///< Probability >= this is dynamic.
  int mask_dilation_px = 3;     ///< Dynamic regions grown by this radius, px (measured: the
                                ///< people's blended edge pixels otherwise leak into the refocus).
  bool photometric_compensation = true;  ///< Match each view's gain to the reference's from
                                         ///< static pixels before refocusing.
  bool visibility_test = true;     ///< Refocus without the rays that a static object nearer than
                                   ///< the background hides (a forward z-buffer per view).
  float visibility_margin = 1.0f;  ///< Disparity margin of that test, px.
  ComputeBackend backend = ComputeBackend::kOpenCl;  ///< Hot stages on OpenCL or the CPU.
  ComputeOptions compute;                            ///< OpenCL device choice.
  RefocusMode refocus = RefocusMode::kSeeThrough;    ///< Output image mode.
  double focal_depth_m = 3.0;                        ///< Focal plane of kFocalPlane, m.
  MaskCompletionOptions completion;  ///< Every view's people carried into the other views.
};

/// Conditions of one snapshot, as bits: none stops the pipeline, all are reported.
enum FrontEndCondition : uint32_t {
  kConditionNone = 0,
  kReferenceMissing = 1u << 0,     ///< The reference view is missing: no output.
  kTooFewViews = 1u << 1,          ///< Fewer than 2 usable views: no depth, the reference as is.
  kViewsMissing = 1u << 2,         ///< Some (not all) views missing: fewer rays.
  kFewSupportPoints = 1u << 3,     ///< Fewer than min_support_points: plane-sweep prior.
  kReferenceAllDynamic = 1u << 4,  ///< No static pixel in the reference view.
  kUnseenBackground = 1u << 5,     ///< Some dynamic pixels whose background no view sees.
  kNoValidDepth = 1u << 6,         ///< The dense stage found no valid disparity at all.
  /// Set by SnapshotPipeline: a segmenter with history (fused) had no remembered background
  /// yet (the first snapshots, after a tracking loss) and gave the network's masks alone.
  kSegmentationNetworkOnly = 1u << 7,
};
inline constexpr int kFrontEndConditionCount = 8;
/// Names of the set bits ("reference_missing", "too_few_views", ...), comma-separated.
std::string conditionNames(uint32_t conditions);
/// The name of bit `index` (0..kFrontEndConditionCount-1).
const char* conditionName(int index);

/// The per-view input of one snapshot.
struct FrontEndInput {
  std::vector<cv::Mat> images;  ///< Raw images per view (geometry order); empty = missing.
  std::vector<cv::Mat> dynamic_probability;  ///< CV_32FC1 per view in [0,1] or CV_8UC1 masks
                                             ///< (255 = dynamic); empty = nothing dynamic.
  /// Optional: StaticDepthMemory::predict() at this snapshot's (predicted) reference pose.
  /// The dynamic reference pixels that exactly one other view sees take it where it is finite,
  /// instead of the prior's plane; empty: none.
  cv::Mat remembered_disparity;
  /// Optional, with remembered_known: StaticDepthMemory::predict()'s image at the same pose (the
  /// views' pixel type), where remembered_known (CV_8UC1) is non-zero. The see-through fills the
  /// pixels no view sees with it first (fillUnseen()).
  cv::Mat remembered_image, remembered_known;
};

/// Milliseconds per stage.
struct FrontEndTimings {
  double undistort = 0, masks = 0, descriptors = 0, support = 0, prior = 0, dense = 0,
         postprocess = 0, refocus = 0;
  double total() const {
    return undistort + masks + descriptors + support + prior + dense + postprocess + refocus;
  }
};

struct FrontEndOutput {
  cv::Mat reference;  ///< Reference view, pinhole (undistorted).
  cv::Mat disparity;  ///< CV_32FC1 static-background disparity, px; < 0 invalid.
  cv::Mat depth;      ///< CV_32FC1 z-depth, m; 0 where invalid.
  cv::Mat refocused;  ///< Refocused image of the static background (type of the inputs).
  cv::Mat unseen;     ///< CV_8UC1 255: dynamic and no view sees the background; `refocused`
                      ///< has them filled (remembered or painted: fillUnseen()), never black.
  cv::Mat rays;       ///< CV_8UC1: static rays averaged per pixel (SeeThroughImage::rays).
  cv::Mat measured;   ///< CV_8UC1 255: the dense matcher's disparity, static in the reference or
                      ///< seen by >= 2 views (not filled, not remembered); see_through only.
  std::vector<cv::Mat> static_masks;     ///< Per view, pinhole geometry, 255 = static.
  SupportPointSet support;               ///< The support points (reference pixel coordinates).
  DisparityPrior prior;                  ///< The prior used.
  uint32_t conditions = kConditionNone;  ///< FrontEndCondition bits.
  int remembered = 0;                    ///< Pixels that took FrontEndInput::remembered_disparity.
  HoleFillStats filled;                  ///< How the unseen pixels were filled.
  MaskCompletionStats completion;        ///< What the cross-view mask completion added.
  FrontEndTimings timings;               ///< Per stage, ms.
};

/// `out.depth` with 0 (unknown) where no view sees the background (`out.unseen`): what lfslamd
/// publishes. The see-through image fills those pixels with a guess; the depth there is the
/// prior's or a neighbour's, and a consumer must not take it as measured (the tracker leaves
/// them out too).
cv::Mat seenDepth(const FrontEndOutput& out);

class LightFieldFrontEnd {
 public:
  /// Validates the options and, for kOpenCl, creates the device context and builds the kernels
  /// (ComputeError when there is no OpenCL device; std::invalid_argument for bad options).
  LightFieldFrontEnd(ArrayGeometry geometry, FrontEndOptions options);
  ~LightFieldFrontEnd();

  /// One snapshot. Not thread-safe (one instance per thread). Never throws for content (missing
  /// views, no texture, everything dynamic): those are conditions; throws std::invalid_argument
  /// when the input does not fit the geometry (count, size, type).
  FrontEndOutput process(const FrontEndInput& input);

  const ArrayGeometry& geometry() const { return geometry_; }
  const FrontEndOptions& options() const { return options_; }
  /// "cpu" or the OpenCL device's name.
  std::string backendName() const;

 private:
  struct ViewsInfo {
    int type = -1;   // the views' pixel type (CV_8UC1 or CV_8UC3)
    int usable = 0;  // views present
  };
  // The stages of process(), in order.
  ViewsInfo checkInput(const FrontEndInput& input) const;
  // Undistorted into the pinhole geometry every later stage works in.
  std::vector<cv::Mat> undistortViews(const FrontEndInput& input) const;
  // Static masks S^k: the people (thresholded, dilated) in the pinhole geometry, completed
  // across the views; outside the raw image (undistortion border) and missing views: not
  // static. Also the views' grey images (`grays`).
  void makeStaticMasks(const FrontEndInput& input, const std::vector<cv::Mat>& views,
                       std::vector<cv::Mat>& grays, FrontEndOutput& out) const;
  void refocusAtFocalPlane(const FrontEndInput& input, FrontEndOutput& out) const;
  void referenceAlone(const FrontEndInput& input, FrontEndOutput& out) const;
  void fillHoles(const FrontEndInput& input, FrontEndOutput& out) const;
  std::vector<DescriptorImage> describeViews(const std::vector<cv::Mat>& views,
                                             const std::vector<cv::Mat>& grays) const;
  // The see-through image at the measured disparity (missing views as black images, the other
  // views' gains matched), the remembered and single-ray disparities, and the z-depth.
  void refocusSeeThrough(const FrontEndInput& input, int type, std::vector<cv::Mat>& views,
                         FrontEndOutput& out) const;

  struct Kernels;
  ArrayGeometry geometry_;
  FrontEndOptions options_;
  std::unique_ptr<ComputeContext> context_;
  std::unique_ptr<Kernels> kernels_;
  std::unique_ptr<FocalPlaneRefocus> focal_plane_;  // kFocalPlane only
  std::vector<cv::Mat> map_x_, map_y_;  // undistortion per view (empty: distortion free)
  std::vector<cv::Mat> inside_;         // per view: 255 where the pinhole image has raw pixels
};

}  // namespace lfslam
