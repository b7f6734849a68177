// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/depth/disparity_prior.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>
#include <opencv2/core/utility.hpp>

namespace lfslam {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using VertexBase = CGAL::Triangulation_vertex_base_with_info_2<int, Kernel>;
using DataStructure = CGAL::Triangulation_data_structure_2<VertexBase>;
using Delaunay = CGAL::Delaunay_triangulation_2<Kernel, DataStructure>;

// The plane sweep keeps this many separated minima per cell, each with its +-1 px neighbours.
constexpr int kSweepMinima = 3;
// Pixels sampled per cell and axis by the plane sweep.
constexpr int kSweepSamplesPerAxis = 4;

float labelDisparity(int label, const DepthOptions& options) {
  return options.disp_min + static_cast<float>(label) * options.disp_step;
}

// The labels within +-1 px of the label nearest to disparity d (clamped to the range).
std::pair<int, int> labelsAround(float d, const DepthOptions& options) {
  const int last = options.labelCount() - 1;
  const int nearest = std::clamp(
      static_cast<int>(std::lround((d - options.disp_min) / options.disp_step)), 0, last);
  const int reach = static_cast<int>(std::floor(1.0f / options.disp_step + 1e-4f));
  return {std::max(0, nearest - reach), std::min(last, nearest + reach)};
}

DisparityPrior emptyPrior(cv::Size size, const DepthOptions& options) {
  DisparityPrior prior;
  prior.grid_cols = (size.width + options.grid_size - 1) / options.grid_size;
  prior.grid_rows = (size.height + options.grid_size - 1) / options.grid_size;
  prior.mean = cv::Mat(size, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  prior.grid = cv::Mat::zeros(prior.grid_rows * prior.grid_cols, 1 + kMaxGridCandidates, CV_16SC1);
  return prior;
}

// Writes one cell's labels from per-label votes: all voted labels when they fit, else the
// kMaxGridCandidates most voted (ties: the lower label), ascending either way.
void writeCell(DisparityPrior& prior, int cell, const std::vector<int>& votes) {
  std::vector<int> labels;
  for (int l = 0; l < static_cast<int>(votes.size()); ++l)
    if (votes[static_cast<size_t>(l)] > 0) labels.push_back(l);
  if (static_cast<int>(labels.size()) > kMaxGridCandidates) {
    std::stable_sort(labels.begin(), labels.end(), [&](int a, int b) {
      return votes[static_cast<size_t>(a)] > votes[static_cast<size_t>(b)];
    });
    labels.resize(kMaxGridCandidates);
    std::sort(labels.begin(), labels.end());
  }
  short* row = prior.grid.ptr<short>(cell);
  row[0] = static_cast<short>(labels.size());
  for (size_t i = 0; i < labels.size(); ++i) row[1 + i] = static_cast<short>(labels[i]);
}

// Triangle (a, b, c) (inclusive edges) and its plane d = alpha u + beta v + gamma, for
// rasterize(); `degenerate` for collinear corners (skipped).
struct TrianglePlane {
  const SupportPoint *a, *b, *c;
  double det, alpha, beta, gamma;
  int x0, x1, y0, y1;  // the pixels of the bounding box, clipped to the image
  bool degenerate;
};

TrianglePlane trianglePlane(const SupportPoint& a, const SupportPoint& b, const SupportPoint& c,
                            cv::Size size) {
  TrianglePlane t{&a, &b, &c, 0, 0, 0, 0, 0, -1, 0, -1, true};
  const double ux1 = b.u - a.u, vy1 = b.v - a.v, dd1 = b.d - a.d;
  const double ux2 = c.u - a.u, vy2 = c.v - a.v, dd2 = c.d - a.d;
  t.det = ux1 * vy2 - ux2 * vy1;
  if (!(std::abs(t.det) > 1e-9)) return t;
  t.degenerate = false;
  t.alpha = (dd1 * vy2 - dd2 * vy1) / t.det;
  t.beta = (ux1 * dd2 - ux2 * dd1) / t.det;
  t.gamma = a.d - t.alpha * a.u - t.beta * a.v;
  t.x0 = std::max(0, static_cast<int>(std::ceil(std::min({a.u, b.u, c.u}))));
  t.x1 = std::min(size.width - 1, static_cast<int>(std::floor(std::max({a.u, b.u, c.u}))));
  t.y0 = std::max(0, static_cast<int>(std::ceil(std::min({a.v, b.v, c.v}))));
  t.y1 = std::min(size.height - 1, static_cast<int>(std::floor(std::max({a.v, b.v, c.v}))));
  return t;
}

// Edge function of (p, q) at (x, y): twice the signed area of (p, q, (x, y)).
inline double edge(double px, double py, double qx, double qy, double x, double y) {
  return (qx - px) * (y - py) - (qy - py) * (x - px);
}

// A column range of row y that holds every pixel of the row that the exact test of rasterize()
// can accept: per edge, the real half-plane edge / det >= tolerance solved for x, widened by
// 2 px and clipped to the box. The float test is off the real one by far less: the edges' x
// slopes are >= 1e-6 (else they give no bound), rounding errors of the edge values ~1e-10.
void rowRange(const TrianglePlane& t, double tolerance, int y, int& x_lo, int& x_hi) {
  double lo = t.x0, hi = t.x1;
  const SupportPoint* corners[3][2] = {{t.b, t.c}, {t.c, t.a}, {t.a, t.b}};
  const double sign = t.det > 0 ? 1.0 : -1.0;
  for (const auto& pq : corners) {
    const SupportPoint &p = *pq[0], &q = *pq[1];
    // sign * edge(x) = sign * (k - m x) >= tolerance * |det|, edge(x) = k - m x.
    const double m = static_cast<double>(q.v) - p.v;
    if (std::abs(m) < 1e-6) continue;  // (nearly) the same along the row: no bound
    const double k = (static_cast<double>(q.u) - p.u) * (y - static_cast<double>(p.v)) + m * p.u;
    // where sign * edge = tolerance * |det|
    const double bound = (k - sign * tolerance * std::abs(t.det)) / m;
    if (sign * m > 0)
      hi = std::min(hi, bound);  // sign * edge falls with x
    else
      lo = std::max(lo, bound);
  }
  const double margin_lo = t.x0 - 4.0, margin_hi = t.x1 + 4.0;  // keeps the casts in range
  x_lo = std::max(t.x0, static_cast<int>(std::floor(std::clamp(lo, margin_lo, margin_hi))) - 2);
  x_hi = std::min(t.x1, static_cast<int>(std::ceil(std::clamp(hi, margin_lo, margin_hi))) + 2);
}

// Fills the pixels of rows [row_begin, row_end) of triangle t with its plane, those whose
// barycentric weights relative to the signed area are all >= a small negative tolerance (it keeps
// shared edges covered).
void rasterize(const TrianglePlane& t, int row_begin, int row_end, cv::Mat& mean) {
  if (t.degenerate) return;
  constexpr double kEdgeTolerance = -1e-7;
  const SupportPoint &a = *t.a, &b = *t.b, &c = *t.c;
  for (int y = std::max(t.y0, row_begin); y <= std::min(t.y1, row_end - 1); ++y) {
    float* row = mean.ptr<float>(y);
    int x_lo, x_hi;
    rowRange(t, kEdgeTolerance, y, x_lo, x_hi);
    for (int x = x_lo; x <= x_hi; ++x) {
      const double w0 = edge(b.u, b.v, c.u, c.v, x, y) / t.det;
      const double w1 = edge(c.u, c.v, a.u, a.v, x, y) / t.det;
      const double w2 = edge(a.u, a.v, b.u, b.v, x, y) / t.det;
      if (w0 < kEdgeTolerance || w1 < kEdgeTolerance || w2 < kEdgeTolerance) continue;
      row[x] = static_cast<float>(t.alpha * x + t.beta * y + t.gamma);
    }
  }
}

}  // namespace

float priorEnergy(float delta, const DepthOptions& options) {
  const float gaussian = std::exp(-delta * delta / (2 * options.sigma * options.sigma));
  return (std::log(options.gamma) - std::log(options.gamma + gaussian)) / options.beta;
}

DisparityPrior buildDisparityPrior(const ArrayGeometry& geometry, const SupportPointSet& support,
                                   const std::vector<DescriptorImage>& descriptors,
                                   const std::vector<cv::Mat>& static_masks,
                                   const DepthOptions& options) {
  options.validate();
  checkDepthInputs(geometry, descriptors, static_masks);
  // Indices into support.points of the usable points (the triangles refer to those indices).
  const std::vector<SupportPoint>& points = support.points;
  std::vector<int> usable;
  int matched = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const SupportPoint& p = points[i];
    if (!std::isfinite(p.u) || !std::isfinite(p.v) || !std::isfinite(p.d)) continue;
    usable.push_back(static_cast<int>(i));
    if (p.source != SupportSource::kCorner) ++matched;
  }
  if (matched < options.min_support_points)
    return planeSweepPrior(geometry, descriptors, static_masks, options);

  const cv::Size size = geometry.size(geometry.referenceView());
  DisparityPrior prior = emptyPrior(size, options);

  std::vector<std::pair<Kernel::Point_2, int>> vertices;
  vertices.reserve(usable.size());
  for (const int i : usable)
    vertices.emplace_back(
        Kernel::Point_2(points[static_cast<size_t>(i)].u, points[static_cast<size_t>(i)].v), i);
  Delaunay triangulation(vertices.begin(), vertices.end());
  for (auto face = triangulation.finite_faces_begin(); face != triangulation.finite_faces_end();
       ++face) {
    prior.triangles.push_back(
        {face->vertex(0)->info(), face->vertex(1)->info(), face->vertex(2)->info()});
  }
  // In bands of rows in parallel: each band takes the triangles in the same order, so a pixel
  // on a shared edge keeps the plane of the last triangle that covers it, as in one pass.
  std::vector<TrianglePlane> planes;
  planes.reserve(prior.triangles.size());
  for (const std::array<int, 3>& t : prior.triangles) {
    planes.push_back(trianglePlane(points[static_cast<size_t>(t[0])],
                                   points[static_cast<size_t>(t[1])],
                                   points[static_cast<size_t>(t[2])], size));
  }
  constexpr int kBandRows = 16;
  cv::parallel_for_(cv::Range(0, (size.height + kBandRows - 1) / kBandRows),
                    [&](const cv::Range& bands) {
                      const int begin = bands.start * kBandRows;
                      const int end = std::min(size.height, bands.end * kBandRows);
                      for (const TrianglePlane& t : planes)
                        if (t.y1 >= begin && t.y0 < end) rasterize(t, begin, end, prior.mean);
                    });

  // ELAS' candidate grid: each point votes its labels into its cell and the 8 around it.
  const int labels = options.labelCount();
  std::vector<std::vector<int>> votes(static_cast<size_t>(prior.grid_rows * prior.grid_cols));
  for (const int i : usable) {
    const SupportPoint& p = points[static_cast<size_t>(i)];
    const int cu =
        std::clamp(static_cast<int>(std::floor(p.u / static_cast<float>(options.grid_size))), 0,
                   prior.grid_cols - 1);
    const int cv =
        std::clamp(static_cast<int>(std::floor(p.v / static_cast<float>(options.grid_size))), 0,
                   prior.grid_rows - 1);
    const auto [first, last] = labelsAround(p.d, options);
    for (int y = std::max(0, cv - 1); y <= std::min(prior.grid_rows - 1, cv + 1); ++y) {
      for (int x = std::max(0, cu - 1); x <= std::min(prior.grid_cols - 1, cu + 1); ++x) {
        std::vector<int>& cell = votes[static_cast<size_t>(y * prior.grid_cols + x)];
        if (cell.empty()) cell.assign(static_cast<size_t>(labels), 0);
        for (int l = first; l <= last; ++l) ++cell[static_cast<size_t>(l)];
      }
    }
  }
  for (size_t c = 0; c < votes.size(); ++c) writeCell(prior, static_cast<int>(c), votes[c]);
  return prior;
}

DisparityPrior planeSweepPrior(const ArrayGeometry& geometry,
                               const std::vector<DescriptorImage>& descriptors,
                               const std::vector<cv::Mat>& static_masks,
                               const DepthOptions& options) {
  options.validate();
  checkDepthInputs(geometry, descriptors, static_masks);
  const int ref = geometry.referenceView();
  const cv::Size size = geometry.size(ref);
  DisparityPrior prior = emptyPrior(size, options);
  prior.plane_sweep_fallback = true;
  const int K = geometry.viewCount();
  const int labels = options.labelCount();
  const int sample_step = std::max(1, options.grid_size / kSweepSamplesPerAxis);

  cv::parallel_for_(cv::Range(0, prior.grid_rows * prior.grid_cols), [&](const cv::Range& range) {
    std::vector<double> cost_sum(static_cast<size_t>(labels));
    std::vector<int> cost_count(static_cast<size_t>(labels));
    for (int cell = range.start; cell < range.end; ++cell) {
      const int cx = (cell % prior.grid_cols) * options.grid_size;
      const int cy = (cell / prior.grid_cols) * options.grid_size;
      std::fill(cost_sum.begin(), cost_sum.end(), 0.0);
      std::fill(cost_count.begin(), cost_count.end(), 0);
      for (int y = cy + sample_step / 2; y < std::min(cy + options.grid_size, size.height);
           y += sample_step) {
        for (int x = cx + sample_step / 2; x < std::min(cx + options.grid_size, size.width);
             x += sample_step) {
          for (int l = 0; l < labels; ++l) {
            const float d = labelDisparity(l, options);
            // Variance of the static rays' descriptors: per byte, E[b^2] - E[b]^2, summed.
            std::array<int, kDescriptorBytes> sum{}, sum_sq{};
            int rays = 0;
            for (int k = 0; k < K; ++k) {
              if (descriptors[static_cast<size_t>(k)].empty()) continue;
              const ViewWarp& w = geometry.warp(k, ref);
              const float fx = static_cast<float>(x), fy = static_cast<float>(y);
              if (!(w.depthRatio(fx, fy, d) > 0)) continue;
              const cv::Point2f p = k == ref ? cv::Point2f(fx, fy) : w.apply(fx, fy, d);
              const int px = cvRound(p.x), py = cvRound(p.y);
              const cv::Mat& mask = static_masks[static_cast<size_t>(k)];
              if (px < 0 || py < 0 || px >= mask.cols || py >= mask.rows ||
                  mask.ptr<uchar>(py)[px] == 0)
                continue;
              const uchar* desc = descriptors[static_cast<size_t>(k)].ptr<uchar>(py) +
                                  static_cast<size_t>(px) * kDescriptorBytes;
              for (int b = 0; b < kDescriptorBytes; ++b) {
                sum[static_cast<size_t>(b)] += desc[b];
                sum_sq[static_cast<size_t>(b)] += desc[b] * desc[b];
              }
              ++rays;
            }
            if (rays < 2) continue;
            double variance = 0;
            for (int b = 0; b < kDescriptorBytes; ++b) {
              const double mean = static_cast<double>(sum[static_cast<size_t>(b)]) / rays;
              variance += static_cast<double>(sum_sq[static_cast<size_t>(b)]) / rays - mean * mean;
            }
            cost_sum[static_cast<size_t>(l)] += variance;
            ++cost_count[static_cast<size_t>(l)];
          }
        }
      }
      // Labels seen by fewer than half the best-covered label's pixels are too noisy to rank.
      const int most = *std::max_element(cost_count.begin(), cost_count.end());
      if (most == 0) continue;  // No static rays pair up anywhere in this cell: no candidates.
      std::vector<int> ranked;
      for (int l = 0; l < labels; ++l)
        if (2 * cost_count[static_cast<size_t>(l)] >= most) ranked.push_back(l);
      auto mean_cost = [&](int l) {
        return cost_sum[static_cast<size_t>(l)] / cost_count[static_cast<size_t>(l)];
      };
      std::stable_sort(ranked.begin(), ranked.end(),
                       [&](int a, int b) { return mean_cost(a) < mean_cost(b); });
      std::vector<int> cell_votes(static_cast<size_t>(labels), 0);
      std::vector<float> chosen;
      for (const int l : ranked) {
        if (static_cast<int>(chosen.size()) == kSweepMinima) break;
        const float d = labelDisparity(l, options);
        // Minima closer than 1 px to a better one are the same minimum.
        if (std::any_of(chosen.begin(), chosen.end(),
                        [&](float c) { return std::abs(c - d) <= 1.0f + 1e-4f; }))
          continue;
        chosen.push_back(d);
        const auto [first, last] = labelsAround(d, options);
        for (int m = first; m <= last; ++m) ++cell_votes[static_cast<size_t>(m)];
      }
      writeCell(prior, cell, cell_votes);
    }
  });
  return prior;
}

}  // namespace lfslam
