// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/segmentation/dnn/dnn_segmenter.h"

#include <algorithm>
#include <chrono>
#include <numeric>
#include <stdexcept>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include "pipeline/core/image.h"

namespace lfslam {
namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

std::string resolveModel(const DnnSegmenterOptions& o) {
  return o.model.empty() ? defaultPersonModelPath() : o.model;
}

const DnnSegmenterOptions& validated(const DnnSegmenterOptions& o) {
  if (o.detector != "hog" && o.detector != "none")
    throw std::invalid_argument("segmentation.dnn.detector must be hog or none, not \"" +
                                o.detector + "\"");
  if (!(o.detector_scale > 0.05 && o.detector_scale <= 2.0))
    throw std::invalid_argument("segmentation.dnn.detector_scale must be in (0.05, 2]");
  if (!(o.crop_margin >= 0.0 && o.crop_margin <= 2.0))
    throw std::invalid_argument("segmentation.dnn.crop_margin must be in [0, 2]");
  if (o.max_crops_per_view < 0)
    throw std::invalid_argument("segmentation.dnn.max_crops_per_view must be >= 0");
  if (!o.full_frame && o.detector == "none")
    throw std::invalid_argument(
        "segmentation.dnn: full_frame false and detector none would segment nothing");
  return o;
}

// One network input: where it came from in its view, and the rectangle of the view it covers
// (may reach outside the image: that part is zero, as MediaPipe pads its crops).
struct NetworkInput {
  int view = 0;
  cv::Rect region;
  cv::Mat pixels;     // CV_8UC3 at the network size
  bool crop = false;  // around a detection (else the whole frame)
};

// The region of a crop around a detection: the box's centre, (1 + 2 margin) x its height, with
// the network's aspect ratio so that people are not stretched.
cv::Rect cropRegion(const cv::Rect& box, cv::Size network, double margin) {
  const double height = box.height * (1.0 + 2.0 * margin);
  const double width = height * network.width / network.height;
  const double cx = box.x + box.width * 0.5, cy = box.y + box.height * 0.5;
  return cv::Rect(cvRound(cx - width * 0.5), cvRound(cy - height * 0.5), cvRound(width),
                  cvRound(height));
}

}  // namespace

DnnSegmenter::DnnSegmenter(const DnnSegmenterOptions& options)
    : options_(validated(options)),
      network_(resolveModel(options), cv::Size(options.network_width, options.network_height)) {}

std::vector<cv::Rect> DnnSegmenter::detectPeople(const cv::Mat& image) const {
  if (options_.detector == "none" || image.empty()) return {};
  const cv::Mat gray = toGray(image);
  cv::Mat small;
  cv::resize(gray, small, cv::Size(), options_.detector_scale, options_.detector_scale,
             cv::INTER_AREA);
  // The descriptor is cheap to build; one per call keeps this const and thread-safe.
  cv::HOGDescriptor hog;
  hog.setSVMDetector(cv::HOGDescriptor::getDefaultPeopleDetector());
  std::vector<cv::Rect> boxes;
  std::vector<double> weights;
  if (small.cols >= hog.winSize.width && small.rows >= hog.winSize.height)
    hog.detectMultiScale(small, boxes, weights, options_.detector_threshold, cv::Size(8, 8),
                         cv::Size(), 1.05, 2.0);
  std::vector<size_t> order(boxes.size());
  std::iota(order.begin(), order.end(), 0);
  // groupRectangles leaves weights unset; keep the detector's order (by size) then.
  if (weights.size() == boxes.size())
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return weights[a] > weights[b]; });
  std::vector<cv::Rect> people;
  const double inverse = 1.0 / options_.detector_scale;
  for (size_t i : order) {
    if (static_cast<int>(people.size()) >= options_.max_crops_per_view) break;
    const cv::Rect& b = boxes[i];
    people.emplace_back(cvRound(b.x * inverse), cvRound(b.y * inverse), cvRound(b.width * inverse),
                        cvRound(b.height * inverse));
  }
  return people;
}

std::vector<cv::Mat> DnnSegmenter::probabilities(const std::vector<cv::Mat>& images) {
  stats_ = {};
  const cv::Size network = network_.inputSize();
  const int views = static_cast<int>(images.size());
  std::vector<cv::Mat> bgr(views);
  for (int v = 0; v < views; ++v)
    if (!images[v].empty()) bgr[v] = toBgr(images[v]);

  // Detection and pre-processing are per view and independent: one task each.
  auto start = Clock::now();
  std::vector<std::vector<NetworkInput>> per_view(views);
  cv::parallel_for_(cv::Range(0, views), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      if (bgr[v].empty()) continue;
      if (options_.full_frame) {
        NetworkInput whole{v, cv::Rect(0, 0, bgr[v].cols, bgr[v].rows), {}, false};
        whole.pixels = networkInput(bgr[v], whole.region, network);
        per_view[v].push_back(std::move(whole));
      }
      for (const cv::Rect& box : detectPeople(bgr[v])) {
        NetworkInput crop{v, cropRegion(box, network, options_.crop_margin), {}, true};
        crop.pixels = networkInput(bgr[v], crop.region, network);
        per_view[v].push_back(std::move(crop));
      }
    }
  });
  std::vector<NetworkInput> inputs;
  for (auto& list : per_view)
    for (auto& in : list) inputs.push_back(std::move(in));
  stats_.detector_ms = msSince(start);
  stats_.network_inputs = static_cast<int>(inputs.size());
  stats_.detections = static_cast<int>(
      std::count_if(inputs.begin(), inputs.end(), [](const NetworkInput& in) { return in.crop; }));

  start = Clock::now();
  std::vector<cv::Mat> pixels;
  pixels.reserve(inputs.size());
  for (const NetworkInput& in : inputs) pixels.push_back(in.pixels);
  const std::vector<cv::Mat> outputs = network_.run(pixels, options_.batch);

  // Each output back into its view's frame, merged by maximum (a person in any input counts).
  std::vector<cv::Mat> maps(views);
  cv::parallel_for_(cv::Range(0, views), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      if (bgr[v].empty()) continue;
      maps[v] = cv::Mat(bgr[v].size(), CV_32FC1, cv::Scalar(0));
      const cv::Rect frame(0, 0, bgr[v].cols, bgr[v].rows);
      for (size_t i = 0; i < inputs.size(); ++i) {
        if (inputs[i].view != v) continue;
        const cv::Rect& region = inputs[i].region;
        const cv::Rect visible = region & frame;
        if (visible.empty()) continue;
        cv::Mat back;
        cv::resize(outputs[i], back, region.size(), 0, 0, cv::INTER_LINEAR);
        cv::Mat target = maps[v](visible);
        cv::max(target, back(visible - region.tl()), target);
      }
    }
  });
  stats_.network_ms = msSince(start);
  return maps;
}

std::vector<cv::Mat> DnnSegmenter::dynamicProbability(const Snapshot& snapshot) {
  std::vector<cv::Mat> images;
  images.reserve(snapshot.frames.size());
  for (const Frame& f : snapshot.frames) images.push_back(f.image);
  return probabilities(images);
}

}  // namespace lfslam
