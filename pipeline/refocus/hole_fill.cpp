// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/refocus/hole_fill.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace lfslam {
namespace {

void check(const cv::Mat& m, const cv::Size& size, int type, const char* name) {
  if (m.empty()) return;
  if (m.size() != size || m.type() != type)
    throw std::invalid_argument(std::string("fillUnseen: ") + name +
                                " must have the image's size and its own type");
}

// Known disparity: > 0 and finite.
bool known(float d) { return d > 0 && std::isfinite(d); }

template <typename Pixel>
Pixel blend(const Pixel& a, const Pixel& b, float wb);

template <>
uchar blend(const uchar& a, const uchar& b, float wb) {
  return cv::saturate_cast<uchar>(a + (b - a) * wb);
}

template <>
cv::Vec3b blend(const cv::Vec3b& a, const cv::Vec3b& b, float wb) {
  return {blend(a[0], b[0], wb), blend(a[1], b[1], wb), blend(a[2], b[2], wb)};
}

// Paints the run [a, b) of row v from its neighbours a - 1 and b (where inside the row).
template <typename Pixel>
void paintRun(cv::Mat& image, const cv::Mat& disparity, float step, int v, int a, int b) {
  Pixel* row = image.ptr<Pixel>(v);
  const int w = image.cols;
  const bool has_left = a > 0, has_right = b < w;
  float wl = 1, wr = 1;  // which sides take part
  if (has_left && has_right && !disparity.empty()) {
    const float dl = disparity.at<float>(v, a - 1), dr = disparity.at<float>(v, b);
    if (known(dl) && known(dr) && dl + step < dr) wr = 0;  // the left is farther
    if (known(dl) && known(dr) && dr + step < dl) wl = 0;
  }
  if (!has_left) wl = 0;
  if (!has_right) wr = 0;
  for (int u = a; u < b; ++u) {
    if (wl == 0) {
      row[u] = row[b];
    } else if (wr == 0) {
      row[u] = row[a - 1];
    } else {
      row[u] =
          blend(row[a - 1], row[b], static_cast<float>(u - a + 1) / static_cast<float>(b - a + 1));
    }
  }
}

// Rows with nothing to paint from: the nearest painted pixel of the column (every column has
// one: the rows painted before cover the whole width).
template <typename Pixel>
int fillColumns(cv::Mat& image, cv::Mat& todo) {
  int filled = 0;
  for (int u = 0; u < image.cols; ++u)
    for (int v = 0; v < image.rows; ++v) {
      if (!todo.at<uchar>(v, u)) continue;
      for (int r = 1; r < image.rows; ++r) {
        const int up = v - r, down = v + r;
        int from = -1;
        if (up >= 0 && !todo.at<uchar>(up, u))
          from = up;
        else if (down < image.rows && !todo.at<uchar>(down, u))
          from = down;
        if (from < 0) continue;
        image.at<Pixel>(v, u) = image.at<Pixel>(from, u);
        ++filled;
        break;
      }
    }
  todo.setTo(0);
  return filled;
}

template <typename Pixel>
int paint(cv::Mat& image, cv::Mat& todo, const cv::Mat& disparity, float step) {
  int painted = 0;
  bool rows_left = false;
  for (int v = 0; v < image.rows; ++v) {
    const uchar* t = todo.ptr<uchar>(v);
    if (cv::countNonZero(todo.row(v)) == image.cols) {
      rows_left = true;  // nothing on this row to paint from
      continue;
    }
    for (int u = 0; u < image.cols;) {
      if (!t[u]) {
        ++u;
        continue;
      }
      int b = u;
      while (b < image.cols && t[b]) ++b;
      paintRun<Pixel>(image, disparity, step, v, u, b);
      painted += b - u;
      u = b;
    }
    todo.row(v).setTo(0);
  }
  if (rows_left && cv::countNonZero(todo) < static_cast<int>(todo.total()))
    painted += fillColumns<Pixel>(image, todo);
  return painted;
}

}  // namespace

HoleFillStats fillUnseen(cv::Mat& image, const cv::Mat& unseen, const cv::Mat& disparity,
                         const cv::Mat& remembered, const cv::Mat& remembered_known,
                         float depth_step_px) {
  if (image.type() != CV_8UC1 && image.type() != CV_8UC3)
    throw std::invalid_argument("fillUnseen: the image must be CV_8UC1 or CV_8UC3");
  if (unseen.size() != image.size() || unseen.type() != CV_8UC1)
    throw std::invalid_argument("fillUnseen: unseen must be CV_8UC1 of the image's size");
  check(disparity, image.size(), CV_32FC1, "disparity");
  check(remembered, image.size(), image.type(), "remembered");
  check(remembered_known, image.size(), CV_8UC1, "remembered_known");
  if (remembered.empty() != remembered_known.empty())
    throw std::invalid_argument("fillUnseen: remembered and remembered_known go together");
  HoleFillStats stats;
  cv::Mat todo = unseen != 0;
  if (!remembered.empty()) {
    const cv::Mat from_memory = todo & (remembered_known != 0);
    remembered.copyTo(image, from_memory);
    stats.remembered = cv::countNonZero(from_memory);
    todo.setTo(0, from_memory);
  }
  if (cv::countNonZero(todo) == 0) return stats;
  stats.painted = image.type() == CV_8UC3 ? paint<cv::Vec3b>(image, todo, disparity, depth_step_px)
                                          : paint<uchar>(image, todo, disparity, depth_step_px);
  return stats;
}

}  // namespace lfslam
