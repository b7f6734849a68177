// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/depth/support_points.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <map>
#include <new>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#include <xmmintrin.h>
#define LFSLAM_SUPPORT_SSE2 1
#else
#define LFSLAM_SUPPORT_SSE2 0
#endif
// AVX2 versions of the nearest scans, chosen at run time (the build targets baseline x86-64).
#if LFSLAM_SUPPORT_SSE2 && defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define LFSLAM_SUPPORT_AVX2 1
#define LFSLAM_TARGET_AVX2 __attribute__((target("avx2")))
#else
#define LFSLAM_SUPPORT_AVX2 0
#endif

namespace lfslam {
namespace {

std::atomic<bool> avx2_allowed{true};  // allowSupportPointAvx2()

// The four descriptors a support match compares sit at (+-2, +-2) around the pixel (ELAS).
constexpr int kSampleReach = 2;
struct Offset {
  int x, y;
};
// The depth-edge step of filterSupportPoints() looks this many candidate cells around a point.
constexpr int kEdgeRadiusCells = 2;
constexpr std::array<Offset, 4> kSampleOffsets = {{{-2, -2}, {2, -2}, {-2, 2}, {2, 2}}};

// One view's inputs, with "usable" false for a missing view (empty descriptors or no static pixel).
struct ViewInput {
  const uchar* descriptors = nullptr;
  size_t row_bytes = 0;
  cv::Mat mask;
  const uchar* mask_data = nullptr;
  size_t mask_step = 0;
  int width = 0, height = 0;
  bool usable = false;
  bool simd = false;  // The SSE2 scans apply: continuous aligned descriptors, sizes below 2^15.

  const uchar* descriptorAt(int x, int y) const {
    return descriptors + static_cast<size_t>(y) * row_bytes +
           static_cast<size_t>(x) * kDescriptorBytes;
  }
  // Mask value at a pixel known to be inside.
  bool staticInside(int x, int y) const {
    return mask_data[static_cast<size_t>(y) * mask_step + static_cast<size_t>(x)] != 0;
  }
  bool isStatic(int x, int y) const {
    return x >= 0 && y >= 0 && x < width && y < height && staticInside(x, y);
  }
  // The pixel and its four sample pixels are inside the image and static.
  bool staticPatch(int x, int y) const {
    if (x < kSampleReach || y < kSampleReach || x >= width - kSampleReach ||
        y >= height - kSampleReach)
      return false;
    if (!staticInside(x, y)) return false;
    for (const Offset& o : kSampleOffsets)
      if (!staticInside(x + o.x, y + o.y)) return false;
    return true;
  }
};

std::vector<ViewInput> viewInputs(const ArrayGeometry& geometry,
                                  const std::vector<DescriptorImage>& descriptors,
                                  const std::vector<cv::Mat>& static_masks) {
  std::vector<ViewInput> views(static_cast<size_t>(geometry.viewCount()));
  for (size_t k = 0; k < views.size(); ++k) {
    ViewInput& v = views[k];
    // 0 or 255 (any non-zero value is static) and continuous, for the SSE2 scans, followed by a
    // dynamic pixel that the AVX2 scans point samples outside the image at.
    const cv::Mat& in = static_masks[k];
    const cv::Mat storage(1, static_cast<int>(in.total()) + 1, CV_8UC1, cv::Scalar(0));
    v.mask = storage.colRange(0, static_cast<int>(in.total())).reshape(1, in.rows);
    cv::compare(in, 0, v.mask, cv::CMP_NE);
    v.mask_data = v.mask.data;
    v.mask_step = v.mask.step[0];
    v.width = v.mask.cols;
    v.height = v.mask.rows;
    if (!descriptors[k].empty()) {
      v.descriptors = descriptors[k].data;
      v.row_bytes = descriptors[k].step[0];
    }
    v.usable = v.descriptors != nullptr && cv::countNonZero(v.mask) > 0;
    v.simd = v.descriptors != nullptr && descriptors[k].isContinuous() &&
             reinterpret_cast<uintptr_t>(v.descriptors) % 16 == 0 && v.width < (1 << 15) &&
             v.height < (1 << 15);
  }
  return views;
}

int sad16(const uchar* a, const uchar* b) {
  int sum = 0;
  for (int i = 0; i < kDescriptorBytes; ++i) sum += std::abs(int(a[i]) - int(b[i]));
  return sum;
}

// The nearest usable view on each side of `view` by offset along the array (-1 where none);
// `excluded` (-1: none) is never chosen.
std::array<int, 2> sideNeighbours(const ArrayGeometry& geometry,
                                  const std::vector<ViewInput>& views, int view, int excluded) {
  std::array<int, 2> best = {-1, -1};
  std::array<double, 2> best_distance = {std::numeric_limits<double>::infinity(),
                                         std::numeric_limits<double>::infinity()};
  for (int k = 0; k < geometry.viewCount(); ++k) {
    if (k == view || k == excluded || !views[static_cast<size_t>(k)].usable) continue;
    const double delta = geometry.offset(k) - geometry.offset(view);
    if (std::abs(delta) < 1e-9) continue;  // Not displaced along the array: no epipolar search.
    const size_t side = delta < 0 ? 0 : 1;
    if (std::abs(delta) < best_distance[side]) {
      best_distance[side] = std::abs(delta);
      best[side] = k;
    }
  }
  return best;
}

// The four sample pixels of a candidate: A p of each (so a label costs only the d * c terms and
// the divisions) and their descriptors in the source view.
struct Samples {
  alignas(16) float x[4];
  alignas(16) float y[4];
  alignas(16) float z[4];
  std::array<const uchar*, 4> source;
};

// The bilinear read of descriptor bytes at (fx, fy) of `dst`, clamped to the image: the top-left
// pixel and the weights towards the right and bottom neighbours.
struct BilinearTap {
  int x0, y0;
  float ax, ay;
};
BilinearTap bilinearTap(const ViewInput& dst, float fx, float fy) {
  const int x0 = std::clamp(static_cast<int>(std::floor(fx)), 0, dst.width - 2);
  const int y0 = std::clamp(static_cast<int>(std::floor(fy)), 0, dst.height - 2);
  return {x0, y0, std::clamp(fx - x0, 0.f, 1.f), std::clamp(fy - y0, 0.f, 1.f)};
}

#if LFSLAM_SUPPORT_SSE2
// 16 descriptor bytes as four vectors of four floats (bytes 0-3, 4-7, 8-11, 12-15).
inline void bytesToFloats(const uchar* p, __m128 out[4]) {
  const __m128i zero = _mm_setzero_si128();
  const __m128i bytes = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
  const __m128i lo = _mm_unpacklo_epi8(bytes, zero), hi = _mm_unpackhi_epi8(bytes, zero);
  out[0] = _mm_cvtepi32_ps(_mm_unpacklo_epi16(lo, zero));
  out[1] = _mm_cvtepi32_ps(_mm_unpackhi_epi16(lo, zero));
  out[2] = _mm_cvtepi32_ps(_mm_unpacklo_epi16(hi, zero));
  out[3] = _mm_cvtepi32_ps(_mm_unpackhi_epi16(hi, zero));
}
#endif

#if LFSLAM_SUPPORT_AVX2
// psadbw of `source` against the descriptor of pixel `pixel`.
LFSLAM_TARGET_AVX2 inline __m128i sadAt(__m128i source, const uchar* descriptors, int pixel) {
  return _mm_sad_epu8(source, _mm_load_si128(reinterpret_cast<const __m128i*>(
                                  descriptors + static_cast<size_t>(pixel) * kDescriptorBytes)));
}
#endif

// Whether a pixel of another view can land on a dynamic pixel of the reference, the place where
// its support point would be kept.
class DynamicReach {
 public:
  DynamicReach(const ArrayGeometry& geometry, const ViewInput& reference,
               const DepthOptions& options)
      : geometry_(geometry), reference_(reference), options_(options) {
    cv::integral(reference.mask == 0, dynamic_sum_, CV_32S);
  }

  // True when some label puts pixel (u, v) of `view` on a dynamic pixel inside the reference
  // (rounded, as transferDisparity() and cvRound place it): only such candidates can give
  // support behind the reference's people. mayLand() rejects most of the others first.
  bool reaches(int view, int u, int v) const {
    const int labels = options_.labelCount();
    auto disparity = [&](int l) {
      return options_.disp_min + static_cast<float>(l) * options_.disp_step;
    };
    if (!mayLand(view, u, v, disparity(0), disparity(labels - 1))) return false;
    const Base b = base(view, u, v);
    for (int l = 0; l < labels; ++l) {
      const float d = disparity(l);
      const float z = b.z + d * b.w->c[2];
      if (!(z > 0)) continue;
      const int x = cvRound((b.x + d * b.w->c[0]) / z), y = cvRound((b.y + d * b.w->c[1]) / z);
      if (x >= 0 && y >= 0 && x < reference_.width && y < reference_.height &&
          !reference_.staticInside(x, y))
        return true;
    }
    return false;
  }

  // False only when no disparity in [d_lo, d_hi] can put pixel (u, v) of `view` on a dynamic
  // reference pixel. With the point in front of the reference at both ends it is in front in
  // between (the float depth ratio is monotonic in d), and each coordinate of the warp is
  // monotonic in d, so every such disparity lands in the box of the two end points (2 px margin
  // for rounding); no dynamic pixel in that box: false. Otherwise (or behind): true.
  bool mayLand(int view, int u, int v, float d_lo, float d_hi) const {
    const Base b = base(view, u, v);
    const cv::Vec3f& c = b.w->c;
    const float z0 = b.z + d_lo * c[2], z1 = b.z + d_hi * c[2];
    if (!(z0 > 0 && z1 > 0)) return true;
    const float x0 = (b.x + d_lo * c[0]) / z0, y0 = (b.y + d_lo * c[1]) / z0;
    const float x1 = (b.x + d_hi * c[0]) / z1, y1 = (b.y + d_hi * c[1]) / z1;
    if (!(std::isfinite(x0) && std::isfinite(y0) && std::isfinite(x1) && std::isfinite(y1)))
      return true;
    return dynamicInBox(std::min(x0, x1) - 2, std::min(y0, y1) - 2, std::max(x0, x1) + 2,
                        std::max(y0, y1) + 2);
  }

 private:
  // The d-independent part of ViewWarp::apply() into the reference, in its float operations.
  struct Base {
    const ViewWarp* w;
    float x, y, z;
  };
  Base base(int view, int u, int v) const {
    const ViewWarp& w = geometry_.warp(geometry_.referenceView(), view);
    const float fu = static_cast<float>(u), fv = static_cast<float>(v);
    return {&w, w.A(0, 0) * fu + w.A(0, 1) * fv + w.A(0, 2),
            w.A(1, 0) * fu + w.A(1, 1) * fv + w.A(1, 2),
            w.A(2, 0) * fu + w.A(2, 1) * fv + w.A(2, 2)};
  }

  // Any dynamic reference pixel in the box (inclusive, clipped to the image).
  bool dynamicInBox(float x0, float y0, float x1, float y1) const {
    const float right = static_cast<float>(reference_.width - 1);
    const float bottom = static_cast<float>(reference_.height - 1);
    if (x1 < 0 || y1 < 0 || x0 > right || y0 > bottom) return false;
    const int c0 = static_cast<int>(std::floor(std::max(x0, 0.f)));
    const int r0 = static_cast<int>(std::floor(std::max(y0, 0.f)));
    const int c1 = static_cast<int>(std::ceil(std::min(x1, right)));
    const int r1 = static_cast<int>(std::ceil(std::min(y1, bottom)));
    const int sum = dynamic_sum_.at<int>(r1 + 1, c1 + 1) - dynamic_sum_.at<int>(r0, c1 + 1) -
                    dynamic_sum_.at<int>(r1 + 1, c0) + dynamic_sum_.at<int>(r0, c0);
    return sum != 0;
  }

  const ArrayGeometry& geometry_;
  const ViewInput& reference_;
  const DepthOptions& options_;
  cv::Mat dynamic_sum_;  // Integral image of the reference's dynamic pixels (255 each).
};

// Allocator of 16-byte aligned storage (for aligned SSE2 loads and stores).
template <typename T>
struct AlignedAllocator {
  using value_type = T;
  AlignedAllocator() = default;
  template <typename U>
  AlignedAllocator(const AlignedAllocator<U>&) {}
  T* allocate(size_t n) {
    return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t(16)));
  }
  void deallocate(T* p, size_t) { ::operator delete(p, std::align_val_t(16)); }
  bool operator==(const AlignedAllocator&) const { return true; }
};

// d * c of every label for the warps between each view and its side neighbours (both ways), each
// product four times (for SSE2 lanes). Both scans add these products instead of multiplying on
// the way, so that a compiler contracting a * b + c into a fused multiply-add cannot make them
// differ.
class LabelTerms {
 public:
  LabelTerms(const ArrayGeometry& geometry, const DepthOptions& options,
             const std::vector<std::pair<int, std::array<int, 2>>>& neighbours)
      : views_(geometry.viewCount()), labels_(options.labelCount()) {
    slot_.assign(static_cast<size_t>(views_ * views_), -1);
    int slots = 0;
    for (const auto& [view, sides] : neighbours)
      for (const int side : sides)
        if (side >= 0)
          for (const int pair : {side * views_ + view, view * views_ + side})
            if (slot_[static_cast<size_t>(pair)] < 0) slot_[static_cast<size_t>(pair)] = slots++;
    terms_.resize(static_cast<size_t>(slots) * static_cast<size_t>(labels_) * 12);
    for (int to = 0; to < views_; ++to) {
      for (int from = 0; from < views_; ++from) {
        if (slot_[static_cast<size_t>(to * views_ + from)] < 0) continue;
        const cv::Vec3f& c = geometry.warp(to, from).c;
        float* t = &terms_[offset(to, from)];
        for (int l = 0; l < labels_; ++l) {
          const float d = options.disp_min + static_cast<float>(l) * options.disp_step;
          for (int j = 0; j < 3; ++j, t += 4) std::fill(t, t + 4, d * c[j]);
        }
      }
    }
    // The same floats by label pair, so that the AVX2 scans load each term of two labels at once.
    pairs_.resize(static_cast<size_t>(slots) * static_cast<size_t>(labels_ / 2) * 24);
    for (int slot = 0; slot < slots; ++slot) {
      const float* t = &terms_[static_cast<size_t>(slot) * static_cast<size_t>(labels_) * 12];
      float* p = &pairs_[static_cast<size_t>(slot) * static_cast<size_t>(labels_ / 2) * 24];
      for (int l = 0; l + 1 < labels_; l += 2, t += 24, p += 24)
        for (int j = 0; j < 3; ++j)
          for (int half = 0; half < 2; ++half)
            std::copy(t + 12 * half + 4 * j, t + 12 * half + 4 * j + 4, p + 8 * j + 4 * half);
    }
  }
  // 12 floats per label: d * c[0] four times, then c[1], c[2]. Only for the pairs given.
  const float* of(int to, int from) const { return &terms_[offset(to, from)]; }
  // 24 floats per label pair (l, l + 1), l even: d * c[0] of l four times and of l + 1 four
  // times, then c[1], c[2]; labelCount() / 2 pairs.
  const float* pairsOf(int to, int from) const {
    return &pairs_[static_cast<size_t>(slot_[static_cast<size_t>(to * views_ + from)]) *
                   static_cast<size_t>(labels_ / 2) * 24];
  }

 private:
  size_t offset(int to, int from) const {
    return static_cast<size_t>(slot_[static_cast<size_t>(to * views_ + from)]) *
           static_cast<size_t>(labels_) * 12;
  }

  int views_, labels_;
  std::vector<int> slot_;  // Per (to, from): where its terms are, -1 for none.
  std::vector<float, AlignedAllocator<float>> terms_, pairs_;
};

// ELAS support matching of pixel (u, v) of view `from` (its patch static) along its epipolar line
// in view `to`: SAD of the four sample descriptors against the warped ones (nearest pixel), over
// every label; labels where a warped sample leaves the image or is dynamic in `to` are skipped.
// The best must beat the best more than 1 px of disparity away from it by the ratio
// support_threshold; the result is refined by a parabola through the costs of its neighbouring
// labels.
//
// The label scans have an SSE2 version (the four samples in the four lanes) that does the float
// operations of the portable one in the same order, so both give the same costs bit for bit: the
// positions add the same LabelTerms products and are rounded with the same rounding mode
// (cvRound and cvtps2dq both round to nearest even), the SAD is psadbw, and the bilinear sums of
// each sample are accumulated byte by byte in the same order (one lane per sample after a 4x4
// transpose).
class EpipolarMatcher {
 public:
  // The cost of a label where a sample is behind the camera, outside or dynamic: above any cost
  // (at most 4 * 16 * 16 * 255).
  static constexpr int kSkipped = std::numeric_limits<int>::max();

  EpipolarMatcher(const ArrayGeometry& geometry, const std::vector<ViewInput>& views,
                  const DepthOptions& options, const LabelTerms* terms)
      : geometry_(geometry),
        views_(views),
        options_(options),
        terms_(terms),
        costs_(static_cast<size_t>(options.labelCount())),
#if LFSLAM_SUPPORT_SSE2
        index_(4 * costs_.size()),
        fx_(options.sampling == Sampling::kBilinear ? 4 * costs_.size() : 0),
        fy_(fx_.size()),
        inside_(costs_.size()),
#endif
#if LFSLAM_SUPPORT_AVX2
        avx2_(avx2_allowed && __builtin_cpu_supports("avx2")),
#endif
        // Labels within 1 px of disparity of the best are not its competitors (with sub-pixel
        // steps nearest reads make them nearly equal to it).
        exclude_(std::max(1, static_cast<int>(std::ceil(1.0f / options.disp_step - 1e-4f)))) {
  }

  std::optional<float> match(int from, int to, int u, int v) {
    const ViewWarp& w = geometry_.warp(to, from);
    const ViewInput& src = views_[static_cast<size_t>(from)];
    const ViewInput& dst = views_[static_cast<size_t>(to)];
    Samples samples;
    for (size_t s = 0; s < kSampleOffsets.size(); ++s) {
      const float x = static_cast<float>(u + kSampleOffsets[s].x);
      const float y = static_cast<float>(v + kSampleOffsets[s].y);
      // w.A * cv::Vec3f(x, y, 1) in cv::Matx's operations (each row summed from 0), written out
      // because the generic product costs ~80 instructions here.
      samples.x[s] = 0.f + w.A(0, 0) * x + w.A(0, 1) * y + w.A(0, 2) * 1.f;
      samples.y[s] = 0.f + w.A(1, 0) * x + w.A(1, 1) * y + w.A(1, 2) * 1.f;
      samples.z[s] = 0.f + w.A(2, 0) * x + w.A(2, 1) * y + w.A(2, 2) * 1.f;
      samples.source[s] = src.descriptorAt(u + kSampleOffsets[s].x, v + kSampleOffsets[s].y);
    }
    if (options_.sampling == Sampling::kBilinear)
      scanBilinear(to, from, dst, samples);
    else
      scanNearest(to, from, dst, samples);
    const int labels = static_cast<int>(costs_.size());
    const int best = firstLeast(0, labels, labels, labels);
    if (best < 0) return std::nullopt;
    // The best more than exclude_ labels away from it.
    const int second =
        firstLeast(0, std::max(0, best - exclude_), std::min(labels, best + exclude_ + 1), labels);
    if (second < 0) return std::nullopt;  // Nothing to compare with: not distinctive.
    const float best_cost = static_cast<float>(costs_[static_cast<size_t>(best)]);
    if (!(best_cost <
          options_.support_threshold * static_cast<float>(costs_[static_cast<size_t>(second)])))
      return std::nullopt;
    float offset = 0;
    if (best > 0 && best + 1 < labels && costs_[static_cast<size_t>(best - 1)] != kSkipped &&
        costs_[static_cast<size_t>(best + 1)] != kSkipped) {
      const float lo = static_cast<float>(costs_[static_cast<size_t>(best - 1)]);
      const float hi = static_cast<float>(costs_[static_cast<size_t>(best + 1)]);
      const float curvature = lo - 2 * best_cost + hi;
      if (curvature > 0) offset = std::clamp(0.5f * (lo - hi) / curvature, -0.5f, 0.5f);
    }
    return options_.disp_min + (static_cast<float>(best) + offset) * options_.disp_step;
  }

  // The left-right check of match()'s `forward` result: the pixel found in `to` is matched back
  // into `from` and its disparity, transferred to `from`, must agree within lr_threshold.
  bool backChecked(int from, int to, int u, int v, float forward) {
    const cv::Point2f p(static_cast<float>(u), static_cast<float>(v));
    cv::Point2f found;
    const float d_to = geometry_.transferDisparity(to, from, p, forward, &found);
    if (!std::isfinite(d_to) || !std::isfinite(found.x) || !std::isfinite(found.y)) return false;
    const int uj = cvRound(found.x), vj = cvRound(found.y);
    if (!views_[static_cast<size_t>(to)].staticPatch(uj, vj)) return false;
    const std::optional<float> backward = match(to, from, uj, vj);
    if (!backward) return false;
    const float d_back = geometry_.transferDisparity(
        from, to, {static_cast<float>(uj), static_cast<float>(vj)}, *backward, nullptr);
    return std::abs(d_back - forward) <= options_.lr_threshold;
  }

  // The disparity of (u, v) of `from` from its side neighbours: the forward match() of a side
  // that passes backChecked(), or the mean of two that pass and agree within lr_threshold (two
  // that disagree: none).
  //
  // With `reach` (another view than the reference, whose point is only kept where it lands on a
  // dynamic reference pixel) the left-right checks are skipped where they cannot change whether
  // the point is kept: the final value is within lr_threshold of every side that passes, so a
  // side whose forward value cannot land within lr_threshold (DynamicReach::mayLand()) rejects
  // the point if it passes, and only matters if some other side can give a landing value. Such
  // points are dropped here instead of by the caller, which gets the same result otherwise.
  std::optional<float> matchNeighbours(int from, const std::array<int, 2>& neighbours, int u, int v,
                                       const DynamicReach* reach = nullptr) {
    std::array<std::optional<float>, 2> forward;
    for (size_t i = 0; i < 2; ++i)
      if (neighbours[i] >= 0) forward[i] = match(from, neighbours[i], u, v);
    std::array<bool, 2> passed = {false, false};
    if (reach) {
      std::array<bool, 2> lands = {false, false};
      for (size_t i = 0; i < 2; ++i)
        lands[i] = forward[i] && reach->mayLand(from, u, v, *forward[i] - options_.lr_threshold,
                                                *forward[i] + options_.lr_threshold);
      // The sides that can give a landing value first: none passes, nothing to keep.
      bool any_landing = false;
      for (size_t i = 0; i < 2; ++i) {
        if (!lands[i]) continue;
        passed[i] = backChecked(from, neighbours[i], u, v, *forward[i]);
        any_landing = any_landing || passed[i];
      }
      if (!any_landing) return std::nullopt;
      for (size_t i = 0; i < 2; ++i)
        if (forward[i] && !lands[i] && backChecked(from, neighbours[i], u, v, *forward[i]))
          return std::nullopt;  // Passes, and the final value would not land.
    } else {
      for (size_t i = 0; i < 2; ++i)
        passed[i] = forward[i] && backChecked(from, neighbours[i], u, v, *forward[i]);
    }
    if (passed[0] && passed[1]) {
      if (!(std::abs(*forward[0] - *forward[1]) <= options_.lr_threshold)) return std::nullopt;
      return 0.5f * (*forward[0] + *forward[1]);
    }
    if (passed[0]) return forward[0];
    if (passed[1]) return forward[1];
    return std::nullopt;
  }

 private:
  // The first label of least cost in [begin0, end0) then [begin1, end1), skipped labels aside
  // (-1: none).
  int firstLeast(int begin0, int end0, int begin1, int end1) const {
    const int least = std::min(leastCost(begin0, end0), leastCost(begin1, end1));
    if (least == kSkipped) return -1;
    const int* costs = costs_.data();
    const int* found = findCost(costs + begin0, costs + end0, least);
    if (found == costs + end0) found = findCost(costs + begin1, costs + end1, least);
    return static_cast<int>(found - costs);
  }
  const int* findCost(const int* first, const int* last, int cost) const {
#if LFSLAM_SUPPORT_AVX2
    if (avx2_) return findCostAvx2(first, last, cost);
#endif
    return std::find(first, last, cost);
  }
  int leastCost(int begin, int end) const {
#if LFSLAM_SUPPORT_AVX2
    if (avx2_) return leastCostAvx2(begin, end);
#endif
    const int* costs = costs_.data();
    int least = kSkipped;
    int l = begin;
#if LFSLAM_SUPPORT_SSE2
    if (end - l >= 4) {
      __m128i m = _mm_set1_epi32(kSkipped);
      for (; l + 4 <= end; l += 4) {
        const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(costs + l));
        const __m128i greater = _mm_cmpgt_epi32(m, v);
        m = _mm_or_si128(_mm_and_si128(greater, v), _mm_andnot_si128(greater, m));
      }
      alignas(16) int lanes[4];
      _mm_store_si128(reinterpret_cast<__m128i*>(lanes), m);
      least = std::min(std::min(lanes[0], lanes[1]), std::min(lanes[2], lanes[3]));
    }
#endif
    for (; l < end; ++l) least = std::min(least, costs[l]);
    return least;
  }

#if LFSLAM_SUPPORT_SSE2
  struct Warp4 {
    __m128 bx, by, bz;     // A p of the four samples.
    const float* dc;       // LabelTerms::of().
    __m128i width_biased;  // width ^ INT_MIN, for 0 <= x < width as one signed compare.
    __m128i height_biased;
    __m128i width;  // For madd: y * width.
  };
  Warp4 warp4(int to, int from, const ViewInput& dst, const Samples& s) const {
    const int biased_w = static_cast<int>(static_cast<unsigned>(dst.width) ^ 0x80000000u);
    const int biased_h = static_cast<int>(static_cast<unsigned>(dst.height) ^ 0x80000000u);
    return {_mm_load_ps(s.x),         _mm_load_ps(s.y),         _mm_load_ps(s.z),
            terms_->of(to, from),     _mm_set1_epi32(biased_w), _mm_set1_epi32(biased_h),
            _mm_set1_epi32(dst.width)};
  }

  // Pass 1 of the SSE2 scans, without branches: for every label the four samples' pixels in
  // `dst` (float operations of the portable scan, rounded to nearest even as cvRound does) as
  // indices y * width + x into index_, 0 for a sample behind the camera or outside so that reads
  // stay inside the images; inside_ 0xFF where all four are in front and inside, else 0; with
  // `unrounded` also the positions into fx_, fy_.
  void positions(const Warp4& k, bool unrounded) {
    const int labels = static_cast<int>(costs_.size());
    const Outputs out = outputs();
    for (int l = 0; l < labels; ++l) position(k, l, unrounded, out);
  }
  // Where positions() writes (locals, so that its byte stores do not make the compiler reload).
  struct Outputs {
    int* index;
    uint8_t* inside;
    float* fx;
    float* fy;
  };
  Outputs outputs() { return {index_.data(), inside_.data(), fx_.data(), fy_.data()}; }
  static void position(const Warp4& k, int l, bool unrounded, const Outputs& out) {
    const __m128i bias = _mm_set1_epi32(std::numeric_limits<int>::min());
    const float* dc = k.dc + 12 * static_cast<size_t>(l);
    const __m128 z = _mm_add_ps(k.bz, _mm_load_ps(dc + 8));
    const __m128 px = _mm_div_ps(_mm_add_ps(k.bx, _mm_load_ps(dc)), z);
    const __m128 py = _mm_div_ps(_mm_add_ps(k.by, _mm_load_ps(dc + 4)), z);
    const __m128i x = _mm_cvtps_epi32(px), y = _mm_cvtps_epi32(py);
    const __m128i ok =
        _mm_and_si128(_mm_and_si128(_mm_cmplt_epi32(_mm_xor_si128(x, bias), k.width_biased),
                                    _mm_cmplt_epi32(_mm_xor_si128(y, bias), k.height_biased)),
                      _mm_castps_si128(_mm_cmpgt_ps(z, _mm_setzero_ps())));
    _mm_store_si128(reinterpret_cast<__m128i*>(out.index + 4 * static_cast<size_t>(l)),
                    _mm_and_si128(ok, _mm_add_epi32(_mm_madd_epi16(y, k.width), x)));
    out.inside[l] = static_cast<uint8_t>(-static_cast<int>(_mm_movemask_epi8(ok) == 0xFFFF));
    if (unrounded) {
      _mm_store_ps(out.fx + 4 * static_cast<size_t>(l), px);
      _mm_store_ps(out.fy + 4 * static_cast<size_t>(l), py);
    }
  }
  // 0xFF when label l's samples are in front, inside and static (the masks are 0 or 255).
  unsigned validLabel(const ViewInput& dst, int l) const {
    const int* p = &index_[4 * static_cast<size_t>(l)];
    const uchar* m = dst.mask_data;
    return inside_[static_cast<size_t>(l)] & m[p[0]] & m[p[1]] & m[p[2]] & m[p[3]];
  }
#endif

#if LFSLAM_SUPPORT_AVX2
  // positions() two labels at a time (eight lanes: label l's samples, then label l + 1's), the
  // same operations lane by lane, except that a sample behind or outside gets the index of the
  // dynamic pixel after the mask (so no inside_ flags are needed).
  LFSLAM_TARGET_AVX2 void positionsAvx2(const Warp4& k, const float* pairs, int outside_index) {
    const int labels = static_cast<int>(costs_.size());
    int* index = index_.data();
    const __m256 bx = _mm256_set_m128(k.bx, k.bx), by = _mm256_set_m128(k.by, k.by);
    const __m256 bz = _mm256_set_m128(k.bz, k.bz);
    const __m256i width_biased = _mm256_set_m128i(k.width_biased, k.width_biased);
    const __m256i height_biased = _mm256_set_m128i(k.height_biased, k.height_biased);
    const __m256i width = _mm256_set_m128i(k.width, k.width);
    const __m256i bias = _mm256_set1_epi32(std::numeric_limits<int>::min());
    const __m256i outside = _mm256_set1_epi32(outside_index);
    int l = 0;
    for (; l + 2 <= labels; l += 2) {
      const float* dc = pairs + 12 * static_cast<size_t>(l);
      const __m256 z = _mm256_add_ps(bz, _mm256_loadu_ps(dc + 16));
      const __m256 px = _mm256_div_ps(_mm256_add_ps(bx, _mm256_loadu_ps(dc)), z);
      const __m256 py = _mm256_div_ps(_mm256_add_ps(by, _mm256_loadu_ps(dc + 8)), z);
      const __m256i x = _mm256_cvtps_epi32(px), y = _mm256_cvtps_epi32(py);
      const __m256i ok = _mm256_and_si256(
          _mm256_and_si256(_mm256_cmpgt_epi32(width_biased, _mm256_xor_si256(x, bias)),
                           _mm256_cmpgt_epi32(height_biased, _mm256_xor_si256(y, bias))),
          _mm256_castps_si256(_mm256_cmp_ps(z, _mm256_setzero_ps(), _CMP_GT_OQ)));
      const __m256i pixel = _mm256_add_epi32(_mm256_madd_epi16(y, width), x);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(index + 4 * static_cast<size_t>(l)),
                          _mm256_blendv_epi8(outside, pixel, ok));
    }
    if (l < labels) {  // An odd label count: the last one in four lanes.
      const float* dc = k.dc + 12 * static_cast<size_t>(l);
      const __m128 z = _mm_add_ps(k.bz, _mm_load_ps(dc + 8));
      const __m128 px = _mm_div_ps(_mm_add_ps(k.bx, _mm_load_ps(dc)), z);
      const __m128 py = _mm_div_ps(_mm_add_ps(k.by, _mm_load_ps(dc + 4)), z);
      const __m128i x = _mm_cvtps_epi32(px), y = _mm_cvtps_epi32(py);
      const __m128i ok = _mm_and_si128(
          _mm_and_si128(
              _mm_cmpgt_epi32(k.width_biased, _mm_xor_si128(x, _mm256_castsi256_si128(bias))),
              _mm_cmpgt_epi32(k.height_biased, _mm_xor_si128(y, _mm256_castsi256_si128(bias)))),
          _mm_castps_si128(_mm_cmpgt_ps(z, _mm_setzero_ps())));
      const __m128i pixel = _mm_add_epi32(_mm_madd_epi16(y, k.width), x);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(index + 4 * static_cast<size_t>(l)),
                       _mm_blendv_epi8(_mm256_castsi256_si128(outside), pixel, ok));
    }
  }

  // scanNearestSse2() with positionsAvx2(), its SAD pass compiled for AVX2 (three-operand forms).
  LFSLAM_TARGET_AVX2 void scanNearestAvx2(int to, int from, const ViewInput& dst,
                                          const Samples& s) {
    const int outside = dst.width * dst.height;
    positionsAvx2(warp4(to, from, dst, s), terms_->pairsOf(to, from), outside);
    __m128i source[4];
    for (int i = 0; i < 4; ++i)
      source[i] = _mm_loadu_si128(reinterpret_cast<const __m128i*>(s.source[i]));
    const int labels = static_cast<int>(costs_.size());
    const int* index = index_.data();
    const uchar* mask = dst.mask_data;
    const uchar* descriptors = dst.descriptors;
    int* costs = costs_.data();
    for (int l = 0; l < labels; ++l, index += 4) {
      if (!(mask[index[0]] & mask[index[1]] & mask[index[2]] & mask[index[3]])) {
        costs[l] = kSkipped;
        continue;
      }
      const __m128i sum = _mm_add_epi64(_mm_add_epi64(sadAt(source[0], descriptors, index[0]),
                                                      sadAt(source[1], descriptors, index[1])),
                                        _mm_add_epi64(sadAt(source[2], descriptors, index[2]),
                                                      sadAt(source[3], descriptors, index[3])));
      // The two halves' sums are below 2^32: adding their low words adds them.
      costs[l] = 16 * _mm_cvtsi128_si32(_mm_add_epi32(sum, _mm_unpackhi_epi64(sum, sum)));
    }
  }

  // std::find() eight labels at a time.
  LFSLAM_TARGET_AVX2 static const int* findCostAvx2(const int* first, const int* last, int cost) {
    const __m256i value = _mm256_set1_epi32(cost);
    for (; last - first >= 8; first += 8) {
      const __m256i equal =
          _mm256_cmpeq_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(first)), value);
      if (const int bits = _mm256_movemask_ps(_mm256_castsi256_ps(equal)))
        return first + __builtin_ctz(static_cast<unsigned>(bits));
    }
    return std::find(first, last, cost);
  }

  // leastCost() eight labels at a time (a last overlapping load covers the rest).
  LFSLAM_TARGET_AVX2 int leastCostAvx2(int begin, int end) const {
    const int* costs = costs_.data();
    if (end - begin < 8) {
      int least = kSkipped;
      for (int l = begin; l < end; ++l) least = std::min(least, costs[l]);
      return least;
    }
    __m256i m = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(costs + end - 8));
    for (int l = begin; l + 8 <= end; l += 8)
      m = _mm256_min_epi32(m, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(costs + l)));
    __m128i h = _mm_min_epi32(_mm256_castsi256_si128(m), _mm256_extracti128_si256(m, 1));
    h = _mm_min_epi32(h, _mm_shuffle_epi32(h, _MM_SHUFFLE(1, 0, 3, 2)));
    h = _mm_min_epi32(h, _mm_shuffle_epi32(h, _MM_SHUFFLE(2, 3, 0, 1)));
    return _mm_cvtsi128_si32(h);
  }
#endif

  // The SAD costs of all labels into costs_ (kSkipped: a sample behind, outside or dynamic).
  void scanNearest(int to, int from, const ViewInput& dst, const Samples& s) {
#if LFSLAM_SUPPORT_AVX2
    if (dst.simd && avx2_) return scanNearestAvx2(to, from, dst, s);
#endif
#if LFSLAM_SUPPORT_SSE2
    if (dst.simd) return scanNearestSse2(to, from, dst, s);
#endif
    const int labels = static_cast<int>(costs_.size());
    const float* dc = terms_->of(to, from);
    for (int l = 0; l < labels; ++l, dc += 12) {
      int cost = 0;
      for (size_t i = 0; i < 4 && cost != kSkipped; ++i) {
        const float z = s.z[i] + dc[8];
        if (!(z > 0)) {
          cost = kSkipped;
          break;
        }
        const int x = cvRound((s.x[i] + dc[0]) / z), y = cvRound((s.y[i] + dc[4]) / z);
        if (!dst.isStatic(x, y)) {
          cost = kSkipped;
          break;
        }
        cost += 16 * sad16(s.source[i], dst.descriptorAt(x, y));
      }
      costs_[static_cast<size_t>(l)] = cost;
    }
  }

  // scanNearest() with bilinear reads: the sample's cost is round(16 * sum |bilinear - source|)
  // over its bytes (float), for labels whose nearest pixels pass the same checks.
  void scanBilinear(int to, int from, const ViewInput& dst, const Samples& s) {
#if LFSLAM_SUPPORT_SSE2
    if (dst.simd) return scanBilinearSse2(to, from, dst, s);
#endif
    const int labels = static_cast<int>(costs_.size());
    const float* dc = terms_->of(to, from);
    for (int l = 0; l < labels; ++l, dc += 12) {
      int cost = 0;
      for (size_t i = 0; i < 4 && cost != kSkipped; ++i) {
        const float z = s.z[i] + dc[8];
        if (!(z > 0)) {
          cost = kSkipped;
          break;
        }
        const float fx = (s.x[i] + dc[0]) / z, fy = (s.y[i] + dc[4]) / z;
        if (!dst.isStatic(cvRound(fx), cvRound(fy))) {
          cost = kSkipped;
          break;
        }
        const BilinearTap t = bilinearTap(dst, fx, fy);
        const uchar* a = dst.descriptorAt(t.x0, t.y0);
        const uchar* b = dst.descriptorAt(t.x0 + 1, t.y0);
        const uchar* c = dst.descriptorAt(t.x0, t.y0 + 1);
        const uchar* e = dst.descriptorAt(t.x0 + 1, t.y0 + 1);
        float sum = 0;
        for (int j = 0; j < kDescriptorBytes; ++j) {
          const float value = (1 - t.ay) * ((1 - t.ax) * a[j] + t.ax * b[j]) +
                              t.ay * ((1 - t.ax) * c[j] + t.ax * e[j]);
          sum += std::abs(value - s.source[i][j]);
        }
        cost += static_cast<int>(std::lround(16 * sum));
      }
      costs_[static_cast<size_t>(l)] = cost;
    }
  }

#if LFSLAM_SUPPORT_SSE2
  // Two passes without branches, so that the labels' long dependency chains (division, then the
  // reads) overlap: positions(), then the mask reads and SADs (psadbw).
  void scanNearestSse2(int to, int from, const ViewInput& dst, const Samples& s) {
    positions(warp4(to, from, dst, s), false);
    __m128i source[4];
    for (int i = 0; i < 4; ++i)
      source[i] = _mm_loadu_si128(reinterpret_cast<const __m128i*>(s.source[i]));
    auto sad = [&](int i, int pixel) {
      const uchar* p = dst.descriptors + static_cast<size_t>(pixel) * kDescriptorBytes;
      return _mm_sad_epu8(source[i], _mm_load_si128(reinterpret_cast<const __m128i*>(p)));
    };
    const int labels = static_cast<int>(costs_.size());
    const int* index = index_.data();
    int* costs = costs_.data();
    for (int l = 0; l < labels; ++l, index += 4) {
      const bool valid = validLabel(dst, l) != 0;
      const __m128i sum = _mm_add_epi64(_mm_add_epi64(sad(0, index[0]), sad(1, index[1])),
                                        _mm_add_epi64(sad(2, index[2]), sad(3, index[3])));
      const int cost =
          16 * (_mm_cvtsi128_si32(sum) + _mm_cvtsi128_si32(_mm_unpackhi_epi64(sum, sum)));
      costs[l] = valid ? cost : kSkipped;
    }
  }

  void scanBilinearSse2(int to, int from, const ViewInput& dst, const Samples& s) {
    positions(warp4(to, from, dst, s), true);
    __m128 source[4][4];
    for (int i = 0; i < 4; ++i) bytesToFloats(s.source[i], source[i]);
    const __m128 sign = _mm_set1_ps(-0.f);
    alignas(16) float sums[4];
    // Each sample's four taps as floats, kept while its top-left pixel stays (sub-pixel steps).
    struct Taps {
      const uchar* top_left = nullptr;
      __m128 a[4], b[4], c[4], e[4];
    };
    Taps taps[4];
    const int labels = static_cast<int>(costs_.size());
    for (int l = 0; l < labels; ++l) {
      int& cost = costs_[static_cast<size_t>(l)];
      cost = kSkipped;
      if (!validLabel(dst, l)) continue;
      // terms[q][i]: |bilinear - source| of bytes 4q..4q+3 of sample i.
      __m128 terms[4][4];
      for (int i = 0; i < 4; ++i) {
        const size_t at = 4 * static_cast<size_t>(l) + static_cast<size_t>(i);
        const BilinearTap t = bilinearTap(dst, fx_[at], fy_[at]);
        const __m128 wx1 = _mm_set1_ps(1 - t.ax), wx = _mm_set1_ps(t.ax);
        const __m128 wy1 = _mm_set1_ps(1 - t.ay), wy = _mm_set1_ps(t.ay);
        Taps& tap = taps[i];
        const uchar* top_left = dst.descriptorAt(t.x0, t.y0);
        if (top_left != tap.top_left) {
          tap.top_left = top_left;
          bytesToFloats(top_left, tap.a);
          bytesToFloats(top_left + kDescriptorBytes, tap.b);
          bytesToFloats(top_left + dst.row_bytes, tap.c);
          bytesToFloats(top_left + dst.row_bytes + kDescriptorBytes, tap.e);
        }
        for (int q = 0; q < 4; ++q) {
          const __m128 top = _mm_add_ps(_mm_mul_ps(wx1, tap.a[q]), _mm_mul_ps(wx, tap.b[q]));
          const __m128 bottom = _mm_add_ps(_mm_mul_ps(wx1, tap.c[q]), _mm_mul_ps(wx, tap.e[q]));
          const __m128 value = _mm_add_ps(_mm_mul_ps(wy1, top), _mm_mul_ps(wy, bottom));
          terms[q][i] = _mm_andnot_ps(sign, _mm_sub_ps(value, source[i][q]));
        }
      }
      // One lane per sample: add its bytes' terms in byte order, as the portable loop does.
      __m128 sum = _mm_setzero_ps();
      for (int q = 0; q < 4; ++q) {
        _MM_TRANSPOSE4_PS(terms[q][0], terms[q][1], terms[q][2], terms[q][3]);
        for (int j = 0; j < 4; ++j) sum = _mm_add_ps(sum, terms[q][j]);
      }
      _mm_store_ps(sums, sum);
      cost = 0;
      for (int i = 0; i < 4; ++i) cost += static_cast<int>(std::lround(16 * sums[i]));
    }
  }
#endif

  const ArrayGeometry& geometry_;
  const std::vector<ViewInput>& views_;
  const DepthOptions& options_;
  const LabelTerms* terms_;
  std::vector<int> costs_;  // Per label, kSkipped where skipped.
#if LFSLAM_SUPPORT_SSE2
  // positions(): per label and sample.
  std::vector<int, AlignedAllocator<int>> index_;
  std::vector<float, AlignedAllocator<float>> fx_, fy_;
  std::vector<uint8_t> inside_;  // Per label.
#endif
#if LFSLAM_SUPPORT_AVX2
  bool avx2_;  // The CPU has AVX2.
#endif
  int exclude_;
};

// Grid candidates of view `view` that are static with their samples and textured enough.
bool isCandidate(const ViewInput& view, int u, int v, const DepthOptions& options) {
  return view.staticPatch(u, v) &&
         descriptorTexture(view.descriptorAt(u, v)) >= options.support_texture;
}

// The candidate rows of a height-row view.
std::vector<int> candidateRows(int height, const DepthOptions& options) {
  std::vector<int> rows;
  for (int v = 0; v < height; v += options.candidate_stepsize)
    if (v >= kSampleReach && v < height - kSampleReach) rows.push_back(v);
  return rows;
}

// Corners and points along the image border with the disparity of the nearest support point, so
// that the triangulation covers the whole image (ELAS adds the four corners).
void addBorderPoints(std::vector<SupportPoint>& points, int width, int height,
                     const DepthOptions& options) {
  if (points.empty()) return;
  const float right = static_cast<float>(width - 1), bottom = static_cast<float>(height - 1);
  // The corners only: one segment per edge.
  const float spacing =
      options.support_border_cells > 0
          ? static_cast<float>(options.support_border_cells * options.candidate_stepsize)
          : std::numeric_limits<float>::infinity();
  std::vector<cv::Point2f> border;
  // Each edge from its first corner up to, not including, the next (where the next edge starts).
  auto along = [&](cv::Point2f a, cv::Point2f b) {
    const float length = static_cast<float>(cv::norm(b - a));
    const int segments =
        std::isfinite(spacing) ? std::max(1, static_cast<int>(std::ceil(length / spacing))) : 1;
    for (int i = 0; i < segments; ++i)
      border.push_back(a + (b - a) * (static_cast<float>(i) / static_cast<float>(segments)));
  };
  along({0, 0}, {right, 0});
  along({right, 0}, {right, bottom});
  along({right, bottom}, {0, bottom});
  along({0, bottom}, {0, 0});
  const size_t interior = points.size();
  for (const cv::Point2f& b : border) {
    if (std::any_of(points.begin() + static_cast<long>(interior), points.end(),
                    [&](const SupportPoint& p) { return p.u == b.x && p.v == b.y; }))
      continue;
    float best_distance = std::numeric_limits<float>::infinity(), d = 0;
    for (size_t i = 0; i < interior; ++i) {
      const float du = points[i].u - b.x, dv = points[i].v - b.y;
      const float dist = du * du + dv * dv;
      if (dist < best_distance) {
        best_distance = dist;
        d = points[i].d;
      }
    }
    points.push_back({b.x, b.y, d, SupportSource::kCorner});
  }
}

}  // namespace

void allowSupportPointAvx2(bool allowed) { avx2_allowed = allowed; }

void checkDepthInputs(const ArrayGeometry& geometry,
                      const std::vector<DescriptorImage>& descriptors,
                      const std::vector<cv::Mat>& static_masks) {
  const size_t K = static_cast<size_t>(geometry.viewCount());
  if (descriptors.size() != K)
    throw std::invalid_argument("expected " + std::to_string(K) + " descriptor images, got " +
                                std::to_string(descriptors.size()));
  if (static_masks.size() != K)
    throw std::invalid_argument("expected " + std::to_string(K) + " static masks, got " +
                                std::to_string(static_masks.size()));
  for (size_t k = 0; k < K; ++k) {
    const cv::Size size = geometry.size(static_cast<int>(k));
    const std::string view = "view " + std::to_string(k);
    const cv::Mat& mask = static_masks[k];
    if (mask.type() != CV_8UC1 || mask.size() != size)
      throw std::invalid_argument(view + ": the static mask must be CV_8UC1 of " +
                                  std::to_string(size.width) + "x" + std::to_string(size.height));
    const DescriptorImage& d = descriptors[k];
    if (d.empty()) {
      if (cv::countNonZero(mask) > 0)
        throw std::invalid_argument(view + ": no descriptors but static pixels in its mask");
      continue;
    }
    if (d.type() != CV_8UC(kDescriptorBytes) || d.size() != size)
      throw std::invalid_argument(view + ": the descriptor image must be CV_8UC(16) of " +
                                  std::to_string(size.width) + "x" + std::to_string(size.height));
  }
}

namespace {

// The depth-edge step of filterSupportPoints(): a point matched beside a nearer surface often
// takes that surface's disparity (the descriptors' footprint spans both), and the triangulation
// carries it into the regions behind people, which have no points of their own. Drops the points
// near people (of kOtherViews, or with one of those within the radius) that have another point
// within kEdgeRadiusCells cells differing by more than `threshold` px; the planes of the points
// farther from the edge span it instead. Without people (no kOtherViews point) nothing changes.
std::vector<SupportPoint> dropDepthEdgePoints(const std::vector<SupportPoint>& points,
                                              float threshold, float step) {
  // Points bucketed by cell of kEdgeRadiusCells * step px: the radius is within the 3 x 3
  // buckets around a point's own.
  const float bucket = static_cast<float>(kEdgeRadiusCells) * step;
  std::map<std::pair<long long, long long>, std::vector<size_t>> buckets;
  auto bucketOf = [&](const SupportPoint& p) {
    return std::make_pair(static_cast<long long>(std::floor(p.u / bucket)),
                          static_cast<long long>(std::floor(p.v / bucket)));
  };
  for (size_t i = 0; i < points.size(); ++i) buckets[bucketOf(points[i])].push_back(i);
  std::vector<SupportPoint> out;
  out.reserve(points.size());
  for (const SupportPoint& p : points) {
    const auto [bu, bv] = bucketOf(p);
    bool edge = false, near_people = p.source == SupportSource::kOtherViews;
    for (long long v = bv - 1; v <= bv + 1; ++v)
      for (long long u = bu - 1; u <= bu + 1; ++u) {
        const auto it = buckets.find({u, v});
        if (it == buckets.end()) continue;
        for (const size_t j : it->second) {
          const SupportPoint& q = points[j];
          const float du = q.u - p.u, dv = q.v - p.v;
          if (du * du + dv * dv > bucket * bucket) continue;
          edge = edge || std::abs(q.d - p.d) > threshold;
          near_people = near_people || q.source == SupportSource::kOtherViews;
        }
      }
    if (!(edge && near_people)) out.push_back(p);
  }
  return out;
}

}  // namespace

std::vector<SupportPoint> filterSupportPoints(std::vector<SupportPoint> points,
                                              const DepthOptions& options,
                                              SupportPointSet* counts) {
  const float step = static_cast<float>(options.candidate_stepsize);
  struct Cell {
    long long u, v;
  };
  auto cellOf = [&](const SupportPoint& p) {
    return Cell{std::llround(p.u / step), std::llround(p.v / step)};
  };
  std::vector<SupportPoint> corners;
  std::vector<SupportPoint> kept;
  std::erase_if(points, [&](const SupportPoint& p) {
    if (p.source == SupportSource::kCorner) corners.push_back(p);
    return p.source == SupportSource::kCorner || !std::isfinite(p.u) || !std::isfinite(p.v) ||
           !std::isfinite(p.d);
  });

  // Duplicates: group by cell; within a cell reference points first, then by disparity.
  // The cells once, not per comparison.
  std::vector<Cell> cells(points.size());
  std::vector<size_t> order(points.size());
  for (size_t i = 0; i < order.size(); ++i) {
    order[i] = i;
    cells[i] = cellOf(points[i]);
  }
  auto key = [&](size_t i) {
    return std::make_tuple(cells[i].v, cells[i].u, points[i].source != SupportSource::kReference,
                           points[i].d);
  };
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return key(a) < key(b); });
  int duplicates = 0;
  for (size_t begin = 0; begin < order.size();) {
    const Cell c = cells[order[begin]];
    size_t end = begin;
    while (end < order.size() && cells[order[end]].u == c.u && cells[order[end]].v == c.v) ++end;
    size_t others_begin = begin;
    while (others_begin < end && points[order[others_begin]].source == SupportSource::kReference)
      kept.push_back(points[order[others_begin++]]);
    const size_t others = end - others_begin;
    if (others > 0) {
      if (others_begin > begin) {
        duplicates += static_cast<int>(others);  // The reference saw this cell itself.
      } else {
        kept.push_back(points[order[others_begin + (others - 1) / 2]]);  // Sorted by d: median.
        duplicates += static_cast<int>(others - 1);
      }
    }
    begin = end;
  }

  // Consistency (ELAS): count agreeing points in the window of cells, the point itself included.
  std::vector<SupportPoint> consistent;
  if (!kept.empty()) {
    long long min_u = std::numeric_limits<long long>::max(), min_v = min_u;
    long long max_u = std::numeric_limits<long long>::min(), max_v = max_u;
    for (const SupportPoint& p : kept) {
      const Cell c = cellOf(p);
      min_u = std::min(min_u, c.u), max_u = std::max(max_u, c.u);
      min_v = std::min(min_v, c.v), max_v = std::max(max_v, c.v);
    }
    const long long cols = max_u - min_u + 1, rows = max_v - min_v + 1;
    auto cellIndex = [&](const Cell& c) {
      return static_cast<size_t>((c.v - min_v) * cols + (c.u - min_u));
    };
    // The disparities sorted by cell (counting sort), so that the cells of a window row are one
    // run of them: first[c] is where cell c's run starts.
    std::vector<Cell> kept_cells(kept.size());
    std::vector<int> first(static_cast<size_t>(cols * rows) + 1, 0);
    for (size_t i = 0; i < kept.size(); ++i) {
      kept_cells[i] = cellOf(kept[i]);
      ++first[cellIndex(kept_cells[i]) + 1];
    }
    for (size_t c = 1; c < first.size(); ++c) first[c] += first[c - 1];
    std::vector<float> by_cell(kept.size());
    std::vector<int> fill(first.begin(), first.end() - 1);
    for (size_t i = 0; i < kept.size(); ++i)
      by_cell[static_cast<size_t>(fill[cellIndex(kept_cells[i])]++)] = kept[i].d;
    const long long window = options.incon_window_size;
    const float threshold = static_cast<float>(options.incon_threshold);
    // Points in parallel (each reads only the runs), kept in their order.
    std::vector<uint8_t> is_consistent(kept.size(), 0);
    cv::parallel_for_(
        cv::Range(0, static_cast<int>(kept.size())),
        [&](const cv::Range& range) {
          for (int i = range.start; i < range.end; ++i) {
            const float d = kept[static_cast<size_t>(i)].d;
            const Cell c = kept_cells[static_cast<size_t>(i)];
            const long long u0 = std::max(min_u, c.u - window), u1 = std::min(max_u, c.u + window);
            int support = 0;
            for (long long v = std::max(min_v, c.v - window); v <= std::min(max_v, c.v + window);
                 ++v) {
              const int end = first[cellIndex({u1, v}) + 1];
              for (int j = first[cellIndex({u0, v})]; j < end; ++j)
                if (std::abs(by_cell[static_cast<size_t>(j)] - d) <= threshold) ++support;
            }
            is_consistent[static_cast<size_t>(i)] = support >= options.incon_min_support;
          }
        },
        8);
    for (size_t i = 0; i < kept.size(); ++i)
      if (is_consistent[i]) consistent.push_back(kept[i]);
  }
  const size_t before_edges = consistent.size();
  if (options.support_edge_threshold > 0)
    consistent = dropDepthEdgePoints(consistent, options.support_edge_threshold, step);
  if (counts) {
    counts->removed_duplicate += duplicates;
    counts->removed_inconsistent += static_cast<int>(kept.size() - before_edges);
    counts->removed_at_edges += static_cast<int>(before_edges - consistent.size());
  }
  consistent.insert(consistent.end(), corners.begin(), corners.end());
  return consistent;
}

SupportPointSet findSupportPoints(const ArrayGeometry& geometry,
                                  const std::vector<DescriptorImage>& descriptors,
                                  const std::vector<cv::Mat>& static_masks,
                                  const DepthOptions& options) {
  options.validate();
  checkDepthInputs(geometry, descriptors, static_masks);
  const std::vector<ViewInput> views = viewInputs(geometry, descriptors, static_masks);
  const int ref = geometry.referenceView();
  const ViewInput& reference = views[static_cast<size_t>(ref)];
  SupportPointSet set;

  // The views whose grids are matched: the reference, then the other views, which only help
  // where the reference has dynamic pixels.
  struct Pass {
    int view;
    std::array<int, 2> neighbours;
  };
  std::vector<Pass> passes;
  if (reference.usable) passes.push_back({ref, sideNeighbours(geometry, views, ref, -1)});
  const bool reference_has_dynamic =
      cv::countNonZero(reference.mask) < static_cast<int>(reference.mask.total());
  if (options.support_from_other_views && reference_has_dynamic) {
    for (int i = 0; i < geometry.viewCount(); ++i) {
      if (i == ref || !views[static_cast<size_t>(i)].usable) continue;
      const std::array<int, 2> neighbours = sideNeighbours(geometry, views, i, ref);
      if (neighbours[0] >= 0 || neighbours[1] >= 0) passes.push_back({i, neighbours});
    }
  }
  std::optional<DynamicReach> reach;
  if (!passes.empty() && passes.back().view != ref) reach.emplace(geometry, reference, options);

  // All passes' candidate rows in one parallel loop (rows are independent, so there is no
  // barrier per view); the rows' points are concatenated in pass and row order, so the result
  // does not depend on the threads.
  struct Row {
    int pass, v;
  };
  std::vector<Row> rows;
  for (size_t p = 0; p < passes.size(); ++p)
    for (const int v : candidateRows(views[static_cast<size_t>(passes[p].view)].height, options))
      rows.push_back({static_cast<int>(p), v});
  std::vector<std::vector<SupportPoint>> per_row(rows.size());
  std::vector<std::pair<int, std::array<int, 2>>> neighbours;
  for (const Pass& pass : passes) neighbours.emplace_back(pass.view, pass.neighbours);
  const LabelTerms terms(geometry, options, neighbours);
  std::atomic<int> tried{0};
  const int step = options.candidate_stepsize;
  cv::parallel_for_(cv::Range(0, static_cast<int>(rows.size())), [&](const cv::Range& range) {
    EpipolarMatcher matcher(geometry, views, options, &terms);
    int tried_here = 0;
    for (int r = range.start; r < range.end; ++r) {
      const Pass& pass = passes[static_cast<size_t>(rows[static_cast<size_t>(r)].pass)];
      const int i = pass.view, v = rows[static_cast<size_t>(r)].v;
      const ViewInput& view = views[static_cast<size_t>(i)];
      std::vector<SupportPoint>& out = per_row[static_cast<size_t>(r)];
      for (int u = 0; u < view.width; u += step) {
        if (u < kSampleReach || u >= view.width - kSampleReach || !isCandidate(view, u, v, options))
          continue;
        if (i == ref) {
          ++tried_here;
          if (const std::optional<float> d = matcher.matchNeighbours(ref, pass.neighbours, u, v))
            out.push_back(
                {static_cast<float>(u), static_cast<float>(v), *d, SupportSource::kReference});
          continue;
        }
        if (!reach->reaches(i, u, v)) continue;
        const std::optional<float> d = matcher.matchNeighbours(i, pass.neighbours, u, v, &*reach);
        if (!d) continue;
        cv::Point2f p;
        const float d_ref = geometry.transferDisparity(
            ref, i, {static_cast<float>(u), static_cast<float>(v)}, *d, &p);
        if (!std::isfinite(d_ref) || !std::isfinite(p.x) || !std::isfinite(p.y)) continue;
        const int x = cvRound(p.x), y = cvRound(p.y);
        if (x < 0 || y < 0 || x >= reference.width || y >= reference.height ||
            reference.staticInside(x, y))
          continue;
        out.push_back({p.x, p.y, d_ref, SupportSource::kOtherViews});
      }
    }
    tried += tried_here;
  });
  set.candidates = tried;
  std::vector<SupportPoint> points;
  for (auto& row : per_row) points.insert(points.end(), row.begin(), row.end());

  set.points = filterSupportPoints(std::move(points), options, &set);
  for (const SupportPoint& p : set.points) {
    if (p.source == SupportSource::kReference) ++set.from_reference;
    if (p.source == SupportSource::kOtherViews) ++set.from_other_views;
  }
  addBorderPoints(set.points, reference.width, reference.height, options);
  return set;
}

}  // namespace lfslam
