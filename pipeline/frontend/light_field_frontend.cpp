// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/frontend/light_field_frontend.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "pipeline/core/image.h"
#include "pipeline/depth/dense_matcher.h"
#include "pipeline/depth/descriptors.h"
#include "pipeline/depth/postprocess.h"
#include "pipeline/refocus/focal_plane_refocus.h"
#include "pipeline/refocus/see_through_refocus.h"

namespace lfslam {
namespace {

constexpr const char* kConditionNames[kFrontEndConditionCount] = {
    "reference_missing",     "too_few_views",     "views_missing",  "few_support_points",
    "reference_all_dynamic", "unseen_background", "no_valid_depth", "segmentation_network_only"};

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point& t) {
  const Clock::time_point now = Clock::now();
  const double ms = std::chrono::duration<double, std::milli>(now - t).count();
  t = now;
  return ms;
}

// z-depth from generalized disparity (scale / d); 0 where the disparity is not positive.
// `valid`: the pixels with a depth.
cv::Mat depthOf(const cv::Mat& disparity, double disparity_scale, int& valid) {
  cv::Mat z = cv::Mat::zeros(disparity.size(), CV_32FC1);
  const float scale = static_cast<float>(disparity_scale);
  valid = 0;
  for (int v = 0; v < disparity.rows; ++v) {
    const float* d = disparity.ptr<float>(v);
    float* out = z.ptr<float>(v);
    for (int u = 0; u < disparity.cols; ++u)
      if (d[u] > 0) {
        out[u] = scale / d[u];
        ++valid;
      }
  }
  return z;
}

// Per-channel gain that maps view k's colours onto the reference's, from static pixels seen by
// both at the estimated disparity (sparse grid). Cameras differ in gain and exposure; averaging
// their rays without this leaves seams and a colour bias in the see-through image. The ratio of
// sums is taken twice: the second time without the pixels that the first gain leaves more than
// kGainOutlier apart in a channel, the background pixels beside a nearer surface that hides them
// in view k (their depth right, their colours not of one point).
cv::Scalar relativeGain(const ArrayGeometry& geometry, int k, const cv::Mat& reference,
                        const cv::Mat& view, const cv::Mat& ref_static, const cv::Mat& view_static,
                        const cv::Mat& disparity) {
  constexpr double kGainOutlier = 24;
  const int ref = geometry.referenceView();
  const ViewWarp& w = geometry.warp(k, ref);
  const int channels = reference.channels();
  std::vector<std::pair<const uchar*, const uchar*>> pairs;  // (reference, view k) pixels
  for (int v = 2; v < reference.rows - 2; v += 4) {
    for (int u = 2; u < reference.cols - 2; u += 4) {
      const float d = disparity.at<float>(v, u);
      if (!(d >= 0) || !ref_static.at<uchar>(v, u)) continue;
      const cv::Point2f p = w.apply(static_cast<float>(u), static_cast<float>(v), d);
      const int x = cvRound(p.x), y = cvRound(p.y);
      if (x < 0 || y < 0 || x >= view.cols || y >= view.rows || !view_static.at<uchar>(y, x))
        continue;
      pairs.emplace_back(reference.ptr<uchar>(v) + u * channels, view.ptr<uchar>(y) + x * channels);
    }
  }
  cv::Scalar gain = cv::Scalar::all(1);
  for (const bool trimmed : {false, true}) {
    double sum_ref[3] = {0, 0, 0}, sum_view[3] = {0, 0, 0};
    int count = 0;
    for (const auto& [a, b] : pairs) {
      bool inlier = true;
      for (int c = 0; c < channels && trimmed; ++c)
        inlier = inlier && std::abs(a[c] - gain[c] * b[c]) <= kGainOutlier;
      if (!inlier) continue;
      for (int c = 0; c < channels; ++c) {
        sum_ref[c] += a[c];
        sum_view[c] += b[c];
      }
      ++count;
    }
    if (count < 200) return gain;  // too little overlap to say
    for (int c = 0; c < channels; ++c)
      if (sum_view[c] > 0) gain[c] = std::clamp(sum_ref[c] / sum_view[c], 0.5, 2.0);
  }
  return gain;
}

// The dynamic pixels with exactly one static ray take the finite `remembered` disparity; their
// ray count becomes 2 so that fillSingleRayDisparities() leaves them and counts them as measured
// (the refocus after it counts again). Returns how many.
int takeRememberedDisparities(const cv::Mat& remembered, cv::Mat& rays, const cv::Mat& static_mask,
                              cv::Mat& disparity) {
  if (remembered.empty()) return 0;
  int taken = 0;
  for (int v = 0; v < disparity.rows; ++v) {
    const float* m = remembered.ptr<float>(v);
    const uchar* s = static_mask.ptr<uchar>(v);
    uchar* r = rays.ptr<uchar>(v);
    float* d = disparity.ptr<float>(v);
    for (int u = 0; u < disparity.cols; ++u)
      if (s[u] == 0 && r[u] == 1 && std::isfinite(m[u]) && m[u] > 0) {
        d[u] = m[u];
        r[u] = 2;
        ++taken;
      }
  }
  return taken;
}

}  // namespace

cv::Mat seenDepth(const FrontEndOutput& out) {
  if (out.unseen.empty() || cv::countNonZero(out.unseen) == 0) return out.depth;
  cv::Mat depth = out.depth.clone();
  depth.setTo(0, out.unseen);
  return depth;
}

const char* conditionName(int index) {
  return index >= 0 && index < kFrontEndConditionCount ? kConditionNames[index] : "?";
}

std::string conditionNames(uint32_t conditions) {
  std::string out;
  for (int i = 0; i < kFrontEndConditionCount; ++i) {
    if (!(conditions & (1u << i))) continue;
    if (!out.empty()) out += ",";
    out += kConditionNames[i];
  }
  return out;
}

struct LightFieldFrontEnd::Kernels {
  explicit Kernels(ComputeContext& context)
      : descriptors(context), dense(context), refocus(context) {}
  DescriptorKernel descriptors;
  DenseMatchKernel dense;
  SeeThroughRefocusKernel refocus;
};

LightFieldFrontEnd::LightFieldFrontEnd(ArrayGeometry geometry, FrontEndOptions options)
    : geometry_(std::move(geometry)), options_(std::move(options)) {
  options_.depth.validate();
  if (!(options_.mask_threshold > 0 && options_.mask_threshold <= 1))
    throw std::invalid_argument("mask_threshold must be in (0, 1]");
  if (options_.mask_dilation_px < 0) throw std::invalid_argument("mask_dilation_px must be >= 0");
  if (!(options_.focal_depth_m > 0)) throw std::invalid_argument("focal_depth_m must be > 0");
  if (!(options_.visibility_margin >= 0))
    throw std::invalid_argument("visibility_margin must be >= 0");
  if (options_.refocus == RefocusMode::kFocalPlane) {
    focal_plane_ = std::make_unique<FocalPlaneRefocus>(
        geometry_.subsetCalibration(), geometry_.referenceView(),
        FocalPlaneRefocusOptions{options_.focal_depth_m});
  } else if (options_.backend == ComputeBackend::kOpenCl) {
    context_ = ComputeContext::create(options_.compute);
    kernels_ = std::make_unique<Kernels>(*context_);
  }
  if (!geometry_.distortionFree()) {
    map_x_.resize(static_cast<size_t>(geometry_.viewCount()));
    map_y_.resize(map_x_.size());
    for (int k = 0; k < geometry_.viewCount(); ++k) {
      cv::Mat mx, my;
      geometry_.undistortMaps(k, mx, my);
      // Fixed-point maps: remap is about twice as fast with them.
      cv::convertMaps(mx, my, map_x_[static_cast<size_t>(k)], map_y_[static_cast<size_t>(k)],
                      CV_16SC2);
    }
  }
  for (int k = 0; k < geometry_.viewCount(); ++k) {
    const cv::Mat all(geometry_.size(k), CV_8UC1, cv::Scalar(255));
    cv::Mat inside = all;
    if (!map_x_.empty())
      cv::remap(all, inside, map_x_[static_cast<size_t>(k)], map_y_[static_cast<size_t>(k)],
                cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
    inside_.push_back(inside);
  }
}

LightFieldFrontEnd::~LightFieldFrontEnd() = default;

std::string LightFieldFrontEnd::backendName() const {
  return context_ ? context_->deviceName() : std::string("cpu");
}

FrontEndOutput LightFieldFrontEnd::process(const FrontEndInput& input) {
  const int ref = geometry_.referenceView();
  const ViewsInfo info = checkInput(input);
  FrontEndOutput out;
  if (info.usable < geometry_.viewCount()) out.conditions |= kViewsMissing;
  if (input.images[static_cast<size_t>(ref)].empty()) {
    out.conditions |= kReferenceMissing;
    return out;
  }
  Clock::time_point t = Clock::now();
  std::vector<cv::Mat> views = undistortViews(input);
  out.reference = views[static_cast<size_t>(ref)];
  out.timings.undistort = msSince(t);
  std::vector<cv::Mat> grays;
  makeStaticMasks(input, views, grays, out);
  out.timings.masks = msSince(t);
  if (focal_plane_) {
    refocusAtFocalPlane(input, out);
    out.timings.refocus = msSince(t);
    return out;
  }
  if (info.usable < 2) {
    referenceAlone(input, out);
    return out;
  }
  const std::vector<DescriptorImage> descriptors = describeViews(views, grays);
  out.timings.descriptors = msSince(t);
  const DepthOptions& depth = options_.depth;
  out.support = findSupportPoints(geometry_, descriptors, out.static_masks, depth);
  out.timings.support = msSince(t);
  out.prior = buildDisparityPrior(geometry_, out.support, descriptors, out.static_masks, depth);
  if (out.prior.plane_sweep_fallback) out.conditions |= kFewSupportPoints;
  out.timings.prior = msSince(t);

  DenseDisparity dense =
      kernels_ ? kernels_->dense.match(geometry_, descriptors, out.static_masks, out.prior, depth)
               : matchDenseCpu(geometry_, descriptors, out.static_masks, out.prior, depth);
  out.timings.dense = msSince(t);

  out.disparity = std::move(dense.disparity);
  postProcessDisparity(out.disparity, depth);
  refineDisparityEdges(out.disparity, out.reference, out.static_masks[static_cast<size_t>(ref)],
                       depth);
  out.timings.postprocess = msSince(t);

  refocusSeeThrough(input, info.type, views, out);
  out.timings.refocus = msSince(t);
  return out;
}

LightFieldFrontEnd::ViewsInfo LightFieldFrontEnd::checkInput(const FrontEndInput& input) const {
  const int K = geometry_.viewCount();
  const int ref = geometry_.referenceView();
  if (static_cast<int>(input.images.size()) != K)
    throw std::invalid_argument("front-end: " + std::to_string(input.images.size()) +
                                " images for " + std::to_string(K) + " views");
  if (!input.dynamic_probability.empty() && static_cast<int>(input.dynamic_probability.size()) != K)
    throw std::invalid_argument("front-end: " + std::to_string(input.dynamic_probability.size()) +
                                " probability maps for " + std::to_string(K) + " views");
  ViewsInfo info;  // pixel type of the views; views present
  for (int k = 0; k < K; ++k) {
    const cv::Mat& image = input.images[static_cast<size_t>(k)];
    if (image.empty()) continue;
    if (image.size() != geometry_.size(k))
      throw std::invalid_argument("front-end: view " + std::to_string(k) + " (camera " +
                                  std::to_string(geometry_.camera(k)) + ") is " +
                                  std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                                  ", its calibration " + std::to_string(geometry_.size(k).width) +
                                  "x" + std::to_string(geometry_.size(k).height));
    if (image.type() != CV_8UC1 && image.type() != CV_8UC3)
      throw std::invalid_argument("front-end: view " + std::to_string(k) +
                                  " is not 8-bit gray or BGR");
    if (info.type >= 0 && image.type() != info.type)
      throw std::invalid_argument("front-end: views differ in pixel type");
    info.type = image.type();
    ++info.usable;
  }
  if (!input.remembered_disparity.empty() &&
      (input.remembered_disparity.type() != CV_32FC1 ||
       input.remembered_disparity.size() != geometry_.size(ref)))
    throw std::invalid_argument(
        "front-end: the remembered disparity must be CV_32FC1 of the reference's size");
  const cv::Mat& image = input.remembered_image;
  const cv::Mat& known = input.remembered_known;
  if (image.empty() != known.empty())
    throw std::invalid_argument("front-end: the remembered image needs its known mask");
  if (!image.empty() && (image.size() != geometry_.size(ref) || image.type() != info.type ||
                         known.size() != image.size() || known.type() != CV_8UC1))
    throw std::invalid_argument(
        "front-end: the remembered image must have the views' type and the reference's size, its "
        "known mask CV_8UC1 of that size");
  return info;
}

// Views in parallel: remap is single-threaded per call for images this small.
std::vector<cv::Mat> LightFieldFrontEnd::undistortViews(const FrontEndInput& input) const {
  const int K = geometry_.viewCount();
  std::vector<cv::Mat> views(static_cast<size_t>(K));
  cv::parallel_for_(cv::Range(0, K), [&](const cv::Range& range) {
    for (int k = range.start; k < range.end; ++k) {
      const cv::Mat& raw = input.images[static_cast<size_t>(k)];
      if (raw.empty()) continue;
      if (map_x_.empty()) {
        views[static_cast<size_t>(k)] = raw;
      } else {
        cv::remap(raw, views[static_cast<size_t>(k)], map_x_[static_cast<size_t>(k)],
                  map_y_[static_cast<size_t>(k)], cv::INTER_LINEAR, cv::BORDER_CONSTANT);
      }
    }
  });
  return views;
}

void LightFieldFrontEnd::makeStaticMasks(const FrontEndInput& input,
                                         const std::vector<cv::Mat>& views,
                                         std::vector<cv::Mat>& grays, FrontEndOutput& out) const {
  SegmentationOptions seg;
  seg.threshold = options_.mask_threshold;
  seg.dilation_px = options_.mask_dilation_px;
  const int K = geometry_.viewCount();
  const int ref = geometry_.referenceView();
  std::vector<cv::Mat> dynamic(static_cast<size_t>(K));
  grays.assign(static_cast<size_t>(K), cv::Mat());
  cv::parallel_for_(cv::Range(0, K), [&](const cv::Range& range) {
    for (int k = range.start; k < range.end; ++k) {
      const cv::Mat& view = views[static_cast<size_t>(k)];
      if (view.empty()) continue;
      grays[static_cast<size_t>(k)] = toGray(view);
      const cv::Mat prob = input.dynamic_probability.empty()
                               ? cv::Mat()
                               : input.dynamic_probability[static_cast<size_t>(k)];
      cv::Mat raw_dynamic;
      cv::bitwise_not(staticMask(prob, geometry_.size(k), seg), raw_dynamic);
      cv::Mat& mask = dynamic[static_cast<size_t>(k)];
      if (map_x_.empty()) {
        mask = raw_dynamic;
      } else {
        cv::remap(raw_dynamic, mask, map_x_[static_cast<size_t>(k)], map_y_[static_cast<size_t>(k)],
                  cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
      }
    }
  });
  const DepthOptions& depth = options_.depth;
  out.completion = completeDynamicMasks(geometry_, grays, depth.disp_min, depth.disp_max,
                                        depth.disp_step, options_.completion, dynamic);
  out.static_masks.resize(static_cast<size_t>(K));
  for (int k = 0; k < K; ++k) {
    cv::Mat& mask = out.static_masks[static_cast<size_t>(k)];
    if (dynamic[static_cast<size_t>(k)].empty()) {
      mask = cv::Mat::zeros(geometry_.size(k), CV_8UC1);
    } else {
      cv::bitwise_not(dynamic[static_cast<size_t>(k)], mask);
      mask &= inside_[static_cast<size_t>(k)];
    }
  }
  if (cv::countNonZero(out.static_masks[static_cast<size_t>(ref)]) == 0)
    out.conditions |= kReferenceAllDynamic;
}

// The baseline: every usable view at one fronto-parallel plane, equal weights, no masks.
void LightFieldFrontEnd::refocusAtFocalPlane(const FrontEndInput& input,
                                             FrontEndOutput& out) const {
  const int K = geometry_.viewCount();
  const cv::Size ref_size = geometry_.size(geometry_.referenceView());
  std::vector<bool> present(static_cast<size_t>(K));
  for (int k = 0; k < K; ++k)
    present[static_cast<size_t>(k)] = !input.images[static_cast<size_t>(k)].empty();
  out.refocused = focal_plane_->refocus(input.images, present);
  out.unseen = cv::Mat::zeros(ref_size, CV_8UC1);
  out.disparity =
      cv::Mat(ref_size, CV_32FC1, cv::Scalar(geometry_.disparityOf(options_.focal_depth_m)));
  out.depth = cv::Mat(ref_size, CV_32FC1, cv::Scalar(options_.focal_depth_m));
}

// One view: no depth from it; the output is the reference with its people marked unseen and
// filled (from the memory where it has them).
void LightFieldFrontEnd::referenceAlone(const FrontEndInput& input, FrontEndOutput& out) const {
  const int ref = geometry_.referenceView();
  const cv::Size ref_size = geometry_.size(ref);
  out.conditions |= kTooFewViews | kNoValidDepth;
  out.disparity = cv::Mat(ref_size, CV_32FC1, cv::Scalar(kInvalidDisparity));
  out.depth = cv::Mat::zeros(ref_size, CV_32FC1);
  cv::bitwise_not(out.static_masks[static_cast<size_t>(ref)], out.unseen);
  out.refocused = out.reference.clone();
  fillHoles(input, out);
}

std::vector<DescriptorImage> LightFieldFrontEnd::describeViews(
    const std::vector<cv::Mat>& views, const std::vector<cv::Mat>& grays) const {
  const int K = geometry_.viewCount();
  std::vector<DescriptorImage> descriptors(static_cast<size_t>(K));
  auto describe = [&](int k) {
    const cv::Mat& view = views[static_cast<size_t>(k)];
    const cv::Mat gray =
        view.empty() ? cv::Mat::zeros(geometry_.size(k), CV_8UC1) : grays[static_cast<size_t>(k)];
    descriptors[static_cast<size_t>(k)] =
        kernels_ ? kernels_->descriptors.compute(gray) : computeDescriptorsCpu(gray);
  };
  if (kernels_) {
    for (int k = 0; k < K; ++k) describe(k);  // one kernel instance: not thread-safe
  } else {
    cv::parallel_for_(cv::Range(0, K), [&](const cv::Range& range) {
      for (int k = range.start; k < range.end; ++k) describe(k);
    });
  }
  return descriptors;
}

// What no view sees is filled, never left black: from the memory where it has the pixel, else
// painted from the background beside it. With nothing seen at all, the reference stays.
void LightFieldFrontEnd::fillHoles(const FrontEndInput& input, FrontEndOutput& out) const {
  const int unseen = cv::countNonZero(out.unseen);
  if (unseen == 0) return;
  out.conditions |= kUnseenBackground;
  const bool memory = !input.remembered_image.empty();  // checked by checkInput()
  if (unseen == static_cast<int>(out.unseen.total()) &&
      (!memory || cv::countNonZero(input.remembered_known) == 0)) {
    out.reference.copyTo(out.refocused);
    return;
  }
  out.filled = fillUnseen(out.refocused, out.unseen, out.disparity,
                          memory ? input.remembered_image : cv::Mat(),
                          memory ? input.remembered_known : cv::Mat());
}

void LightFieldFrontEnd::refocusSeeThrough(const FrontEndInput& input, int type,
                                           std::vector<cv::Mat>& views, FrontEndOutput& out) const {
  const int K = geometry_.viewCount();
  const int ref = geometry_.referenceView();
  const DepthOptions& depth = options_.depth;
  // Missing views take part as black images with all-zero masks: they contribute no ray. The
  // gains scale the colours in float, inside the refocus.
  SeeThroughOptions see;
  see.gains.assign(static_cast<size_t>(K), cv::Scalar::all(1));
  for (int k = 0; k < K; ++k) {
    cv::Mat& view = views[static_cast<size_t>(k)];
    if (view.empty()) {
      view = cv::Mat::zeros(geometry_.size(k), type);
    } else if (k != ref && options_.photometric_compensation) {
      see.gains[static_cast<size_t>(k)] = relativeGain(
          geometry_, k, out.reference, view, out.static_masks[static_cast<size_t>(ref)],
          out.static_masks[static_cast<size_t>(k)], out.disparity);
    }
  }
  auto refocus = [&] {
    if (options_.visibility_test) {
      see.nearest = nearestDisparities(geometry_, out.disparity);
      see.visibility_margin = options_.visibility_margin;
    }
    return kernels_
               ? kernels_->refocus.refocus(geometry_, views, out.static_masks, out.disparity, see)
               : refocusSeeThroughCpu(geometry_, views, out.static_masks, out.disparity, see);
  };
  SeeThroughImage refocused = refocus();
  // The refocus counted each dynamic pixel's visible static rays. What a static depth memory
  // may keep is the matcher's own disparity where the reference or two views saw the
  // background; the pixels with one ray take the remembered disparity where there is one, the
  // others theirs from the measured pixels around them, and the refocus runs again with it
  // (not when nothing changed, e.g. nobody in view).
  cv::bitwise_or(refocused.rays >= 2, out.static_masks[static_cast<size_t>(ref)], out.measured);
  out.measured.setTo(0, out.disparity <= 0);
  out.remembered =
      takeRememberedDisparities(input.remembered_disparity, refocused.rays,
                                out.static_masks[static_cast<size_t>(ref)], out.disparity);
  if (fillSingleRayDisparities(out.disparity, refocused.rays,
                               out.static_masks[static_cast<size_t>(ref)], out.prior.mean, depth) +
          out.remembered >
      0)
    refocused = refocus();
  out.refocused = std::move(refocused.image);
  out.unseen = std::move(refocused.unseen);
  out.rays = std::move(refocused.rays);
  fillHoles(input, out);

  int valid = 0;
  out.depth = depthOf(out.disparity, geometry_.disparityScale(), valid);
  if (valid == 0) out.conditions |= kNoValidDepth;
}

}  // namespace lfslam
