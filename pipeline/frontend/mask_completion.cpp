// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/frontend/mask_completion.h"

#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

namespace lfslam {
namespace {

struct Sample {
  float u, v;
  int grey;
};

// Mean absolute grey difference of the samples against the other views at disparity d, averaged
// over the views that see at least half of them; +inf when none does.
float matchCost(const ArrayGeometry& geometry, const std::vector<cv::Mat>& gray, int from,
                const std::vector<Sample>& samples, float d) {
  float total = 0;
  int views = 0;
  for (int to = 0; to < geometry.viewCount(); ++to) {
    const cv::Mat& target = gray[static_cast<size_t>(to)];
    if (to == from || target.empty()) continue;
    const ViewWarp& w = geometry.warp(to, from);
    long sum = 0;
    int seen = 0;
    for (const Sample& s : samples) {
      const cv::Point2f q = w.apply(s.u, s.v, d);
      const int x = cvRound(q.x), y = cvRound(q.y);
      if (x < 0 || y < 0 || x >= target.cols || y >= target.rows) continue;
      sum += std::abs(s.grey - target.at<uchar>(y, x));
      ++seen;
    }
    if (seen * 2 < static_cast<int>(samples.size())) continue;
    total += static_cast<float>(sum) / seen;
    ++views;
  }
  return views ? total / views : std::numeric_limits<float>::infinity();
}

}  // namespace

MaskCompletionStats completeDynamicMasks(const ArrayGeometry& geometry,
                                         const std::vector<cv::Mat>& gray, float disp_min,
                                         float disp_max, float disp_step,
                                         const MaskCompletionOptions& options,
                                         std::vector<cv::Mat>& dynamic) {
  const int K = geometry.viewCount();
  if (static_cast<int>(gray.size()) != K || static_cast<int>(dynamic.size()) != K)
    throw std::invalid_argument("completeDynamicMasks: one gray image and one mask per view");
  if (options.block_px < 4 || options.sample_step < 1 || options.coarse_step < 1 ||
      options.grow_px < 0 || !(disp_step > 0) || disp_max < disp_min)
    throw std::invalid_argument("completeDynamicMasks: options out of range");
  MaskCompletionStats stats;
  if (!options.enabled) return stats;
  for (int k = 0; k < K; ++k) {
    const cv::Mat& m = dynamic[static_cast<size_t>(k)];
    if (m.empty() != gray[static_cast<size_t>(k)].empty() ||
        (!m.empty() && (m.type() != CV_8UC1 || gray[static_cast<size_t>(k)].type() != CV_8UC1 ||
                        m.size() != gray[static_cast<size_t>(k)].size())))
      throw std::invalid_argument("completeDynamicMasks: view " + std::to_string(k) +
                                  ": mask and gray image must both be 8-bit and the same size");
  }
  const std::vector<cv::Mat> original = [&] {
    std::vector<cv::Mat> copy(dynamic.size());
    for (size_t k = 0; k < dynamic.size(); ++k) copy[k] = dynamic[k].clone();
    return copy;
  }();
  const int steps = static_cast<int>(std::floor((disp_max - disp_min) / disp_step)) + 1;

  // painted[to][from]: what view `from` carries into view `to`; one writer per (to, from).
  std::vector<cv::Mat> painted(static_cast<size_t>(K * K));
  std::atomic<int> blocks{0};
  cv::parallel_for_(cv::Range(0, K), [&](const cv::Range& range) {
    for (int from = range.start; from < range.end; ++from) {
      const cv::Mat& source = original[static_cast<size_t>(from)];
      if (source.empty()) continue;
      for (int to = 0; to < K; ++to)
        if (to != from && !dynamic[static_cast<size_t>(to)].empty())
          painted[static_cast<size_t>(to * K + from)] = cv::Mat::zeros(source.size(), CV_8UC1);
      const cv::Mat& grey = gray[static_cast<size_t>(from)];
      for (int by = 0; by < source.rows; by += options.block_px) {
        for (int bx = 0; bx < source.cols; bx += options.block_px) {
          const cv::Rect block =
              cv::Rect(bx, by, options.block_px, options.block_px) & cv::Rect({}, source.size());
          if (cv::countNonZero(source(block)) < options.min_block_pixels) continue;
          std::vector<Sample> samples;
          for (int v = block.y; v < block.br().y; v += options.sample_step)
            for (int u = block.x; u < block.br().x; u += options.sample_step)
              if (source.at<uchar>(v, u))
                samples.push_back(
                    {static_cast<float>(u), static_cast<float>(v), grey.at<uchar>(v, u)});
          // Coarse candidates, then every step around the best one.
          int best = -1;
          float best_cost = std::numeric_limits<float>::infinity();
          for (int s = 0; s < steps; s += options.coarse_step) {
            const float c = matchCost(geometry, gray, from, samples, disp_min + s * disp_step);
            if (c < best_cost) best_cost = c, best = s;
          }
          if (best < 0) continue;  // no other view sees it
          const int centre = best;
          for (int s = std::max(0, centre - options.coarse_step + 1);
               s < std::min(steps, centre + options.coarse_step); ++s) {
            const float c = matchCost(geometry, gray, from, samples, disp_min + s * disp_step);
            if (c < best_cost) best_cost = c, best = s;
          }
          const float d = disp_min + best * disp_step;
          for (int to = 0; to < K; ++to) {
            cv::Mat& target = painted[static_cast<size_t>(to * K + from)];
            if (target.empty()) continue;
            const ViewWarp& w = geometry.warp(to, from);
            for (int v = block.y; v < block.br().y; ++v)
              for (int u = block.x; u < block.br().x; ++u) {
                if (!source.at<uchar>(v, u)) continue;
                const cv::Point2f q = w.apply(static_cast<float>(u), static_cast<float>(v), d);
                const int x = cvRound(q.x), y = cvRound(q.y);
                if (x >= 0 && y >= 0 && x < target.cols && y < target.rows)
                  target.at<uchar>(y, x) = 255;
              }
          }
          ++blocks;
        }
      }
    }
  });
  stats.blocks = blocks;

  // Forward painting leaves pinholes where the target view magnifies: close, then grow.
  const int d = 2 * options.grow_px + 1;
  const cv::Mat grow = cv::getStructuringElement(cv::MORPH_ELLIPSE, {d, d});
  const cv::Mat close = cv::getStructuringElement(cv::MORPH_RECT, {3, 3});
  for (int to = 0; to < K; ++to) {
    cv::Mat& mask = dynamic[static_cast<size_t>(to)];
    if (mask.empty()) continue;
    cv::Mat carried = cv::Mat::zeros(mask.size(), CV_8UC1);
    for (int from = 0; from < K; ++from)
      if (!painted[static_cast<size_t>(to * K + from)].empty())
        carried |= painted[static_cast<size_t>(to * K + from)];
    cv::morphologyEx(carried, carried, cv::MORPH_CLOSE, close);
    if (options.grow_px > 0) cv::dilate(carried, carried, grow);
    const int before = cv::countNonZero(mask);
    mask |= carried;
    stats.added_px += cv::countNonZero(mask) - before;
  }
  return stats;
}

}  // namespace lfslam
