#include "pipeline/depth/postprocess.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <opencv2/core/utility.hpp>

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
// fewer than min_size pixels are set invalid. One flood fill per segment, O(pixels).
void removeSpeckles(cv::Mat& disparity, int min_size, float sim_threshold) {
  if (min_size <= 1) return;
  const int w = disparity.cols, h = disparity.rows;
  float* d = disparity.ptr<float>();
  std::vector<uchar> visited(static_cast<size_t>(w) * h, 0);
  std::vector<int> segment;  // Pixel indices of the current segment; also the fill's stack.
  for (int start = 0; start < w * h; ++start) {
    if (visited[start] || !valid(d[start])) continue;
    segment.clear();
    segment.push_back(start);
    visited[start] = 1;
    for (size_t next = 0; next < segment.size(); ++next) {
      const int i = segment[next];
      const int x = i % w, y = i / w;
      const float di = d[i];
      auto visit = [&](int j) {
        if (!visited[j] && valid(d[j]) && std::abs(d[j] - di) <= sim_threshold) {
          visited[j] = 1;
          segment.push_back(j);
        }
      };
      if (x > 0) visit(i - 1);
      if (x + 1 < w) visit(i + 1);
      if (y > 0) visit(i - w);
      if (y + 1 < h) visit(i + w);
    }
    if (static_cast<int>(segment.size()) < min_size)
      for (const int i : segment) d[i] = kInvalidDisparity;
  }
}

// Fills the invalid runs of one line (a row or a column: `count` values `stride` apart) that
// have valid ends on both sides and are at most max_gap long.
void interpolateLine(float* line, int count, int stride, int max_gap) {
  int last_valid = -1;  // Index of the last valid value seen.
  for (int i = 0; i < count; ++i) {
    if (!valid(line[i * stride])) continue;
    const int gap = i - last_valid - 1;
    if (last_valid >= 0 && gap > 0 && gap <= max_gap) {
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
    last_valid = i;
  }
}

void interpolateGaps(cv::Mat& disparity, int max_gap) {
  if (max_gap <= 0) return;
  const int w = disparity.cols, h = disparity.rows;
  float* d = disparity.ptr<float>();
  for (int y = 0; y < h; ++y) interpolateLine(d + static_cast<size_t>(y) * w, w, 1, max_gap);
  for (int x = 0; x < w; ++x) interpolateLine(d + x, h, w, max_gap);
}

// One pass of the adaptive mean along rows (horizontal) or columns: each valid pixel becomes the
// weighted mean of the valid pixels within kAdaptiveMeanRadius along the line, weight
// max(0, kAdaptiveMeanRange - |d_j - d_p|). Neighbours across a depth step of kAdaptiveMeanRange
// px or more get no weight, so discontinuities stay sharp while noise on a surface averages out.
void adaptiveMeanPass(const cv::Mat& src, cv::Mat& dst, bool horizontal) {
  const int w = src.cols, h = src.rows;
  const int lines = horizontal ? h : w, length = horizontal ? w : h;
  const size_t along = horizontal ? 1 : static_cast<size_t>(w);
  const size_t across = horizontal ? static_cast<size_t>(w) : 1;
  const float* in = src.ptr<float>();
  float* out = dst.ptr<float>();
  cv::parallel_for_(cv::Range(0, lines), [&](const cv::Range& range) {
    for (int line = range.start; line < range.end; ++line) {
      const float* s = in + line * across;
      float* o = out + line * across;
      for (int i = 0; i < length; ++i) {
        const float dp = s[i * along];
        if (!valid(dp)) {
          o[i * along] = dp;
          continue;
        }
        float weight_sum = 0, sum = 0;
        const int lo = std::max(i - kAdaptiveMeanRadius, 0);
        const int hi = std::min(i + kAdaptiveMeanRadius, length - 1);
        for (int j = lo; j <= hi; ++j) {
          const float dj = s[j * along];
          if (!valid(dj)) continue;
          const float weight = std::max(0.0f, kAdaptiveMeanRange - std::abs(dj - dp));
          weight_sum += weight;
          sum += weight * dj;
        }
        o[i * along] = sum / weight_sum;  // weight_sum >= kAdaptiveMeanRange (the pixel itself).
      }
    }
  });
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

}  // namespace lfslam
