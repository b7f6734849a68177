// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/dataset/contact_sheet.h"

#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace lfslam {
namespace {

cv::Mat toBgr(const cv::Mat& img) {
  if (img.empty()) return img;
  cv::Mat out;
  if (img.channels() == 1) {
    cv::cvtColor(img, out, cv::COLOR_GRAY2BGR);
  } else {
    out = img;
  }
  return out;
}

cv::Mat depthColour(const cv::Mat& depth, double max_depth) {
  cv::Mat scaled;
  // Near is red, far is blue; unknown (0) is black.
  depth.convertTo(scaled, CV_8U, -255.0 / max_depth, 255.0);
  cv::Mat out;
  cv::applyColorMap(scaled, out, cv::COLORMAP_TURBO);
  out.setTo(cv::Scalar::all(0), depth <= 0);
  return out;
}

cv::Mat tint(const cv::Mat& img, const cv::Mat& mask) {
  cv::Mat out = toBgr(img).clone();
  if (mask.empty()) return out;
  cv::Mat red(out.size(), CV_8UC3, cv::Scalar(0, 0, 255));
  cv::Mat blended;
  cv::addWeighted(out, 0.45, red, 0.55, 0, blended);
  blended.copyTo(out, mask >= 128);
  return out;
}

void place(cv::Mat& sheet, const cv::Mat& tile, cv::Point at, cv::Size size,
           const std::string& label) {
  cv::Rect r(at, size);
  if (tile.empty()) {
    sheet(r).setTo(cv::Scalar(40, 40, 40));
    cv::putText(sheet, "(none)", at + cv::Point(10, size.height / 2), cv::FONT_HERSHEY_SIMPLEX, 0.6,
                cv::Scalar(200, 200, 200), 1, cv::LINE_AA);
  } else {
    cv::resize(tile, sheet(r), size, 0, 0, cv::INTER_AREA);
  }
  cv::putText(sheet, label, at + cv::Point(6, 20), cv::FONT_HERSHEY_SIMPLEX, 0.55,
              cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(sheet, label, at + cv::Point(6, 20), cv::FONT_HERSHEY_SIMPLEX, 0.55,
              cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

}  // namespace

cv::Mat contactSheet(const GroundTruthSnapshot& gt, const std::string& title,
                     const ContactSheetOptions& options) {
  const int K = static_cast<int>(gt.snapshot.frames.size());
  const cv::Size image = gt.snapshot.frames.at(0).image.size();
  const cv::Size tile(static_cast<int>(image.width * options.scale),
                      static_cast<int>(image.height * options.scale));
  const int header = 36;
  const int cols = std::max(K, 3);
  cv::Mat sheet(header + 4 * tile.height, cols * tile.width, CV_8UC3, cv::Scalar(25, 25, 25));
  cv::putText(sheet, title, {8, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(255, 255, 255), 1,
              cv::LINE_AA);
  for (int k = 0; k < K; ++k) {
    const std::string cam = "cam" + std::to_string(k) + (k == gt.reference ? " (ref)" : "");
    const cv::Mat& img = gt.snapshot.frames[static_cast<size_t>(k)].image;
    const cv::Mat mask =
        k < static_cast<int>(gt.masks.size()) ? gt.masks[static_cast<size_t>(k)] : cv::Mat();
    const cv::Mat depth =
        k < static_cast<int>(gt.depth.size()) ? gt.depth[static_cast<size_t>(k)] : cv::Mat();
    place(sheet, toBgr(img), {k * tile.width, header}, tile, cam);
    place(sheet, tint(img, mask), {k * tile.width, header + tile.height}, tile, cam + " mask");
    place(sheet, depth.empty() ? depth : depthColour(depth, options.max_depth),
          {k * tile.width, header + 2 * tile.height}, tile, cam + " depth");
  }
  const int y = header + 3 * tile.height;
  const cv::Mat& ref = gt.snapshot.frames.at(static_cast<size_t>(gt.reference)).image;
  char cov[64];
  std::snprintf(cov, sizeof cov, "people %.1f %%", 100.0 * gt.coverage);
  place(sheet, toBgr(ref), {0, y}, tile, std::string("reference, ") + cov);
  place(sheet, toBgr(gt.background), {tile.width, y}, tile, "true background");
  place(sheet,
        gt.background_depth.empty() ? gt.background_depth
                                    : depthColour(gt.background_depth, options.max_depth),
        {2 * tile.width, y}, tile, "background depth");
  return sheet;
}

}  // namespace lfslam
