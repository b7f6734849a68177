// SPDX-License-Identifier: GPL-3.0-or-later
// Support points (ELAS, extended to the light field as in the paper, section III-C1): sparse,
// confidently matched pixels of the reference view with their disparities, on the static
// background only, including background behind the reference view's people that other views see.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/depth/array_geometry.h"
#include "pipeline/depth/depth_options.h"
#include "pipeline/depth/descriptors.h"

namespace lfslam {

/// Where a support point came from.
enum class SupportSource : uint8_t {
  kReference,   ///< A static reference pixel matched against its neighbouring views.
  kOtherViews,  ///< Matched between two other views, re-projected onto a dynamic reference pixel.
  kCorner,      ///< Added at the image border so that the triangulation covers the image.
};

/// A support point in the reference view.
struct SupportPoint {
  float u = 0;  ///< Column, px (reference pinhole image).
  float v = 0;  ///< Row, px.
  float d = 0;  ///< Generalized disparity in the reference view, px.
  SupportSource source = SupportSource::kReference;
};

/// The support points and what happened on the way.
struct SupportPointSet {
  std::vector<SupportPoint> points;  ///< Kept points (reference, other views, corners).
  int candidates = 0;        ///< Reference grid candidates matched (static and textured enough).
  int from_reference = 0;    ///< Kept from the reference view.
  int from_other_views = 0;  ///< Kept from the other views.
  int removed_inconsistent = 0;  ///< Dropped by the consistency filter.
  int removed_duplicate = 0;     ///< Dropped as duplicates (same place, other views).
  int removed_at_edges = 0;      ///< Dropped beside a depth edge (support_edge_threshold).
};

/// Descriptor texture of one 16-byte descriptor: the sum over its bytes of |b - 128|, i.e. the
/// L1 norm of the Sobel responses it samples (0 on a flat patch). A support candidate needs
/// texture >= support_texture (libelas uses the same sum).
inline int descriptorTexture(const uint8_t* descriptor) {
  int sum = 0;
  for (int i = 0; i < kDescriptorBytes; ++i)
    sum += descriptor[i] > 128 ? descriptor[i] - 128 : 128 - descriptor[i];
  return sum;
}

/// Checks the per-view inputs of the depth stage against the geometry: one CV_8UC1 mask and one
/// CV_8UC(16) descriptor image per view, each of the view's size; an empty descriptor image is
/// accepted for a view whose mask is all zero (a missing view). Throws std::invalid_argument
/// naming the view and what is wrong otherwise.
void checkDepthInputs(const ArrayGeometry& geometry,
                      const std::vector<DescriptorImage>& descriptors,
                      const std::vector<cv::Mat>& static_masks);

/// Finds the support points. `descriptors[k]` and `static_masks[k]` (CV_8UC1, 255 = static,
/// 0 = dynamic; an all-zero mask for a missing view) are per view of `geometry`, in its pinhole
/// image geometry (see checkDepthInputs()). Never throws for degenerate content (no texture,
/// everything dynamic): it returns few or no points and the caller falls back (see
/// DisparityPrior); bad options or inputs throw std::invalid_argument.
///
///  1. Reference points: grid pixels (multiples of candidate_stepsize, 2 px inside the image)
///     whose patch (the pixel and its samples at (+-2, +-2)) is static, with descriptorTexture()
///     >= support_texture, matched against the nearest usable view on each side of the
///     reference by offset() (a view is unusable without descriptors or static pixels, so a
///     missing neighbour is replaced by the next one). Cost of a label: SAD of the 4 sample
///     descriptors against those at the warped positions (nearest pixel; with sampling
///     kBilinear, bilinear reads at the positions whose nearest pixels pass), times 16; labels
///     where a warped sample is behind, outside or dynamic are skipped. Accepted when best <
///     support_threshold * the best more than 1 px of disparity (and at least one label) away,
///     the found pixel matched back agrees within lr_threshold (after transferDisparity),
///     refined by a parabola. Two sides: their mean if they agree within lr_threshold, else
///     dropped; one side: its value.
///  2. With support_from_other_views and a dynamic pixel in the reference: the same for the grid
///     of every other view against its side neighbours other than the reference, transferred to
///     the reference and kept where they land on a dynamic reference pixel. Only candidates
///     that land on one at some label are matched, and left-right checks that cannot change
///     whether a point lands are skipped (same result, less work).
///  3. filterSupportPoints(), then kCorner points: the four corners and, with
///     support_border_cells > 0, border points every that many candidate cells, with the
///     disparity of the nearest kept point (none if nothing kept).
/// Deterministic: the rows of all views run in one parallel loop but the result does not depend
/// on the threads. On x86-64 the label scans use SSE2 (continuous 16-byte aligned descriptor
/// images, sizes below 32768) and give bit for bit the results of the portable scans, which
/// other inputs (views into larger images) take; with AVX2 (checked at run time) the nearest
/// scans use it, with the same results.
SupportPointSet findSupportPoints(const ArrayGeometry& geometry,
                                  const std::vector<DescriptorImage>& descriptors,
                                  const std::vector<cv::Mat>& static_masks,
                                  const DepthOptions& options);

/// For tests: false keeps findSupportPoints() on its SSE2 scans on a CPU with AVX2, where it
/// otherwise uses AVX2 versions of the nearest scans (same results bit for bit). Not to be called
/// while findSupportPoints() runs.
void allowSupportPointAvx2(bool allowed);

/// The filtering step of findSupportPoints() on its own, on non-corner points in reference pixel
/// coordinates (exposed for tests). Cells are those of the candidate grid (candidate_stepsize px,
/// the cell of (u, v) is (round(u / step), round(v / step))). First duplicates: several
/// kOtherViews points in one cell become the one with the median disparity (the lower middle one
/// for an even count), and kOtherViews points in a cell that holds a kReference point are dropped
/// (the reference observed it directly). Then ELAS' consistency test: a point is kept when at
/// least incon_min_support points, itself included as libelas counts, lie within
/// incon_window_size cells and incon_threshold px of its disparity. Then, with
/// support_edge_threshold > 0, the points near people (kOtherViews, or with such a point within
/// the radius) that have another kept point within 2 cells (Euclidean, 2 * candidate_stepsize
/// px) whose disparity differs by more than it are dropped. Adds to the removal counts.
std::vector<SupportPoint> filterSupportPoints(std::vector<SupportPoint> points,
                                              const DepthOptions& options, SupportPointSet* counts);

}  // namespace lfslam
