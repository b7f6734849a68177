// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/depth/dense_matcher.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <opencv2/core/utility.hpp>

#include "dense_matcher_cl.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#define LFSLAM_DENSE_SSE2 1
#else
#define LFSLAM_DENSE_SSE2 0
#endif

// The float expressions below are repeated operation for operation by dense_matcher.cl; this
// file is built with -ffp-contract=off (pipeline/depth/CMakeLists.txt) so that no multiply-add
// is fused here either.

namespace lfslam {
namespace {

constexpr int kBytes = kDescriptorBytes;
constexpr uchar kStatic = 255;

std::string viewName(int k) { return "view " + std::to_string(k); }

// Throws std::invalid_argument for inputs that do not fit the geometry or the options.
void checkInputs(const ArrayGeometry& geometry, const std::vector<DescriptorImage>& descriptors,
                 const std::vector<cv::Mat>& static_masks, const DisparityPrior& prior,
                 const DepthOptions& options) {
  options.validate();
  const int K = geometry.viewCount();
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("dense matching: " + what);
  };
  if (K > kMaxDenseViews) {
    fail(std::to_string(K) + " views, at most " + std::to_string(kMaxDenseViews) + " supported");
  }
  if (static_cast<int>(descriptors.size()) != K || static_cast<int>(static_masks.size()) != K) {
    fail(std::to_string(descriptors.size()) + " descriptor images and " +
         std::to_string(static_masks.size()) + " static masks for " + std::to_string(K) + " views");
  }
  for (int k = 0; k < K; ++k) {
    const cv::Size size = geometry.size(k);
    const cv::Mat& mask = static_masks[static_cast<size_t>(k)];
    const cv::Mat& desc = descriptors[static_cast<size_t>(k)];
    if (mask.type() != CV_8UC1 || mask.size() != size) {
      fail("the static mask of " + viewName(k) + " must be CV_8UC1 " + std::to_string(size.width) +
           "x" + std::to_string(size.height));
    }
    if (desc.empty()) {
      if (cv::countNonZero(mask) != 0) {
        fail("the descriptors of " + viewName(k) + " are empty but its mask has static pixels");
      }
    } else if (desc.type() != CV_8UC(kBytes) || desc.size() != size) {
      fail("the descriptors of " + viewName(k) + " must be CV_8UC(16) " +
           std::to_string(size.width) + "x" + std::to_string(size.height));
    }
  }
  const cv::Size ref_size = geometry.size(geometry.referenceView());
  if (prior.mean.type() != CV_32FC1 || prior.mean.size() != ref_size) {
    fail("the prior's mean must be CV_32FC1 of the reference size");
  }
  if (prior.grid_cols < 0 || prior.grid_rows < 0) fail("negative prior grid size");
  const int cells = prior.grid_cols * prior.grid_rows;
  if (cells > 0 ? prior.grid.type() != CV_16SC1 || prior.grid.rows != cells ||
                      prior.grid.cols != 1 + kMaxGridCandidates
                : !prior.grid.empty()) {
    fail("the prior's grid must be CV_16SC1 with grid_rows * grid_cols rows and " +
         std::to_string(1 + kMaxGridCandidates) + " columns");
  }
}

// max(ceil(sigma * sradius), 2) px, as a float for both matchers.
float candidateRadius(const DepthOptions& o) {
  return static_cast<float>(std::max(static_cast<int>(std::ceil(o.sigma * o.sradius)), 2));
}

// Every how many pixels (in u and in v) the matchers match: 2 with subsampling.
int matchStep(const DepthOptions& o) { return o.subsampling ? kSubsamplingStep : 1; }

// With subsampling, the pixels that were not matched (u or v odd): the bilinear interpolation of
// the (up to) four matched pixels around them where all four are valid and within
// kSubsamplingAgreement px of each other (a smooth surface), else the value and rays of the
// matched pixel at (u & ~1, v & ~1) (across a depth edge, no mixed disparity). At the last row
// or column of an even size the missing neighbours are the matched pixel itself.
void interpolateSubsampled(DenseDisparity& out) {
  cv::Mat& disparity = out.disparity;
  const int width = disparity.cols, height = disparity.rows;
  const int last_u = (width - 1) & ~1, last_v = (height - 1) & ~1;  // last matched column, row
  cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      const int v0 = v & ~1, v1 = std::min(v0 + 2, last_v);
      const float fy = v == v0 ? 0.0f : 0.5f;
      const float* top = disparity.ptr<float>(v0);
      const float* bottom = disparity.ptr<float>(v1);
      const uchar* top_rays = out.rays.ptr<uchar>(v0);
      float* row = disparity.ptr<float>(v);
      uchar* rays = out.rays.ptr<uchar>(v);
      for (int u = v == v0 ? 1 : 0; u < width; u += v == v0 ? 2 : 1) {
        const int u0 = u & ~1, u1 = std::min(u0 + 2, last_u);
        const float fx = u == u0 ? 0.0f : 0.5f;
        const float a = top[u0], b = top[u1], c = bottom[u0], e = bottom[u1];
        const float low = std::min(std::min(a, b), std::min(c, e));
        const float high = std::max(std::max(a, b), std::max(c, e));
        rays[u] = top_rays[u0];
        if (low >= 0 && high - low <= kSubsamplingAgreement)
          row[u] = (a + fx * (b - a)) + fy * ((c + fx * (e - c)) - (a + fx * (b - a)));
        else
          row[u] = a;
      }
    }
  });
}

// The window of labels within `radius` of mu, clipped to [0, labels); empty: lo > hi.
void windowLabels(float mu, float radius, const DepthOptions& o, int labels, int& lo, int& hi) {
  lo = 0;
  hi = -1;
  if (!std::isfinite(mu)) return;
  const float lo_f = std::max(std::ceil((mu - radius - o.disp_min) / o.disp_step), 0.0f);
  const float hi_f = std::min(std::floor((mu + radius - o.disp_min) / o.disp_step),
                              static_cast<float>(labels - 1));
  if (lo_f <= hi_f) {
    lo = static_cast<int>(lo_f);
    hi = static_cast<int>(hi_f);
  }
}

// std::round(a) for a >= 0 (or NaN) without the libm call: the fraction a - trunc(a) is exact;
// from 2^23 on every float is an integer.
inline float roundNonNegative(float a) {
  if (!(a < 8388608.0f)) return a;
  const float t = static_cast<float>(static_cast<int>(a));
  return a - t >= 0.5f ? t + 1.0f : t;
}

// Index into the prior table of a disparity delta px from the plane.
int priorIndex(float delta, int table_size) {
  const float q = roundNonNegative(std::fabs(delta) * static_cast<float>(kPriorTableStepsPerPx));
  return q < static_cast<float>(table_size - 1) ? static_cast<int>(q) : table_size - 1;
}

// The halves of the array (dense_matcher.h): bit 0 the left, bit 1 the right.
constexpr unsigned kLeftHalf = 1u, kRightHalf = 2u;

// The halves view k belongs to: by the sign of its offset along the array from the reference;
// the reference (and a view beside it across the array) in both.
unsigned halvesOf(const ArrayGeometry& geometry, int k) {
  const double offset = geometry.offset(k) - geometry.offset(geometry.referenceView());
  constexpr double kBeside = 1e-3;  // units of the unit baseline
  return offset < -kBeside ? kLeftHalf : offset > kBeside ? kRightHalf : kLeftHalf | kRightHalf;
}

// One view as the CPU matcher reads it.
struct View {
  const uchar* desc = nullptr;
  size_t desc_step = 0;
  const uchar* mask = nullptr;
  size_t mask_step = 0;
  int width = 0, height = 0;
  float max_x = 0, max_y = 0;  // (float)(width - 1), (float)(height - 1)
  cv::Vec3f c;                 // the warp's d-term from the reference
  unsigned halves = 0;         // kLeftHalf | kRightHalf: the halves the view belongs to
  bool fixed = false;          // c == 0 (the reference): its ray is the same at every d
};

// A static ray of a view at disparity d: its position and nearest pixel.
struct Ray {
  float x, y;
  int nx, ny;
};

// Whether view `w`'s ray counts at disparity d. `base` is A p of the warp from the reference
// ((A00 u + A01 v) + A02 and so on), so x, y are exactly ViewWarp::apply(u, v, d).
inline bool staticRay(const View& w, const float* base, float d, Ray& r) {
  const float hx = base[0] + d * w.c[0];
  const float hy = base[1] + d * w.c[1];
  const float hz = base[2] + d * w.c[2];
  if (!(hz > 0.0f)) return false;  // behind view k
  r.x = hx / hz;
  r.y = hy / hz;
  const float rx = std::floor(r.x + 0.5f), ry = std::floor(r.y + 0.5f);
  if (!(rx >= 0.0f && rx <= w.max_x && ry >= 0.0f && ry <= w.max_y)) return false;
  r.nx = static_cast<int>(rx);
  r.ny = static_cast<int>(ry);
  return w.mask[static_cast<size_t>(r.ny) * w.mask_step + static_cast<size_t>(r.nx)] == kStatic;
}

// The views whose rays move with d, side by side (lane j is view view[j]) so that castRays()
// warps four at a time. Lanes past `count` keep c = 0 and a zero base: hz = 0 never counts.
struct MovingLanes {
  int count = 0;
  int view[kMaxDenseViews] = {};
  alignas(16) float cx[kMaxDenseViews] = {}, cy[kMaxDenseViews] = {}, cz[kMaxDenseViews] = {};
  alignas(16) float width[kMaxDenseViews] = {}, height[kMaxDenseViews] = {};  // (float) size
  // The lanes' masks, their row steps, and per group of four lanes the view bits of each
  // 4-bit set of its lanes. With row_offsets (every moving view's ny * step fits 32 bits),
  // castRays() computes the mask offsets four at a time.
  const uchar* mask[kMaxDenseViews] = {};
  alignas(16) int mask_step[kMaxDenseViews] = {};
  unsigned view_bits[kMaxDenseViews / 4][16] = {};
  int offset_groups_end = 0;  // with row_offsets, the lanes of the full groups; else 0
  // The warps' A columns 0 and 2 by row (x, y, z), for the lanes' A p (column 1 per image row).
  alignas(16) float a0[3][kMaxDenseViews] = {}, a2[3][kMaxDenseViews] = {};
};

// A p per moving lane for the current pixel (see staticRay()).
struct LaneBase {
  alignas(16) float x[kMaxDenseViews] = {}, y[kMaxDenseViews] = {}, z[kMaxDenseViews] = {};
};

// The views whose rays count at disparity d as bits (bit k: view k), with their rays in
// rays[k]: `fixed` (the fixed views' bits, their rays already in `rays`) and the moving lanes'.
// Each lane is staticRay() operation for operation; its pixel test floor(t) in [0, w - 1] is
// written as t in [0, w), where (int)t is floor(t): the same answer for every t, NaN included.
// kPositions: also the positions x, y (bilinear sampling); nearest needs only the pixels.
template <bool kPositions>
inline __attribute__((always_inline)) unsigned castRays(const View* views, const MovingLanes& lanes,
                                                        const LaneBase& b, float d, unsigned fixed,
                                                        Ray* rays) {
  unsigned valid = fixed;
#if LFSLAM_DENSE_SSE2
  const __m128 dv = _mm_set1_ps(d), zero = _mm_setzero_ps(), half = _mm_set1_ps(0.5f);
  for (int j0 = 0; j0 < lanes.count; j0 += 4) {
    const __m128 hx = _mm_add_ps(_mm_load_ps(b.x + j0), _mm_mul_ps(dv, _mm_load_ps(lanes.cx + j0)));
    const __m128 hy = _mm_add_ps(_mm_load_ps(b.y + j0), _mm_mul_ps(dv, _mm_load_ps(lanes.cy + j0)));
    const __m128 hz = _mm_add_ps(_mm_load_ps(b.z + j0), _mm_mul_ps(dv, _mm_load_ps(lanes.cz + j0)));
    const __m128 x = _mm_div_ps(hx, hz), y = _mm_div_ps(hy, hz);
    const __m128 tx = _mm_add_ps(x, half), ty = _mm_add_ps(y, half);
    const __m128 in_x =
        _mm_and_ps(_mm_cmpge_ps(tx, zero), _mm_cmplt_ps(tx, _mm_load_ps(lanes.width + j0)));
    const __m128 in_y =
        _mm_and_ps(_mm_cmpge_ps(ty, zero), _mm_cmplt_ps(ty, _mm_load_ps(lanes.height + j0)));
    const __m128 in = _mm_and_ps(_mm_cmpgt_ps(hz, zero), _mm_and_ps(in_x, in_y));
    const int inside = _mm_movemask_ps(in);
    if (inside == 0) continue;
    // Without branches on the mask (they mispredict): a lane outside reads pixel (0, 0) and
    // keeps its bit clear; rays[k] of a ray that does not count is never read.
    alignas(16) float xs[4], ys[4];
    alignas(16) int nx[4], ny[4];
    if constexpr (kPositions) {
      _mm_store_ps(xs, x);
      _mm_store_ps(ys, y);
    }
    const __m128i in_i = _mm_castps_si128(in);
    const __m128i nxv = _mm_and_si128(_mm_cvttps_epi32(tx), in_i);
    const __m128i nyv = _mm_and_si128(_mm_cvttps_epi32(ty), in_i);
    _mm_store_si128(reinterpret_cast<__m128i*>(nx), nxv);
    _mm_store_si128(reinterpret_cast<__m128i*>(ny), nyv);
    if (j0 < lanes.offset_groups_end) {
      // A full group: the mask offsets ny * step + nx four at a time (SSE2 multiplies the even
      // 32-bit lanes; the odd ones shifted down), then one table lookup for the view bits.
      const __m128i step = _mm_load_si128(reinterpret_cast<const __m128i*>(lanes.mask_step + j0));
      const __m128i even = _mm_mul_epu32(nyv, step);
      const __m128i odd = _mm_mul_epu32(_mm_srli_epi64(nyv, 32), _mm_srli_epi64(step, 32));
      const __m128i rows = _mm_unpacklo_epi32(_mm_shuffle_epi32(even, _MM_SHUFFLE(3, 1, 2, 0)),
                                              _mm_shuffle_epi32(odd, _MM_SHUFFLE(3, 1, 2, 0)));
      alignas(16) int offset[4];
      _mm_store_si128(reinterpret_cast<__m128i*>(offset), _mm_add_epi32(rows, nxv));
      const uchar* const* mask = lanes.mask + j0;
      const unsigned statics = static_cast<unsigned>(mask[0][offset[0]] == kStatic) |
                               static_cast<unsigned>(mask[1][offset[1]] == kStatic) << 1 |
                               static_cast<unsigned>(mask[2][offset[2]] == kStatic) << 2 |
                               static_cast<unsigned>(mask[3][offset[3]] == kStatic) << 3;
      auto store = [&](int j) __attribute__((always_inline)) {
        Ray& r = rays[lanes.view[j0 + j]];
        r.nx = nx[j];
        r.ny = ny[j];
        if constexpr (kPositions) {
          r.x = xs[j];
          r.y = ys[j];
        }
      };
      store(0);
      store(1);
      store(2);
      store(3);
      valid |= lanes.view_bits[j0 / 4][statics & static_cast<unsigned>(inside)];
      continue;
    }
    auto lane = [&](int j) {
      const int k = lanes.view[j0 + j];
      const View& w = views[k];
      const bool is_static =
          w.mask[static_cast<size_t>(ny[j]) * w.mask_step + static_cast<size_t>(nx[j])] == kStatic;
      rays[k].nx = nx[j];
      rays[k].ny = ny[j];
      if constexpr (kPositions) {
        rays[k].x = xs[j];
        rays[k].y = ys[j];
      }
      valid |= (static_cast<unsigned>(inside >> j) & static_cast<unsigned>(is_static)) << k;
    };
    if (j0 + 4 <= lanes.count) {  // a full group, unrolled
      lane(0);
      lane(1);
      lane(2);
      lane(3);
    } else {
      for (int j = 0; j < lanes.count - j0; ++j) lane(j);
    }
  }
#else
  auto add = [&](int k, float x, float y, int nx, int ny) {
    const View& w = views[k];
    if (w.mask[static_cast<size_t>(ny) * w.mask_step + static_cast<size_t>(nx)] != kStatic) return;
    rays[k] = {x, y, nx, ny};
    valid |= 1u << k;
  };
  for (int j = 0; j < lanes.count; ++j) {
    const float hx = b.x[j] + d * lanes.cx[j];
    const float hy = b.y[j] + d * lanes.cy[j];
    const float hz = b.z[j] + d * lanes.cz[j];
    if (!(hz > 0.0f)) continue;
    const float x = hx / hz, y = hy / hz;
    const float tx = x + 0.5f, ty = y + 0.5f;
    if (!(tx >= 0.0f && tx < lanes.width[j] && ty >= 0.0f && ty < lanes.height[j])) continue;
    add(lanes.view[j], x, y, static_cast<int>(tx), static_cast<int>(ty));
  }
#endif
  return valid;
}

// The set bits of `bits` (x86-64 without POPCNT makes __builtin_popcount a call): a table up
// to 8 views, SWAR beyond.
inline int bitCount(unsigned bits) {
  static constexpr std::array<unsigned char, 256> kByte = [] {
    std::array<unsigned char, 256> t{};
    for (int i = 1; i < 256; ++i)
      t[static_cast<size_t>(i)] = (i & 1) + t[static_cast<size_t>(i / 2)];
    return t;
  }();
  if (bits < 256u) return kByte[bits];
  bits = bits - ((bits >> 1) & 0x55555555u);
  bits = (bits & 0x33333333u) + ((bits >> 2) & 0x33333333u);
  return static_cast<int>((((bits + (bits >> 4)) & 0x0f0f0f0fu) * 0x01010101u) >> 24);
}

// Calls f(k) for the set bits k of `bits`, ascending (view order).
template <typename F>
inline void forEachBit(unsigned bits, F&& f) {
  for (; bits != 0; bits &= bits - 1) f(__builtin_ctz(bits));
}

inline const uchar* descriptorAt(const View& w, int x, int y) {
  return w.desc + static_cast<size_t>(y) * w.desc_step + static_cast<size_t>(x) * kBytes;
}

// The 16 bytes interpolated bilinearly at (x, y), reads clamped to the image.
inline void bilinear(const View& w, float x, float y, float (&out)[kBytes]) {
  const float x0 = std::floor(x), y0 = std::floor(y);
  const float ax = x - x0, ay = y - y0;
  const int ix = static_cast<int>(x0), iy = static_cast<int>(y0);
  const int xa = std::clamp(ix, 0, w.width - 1), xb = std::clamp(ix + 1, 0, w.width - 1);
  const int ya = std::clamp(iy, 0, w.height - 1), yb = std::clamp(iy + 1, 0, w.height - 1);
  const uchar* p00 = descriptorAt(w, xa, ya);
  const uchar* p01 = descriptorAt(w, xb, ya);
  const uchar* p10 = descriptorAt(w, xa, yb);
  const uchar* p11 = descriptorAt(w, xb, yb);
  float f[kBytes];  // local, so that the byte loop vectorizes (uchar reads may alias `out`)
  for (int b = 0; b < kBytes; ++b) {
    const float a = p00[b], bb = p01[b], c = p10[b], e = p11[b];
    const float top = a + ax * (bb - a);
    const float bottom = c + ax * (e - c);
    f[b] = top + ay * (bottom - top);
  }
  std::copy(f, f + kBytes, out);
}

// Sorts the rows v[0..n) byte by byte (lane-wise) with the compare-exchange insertion network
// of the kernel: afterwards v[i][b] is the i-th smallest of byte b.
template <typename T>
inline void sortLanes(T (*v)[kBytes], int n) {
  for (int i = 1; i < n; ++i) {
    for (int j = i; j > 0; --j) {
      for (int b = 0; b < kBytes; ++b) {
        const T lo = std::min(v[j - 1][b], v[j][b]), hi = std::max(v[j - 1][b], v[j][b]);
        v[j - 1][b] = lo;
        v[j][b] = hi;
      }
    }
  }
}

// The variance term from the per-byte sums of m >= 2 rays: sum_b (m s2_b - s1_b^2) / (m (m - 1)),
// exact in int up to 32 views (m s2_b - s1_b^2 <= 32^2 * 255^2 / 4 per byte).
// The sums are those of two disjoint sets of rays (a and b), added here.
inline float varianceOfSums(const int* s1a, const int* s2a, const int* s1b, const int* s2b, int m) {
  int total = 0;
  for (int b = 0; b < kBytes; ++b) {
    const int s1 = s1a[b] + s1b[b];
    total += m * (s2a[b] + s2b[b]) - s1 * s1;
  }
  return static_cast<float>(total) / static_cast<float>(m * (m - 1));
}

// The nearest median term of the m >= 2 views of `set` (bits; p[k] view k's 16 bytes):
// sum_b sum_k |f_kb - med_b| / (m - 1), med_b the lower median. The sum is an integer, so any
// exact way to it gives the kernel's value; per byte, m = 2 gives |a - b| and m = 3 (sorted
// v0 <= v1 <= v2) gives (v1 - v0) + (v2 - v1) = max - min, both one SAD.
inline float medianTermNearest(const uchar* const* p, unsigned set, int m) {
  int total = 0;
#if LFSLAM_DENSE_SSE2
  auto load = [&](int k) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p[k])); };
  auto sad = [](__m128i a, __m128i b) {  // sum_b |a_b - b_b|
    const __m128i s = _mm_sad_epu8(a, b);
    return _mm_cvtsi128_si32(s) + _mm_cvtsi128_si32(_mm_srli_si128(s, 8));
  };
  const unsigned rest = set & (set - 1);  // without the first view
  const __m128i a = load(__builtin_ctz(set)), b = load(__builtin_ctz(rest));
  if (m == 2) {
    total = sad(a, b);
  } else if (m == 3) {
    const __m128i c = load(__builtin_ctz(rest & (rest - 1)));
    total = sad(_mm_max_epu8(_mm_max_epu8(a, b), c), _mm_min_epu8(_mm_min_epu8(a, b), c));
  } else {  // sorted byte by byte; the sum over the sorted rows is the sum over the rays
    __m128i s[kMaxDenseViews];
    int i = 0;
    forEachBit(set, [&](int k) { s[i++] = load(k); });
    for (int n = 1; n < m; ++n) {
      for (int j = n; j > 0; --j) {
        const __m128i lo = _mm_min_epu8(s[j - 1], s[j]), hi = _mm_max_epu8(s[j - 1], s[j]);
        s[j - 1] = lo;
        s[j] = hi;
      }
    }
    const __m128i median = s[(m - 1) / 2];
    for (int j = 0; j < m; ++j) total += sad(s[j], median);
  }
#else
  uchar sorted[kMaxDenseViews][kBytes];
  int i = 0;
  forEachBit(set, [&](int k) { std::copy_n(p[k], kBytes, sorted[i++]); });
  sortLanes(sorted, m);
  const uchar* median = sorted[(m - 1) / 2];
  forEachBit(set, [&](int k) {
    for (int b = 0; b < kBytes; ++b) total += std::abs(p[k][b] - median[b]);
  });
#endif
  return static_cast<float>(total) / static_cast<float>(m - 1);
}

// The bilinear data term of the m >= 2 views of `set` (f[k]: view k's bytes), in view order;
// see dense_matcher.h.
template <MatchCost kCost>
float subsetTermFloat(const float (*f)[kBytes], unsigned set, int m) {
  // Per byte, the rays in view order; then the bytes summed in order 0..15, as the kernel.
  float acc[kBytes] = {};
  const float fm = static_cast<float>(m), denominator = static_cast<float>(m - 1);
  if constexpr (kCost == MatchCost::kVariance) {
    float mean[kBytes] = {};
    forEachBit(set, [&](int k) {
      for (int b = 0; b < kBytes; ++b) mean[b] += f[k][b];
    });
    for (int b = 0; b < kBytes; ++b) mean[b] /= fm;
    forEachBit(set, [&](int k) {
      for (int b = 0; b < kBytes; ++b) {
        const float t = f[k][b] - mean[b];
        acc[b] += t * t;
      }
    });
  } else {
    float sorted[kMaxDenseViews][kBytes];
    int i = 0;
    forEachBit(set, [&](int k) { std::copy_n(f[k], kBytes, sorted[i++]); });
    sortLanes(sorted, m);
    const float* median = sorted[(m - 1) / 2];
    forEachBit(set, [&](int k) {
      for (int b = 0; b < kBytes; ++b) acc[b] += std::fabs(f[k][b] - median[b]);
    });
  }
  float total = 0;
  for (int b = 0; b < kBytes; ++b) total += acc[b];
  return total / denominator;
}

// The data term of the n >= 2 static rays `valid` (bits; rays[k] view k's), with the halves
// `left` and `right` (bits). Byte loops run over the 16 lanes so that they vectorize as the
// kernel's uchar16 / float16.
template <MatchCost kCost, Sampling kSampling, OcclusionHandling kOcclusion>
float dataTerm(const View* views, unsigned valid, int n, const Ray* rays, unsigned left,
               unsigned right) {
  constexpr bool kHalves = kOcclusion == OcclusionHandling::kHalves;
  if constexpr (kSampling == Sampling::kNearest && kCost == MatchCost::kVariance) {
    // Per-byte sums of the rays and of their squares: of all rays, or with the halves of the
    // views only in the left one (set 0), only in the right one (1) and in both (2).
    constexpr int kSets = kHalves ? 3 : 1;
    int s1[kSets][kBytes] = {}, s2[kSets][kBytes] = {}, m[kSets] = {};
    forEachBit(valid, [&](int k) {
      const uchar* f = descriptorAt(views[k], rays[k].nx, rays[k].ny);
      auto add = [&](int set) {
        for (int b = 0; b < kBytes; ++b) {
          s1[set][b] += f[b];
          s2[set][b] += f[b] * f[b];
        }
        ++m[set];
      };
      if constexpr (kHalves) {
        const unsigned h = views[k].halves;  // kLeftHalf, kRightHalf or both: sets 0, 1, 2
        h == kLeftHalf ? add(0) : h == kRightHalf ? add(1) : add(2);
      } else {
        add(0);
      }
    });
    if constexpr (!kHalves) {
      constexpr int kZero[kBytes] = {};
      return varianceOfSums(s1[0], s2[0], kZero, kZero, n);
    } else {
      // The halves: their own rays and the shared ones. With fewer than 2 rays in each, one ray
      // is on each side and none at the reference: the halves are disjoint, their union all rays.
      const int ml = m[0] + m[2], mr = m[1] + m[2];
      if (ml < 2 && mr < 2) return varianceOfSums(s1[0], s2[0], s1[1], s2[1], n);
      float e = std::numeric_limits<float>::infinity();
      if (ml >= 2) e = varianceOfSums(s1[0], s2[0], s1[2], s2[2], ml);
      if (mr >= 2) e = std::min(e, varianceOfSums(s1[1], s2[1], s1[2], s2[2], mr));
      return e;
    }
  } else {
    // The smaller of the halves' terms where one has >= 2 rays (dense_matcher.h), else all's.
    auto pick = [&](auto&& term) {
      if constexpr (kHalves) {
        const unsigned lv = valid & left, rv = valid & right;
        const int nl = bitCount(lv), nr = bitCount(rv);
        if (nl >= 2 || nr >= 2) {
          float e = std::numeric_limits<float>::infinity();
          if (nl >= 2) e = term(lv, nl);
          if (nr >= 2) e = std::min(e, term(rv, nr));
          return e;
        }
      }
      return term(valid, n);
    };
    if constexpr (kSampling == Sampling::kNearest) {
      static_assert(kCost == MatchCost::kMedian, "nearest variance sums the rays directly");
      const uchar* p[kMaxDenseViews];
      forEachBit(valid, [&](int k) { p[k] = descriptorAt(views[k], rays[k].nx, rays[k].ny); });
      return pick([&](unsigned set, int m) { return medianTermNearest(p, set, m); });
    } else {
      float f[kMaxDenseViews][kBytes];
      forEachBit(valid, [&](int k) { bilinear(views[k], rays[k].x, rays[k].y, f[k]); });
      return pick([&](unsigned set, int m) { return subsetTermFloat<kCost>(f, set, m); });
    }
  }
}

class CpuMatcher {
 public:
  CpuMatcher(const ArrayGeometry& geometry, const std::vector<DescriptorImage>& descriptors,
             const std::vector<cv::Mat>& static_masks, const DisparityPrior& prior,
             const DepthOptions& options)
      : prior_(prior),
        o_(options),
        K_(geometry.viewCount()),
        ref_(geometry.referenceView()),
        labels_(options.labelCount()),
        radius_(candidateRadius(options)),
        table_(priorEnergyTable(options)) {
    for (int k = 0; k < K_; ++k) {
      View& w = views_[k];
      const cv::Mat& desc = descriptors[static_cast<size_t>(k)];
      const cv::Mat& mask = static_masks[static_cast<size_t>(k)];
      w.desc = desc.empty() ? nullptr : desc.ptr();
      w.desc_step = desc.empty() ? 0 : desc.step[0];
      w.mask = mask.ptr();
      w.mask_step = mask.step[0];
      w.width = mask.cols;
      w.height = mask.rows;
      w.max_x = static_cast<float>(w.width - 1);
      w.max_y = static_cast<float>(w.height - 1);
      warps_[k] = geometry.warp(k, ref_);
      w.c = warps_[k].c;
      w.halves = halvesOf(geometry, k);
      left_ |= w.halves & kLeftHalf ? 1u << k : 0u;
      right_ |= w.halves & kRightHalf ? 1u << k : 0u;
      w.fixed = w.c[0] == 0.0f && w.c[1] == 0.0f && w.c[2] == 0.0f;
      if (w.fixed) {
        fixed_views_[fixed_count_++] = k;
        continue;
      }
      const int j = lanes_.count++;
      for (int r = 0; r < 3; ++r) {
        lanes_.a0[r][j] = warps_[k].A(r, 0);
        lanes_.a2[r][j] = warps_[k].A(r, 2);
      }
      lanes_.view[j] = k;
      lanes_.cx[j] = w.c[0];
      lanes_.cy[j] = w.c[1];
      lanes_.cz[j] = w.c[2];
      lanes_.width[j] = static_cast<float>(w.width);
      lanes_.height[j] = static_cast<float>(w.height);
      lanes_.mask[j] = w.mask;
      lanes_.mask_step[j] = static_cast<int>(w.mask_step);
    }
    // Offsets in int32: every moving view's last row start plus its width fits.
    bool row_offsets = true;
    for (int j = 0; j < lanes_.count; ++j) {
      const View& w = views_[lanes_.view[j]];
      row_offsets &= w.mask_step <= static_cast<size_t>(std::numeric_limits<int>::max()) &&
                     static_cast<double>(w.height) * static_cast<double>(w.mask_step) <=
                         static_cast<double>(std::numeric_limits<int>::max());
    }
    lanes_.offset_groups_end = row_offsets ? lanes_.count / 4 * 4 : 0;
    for (int g = 0; g < kMaxDenseViews / 4; ++g)
      for (unsigned set = 0; set < 16; ++set)
        for (int j = 0; j < 4; ++j)
          if (set >> j & 1u && 4 * g + j < lanes_.count)
            lanes_.view_bits[g][set] |= 1u << lanes_.view[4 * g + j];
  }

  void run(DenseDisparity& out) const {
    const View& ref = views_[ref_];
    out.disparity.create(ref.height, ref.width, CV_32FC1);
    out.rays.create(ref.height, ref.width, CV_8UC1);
    o_.occlusion == OcclusionHandling::kAll ? withCost<OcclusionHandling::kAll>(out)
                                            : withCost<OcclusionHandling::kHalves>(out);
  }

 private:
  // The energies evaluated at the current pixel, by label (stamp = pixel id), so that the
  // sub-pixel step reuses a neighbour's when it was a candidate.
  struct Scratch {
    std::vector<float> energy;
    std::vector<int> rays;
    std::vector<int> stamp;
    std::vector<int> candidates;  // the current pixel's, in the order evaluated
    std::vector<float> priors;    // their prior energies (with a finite mu)
    std::vector<float> window;    // the prior energies of the window's labels lo..hi
    explicit Scratch(int labels)
        : energy(static_cast<size_t>(labels)),
          rays(static_cast<size_t>(labels)),
          stamp(static_cast<size_t>(labels), -1),
          candidates(static_cast<size_t>(labels + kMaxGridCandidates)),
          priors(candidates.size()),
          window(static_cast<size_t>(labels)) {}
  };

  template <OcclusionHandling kOcclusion>
  void withCost(DenseDisparity& out) const {
    constexpr MatchCost kVar = MatchCost::kVariance, kMed = MatchCost::kMedian;
    constexpr Sampling kNear = Sampling::kNearest, kBil = Sampling::kBilinear;
    if (o_.cost == kVar) {
      o_.sampling == kNear ? rows<kVar, kNear, kOcclusion>(out) : rows<kVar, kBil, kOcclusion>(out);
    } else {
      o_.sampling == kNear ? rows<kMed, kNear, kOcclusion>(out) : rows<kMed, kBil, kOcclusion>(out);
    }
  }

  template <MatchCost kCost, Sampling kSampling, OcclusionHandling kOcclusion>
  void rows(DenseDisparity& out) const {
    const int step = matchStep(o_);
    cv::parallel_for_(cv::Range(0, (views_[ref_].height + step - 1) / step),
                      [&](const cv::Range& range) {
                        Scratch scratch(labels_);
                        for (int i = range.start; i < range.end; ++i)
                          row<kCost, kSampling, kOcclusion>(i * step, scratch, out);
                      });
  }

  template <MatchCost kCost, Sampling kSampling, OcclusionHandling kOcclusion>
  void row(int v, Scratch& s, DenseDisparity& out) const {
    const View& ref = views_[ref_];
    const int width = ref.width;
    const float* mean = prior_.mean.ptr<float>(v);
    const uchar* ref_mask = ref.mask + static_cast<size_t>(v) * ref.mask_step;
    float* disparity = out.disparity.ptr<float>(v);
    uchar* rays = out.rays.ptr<uchar>(v);
    const int grid_cols = prior_.grid_cols;
    const int cell_row =
        prior_.grid_rows > 0 ? std::min(v / o_.grid_size, prior_.grid_rows - 1) : 0;
    const float fv = static_cast<float>(v);
    LaneBase lanes;    // the moving views' A p (lanes past lanes_.count stay 0)
    LaneBase column1;  // A(r, 1) * v per moving lane: x, y, z for r = 0, 1, 2
    for (int j = 0; j < lanes_.count; ++j) {
      const cv::Matx33f& A = warps_[lanes_.view[j]].A;
      column1.x[j] = A(0, 1) * fv;
      column1.y[j] = A(1, 1) * fv;
      column1.z[j] = A(2, 1) * fv;
    }
    Ray rays_at[kMaxDenseViews];

    for (int u = 0; u < width; u += matchStep(o_)) {
      const int id = v * width + u;
      if (ref_mask[u] == kStatic) {
        const uchar* f = descriptorAt(ref, u, v);
        int texture = 0;
        for (int b = 0; b < kBytes; ++b) texture += std::abs(f[b] - 128);
        if (texture < o_.match_texture) {
          disparity[u] = kInvalidDisparity;
          rays[u] = 0;
          continue;
        }
      }
      // A p per view, (A(r, 0) u + A(r, 1) v) + A(r, 2) as written; the fixed views' rays (the
      // same at every d: d * 0 adds a zero) once here.
      const float fu = static_cast<float>(u);
      unsigned fixed = 0;
      for (int i = 0; i < fixed_count_; ++i) {
        const int k = fixed_views_[i];
        const cv::Matx33f& A = warps_[k].A;
        const float base[3] = {A(0, 0) * fu + A(0, 1) * fv + A(0, 2),
                               A(1, 0) * fu + A(1, 1) * fv + A(1, 2),
                               A(2, 0) * fu + A(2, 1) * fv + A(2, 2)};
        fixed |= staticRay(views_[k], base, 0.0f, rays_at[k]) ? 1u << k : 0u;
      }
#if LFSLAM_DENSE_SSE2
      const __m128 vu = _mm_set1_ps(fu);
      auto basis = [&](const float* a0, const float* a1v, const float* a2, float* out, int j0) {
        _mm_store_ps(out + j0, _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_load_ps(a0 + j0), vu),
                                                     _mm_load_ps(a1v + j0)),
                                          _mm_load_ps(a2 + j0)));
      };
      for (int j0 = 0; j0 < lanes_.count; j0 += 4) {
        basis(lanes_.a0[0], column1.x, lanes_.a2[0], lanes.x, j0);
        basis(lanes_.a0[1], column1.y, lanes_.a2[1], lanes.y, j0);
        basis(lanes_.a0[2], column1.z, lanes_.a2[2], lanes.z, j0);
      }
#else
      for (int j = 0; j < lanes_.count; ++j) {
        lanes.x[j] = lanes_.a0[0][j] * fu + column1.x[j] + lanes_.a2[0][j];
        lanes.y[j] = lanes_.a0[1][j] * fu + column1.y[j] + lanes_.a2[1][j];
        lanes.z[j] = lanes_.a0[2][j] * fu + column1.z[j] + lanes_.a2[2][j];
      }
#endif
      auto cast = [&](float d) __attribute__((always_inline)) {
        return castRays<kSampling == Sampling::kBilinear>(views_, lanes_, lanes, d, fixed, rays_at);
      };
      const float mu = mean[u];
      const bool has_mu = std::isfinite(mu);

      // The prior energy of label l at this pixel (has_mu).
      auto priorOf = [&](int l) __attribute__((always_inline)) {
        const float d = o_.disp_min + static_cast<float>(l) * o_.disp_step;
        return table_[static_cast<size_t>(priorIndex(d - mu, tableSize()))];
      };
      // Evaluates label l into the cache, `prior` its prior energy (used with a finite mu).
      auto evaluate = [&](int l, float prior) __attribute__((always_inline)) {
        const size_t i = static_cast<size_t>(l);
        const float d = o_.disp_min + static_cast<float>(l) * o_.disp_step;
        const unsigned valid = cast(d);
        const int count = bitCount(valid);
        float value = count >= 2 ? dataTerm<kCost, kSampling, kOcclusion>(views_, valid, count,
                                                                          rays_at, left_, right_)
                                 : 0.0f;
        if (count >= 2 && has_mu) value += prior;
        s.stamp[i] = id;
        s.energy[i] = value;
        s.rays[i] = count;
      };
      // Energy of label l (cached for this pixel); false when it has no data term.
      auto energy = [&](int l, float& e, int& n) __attribute__((always_inline)) {
        const size_t i = static_cast<size_t>(l);
        if (s.stamp[i] != id) evaluate(l, has_mu ? priorOf(l) : 0.0f);
        e = s.energy[i];
        n = s.rays[i];
        return n >= 2;
      };
      int best = -1, best_rays = 0;
      float best_e = std::numeric_limits<float>::infinity();
      // The winner is the least (energy, label) of the candidates, whatever their order. The
      // data term is >= 0, so a label's energy is at least its prior energy (float addition is
      // monotonic): a label whose prior energy alone exceeds the best so far cannot win and is
      // not evaluated (the sub-pixel step below evaluates the best's neighbours as needed).
      auto consider = [&](int l, float prior) {
        if (has_mu && prior > best_e) return;
        const size_t i = static_cast<size_t>(l);
        if (s.stamp[i] != id) evaluate(l, prior);
        const float e = s.energy[i];
        const int n = s.rays[i];
        if (n >= 2 && (e < best_e || (e == best_e && l < best))) {
          best = l;
          best_e = e;
          best_rays = n;
        }
      };
      // The candidates in one list (so that consider() is inlined once): the window's label of
      // the least prior energy first (the nearest to mu), then the window's others outwards by
      // their prior energy, so that the best so far bounds early; then the grid's.
      int* candidates = s.candidates.data();
      float* priors = s.priors.data();
      int n_candidates = 0;
      int lo, hi;
      windowLabels(mu, radius_, o_, labels_, lo, hi);
      if (lo <= hi) {                     // then mu is finite
        float* window = s.window.data();  // window[l - lo], l = lo..hi
        int first = lo;
        for (int l = lo; l <= hi; ++l) {
          window[l - lo] = priorOf(l);
          if (window[l - lo] < window[first - lo]) first = l;
        }
        auto add = [&](int l) {
          candidates[n_candidates] = l;
          priors[n_candidates++] = window[l - lo];
        };
        add(first);
        int below = first - 1, above = first + 1;
        while (below >= lo || above <= hi) {
          if (above > hi || (below >= lo && window[below - lo] <= window[above - lo]))
            add(below--);
          else
            add(above++);
        }
      }
      if (grid_cols > 0) {
        const int cell = cell_row * grid_cols + std::min(u / o_.grid_size, grid_cols - 1);
        const short* g = prior_.grid.ptr<short>(cell);
        const int n = std::clamp<int>(g[0], 0, kMaxGridCandidates);
        for (int i = 1; i <= n; ++i) {
          const int l = g[i];
          if (l >= 0 && l < labels_ && (l < lo || l > hi)) {
            candidates[n_candidates] = l;
            priors[n_candidates++] = has_mu ? priorOf(l) : 0.0f;
          }
        }
      }
      for (int i = 0; i < n_candidates; ++i) consider(candidates[i], priors[i]);

      if (best < 0) {  // no data term anywhere: the prior alone
        disparity[u] = has_mu ? mu : kInvalidDisparity;
        rays[u] = static_cast<uchar>(has_mu ? bitCount(cast(mu)) : 0);
        continue;
      }
      float offset = 0;
      if (o_.subpixel && best > 0 && best + 1 < labels_) {
        float em, ep;
        int nm, np;
        if (energy(best - 1, em, nm) && energy(best + 1, ep, np)) {
          const float curvature = em - 2.0f * best_e + ep;
          if (curvature > 0.0f) offset = std::clamp((em - ep) / (2.0f * curvature), -0.5f, 0.5f);
        }
      }
      disparity[u] = o_.disp_min + (static_cast<float>(best) + offset) * o_.disp_step;
      rays[u] = static_cast<uchar>(best_rays);
    }
  }

  int tableSize() const { return static_cast<int>(table_.size()); }

  const DisparityPrior& prior_;
  const DepthOptions& o_;
  int K_, ref_, labels_;
  float radius_;
  std::vector<float> table_;
  View views_[kMaxDenseViews];
  ViewWarp warps_[kMaxDenseViews];
  unsigned left_ = 0, right_ = 0;  // the halves' views as bits (also set with kAll)
  MovingLanes lanes_;              // the views that are not fixed
  int fixed_views_[kMaxDenseViews] = {}, fixed_count_ = 0;  // the fixed views, ascending
};

void checkCl(cl_int err) {
  if (err != CL_SUCCESS) throw ComputeError("clEnqueueWriteBuffer failed: " + clErrorName(err));
}

// Calls queue.finish() when leaving scope, so that no non-blocking write outlives its host data.
struct FinishOnExit {
  cl::CommandQueue& queue;
  ~FinishOnExit() { queue.finish(); }
};

}  // namespace

std::vector<float> priorEnergyTable(const DepthOptions& options) {
  constexpr double kMaxEntries = 1 << 20;
  const double entries =
      std::min(std::ceil(8.0 * options.sigma * kPriorTableStepsPerPx) + 1.0, kMaxEntries);
  std::vector<float> table(static_cast<size_t>(std::max(entries, 2.0)));
  const double gamma = options.gamma, beta = options.beta;
  const double two_sigma2 = 2.0 * double(options.sigma) * double(options.sigma);
  for (size_t i = 0; i < table.size(); ++i) {
    const double delta = static_cast<double>(i) / kPriorTableStepsPerPx;
    table[i] = static_cast<float>(
        (std::log(gamma) - std::log(gamma + std::exp(-delta * delta / two_sigma2))) / beta);
  }
  return table;
}

DenseDisparity matchDenseCpu(const ArrayGeometry& geometry,
                             const std::vector<DescriptorImage>& descriptors,
                             const std::vector<cv::Mat>& static_masks, const DisparityPrior& prior,
                             const DepthOptions& options) {
  checkInputs(geometry, descriptors, static_masks, prior, options);
  DenseDisparity out;
  CpuMatcher(geometry, descriptors, static_masks, prior, options).run(out);
  if (options.subsampling) interpolateSubsampled(out);
  return out;
}

DenseMatchKernel::DenseMatchKernel(ComputeContext& context) : context_(context) {}

cl::Kernel& DenseMatchKernel::kernelFor(const ArrayGeometry& geometry, const DepthOptions& o) {
  const int K = geometry.viewCount();
  // The halves as build constants (so the unrolled loops keep to their slots); 0 with kAll.
  unsigned left = 0, right = 0;
  if (o.occlusion == OcclusionHandling::kHalves) {
    for (int k = 0; k < K; ++k) {
      const unsigned halves = halvesOf(geometry, k);
      left |= halves & kLeftHalf ? 1u << k : 0u;
      right |= halves & kRightHalf ? 1u << k : 0u;
    }
  }
  const KernelKey key{K, static_cast<int>(o.cost), static_cast<int>(o.sampling), left, right};
  if (auto it = kernels_.find(key); it != kernels_.end()) return it->second;
  std::string build =
      "-DVIEWS=" + std::to_string(K) +
      " -DCOST_MEDIAN=" + std::to_string(o.cost == MatchCost::kMedian ? 1 : 0) +
      " -DBILINEAR=" + std::to_string(o.sampling == Sampling::kBilinear ? 1 : 0) +
      " -DHALVES=" + std::to_string(o.occlusion == OcclusionHandling::kHalves ? 1 : 0) +
      " -DLEFT_VIEWS=" + std::to_string(left) + "u" + " -DRIGHT_VIEWS=" + std::to_string(right) +
      "u";
  // Division as on the CPU (without it OpenCL allows 2.5 ulp); devices lacking it still work,
  // only not bit for bit.
  const cl_device_fp_config fp = context_.device().getInfo<CL_DEVICE_SINGLE_FP_CONFIG>();
  if (fp & CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT) build += " -cl-fp32-correctly-rounded-divide-sqrt";
  const cl::Program program = context_.program("dense_matcher.cl", kernels::kDenseMatcherCl, build);
  return kernels_.emplace(key, context_.kernel(program, "match_dense")).first->second;
}

DenseDisparity DenseMatchKernel::match(const ArrayGeometry& geometry,
                                       const std::vector<DescriptorImage>& descriptors,
                                       const std::vector<cv::Mat>& static_masks,
                                       const DisparityPrior& prior, const DepthOptions& options) {
  checkInputs(geometry, descriptors, static_masks, prior, options);
  const int K = geometry.viewCount(), ref = geometry.referenceView();
  cl::Kernel& kernel = kernelFor(geometry, options);
  cl::CommandQueue& queue = context_.queue();
  const FinishOnExit finish{queue};

  // Pack the views: pixel offsets, sizes; descriptors and masks into one buffer each.
  std::vector<cl_int4> info(static_cast<size_t>(K));
  size_t pixels = 0;
  for (int k = 0; k < K; ++k) {
    const cv::Size size = geometry.size(k);
    info[static_cast<size_t>(k)] = {{static_cast<cl_int>(pixels), size.width, size.height, 0}};
    pixels += static_cast<size_t>(size.area());
  }
  if (pixels > static_cast<size_t>(std::numeric_limits<cl_int>::max()) / kBytes) {
    throw std::invalid_argument("dense matching: the views hold too many pixels for the kernel");
  }
  cl::Buffer& desc_buf = descriptors_.reserve(context_, pixels * kBytes);
  cl::Buffer& mask_buf = masks_.reserve(context_, pixels);
  std::vector<cv::Mat> keep;  // continuous copies, alive until the queue has read them
  auto write = [&](cl::Buffer& buffer, size_t offset, const cv::Mat& mat) {
    const cv::Mat& m = mat.isContinuous() ? mat : keep.emplace_back(mat.clone());
    if (m.empty()) return;
    checkCl(queue.enqueueWriteBuffer(buffer, CL_FALSE, offset, m.total() * m.elemSize(), m.ptr()));
  };
  for (int k = 0; k < K; ++k) {
    const size_t offset = static_cast<size_t>(info[static_cast<size_t>(k)].s[0]);
    write(desc_buf, offset * kBytes, descriptors[static_cast<size_t>(k)]);
    write(mask_buf, offset, static_masks[static_cast<size_t>(k)]);
  }
  std::vector<float> warps(static_cast<size_t>(K) * 12);
  for (int k = 0; k < K; ++k) {
    const ViewWarp& w = geometry.warp(k, ref);
    float* dst = warps.data() + 12 * k;
    for (int i = 0; i < 9; ++i) dst[i] = w.A.val[i];
    for (int i = 0; i < 3; ++i) dst[9 + i] = w.c[i];
  }
  cl::Buffer& info_buf = views_.reserve(context_, info.size() * sizeof(cl_int4));
  checkCl(
      queue.enqueueWriteBuffer(info_buf, CL_FALSE, 0, info.size() * sizeof(cl_int4), info.data()));
  cl::Buffer& warp_buf = warps_.reserve(context_, warps.size() * sizeof(float));
  checkCl(
      queue.enqueueWriteBuffer(warp_buf, CL_FALSE, 0, warps.size() * sizeof(float), warps.data()));

  const cv::Size size = geometry.size(ref);
  const size_t ref_pixels = static_cast<size_t>(size.area());
  cl::Buffer& mean_buf = mean_.reserve(context_, ref_pixels * sizeof(float));
  write(mean_buf, 0, prior.mean);
  cl::Buffer& grid_buf = grid_.reserve(context_, prior.grid.total() * sizeof(short));
  write(grid_buf, 0, prior.grid);
  std::vector<float> table = priorEnergyTable(options);
  cl::Buffer& table_buf = table_.reserve(context_, table.size() * sizeof(float));
  if (table != table_host_) {  // (a larger table also means a new buffer)
    table_host_ = std::move(table);
    checkCl(queue.enqueueWriteBuffer(table_buf, CL_FALSE, 0, table_host_.size() * sizeof(float),
                                     table_host_.data()));
  }
  cl::Buffer& disp_buf = disparity_.reserve(context_, ref_pixels * sizeof(float));
  cl::Buffer& rays_buf = rays_.reserve(context_, ref_pixels);

  const int step = matchStep(options);
  setArgs(kernel, desc_buf, mask_buf, info_buf, warp_buf, cl_int(ref), cl_int(size.width),
          cl_int(size.height), mean_buf, grid_buf, cl_int(prior.grid_cols), cl_int(prior.grid_rows),
          cl_int(options.grid_size), cl_float(options.disp_min), cl_float(options.disp_step),
          cl_int(options.labelCount()), cl_float(candidateRadius(options)), table_buf,
          cl_int(table_host_.size()), cl_int(options.match_texture),
          cl_int(options.subpixel ? 1 : 0), cl_int(step), disp_buf, rays_buf);
  context_.enqueue(kernel, cl::NDRange(static_cast<size_t>((size.width + step - 1) / step),
                                       static_cast<size_t>((size.height + step - 1) / step)));
  DenseDisparity out;
  out.disparity.create(size, CV_32FC1);
  out.rays.create(size, CV_8UC1);
  context_.download(disp_buf, out.disparity);
  context_.download(rays_buf, out.rays);
  if (options.subsampling) interpolateSubsampled(out);  // the pixels it did not match
  return out;
}

}  // namespace lfslam
