// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/segmentation/fused/fused_segmenter.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "pipeline/core/image.h"

namespace lfslam {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Mean of |a - b| over a window where both are finite (NaN: outside a view); `valid` gets 255
// where at least 70 % of the window was.
cv::Mat windowedDifference(const cv::Mat& a, const cv::Mat& b, int window, cv::Mat& valid) {
  cv::Mat diff = cv::abs(a - b);
  cv::Mat finite = diff == diff;  // NaN != NaN
  diff.setTo(0, ~finite);
  cv::Mat weight;
  finite.convertTo(weight, CV_32F, 1.0 / 255);
  const cv::Size w(window, window);
  cv::boxFilter(diff, diff, CV_32F, w, {-1, -1}, false, cv::BORDER_REPLICATE);
  cv::boxFilter(weight, weight, CV_32F, w, {-1, -1}, false, cv::BORDER_REPLICATE);
  valid = weight >= 0.7 * window * window;
  cv::Mat mean = diff / cv::max(weight, 1.0f);
  return mean;
}

// The smallest windowedDifference of `reference` against several candidates, and where any
// of them was valid.
struct BestDifference {
  cv::Mat best, valid;
  BestDifference(cv::Size size)
      : best(size, CV_32FC1, cv::Scalar(std::numeric_limits<float>::max())),
        valid(cv::Mat::zeros(size, CV_8UC1)) {}
  void add(const cv::Mat& reference, const cv::Mat& candidate, int window) {
    cv::Mat v;
    cv::Mat e = windowedDifference(reference, candidate, window, v);
    e.setTo(std::numeric_limits<float>::max(), ~v);
    best = cv::min(best, e);
    valid |= v;
  }
};

// The gain (0.5..2) that matches `image` to `reference` on the pixels `where`; 1 without any.
double matchingGain(const cv::Mat& image, const cv::Mat& reference, const cv::Mat& where) {
  const double mean_image = cv::mean(image, where)[0];
  return mean_image > 0 ? std::clamp(cv::mean(reference, where)[0] / mean_image, 0.5, 2.0) : 1.0;
}

// 3x3 minimum and maximum of a disparity map whose NaN are unknown (NaN stays NaN).
void localRange(const cv::Mat& d, cv::Mat& lo, cv::Mat& hi) {
  const cv::Mat known = d == d;
  cv::Mat for_min = d.clone(), for_max = d.clone();
  for_min.setTo(std::numeric_limits<float>::max(), ~known);
  for_max.setTo(-std::numeric_limits<float>::max(), ~known);
  cv::erode(for_min, lo, cv::Mat());
  cv::dilate(for_max, hi, cv::Mat());
  lo.setTo(kNaN, ~known);
  hi.setTo(kNaN, ~known);
}

// Regions of `mask` smaller than `min_pixels` are cleared.
void dropSmallRegions(cv::Mat& mask, int min_pixels) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  std::vector<uchar> small(static_cast<size_t>(n), 0);
  for (int i = 1; i < n; ++i)
    small[static_cast<size_t>(i)] = stats.at<int>(i, cv::CC_STAT_AREA) < min_pixels;
  for (int y = 0; y < mask.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uchar* m = mask.ptr<uchar>(y);
    for (int x = 0; x < mask.cols; ++x)
      if (small[static_cast<size_t>(l[x])]) m[x] = 0;
  }
}

// Regions of `mask` in which more than `share` of the `checkable` pixels are `verified` are
// cleared (regions with no checkable pixel stay).
void dropVerifiedRegions(cv::Mat& mask, const cv::Mat& verified, const cv::Mat& checkable,
                         double share) {
  cv::Mat labels;
  const int n = cv::connectedComponents(mask, labels, 8, CV_32S);
  std::vector<int> checked(static_cast<size_t>(n), 0), seen_again(static_cast<size_t>(n), 0);
  for (int y = 0; y < mask.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const uchar* c = checkable.ptr<uchar>(y);
    const uchar* v = verified.ptr<uchar>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (!c[x] || l[x] == 0) continue;
      ++checked[static_cast<size_t>(l[x])];
      if (v[x]) ++seen_again[static_cast<size_t>(l[x])];
    }
  }
  for (int y = 0; y < mask.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uchar* m = mask.ptr<uchar>(y);
    for (int x = 0; x < mask.cols; ++x) {
      const size_t i = static_cast<size_t>(l[x]);
      if (i > 0 && seen_again[i] > share * checked[i]) m[x] = 0;
    }
  }
}

// Holes of `mask` (regions of its complement that do not touch the image border) are filled
// unless more than `share` of their pixels are `verified` (the background seen between an arm
// and the body).
void fillHoles(cv::Mat& mask, const cv::Mat& verified, double share) {
  cv::Mat labels;
  const int n = cv::connectedComponents(~mask, labels, 4, CV_32S);
  std::vector<int> area(static_cast<size_t>(n), 0), seen(static_cast<size_t>(n), 0);
  std::vector<uchar> border(static_cast<size_t>(n), 0);
  for (int y = 0; y < mask.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const uchar* v = verified.ptr<uchar>(y);
    for (int x = 0; x < mask.cols; ++x) {
      const size_t i = static_cast<size_t>(l[x]);
      ++area[i];
      if (v[x]) ++seen[i];
      if (x == 0 || y == 0 || x == mask.cols - 1 || y == mask.rows - 1) border[i] = 1;
    }
  }
  for (int y = 0; y < mask.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uchar* m = mask.ptr<uchar>(y);
    for (int x = 0; x < mask.cols; ++x) {
      const size_t i = static_cast<size_t>(l[x]);
      if (i > 0 && !border[i] && seen[i] <= share * area[i]) m[x] = 255;
    }
  }
}

}  // namespace

FusedSegmenter::FusedSegmenter(const ArrayGeometry& geometry, FusedSegmenterOptions options,
                               double threshold, std::unique_ptr<Segmenter> network)
    : geometry_(geometry),
      options_(options),
      threshold_(threshold),
      network_(std::move(network)),
      scale_(options.scale) {
  if (!network_) throw std::invalid_argument("segmentation.fused: no network cue");
  if (options_.scale < 1 || options_.scale > 8)
    throw std::invalid_argument("segmentation.fused.scale must be 1..8");
  if (options_.window_px < 1 || options_.window_px % 2 == 0)
    throw std::invalid_argument("segmentation.fused.window_px must be odd and >= 1");
  if (!(options_.agree_grey > 0 && options_.agree_grey < options_.disagree_grey))
    throw std::invalid_argument(
        "segmentation.fused: agree_grey must be > 0 and below disagree_grey");
  if (!(options_.front_ratio == 0 || options_.front_ratio > 1))
    throw std::invalid_argument("segmentation.fused.front_ratio must be 0 (off) or > 1");
  if (!(options_.veto_share >= 0 && options_.veto_share <= 1))
    throw std::invalid_argument("segmentation.fused.veto_share must be in [0, 1]");
  const int ref = geometry_.referenceView();
  const cv::Size full = geometry_.size(ref);
  working_size_ = cv::Size(full.width / scale_, full.height / scale_);
  undistort_x_.resize(static_cast<size_t>(geometry_.viewCount()));
  undistort_y_.resize(undistort_x_.size());
  if (!geometry_.distortionFree())
    for (int k = 0; k < geometry_.viewCount(); ++k)
      geometry_.undistortMaps(k, undistort_x_[static_cast<size_t>(k)],
                              undistort_y_[static_cast<size_t>(k)]);
  // Every raw reference pixel's place in the working pinhole image: where the fused mask is read.
  const CameraModel& m = geometry_.model(ref);
  const cv::Mat rays = m.normalizedRayMap();
  raw_to_pinhole_x_.create(full, CV_32FC1);
  raw_to_pinhole_y_.create(full, CV_32FC1);
  const double s = scale_;
  for (int v = 0; v < full.height; ++v)
    for (int u = 0; u < full.width; ++u) {
      const cv::Vec2d r = rays.at<cv::Vec2d>(v, u);
      raw_to_pinhole_x_.at<float>(v, u) = static_cast<float>((r[0] * m.fx + m.cx + 0.5) / s - 0.5);
      raw_to_pinhole_y_.at<float>(v, u) = static_cast<float>((r[1] * m.fy + m.cy + 0.5) / s - 0.5);
    }
}

FusedSegmenter::~FusedSegmenter() = default;

std::vector<cv::Mat> FusedSegmenter::dynamicProbability(const Snapshot& snapshot) {
  report_ = {};
  age_.release();
  return network_->dynamicProbability(snapshot);
}

std::vector<cv::Mat> FusedSegmenter::segment(const Snapshot& snapshot,
                                             const SegmentationContext& context) {
  std::vector<cv::Mat> probability = network_->dynamicProbability(snapshot);
  const int ref = geometry_.referenceView();
  const size_t r = static_cast<size_t>(ref);
  if (static_cast<int>(snapshot.frames.size()) != geometry_.viewCount())
    throw std::invalid_argument("segmentation fused: the snapshot has " +
                                std::to_string(snapshot.frames.size()) + " frames, the array " +
                                std::to_string(geometry_.viewCount()) + " views");
  report_ = {};
  background_.release();
  report_.working_pixels = working_size_.area();
  const cv::Mat& reference = snapshot.frames[r].image;
  if (reference.empty()) {
    age_.release();
    return probability;
  }
  // The network's reference mask in the working pinhole geometry.
  cv::Mat net =
      probability[r].empty() ? cv::Mat::zeros(reference.size(), CV_32FC1) : probability[r];
  if (net.type() == CV_8UC1) net.convertTo(net, CV_32F, 1.0 / 255);
  if (!undistort_x_[r].empty())
    cv::remap(net, net, undistort_x_[r], undistort_y_[r], cv::INTER_LINEAR);
  cv::resize(net, net, working_size_, 0, 0, cv::INTER_AREA);
  report_.network = net >= threshold_;
  report_.network_px = cv::countNonZero(report_.network);

  const cv::Mat& bg = context.background_disparity;
  const bool remembered = !bg.empty() && cv::countNonZero(bg == bg) > 0;
  if (!remembered) {
    report_.network_only = true;
    report_.fused = report_.network;
    report_.fused_px = report_.network_px;
    age_.release();
    return probability;
  }
  report_.network_only = false;
  background_ = bg;
  std::vector<cv::Mat> gray(snapshot.frames.size());
  for (size_t k = 0; k < snapshot.frames.size(); ++k) {
    const cv::Mat& image = snapshot.frames[k].image;
    if (image.empty()) continue;
    cv::Mat g = toGray(image);
    if (!undistort_x_[k].empty())
      cv::remap(g, g, undistort_x_[k], undistort_y_[k], cv::INTER_LINEAR);
    cv::resize(g, g, working_size_, 0, 0, cv::INTER_AREA);
    g.convertTo(gray[k], CV_32F);
  }
  geometricCue(gray, bg);
  cv::Mat seen_again = report_.verified_static.clone();
  if (options_.appearance) appearanceCue(gray[r], context.background_grey, seen_again);
  // A network region whose checkable pixels mostly show the remembered background is no person
  // (a poster, a patterned wall): dropped whole. A person's pixels disagree with the views.
  if (options_.veto)
    dropVerifiedRegions(report_.network, report_.verified_static, checkable_, options_.veto_share);
  // Speckles of the geometric cue are noise, not evidence to carry.
  dropSmallRegions(report_.geometric, options_.min_region_px);
  cv::Mat cues = report_.geometric.clone();
  if (!report_.appearance.empty()) {
    dropSmallRegions(report_.appearance, options_.min_region_px);
    cues |= report_.appearance;
  }
  const cv::Mat evidence = report_.network | cues;
  if (options_.carry) {
    report_.carried = carriedMask(context, evidence, seen_again);
    cues |= report_.carried;
  }
  // Gaps between the found parts of one person (uniform clothes match anywhere) are closed;
  // the background verified between two people is not bridged: the veto comes after. The
  // network's own pixels are not vetoed (stripes along the baseline match at any depth).
  cv::Mat fused = cues | report_.network;
  if (options_.close_px > 0) {
    const int d = 2 * options_.close_px + 1;
    cv::morphologyEx(fused, fused, cv::MORPH_CLOSE,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, {d, d}));
  }
  if (options_.veto) fused &= ~(seen_again & ~report_.network);
  // Small regions are noise of the cues, not people.
  dropSmallRegions(fused, options_.min_region_px);
  // A hole inside a person is a part no cue found (a uniform shirt in front of a background the
  // memory never saw), unless the views verify the background there.
  fillHoles(fused, report_.verified_static, 0.2);
  report_.fused = fused;
  report_.fused_px = cv::countNonZero(fused);
  report_.geometric_px = cv::countNonZero(report_.geometric);
  if (!report_.appearance.empty()) report_.appearance_px = cv::countNonZero(report_.appearance);
  report_.verified_static_px = cv::countNonZero(report_.verified_static);
  if (!report_.carried.empty()) report_.carried_px = cv::countNonZero(report_.carried);
  probability[r] = toRawReference(fused);
  return probability;
}

void FusedSegmenter::geometricCue(const std::vector<cv::Mat>& gray,
                                  const cv::Mat& background_disparity) {
  const int ref = geometry_.referenceView();
  const cv::Mat& g_ref = gray[static_cast<size_t>(ref)];
  cv::Mat bg;
  cv::resize(background_disparity, bg, working_size_, 0, 0, cv::INTER_NEAREST);
  cv::Mat lo, hi;
  localRange(bg, lo, hi);
  const cv::Mat hypotheses[3] = {bg, lo, hi};
  const float s = static_cast<float>(scale_);
  // Each other view sampled where the remembered surface lands in it, under each hypothesis.
  std::vector<int> others;
  std::vector<std::array<cv::Mat, 3>> warped;
  for (int k = 0; k < geometry_.viewCount(); ++k) {
    if (k == ref || gray[static_cast<size_t>(k)].empty()) continue;
    const ViewWarp& w = geometry_.warp(k, ref);
    std::array<cv::Mat, 3> images;
    for (int h = 0; h < 3; ++h) {
      cv::Mat map_x(working_size_, CV_32FC1), map_y(working_size_, CV_32FC1);
      for (int y = 0; y < working_size_.height; ++y) {
        const float* d = hypotheses[h].ptr<float>(y);
        float* mx = map_x.ptr<float>(y);
        float* my = map_y.ptr<float>(y);
        for (int x = 0; x < working_size_.width; ++x) {
          if (std::isnan(d[x])) {
            mx[x] = my[x] = -1000;
            continue;
          }
          const cv::Point2f p = w.apply((x + 0.5f) * s - 0.5f, (y + 0.5f) * s - 0.5f, d[x]);
          mx[x] = (p.x + 0.5f) / s - 0.5f;
          my[x] = (p.y + 0.5f) / s - 0.5f;
        }
      }
      cv::remap(gray[static_cast<size_t>(k)], images[static_cast<size_t>(h)], map_x, map_y,
                cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(kNaN));
    }
    // The view's gain against the reference on the pixels both see at the remembered depth.
    const double gain = matchingGain(images[0], g_ref, (images[0] == images[0]) & (g_ref == g_ref));
    for (cv::Mat& img : images) img *= gain;
    others.push_back(k);
    warped.push_back(images);
  }
  const cv::Size size = working_size_;
  cv::Mat agree_count = cv::Mat::zeros(size, CV_8UC1), disagree_count = agree_count.clone(),
          valid_count = agree_count.clone(), pair_agrees = agree_count.clone();
  const int win = options_.window_px;
  const float agree = static_cast<float>(options_.agree_grey);
  const float disagree = static_cast<float>(options_.disagree_grey);
  for (size_t i = 0; i < others.size(); ++i) {
    // The reference against view i: the best of the three hypotheses.
    BestDifference d(size);
    for (int h = 0; h < 3; ++h) d.add(g_ref, warped[i][static_cast<size_t>(h)], win);
    cv::add(agree_count, 1, agree_count, d.valid & (d.best <= agree));
    cv::add(disagree_count, 1, disagree_count, d.valid & (d.best >= disagree));
    cv::add(valid_count, 1, valid_count, d.valid);
    // Two other views that see the same surface point: the remembered background is there.
    for (size_t j = i + 1; j < others.size(); ++j)
      for (int h = 0; h < 3; ++h) {
        cv::Mat valid;
        const cv::Mat e = windowedDifference(warped[i][static_cast<size_t>(h)],
                                             warped[j][static_cast<size_t>(h)], win, valid);
        pair_agrees |= valid & (e <= agree);
      }
  }
  // Agreement is evidence only where the reference has texture along the baseline: a uniform
  // shirt, or stripes along the array, agree with other views that see them elsewhere.
  cv::Mat gradient;
  cv::Sobel(g_ref, gradient, CV_32F, 1, 0, 3, 0.25);
  gradient = cv::abs(gradient);
  cv::boxFilter(gradient, gradient, CV_32F, {win, win}, {-1, -1}, true, cv::BORDER_REPLICATE);
  const cv::Mat textured = gradient >= static_cast<float>(options_.texture_grey);
  const cv::Mat known = bg == bg;
  report_.verified_static = known & textured & (agree_count >= 2);
  checkable_ = known & textured & (valid_count >= 2);
  // Something in front: the reference disagrees with every other view, and either two of them
  // see the remembered surface, or three or more see something else (the middle of a person
  // close to the array, whom every view sees, each another part).
  report_.geometric = known & (disagree_count == valid_count) &
                      ((pair_agrees & (valid_count >= 2)) | (valid_count >= 3));
}

void FusedSegmenter::appearanceCue(const cv::Mat& g_ref, const cv::Mat& background_grey,
                                   cv::Mat& seen_again) {
  if (background_grey.empty() || g_ref.empty()) return;
  // Averaged over each working pixel's area as the reference is (a point sample of a textured
  // wall would differ from the area mean), the cracks between the remembered points left out.
  const cv::Mat known = background_grey == background_grey;
  cv::Mat values = background_grey.clone(), weight, remembered;
  values.setTo(0, ~known);
  known.convertTo(weight, CV_32F, 1.0 / 255);
  cv::resize(values, values, working_size_, 0, 0, cv::INTER_AREA);
  cv::resize(weight, weight, working_size_, 0, 0, cv::INTER_AREA);
  // Both a little blurred: a fine texture a fraction of a pixel off differs from itself,
  // a person differs over their whole area.
  cv::GaussianBlur(values, values, {5, 5}, 1.0);
  cv::GaussianBlur(weight, weight, {5, 5}, 1.0);
  remembered = values / cv::max(weight, 1e-6f);
  remembered.setTo(kNaN, weight < 0.5f);
  cv::Mat reference;
  cv::GaussianBlur(g_ref, reference, {5, 5}, 1.0);
  const cv::Size size = working_size_;
  // The reference's gain against the remembered background (another exposure is no person),
  // on the pixels where it is seen again (verified static; the people would bias any mean).
  const cv::Mat both = (remembered == remembered) & report_.verified_static;
  if (cv::countNonZero(both) < size.area() / 100) return;
  remembered *= matchingGain(remembered, reference, both);
  // The predicted pose is a few pixels off (mostly its rotation: the whole image shifts): the
  // remembered background is first moved by the shift that aligns it best with the reference
  // (phase correlation, the unknown pixels at the mean), then compared at the best of the
  // integer shifts around that, so that a textured wall does not differ from itself.
  {
    cv::Mat filled = remembered.clone();
    cv::patchNaNs(filled, cv::mean(reference, both)[0]);
    const cv::Point2d shift = cv::phaseCorrelate(reference, filled);
    if (std::abs(shift.x) < size.width / 8.0 && std::abs(shift.y) < size.height / 8.0) {
      const cv::Matx23d move(1, 0, -shift.x, 0, 1, -shift.y);
      cv::warpAffine(remembered, remembered, move, size, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                     cv::Scalar(kNaN));
    }
  }
  BestDifference d(size);
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      cv::Mat shifted;
      const cv::Matx23d shift(1, 0, dx, 0, 1, dy);
      cv::warpAffine(remembered, shifted, shift, size, cv::INTER_NEAREST, cv::BORDER_CONSTANT,
                     cv::Scalar(kNaN));
      d.add(reference, shifted, options_.window_px);
    }
  report_.appearance =
      d.valid & (d.best >= static_cast<float>(options_.disagree_grey)) & ~report_.verified_static;
  // Where the reference looks as the remembered background did, that background is seen again.
  seen_again |= d.valid & (d.best <= static_cast<float>(options_.agree_grey));
}

cv::Mat FusedSegmenter::observeStaticDepth(const cv::Mat& disparity,
                                           const cv::Mat& static_reference) {
  if (background_.empty() || options_.front_ratio <= 0 || disparity.empty() ||
      disparity.size() != background_.size())
    return {};
  // The remembered background's nearest disparity around each pixel: a pose or depth a few
  // pixels off at a depth edge is no person.
  cv::Mat nearest = background_.clone();
  nearest.setTo(-1, background_ != background_);
  cv::dilate(nearest, nearest, cv::getStructuringElement(cv::MORPH_RECT, {7, 7}));
  const cv::Mat in_front = static_reference & (nearest > 0) & (disparity > 0) &
                           (disparity > nearest * options_.front_ratio + 1.0);
  cv::Mat share, working;
  in_front.convertTo(share, CV_32F, 1.0 / 255);
  cv::resize(share, share, working_size_, 0, 0, cv::INTER_AREA);
  working = share >= 0.5f;
  dropSmallRegions(working, options_.min_region_px);
  report_.in_front = working;
  report_.in_front_px = cv::countNonZero(working);
  if (!age_.empty()) age_.setTo(0, working);
  cv::Mat full;
  cv::resize(working, full, disparity.size(), 0, 0, cv::INTER_NEAREST);
  return full;
}

cv::Mat FusedSegmenter::carriedMask(const SegmentationContext& context, const cv::Mat& evidence,
                                    const cv::Mat& seen_again) {
  // Snapshots since each pixel last had direct evidence, moved with the camera's rotation.
  cv::Mat age(working_size_, CV_8UC1, cv::Scalar(255));
  if (context.continuous && !age_.empty()) {
    const CameraModel& m = geometry_.model(geometry_.referenceView());
    const double s = scale_;
    const cv::Matx33d K(m.fx / s, 0, (m.cx + 0.5) / s - 0.5, 0, m.fy / s, (m.cy + 0.5) / s - 0.5, 0,
                        0, 1);
    const cv::Matx33d H = K * context.R_now_last * K.inv();
    cv::warpPerspective(age_, age, H, working_size_, cv::INTER_NEAREST, cv::BORDER_CONSTANT,
                        cv::Scalar(255));
    cv::add(age, 1, age, age < 255);
  }
  age.setTo(0, evidence);
  age_ = age;
  // Kept where the background is not seen again.
  return (age > 0) & (age <= options_.carry_snapshots) & ~seen_again;
}

cv::Mat FusedSegmenter::toRawReference(const cv::Mat& fused_working) const {
  cv::Mat smooth, raw;
  fused_working.convertTo(smooth, CV_32F, 1.0 / 255);
  cv::remap(smooth, raw, raw_to_pinhole_x_, raw_to_pinhole_y_, cv::INTER_LINEAR,
            cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat probability;
  cv::threshold(raw, probability, 0.5, 1.0, cv::THRESH_BINARY);
  return probability;
}

}  // namespace lfslam
