#include "pipeline/depth/support_points.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include <opencv2/core/utility.hpp>

namespace lfslam {
namespace {

// The four descriptors a support match compares sit at (+-2, +-2) around the pixel (ELAS).
constexpr int kSampleReach = 2;
struct Offset {
  int x, y;
};
constexpr std::array<Offset, 4> kSampleOffsets = {{{-2, -2}, {2, -2}, {-2, 2}, {2, 2}}};
// Border points are spaced this many candidate cells apart along each image edge.
constexpr int kBorderSpacingCells = 10;

// One view's inputs, with "usable" false for a missing view (empty descriptors or no static pixel).
struct ViewInput {
  const uchar* descriptors = nullptr;
  size_t row_bytes = 0;
  cv::Mat mask;
  int width = 0, height = 0;
  bool usable = false;

  const uchar* descriptorAt(int x, int y) const {
    return descriptors + static_cast<size_t>(y) * row_bytes +
           static_cast<size_t>(x) * kDescriptorBytes;
  }
  bool isStatic(int x, int y) const {
    return x >= 0 && y >= 0 && x < width && y < height && mask.ptr<uchar>(y)[x] != 0;
  }
  // The pixel and its four sample pixels are inside the image and static.
  bool staticPatch(int x, int y) const {
    if (x < kSampleReach || y < kSampleReach || x >= width - kSampleReach ||
        y >= height - kSampleReach)
      return false;
    if (!isStatic(x, y)) return false;
    for (const Offset& o : kSampleOffsets)
      if (!isStatic(x + o.x, y + o.y)) return false;
    return true;
  }
};

std::vector<ViewInput> viewInputs(const ArrayGeometry& geometry,
                                  const std::vector<DescriptorImage>& descriptors,
                                  const std::vector<cv::Mat>& static_masks) {
  std::vector<ViewInput> views(static_cast<size_t>(geometry.viewCount()));
  for (size_t k = 0; k < views.size(); ++k) {
    ViewInput& v = views[k];
    v.mask = static_masks[k];
    v.width = v.mask.cols;
    v.height = v.mask.rows;
    if (!descriptors[k].empty()) {
      v.descriptors = descriptors[k].data;
      v.row_bytes = descriptors[k].step[0];
    }
    v.usable = v.descriptors != nullptr && cv::countNonZero(v.mask) > 0;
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

// ELAS support matching of pixel (u, v) of view `from` (its patch static) along its epipolar line
// in view `to`: SAD of the four sample descriptors against the warped ones (nearest pixel), over
// every label; labels where a warped sample leaves the image or is dynamic in `to` are skipped.
// The best must beat the best outside +-1 label of it by the ratio support_threshold; the result
// is refined by a parabola through the costs of its neighbouring labels.
class EpipolarMatcher {
 public:
  EpipolarMatcher(const ArrayGeometry& geometry, const std::vector<ViewInput>& views,
                  const DepthOptions& options)
      : geometry_(geometry),
        views_(views),
        options_(options),
        costs_(static_cast<size_t>(options.labelCount())) {}

  std::optional<float> match(int from, int to, int u, int v) {
    const ViewWarp& w = geometry_.warp(to, from);
    const ViewInput& src = views_[static_cast<size_t>(from)];
    const ViewInput& dst = views_[static_cast<size_t>(to)];
    // A p of each sample, so each label costs only the d * c terms and the division.
    std::array<cv::Vec3f, 4> base;
    std::array<const uchar*, 4> source;
    for (size_t s = 0; s < kSampleOffsets.size(); ++s) {
      const float x = static_cast<float>(u + kSampleOffsets[s].x);
      const float y = static_cast<float>(v + kSampleOffsets[s].y);
      base[s] = w.A * cv::Vec3f(x, y, 1.f);
      source[s] = src.descriptorAt(u + kSampleOffsets[s].x, v + kSampleOffsets[s].y);
    }
    const int labels = static_cast<int>(costs_.size());
    int best = -1;
    for (int l = 0; l < labels; ++l) {
      const float d = options_.disp_min + static_cast<float>(l) * options_.disp_step;
      int cost = 0;
      for (size_t s = 0; s < base.size() && cost >= 0; ++s) {
        const float z = base[s][2] + d * w.c[2];
        if (!(z > 0)) {
          cost = -1;
          break;
        }
        const float fx = (base[s][0] + d * w.c[0]) / z, fy = (base[s][1] + d * w.c[1]) / z;
        const int x = cvRound(fx);
        const int y = cvRound(fy);
        if (!dst.isStatic(x, y)) {
          cost = -1;
          break;
        }
        if (options_.sampling == Sampling::kBilinear) {
          const int x0 = std::clamp(static_cast<int>(std::floor(fx)), 0, dst.width - 2);
          const int y0 = std::clamp(static_cast<int>(std::floor(fy)), 0, dst.height - 2);
          const float ax = std::clamp(fx - x0, 0.f, 1.f), ay = std::clamp(fy - y0, 0.f, 1.f);
          const uchar* a = dst.descriptorAt(x0, y0);
          const uchar* b = dst.descriptorAt(x0 + 1, y0);
          const uchar* c = dst.descriptorAt(x0, y0 + 1);
          const uchar* e = dst.descriptorAt(x0 + 1, y0 + 1);
          float sum = 0;
          for (int i = 0; i < kDescriptorBytes; ++i) {
            const float val = (1 - ay) * ((1 - ax) * a[i] + ax * b[i]) + ay * ((1 - ax) * c[i] + ax * e[i]);
            sum += std::abs(val - source[s][i]);
          }
          cost += static_cast<int>(std::lround(16 * sum));
        } else {
          cost += 16 * sad16(source[s], dst.descriptorAt(x, y));
        }
      }
      costs_[static_cast<size_t>(l)] = cost;
      if (cost >= 0 && (best < 0 || cost < costs_[static_cast<size_t>(best)])) best = l;
    }
    if (best < 0) return std::nullopt;
    int second = -1;
    for (int l = 0; l < labels; ++l) {
      const int exclude = std::max(1, static_cast<int>(std::ceil(1.0f / options_.disp_step - 1e-4f)));
      if (std::abs(l - best) <= exclude || costs_[static_cast<size_t>(l)] < 0) continue;
      if (second < 0 || costs_[static_cast<size_t>(l)] < costs_[static_cast<size_t>(second)])
        second = l;
    }
    if (second < 0) return std::nullopt;  // Nothing to compare with: not distinctive.
    const float best_cost = static_cast<float>(costs_[static_cast<size_t>(best)]);
    if (!(best_cost <
          options_.support_threshold * static_cast<float>(costs_[static_cast<size_t>(second)])))
      return std::nullopt;
    float offset = 0;
    if (best > 0 && best + 1 < labels && costs_[static_cast<size_t>(best - 1)] >= 0 &&
        costs_[static_cast<size_t>(best + 1)] >= 0) {
      const float lo = static_cast<float>(costs_[static_cast<size_t>(best - 1)]);
      const float hi = static_cast<float>(costs_[static_cast<size_t>(best + 1)]);
      const float curvature = lo - 2 * best_cost + hi;
      if (curvature > 0) offset = std::clamp(0.5f * (lo - hi) / curvature, -0.5f, 0.5f);
    }
    return options_.disp_min + (static_cast<float>(best) + offset) * options_.disp_step;
  }

  // match() with the left-right check: the pixel found in `to` is matched back into `from` and
  // its disparity, transferred to `from`, must agree within lr_threshold.
  std::optional<float> matchChecked(int from, int to, int u, int v) {
    const std::optional<float> forward = match(from, to, u, v);
    if (!forward) return std::nullopt;
    const cv::Point2f p(static_cast<float>(u), static_cast<float>(v));
    cv::Point2f found;
    const float d_to = geometry_.transferDisparity(to, from, p, *forward, &found);
    if (!std::isfinite(d_to) || !std::isfinite(found.x) || !std::isfinite(found.y))
      return std::nullopt;
    const int uj = cvRound(found.x), vj = cvRound(found.y);
    if (!views_[static_cast<size_t>(to)].staticPatch(uj, vj)) return std::nullopt;
    const std::optional<float> backward = match(to, from, uj, vj);
    if (!backward) return std::nullopt;
    const float d_back = geometry_.transferDisparity(
        from, to, {static_cast<float>(uj), static_cast<float>(vj)}, *backward, nullptr);
    if (!(std::abs(d_back - *forward) <= options_.lr_threshold)) return std::nullopt;
    return forward;
  }

  // The disparity of (u, v) of `from` from its side neighbours: one that passes, or the mean of
  // two that pass and agree within lr_threshold (two that disagree: none).
  std::optional<float> matchNeighbours(int from, const std::array<int, 2>& neighbours, int u,
                                       int v) {
    std::array<float, 2> found{};
    int count = 0;
    for (const int to : neighbours) {
      if (to < 0) continue;
      if (const std::optional<float> d = matchChecked(from, to, u, v)) found[count++] = *d;
    }
    if (count == 0) return std::nullopt;
    if (count == 2) {
      if (!(std::abs(found[0] - found[1]) <= options_.lr_threshold)) return std::nullopt;
      return 0.5f * (found[0] + found[1]);
    }
    return found[0];
  }

 private:
  const ArrayGeometry& geometry_;
  const std::vector<ViewInput>& views_;
  const DepthOptions& options_;
  std::vector<int> costs_;
};

// Grid candidates of view `view` that are static with their samples and textured enough.
bool isCandidate(const ViewInput& view, int u, int v, const DepthOptions& options) {
  return view.staticPatch(u, v) &&
         descriptorTexture(view.descriptorAt(u, v)) >= options.support_texture;
}

// True when some label puts pixel (u, v) of `view` on a dynamic pixel inside the reference: only
// such candidates can give support behind the reference's people.
bool reachesDynamicReference(const ArrayGeometry& geometry, const ViewInput& reference, int view,
                             int u, int v, const DepthOptions& options) {
  const ViewWarp& w = geometry.warp(geometry.referenceView(), view);
  const int labels = options.labelCount();
  for (int l = 0; l < labels; ++l) {
    const float d = options.disp_min + static_cast<float>(l) * options.disp_step;
    if (!(w.depthRatio(static_cast<float>(u), static_cast<float>(v), d) > 0)) continue;
    const cv::Point2f p = w.apply(static_cast<float>(u), static_cast<float>(v), d);
    const int x = cvRound(p.x), y = cvRound(p.y);
    if (x >= 0 && y >= 0 && x < reference.width && y < reference.height &&
        reference.mask.ptr<uchar>(y)[x] == 0)
      return true;
  }
  return false;
}

// Runs `body(matcher, u, v, out)` over the candidate grid of a width x height view, rows in
// parallel (one matcher per chunk of rows), and concatenates the rows' points in row order, so
// the result does not depend on the threads.
template <typename Body>
std::vector<SupportPoint> overCandidateGrid(const ArrayGeometry& geometry,
                                            const std::vector<ViewInput>& views,
                                            const DepthOptions& options, int width, int height,
                                            Body body) {
  const int step = options.candidate_stepsize;
  std::vector<int> rows;
  for (int v = 0; v < height; v += step)
    if (v >= kSampleReach && v < height - kSampleReach) rows.push_back(v);
  std::vector<std::vector<SupportPoint>> per_row(rows.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(rows.size())), [&](const cv::Range& range) {
    EpipolarMatcher matcher(geometry, views, options);
    for (int r = range.start; r < range.end; ++r) {
      for (int u = 0; u < width; u += step) {
        if (u < kSampleReach || u >= width - kSampleReach) continue;
        body(matcher, u, rows[static_cast<size_t>(r)], per_row[static_cast<size_t>(r)]);
      }
    }
  });
  std::vector<SupportPoint> all;
  for (auto& row : per_row) all.insert(all.end(), row.begin(), row.end());
  return all;
}

// Corners and points along the image border with the disparity of the nearest support point, so
// that the triangulation covers the whole image (ELAS adds the four corners).
void addBorderPoints(std::vector<SupportPoint>& points, int width, int height,
                     const DepthOptions& options) {
  if (points.empty()) return;
  const float right = static_cast<float>(width - 1), bottom = static_cast<float>(height - 1);
  const float spacing = static_cast<float>(kBorderSpacingCells * options.candidate_stepsize);
  std::vector<cv::Point2f> border;
  // Each edge from its first corner up to, not including, the next (where the next edge starts).
  auto along = [&](cv::Point2f a, cv::Point2f b) {
    const float length = static_cast<float>(cv::norm(b - a));
    const int segments = std::max(1, static_cast<int>(std::ceil(length / spacing)));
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
  std::vector<size_t> order(points.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto key = [&](size_t i) {
    const Cell c = cellOf(points[i]);
    return std::make_tuple(c.v, c.u, points[i].source != SupportSource::kReference, points[i].d);
  };
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return key(a) < key(b); });
  int duplicates = 0;
  for (size_t begin = 0; begin < order.size();) {
    const Cell c = cellOf(points[order[begin]]);
    size_t end = begin;
    while (end < order.size() && cellOf(points[order[end]]).u == c.u &&
           cellOf(points[order[end]]).v == c.v)
      ++end;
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
    std::vector<int> head(static_cast<size_t>(cols * rows), -1), next(kept.size(), -1);
    for (size_t i = 0; i < kept.size(); ++i) {
      const Cell c = cellOf(kept[i]);
      int& h = head[static_cast<size_t>((c.v - min_v) * cols + (c.u - min_u))];
      next[i] = h;
      h = static_cast<int>(i);
    }
    const long long window = options.incon_window_size;
    for (const SupportPoint& p : kept) {
      const Cell c = cellOf(p);
      int support = 0;
      for (long long v = std::max(min_v, c.v - window); v <= std::min(max_v, c.v + window); ++v) {
        for (long long u = std::max(min_u, c.u - window); u <= std::min(max_u, c.u + window); ++u) {
          for (int j = head[static_cast<size_t>((v - min_v) * cols + (u - min_u))]; j >= 0;
               j = next[static_cast<size_t>(j)]) {
            if (std::abs(kept[static_cast<size_t>(j)].d - p.d) <=
                static_cast<float>(options.incon_threshold))
              ++support;
          }
        }
      }
      if (support >= options.incon_min_support) consistent.push_back(p);
    }
  }
  if (counts) {
    counts->removed_duplicate += duplicates;
    counts->removed_inconsistent += static_cast<int>(kept.size() - consistent.size());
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

  std::vector<SupportPoint> points;
  if (reference.usable) {
    const std::array<int, 2> neighbours = sideNeighbours(geometry, views, ref, -1);
    std::atomic<int> tried{0};
    points = overCandidateGrid(
        geometry, views, options, reference.width, reference.height,
        [&](EpipolarMatcher& matcher, int u, int v, std::vector<SupportPoint>& out) {
          if (!isCandidate(reference, u, v, options)) return;
          ++tried;
          if (const std::optional<float> d = matcher.matchNeighbours(ref, neighbours, u, v))
            out.push_back(
                {static_cast<float>(u), static_cast<float>(v), *d, SupportSource::kReference});
        });
    set.candidates = tried;
  }
  // Other views only help where the reference has dynamic pixels.
  const bool reference_has_dynamic =
      cv::countNonZero(reference.mask) < static_cast<int>(reference.mask.total());
  if (options.support_from_other_views && reference_has_dynamic) {
    for (int i = 0; i < geometry.viewCount(); ++i) {
      const ViewInput& view = views[static_cast<size_t>(i)];
      if (i == ref || !view.usable) continue;
      const std::array<int, 2> neighbours = sideNeighbours(geometry, views, i, ref);
      if (neighbours[0] < 0 && neighbours[1] < 0) continue;
      std::vector<SupportPoint> found = overCandidateGrid(
          geometry, views, options, view.width, view.height,
          [&](EpipolarMatcher& matcher, int u, int v, std::vector<SupportPoint>& out) {
            if (!isCandidate(view, u, v, options) ||
                !reachesDynamicReference(geometry, reference, i, u, v, options))
              return;
            const std::optional<float> d = matcher.matchNeighbours(i, neighbours, u, v);
            if (!d) return;
            cv::Point2f p;
            const float d_ref = geometry.transferDisparity(
                ref, i, {static_cast<float>(u), static_cast<float>(v)}, *d, &p);
            if (!std::isfinite(d_ref) || !std::isfinite(p.x) || !std::isfinite(p.y)) return;
            const int x = cvRound(p.x), y = cvRound(p.y);
            if (x < 0 || y < 0 || x >= reference.width || y >= reference.height ||
                reference.mask.ptr<uchar>(y)[x] != 0)
              return;
            out.push_back({p.x, p.y, d_ref, SupportSource::kOtherViews});
          });
      points.insert(points.end(), found.begin(), found.end());
    }
  }

  set.points = filterSupportPoints(std::move(points), options, &set);
  for (const SupportPoint& p : set.points) {
    if (p.source == SupportSource::kReference) ++set.from_reference;
    if (p.source == SupportSource::kOtherViews) ++set.from_other_views;
  }
  addBorderPoints(set.points, reference.width, reference.height, options);
  return set;
}

}  // namespace lfslam
