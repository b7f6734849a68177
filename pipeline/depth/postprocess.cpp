// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/depth/postprocess.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#define LFSLAM_POST_SSE2 1
#else
#define LFSLAM_POST_SSE2 0
#endif

#include "pipeline/depth/dense_matcher.h"

namespace lfslam {
namespace {

bool valid(float d) { return d >= 0; }  // False for kInvalidDisparity, any negative and NaN.

// Every invalid pixel (negative or NaN) becomes exactly kInvalidDisparity, so the stages below
// compare against one value.
void normalizeInvalid(cv::Mat& disparity) {
  for (int y = 0; y < disparity.rows; ++y) {
    float* row = disparity.ptr<float>(y);
    for (int x = 0; x < disparity.cols; ++x)
      if (!valid(row[x])) row[x] = kInvalidDisparity;
  }
}

// 4-connected segments of valid pixels whose neighbours differ by <= sim_threshold; segments of
// fewer than min_size pixels are set invalid. One flood fill per segment, O(pixels). The fill
// keeps each pixel's column and row (x, y) rather than dividing its index by the width.
void removeSpeckles(cv::Mat& disparity, int min_size, float sim_threshold) {
  if (min_size <= 1) return;
  const int w = disparity.cols, h = disparity.rows;
  float* d = disparity.ptr<float>();
  std::vector<uchar> visited(static_cast<size_t>(w) * h, 0);
  struct Pixel {
    int x, y;
  };
  std::vector<Pixel> segment;  // The current segment's pixels; also the fill's queue.
  for (int y0 = 0; y0 < h; ++y0) {
    for (int x0 = 0; x0 < w; ++x0) {
      const int start = y0 * w + x0;
      if (visited[start] || !valid(d[start])) continue;
      segment.clear();
      segment.push_back({x0, y0});
      visited[start] = 1;
      for (size_t next = 0; next < segment.size(); ++next) {
        const auto [x, y] = segment[next];
        const int i = y * w + x;
        const float di = d[i];
        auto visit = [&](int j, int xj, int yj) {
          if (!visited[j] && valid(d[j]) && std::abs(d[j] - di) <= sim_threshold) {
            visited[j] = 1;
            segment.push_back({xj, yj});
          }
        };
        if (x > 0) visit(i - 1, x - 1, y);
        if (x + 1 < w) visit(i + 1, x + 1, y);
        if (y > 0) visit(i - w, x, y - 1);
        if (y + 1 < h) visit(i + w, x, y + 1);
      }
      if (static_cast<int>(segment.size()) < min_size)
        for (const Pixel& p : segment) d[p.y * w + p.x] = kInvalidDisparity;
    }
  }
}

// Fills the gap of a line (values `stride` apart) between its valid values at `last_valid` and
// `i` when it is at most max_gap long.
void fillGap(float* line, int stride, int last_valid, int i, int max_gap) {
  const int gap = i - last_valid - 1;
  if (last_valid < 0 || gap <= 0 || gap > max_gap) return;
  const float d1 = line[last_valid * stride], d2 = line[i * stride];
  if (std::abs(d1 - d2) < kIpolSimilarEnds) {
    for (int j = last_valid + 1; j < i; ++j) {
      const float t = static_cast<float>(j - last_valid) / static_cast<float>(gap + 1);
      line[j * stride] = d1 + t * (d2 - d1);
    }
  } else {
    // A depth step: the gap is most likely the background that the nearer surface occludes
    // in the other views, so it takes the farther (smaller) disparity, as ELAS does.
    const float far = std::min(d1, d2);
    for (int j = last_valid + 1; j < i; ++j) line[j * stride] = far;
  }
}

// Fills the invalid runs of every row, then of every column, that have valid ends on both sides
// and are at most max_gap long. The columns are independent, so their pass runs row by row
// (sequential reads) with each column's last valid row kept aside.
void interpolateGaps(cv::Mat& disparity, int max_gap) {
  if (max_gap <= 0) return;
  const int w = disparity.cols, h = disparity.rows;
  float* d = disparity.ptr<float>();
  for (int y = 0; y < h; ++y) {
    float* row = d + static_cast<size_t>(y) * w;
    int last_valid = -1;
    for (int x = 0; x < w; ++x) {
      if (!valid(row[x])) continue;
      fillGap(row, 1, last_valid, x, max_gap);
      last_valid = x;
    }
  }
  std::vector<int> last_valid(static_cast<size_t>(w), -1);  // per column
  for (int y = 0; y < h; ++y) {
    const float* row = d + static_cast<size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      if (!valid(row[x])) continue;
      fillGap(d + x, w, last_valid[static_cast<size_t>(x)], y, max_gap);
      last_valid[static_cast<size_t>(x)] = y;
    }
  }
}

// The adaptive mean of pixel s[0] of a line from the taps s[t * along], t = lo..hi (the window
// clipped to the line): the weighted mean of the valid taps, weight max(0, kAdaptiveMeanRange -
// |d_t - d_p|); an invalid pixel is kept.
float adaptiveMeanAt(const float* s, ptrdiff_t along, int lo, int hi) {
  const float dp = s[0];
  if (!valid(dp)) return dp;
  float weight_sum = 0, sum = 0;
  for (int t = lo; t <= hi; ++t) {
    const float dj = s[t * along];
    if (!valid(dj)) continue;
    const float weight = std::max(0.0f, kAdaptiveMeanRange - std::abs(dj - dp));
    weight_sum += weight;
    sum += weight * dj;
  }
  return sum / weight_sum;  // weight_sum >= kAdaptiveMeanRange (the pixel itself).
}

#if LFSLAM_POST_SSE2
// adaptiveMeanAt() of the four adjacent pixels s[0..3] with the same taps (t = lo..hi at
// s[t * along ..]), lane by lane its float operations in its order: an invalid tap adds +0 to
// both sums, which leaves them as they are (they are never -0), where the scalar loop skips it.
void adaptiveMean4(const float* s, ptrdiff_t along, int lo, int hi, float* out) {
  const __m128 zero = _mm_setzero_ps(), range = _mm_set1_ps(kAdaptiveMeanRange);
  const __m128 magnitude = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
  const __m128 dp = _mm_loadu_ps(s);
  __m128 weight_sum = zero, sum = zero;
  for (int t = lo; t <= hi; ++t) {
    const __m128 dj = _mm_loadu_ps(s + t * along);
    const __m128 tap = _mm_cmpge_ps(dj, zero);  // valid(): false for negatives and NaN
    // max(x, 0) is x > 0 ? x : 0, as std::max(0.0f, x).
    const __m128 weight = _mm_and_ps(
        tap, _mm_max_ps(_mm_sub_ps(range, _mm_and_ps(_mm_sub_ps(dj, dp), magnitude)), zero));
    weight_sum = _mm_add_ps(weight_sum, weight);
    sum = _mm_add_ps(sum, _mm_and_ps(tap, _mm_mul_ps(weight, dj)));
  }
  const __m128 keep = _mm_cmpge_ps(dp, zero);
  const __m128 mean = _mm_div_ps(sum, weight_sum);
  _mm_storeu_ps(out, _mm_or_ps(_mm_and_ps(keep, mean), _mm_andnot_ps(keep, dp)));
}
#endif

// One pass of the adaptive mean along rows (horizontal) or columns: each valid pixel becomes the
// weighted mean of the valid pixels within kAdaptiveMeanRadius along the line, weight
// max(0, kAdaptiveMeanRange - |d_j - d_p|). Neighbours across a depth step of kAdaptiveMeanRange
// px or more get no weight, so discontinuities stay sharp while noise on a surface averages out.
// With SSE2 four pixels at a time: along a row those whose windows lie inside it, down the
// columns four columns side by side (row by row, so that the reads are sequential).
void adaptiveMeanPass(const cv::Mat& src, cv::Mat& dst, bool horizontal) {
  constexpr int R = kAdaptiveMeanRadius;
  const int w = src.cols, h = src.rows;
  const float* in = src.ptr<float>();
  float* out = dst.ptr<float>();
  if (horizontal) {
    cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& range) {
      for (int y = range.start; y < range.end; ++y) {
        const float* s = in + static_cast<size_t>(y) * w;
        float* o = out + static_cast<size_t>(y) * w;
        int i = 0;
        auto scalar = [&](int end) {
          for (; i < end; ++i)
            o[i] = adaptiveMeanAt(s + i, 1, std::max(-i, -R), std::min(R, w - 1 - i));
        };
#if LFSLAM_POST_SSE2
        scalar(std::min(R, w));
        for (; i + 3 + R <= w - 1; i += 4) adaptiveMean4(s + i, 1, -R, R, o + i);
#endif
        scalar(w);
      }
    });
  } else {
    // Blocks of 16 columns (a cache line of each row), walked row by row.
    constexpr int kBlock = 16;
    cv::parallel_for_(cv::Range(0, (w + kBlock - 1) / kBlock), [&](const cv::Range& range) {
      for (int block = range.start; block < range.end; ++block) {
        const int x0 = block * kBlock, x1 = std::min(x0 + kBlock, w);
        for (int y = 0; y < h; ++y) {
          const int lo = std::max(-y, -R), hi = std::min(R, h - 1 - y);
          const size_t row = static_cast<size_t>(y) * w;
          int x = x0;
#if LFSLAM_POST_SSE2
          for (; x + 4 <= x1; x += 4) adaptiveMean4(in + row + x, w, lo, hi, out + row + x);
#endif
          for (; x < x1; ++x) out[row + x] = adaptiveMeanAt(in + row + x, w, lo, hi);
        }
      }
    });
  }
}

void adaptiveMean(cv::Mat& disparity) {
  cv::Mat tmp(disparity.size(), CV_32FC1);
  adaptiveMeanPass(disparity, tmp, true);
  adaptiveMeanPass(tmp, disparity, false);
}

// 3x3 median of the valid pixels around each valid pixel; invalid pixels are neither changed
// nor counted. With an even count the upper of the two middle values is taken.
void median3x3(cv::Mat& disparity) {
  const cv::Mat src = disparity.clone();
  const int w = src.cols, h = src.rows;
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& range) {
    std::array<float, 9> window;
    for (int y = range.start; y < range.end; ++y) {
      const float* s0 = src.ptr<float>(y);
      float* o = disparity.ptr<float>(y);
      for (int x = 0; x < w; ++x) {
        if (!valid(s0[x])) continue;
        int n = 0;
        for (int yy = std::max(y - 1, 0); yy <= std::min(y + 1, h - 1); ++yy) {
          const float* s = src.ptr<float>(yy);
          for (int xx = std::max(x - 1, 0); xx <= std::min(x + 1, w - 1); ++xx)
            if (valid(s[xx])) window[n++] = s[xx];
        }
        std::nth_element(window.begin(), window.begin() + n / 2, window.begin() + n);
        o[x] = window[n / 2];
      }
    }
  });
}

// Weight of a colour difference by its channel sum s: exp(-(s / channels) / sigma).
std::vector<float> edgeWeights(int channels, float sigma) {
  std::vector<float> weight(static_cast<size_t>(255 * channels + 1));
  for (size_t s = 0; s < weight.size(); ++s)
    weight[s] = std::exp(-static_cast<float>(s) / (static_cast<float>(channels) * sigma));
  return weight;
}

}  // namespace

void postProcessDisparity(cv::Mat& disparity, const DepthOptions& options) {
  if (disparity.empty()) return;
  if (disparity.type() != CV_32FC1)
    throw std::invalid_argument("postProcessDisparity needs a CV_32FC1 disparity");
  // The stages index the pixels linearly; a view into a larger Mat is worked on as a copy.
  cv::Mat work = disparity.isContinuous() ? disparity : disparity.clone();
  normalizeInvalid(work);
  removeSpeckles(work, options.speckle_size, options.speckle_sim_threshold);
  interpolateGaps(work, options.ipol_gap_width);
  if (options.filter_adaptive_mean) adaptiveMean(work);
  if (options.filter_median) median3x3(work);
  if (work.data != disparity.data) work.copyTo(disparity);
}

void refineDisparityEdges(cv::Mat& disparity, const cv::Mat& reference, const cv::Mat& static_mask,
                          const DepthOptions& options) {
  if (options.edge_radius == 0 || disparity.empty()) return;
  if (disparity.type() != CV_32FC1)
    throw std::invalid_argument("refineDisparityEdges needs a CV_32FC1 disparity");
  if (reference.size() != disparity.size() ||
      (reference.type() != CV_8UC1 && reference.type() != CV_8UC3))
    throw std::invalid_argument("refineDisparityEdges needs an 8-bit reference of its size");
  if (static_mask.size() != disparity.size() || static_mask.type() != CV_8UC1)
    throw std::invalid_argument("refineDisparityEdges needs a CV_8UC1 mask of its size");
  const int w = disparity.cols, h = disparity.rows;
  // The votes: valid static pixels; lo / hi are them with +-inf elsewhere, for the band's range
  // (its mid-range parts the near side from the far one).
  constexpr float kInf = std::numeric_limits<float>::infinity();
  cv::Mat votes(disparity.size(), CV_32FC1), lo(disparity.size(), CV_32FC1),
      hi(disparity.size(), CV_32FC1);
  for (int y = 0; y < h; ++y) {
    const float* d = disparity.ptr<float>(y);
    const uchar* m = static_mask.ptr<uchar>(y);
    float *o = votes.ptr<float>(y), *l = lo.ptr<float>(y), *u = hi.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      const bool vote = valid(d[x]) && m[x] == 255;
      o[x] = vote ? d[x] : kInvalidDisparity;
      l[x] = vote ? d[x] : kInf;
      u[x] = vote ? d[x] : -kInf;
    }
  }
  // Steps: pixels whose right or lower neighbour differs by more than speckle_sim_threshold (a
  // boundary between speckle segments; a slanted surface has none), then the band around them.
  cv::Mat steps = cv::Mat::zeros(disparity.size(), CV_8UC1);
  for (int y = 0; y < h; ++y) {
    const float* v = votes.ptr<float>(y);
    const float* below = votes.ptr<float>(std::min(y + 1, h - 1));
    uchar* s = steps.ptr<uchar>(y);
    for (int x = 0; x < w; ++x) {
      if (!valid(v[x])) continue;
      const float right = v[std::min(x + 1, w - 1)];
      s[x] = (valid(right) && std::abs(right - v[x]) > options.speckle_sim_threshold) ||
             (valid(below[x]) && std::abs(below[x] - v[x]) > options.speckle_sim_threshold);
    }
  }
  const cv::Mat band =
      cv::getStructuringElement(cv::MORPH_RECT, {2 * kEdgeBand + 1, 2 * kEdgeBand + 1});
  cv::dilate(steps, steps, band);
  cv::erode(lo, lo, band);
  cv::dilate(hi, hi, band);
  const int channels = reference.channels(), r = options.edge_radius;
  const std::vector<float> weight = edgeWeights(channels, options.edge_sigma);
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& range) {
    for (int y = range.start; y < range.end; ++y) {
      const float *v0 = votes.ptr<float>(y), *l = lo.ptr<float>(y), *u = hi.ptr<float>(y);
      const uchar* in_band = steps.ptr<uchar>(y);
      const uchar* c0 = reference.ptr<uchar>(y);
      float* out = disparity.ptr<float>(y);
      for (int x = 0; x < w; ++x) {
        // Only the near side of a step: the fattening spreads the nearer surface, which every
        // view sees, onto the farther one, which some views miss.
        const float dp = v0[x], mid = 0.5f * (l[x] + u[x]);
        if (!valid(dp) || !in_band[x] || dp <= mid) continue;
        const uchar* cp = c0 + x * channels;
        float weight_near = 0, weight_far = 0, sum_far = 0;
        // Half the window, the pixels q with (q - p) even in x + y (a checkerboard): the vote is a
        // majority of the many pixels beyond the spread band, which every row and column of the
        // window still has its share of.
        for (int dy = std::max(-r, -y); dy <= std::min(r, h - 1 - y); ++dy) {
          const float* v = votes.ptr<float>(y + dy);
          const uchar* c = reference.ptr<uchar>(y + dy);
          const int dx0 = std::max(-r, -x);
          for (int xx = x + dx0 + ((dx0 + dy) & 1); xx <= std::min(x + r, w - 1); xx += 2) {
            const float dq = v[xx];
            if (!valid(dq)) continue;
            int sad = 0;
            for (int k = 0; k < channels; ++k) sad += std::abs(c[xx * channels + k] - cp[k]);
            const float wq = weight[static_cast<size_t>(sad)];
            if (dq > mid) {
              weight_near += wq;
            } else {
              weight_far += wq;
              sum_far += wq * dq;
            }
          }
        }
        // On the far side by its colour: the far side's colour-weighted mean.
        if (weight_far > weight_near) out[x] = sum_far / weight_far;
      }
    }
  });
}

int fillSingleRayDisparities(cv::Mat& disparity, const cv::Mat& rays, const cv::Mat& static_mask,
                             const cv::Mat& prior_mean, const DepthOptions& options) {
  if (options.single_ray_sigma <= 0 || disparity.empty()) return 0;
  if (disparity.type() != CV_32FC1 || rays.type() != CV_8UC1 || static_mask.type() != CV_8UC1 ||
      prior_mean.type() != CV_32FC1 || rays.size() != disparity.size() ||
      static_mask.size() != disparity.size() || prior_mean.size() != disparity.size())
    throw std::invalid_argument(
        "fillSingleRayDisparities: disparity and prior_mean CV_32FC1, rays and static_mask "
        "CV_8UC1, all of one size");
  const cv::Size size = disparity.size();
  cv::Mat weight(size, CV_32FC1), weighted(size, CV_32FC1);
  for (int v = 0; v < size.height; ++v) {
    const float* d = disparity.ptr<float>(v);
    const uchar* r = rays.ptr<uchar>(v);
    const uchar* s = static_mask.ptr<uchar>(v);
    const float* mu = prior_mean.ptr<float>(v);
    float* w = weight.ptr<float>(v);
    float* wd = weighted.ptr<float>(v);
    for (int u = 0; u < size.width; ++u) {
      const bool measured = d[u] > 0 && std::isfinite(mu[u]) && (s[u] != 0 || r[u] >= 2);
      w[u] = measured ? 1.0f : 0.0f;
      wd[u] = measured ? d[u] - mu[u] : 0.0f;
    }
  }
  // The mean is smooth at this scale: computed on an image 1/scale the size (area sums) and read
  // back bilinearly, it gives the same figures on preset C for a small part of the cost.
  const int scale = std::clamp(static_cast<int>(options.single_ray_sigma / 3), 1, 4);
  const double sigma = options.single_ray_sigma / scale;
  const int half = static_cast<int>(std::ceil(3 * sigma));
  const cv::Size window(2 * half + 1, 2 * half + 1);
  const cv::Size small((size.width + scale - 1) / scale, (size.height + scale - 1) / scale);
  for (cv::Mat* m : {&weight, &weighted}) {
    cv::Mat reduced;
    cv::resize(*m, reduced, small, 0, 0, cv::INTER_AREA);
    // Zero outside the image: the normalization leaves out what is not there.
    cv::GaussianBlur(reduced, reduced, window, sigma, sigma, cv::BORDER_CONSTANT);
    cv::resize(reduced, *m, size, 0, 0, cv::INTER_LINEAR);
  }
  int filled = 0;
  for (int v = 0; v < size.height; ++v) {
    float* d = disparity.ptr<float>(v);
    const uchar* r = rays.ptr<uchar>(v);
    const uchar* s = static_mask.ptr<uchar>(v);
    const float* mu = prior_mean.ptr<float>(v);
    const float* w = weight.ptr<float>(v);
    const float* wd = weighted.ptr<float>(v);
    for (int u = 0; u < size.width; ++u)
      if (s[u] == 0 && r[u] == 1 && std::isfinite(mu[u]) && w[u] >= kSingleRayMinWeight) {
        d[u] = std::max(mu[u] + wd[u] / w[u], kMinFilledDisparity);
        ++filled;
      }
  }
  return filled;
}

}  // namespace lfslam
