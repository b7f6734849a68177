// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/segmentation/dnn/person_network.h"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "pipeline/segmentation/dnn/onnx_check.h"
#include "pipeline/segmentation/segmenter.h"

namespace lfslam {
namespace {

// OpenCV's messages end in a newline; ours are one line.
std::string oneLine(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  for (char& c : text)
    if (c == '\n') c = ' ';
  return text;
}

}  // namespace

cv::Mat toBgr(const cv::Mat& image) {
  if (image.type() == CV_8UC3) return image;
  if (image.type() == CV_8UC1) {
    cv::Mat bgr;
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
    return bgr;
  }
  throw std::invalid_argument("segmentation: images must be 8-bit mono or BGR");
}

cv::Mat networkInput(const cv::Mat& bgr, const cv::Rect& region, cv::Size input_size) {
  const double sx = static_cast<double>(input_size.width) / region.width;
  const double sy = static_cast<double>(input_size.height) / region.height;
  const cv::Matx23d to_tensor(sx, 0, -sx * region.x, 0, sy, -sy * region.y);
  cv::Mat input;
  cv::warpAffine(bgr, input, to_tensor, input_size, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                 cv::Scalar::all(0));
  return input;
}

PersonNetwork::PersonNetwork(const std::string& model_path, cv::Size input_size)
    : path_(model_path), input_size_(input_size) {
  const std::string where = "segmentation model " + model_path + ": ";
  if (input_size.width < 32 || input_size.height < 32 || input_size.width % 16 != 0 ||
      input_size.height % 16 != 0)
    throw SegmentationError(where + "network input " + std::to_string(input_size.width) + "x" +
                            std::to_string(input_size.height) +
                            " must be at least 32x32 and a multiple of 16");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(model_path, ec))
    throw SegmentationError(where +
                            "no such file (tools/setup converts it: tools/model/fetch-model)");
  std::ifstream in(model_path, std::ios::binary);
  if (!in) throw SegmentationError(where + "cannot be read");
  // OpenCV 4.6 reads past a tensor whose data is shorter than its dims: refuse those first.
  if (const std::string problem = onnxProblem({std::istreambuf_iterator<char>(in), {}});
      !problem.empty())
    throw SegmentationError(where + problem);
  try {
    net_ = cv::dnn::readNetFromONNX(model_path);
  } catch (const cv::Exception& e) {
    throw SegmentationError(where + "not an ONNX model OpenCV can load (" + oneLine(e.msg) + ")");
  }
  if (net_.empty()) throw SegmentationError(where + "OpenCV loaded an empty network");
  net_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net_.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  // One forward now, so that a model of the wrong shape fails at start-up, not mid-run.
  cv::Mat blank(input_size, CV_8UC3, cv::Scalar::all(128));
  std::vector<cv::Mat> out;
  try {
    out = run({blank}, true);
  } catch (const SegmentationError&) {
    throw;
  } catch (const cv::Exception& e) {
    throw SegmentationError(where + "cannot run on 1x3x" + std::to_string(input_size.height) + "x" +
                            std::to_string(input_size.width) +
                            " input: is network_width/network_height the model's input size? (" +
                            oneLine(e.msg) + ")");
  }
  double lowest = 0, highest = 0;
  cv::minMaxLoc(out.front(), &lowest, &highest);
  if (!cv::checkRange(out.front()) || lowest < 0.0 || highest > 1.0)
    throw SegmentationError(where + "outputs values outside [0, 1]: not probabilities");
}

std::vector<cv::Mat> PersonNetwork::run(const std::vector<cv::Mat>& inputs, bool batch) {
  for (const cv::Mat& in : inputs)
    if (in.type() != CV_8UC3 || in.size() != input_size_)
      throw std::invalid_argument(
          "PersonNetwork::run: inputs must be 8-bit BGR at the network size");
  std::vector<cv::Mat> probabilities;
  const size_t step = batch ? std::max<size_t>(inputs.size(), 1) : 1;
  for (size_t first = 0; first < inputs.size(); first += step) {
    const size_t count = std::min(step, inputs.size() - first);
    std::vector<cv::Mat> group(inputs.begin() + first, inputs.begin() + first + count);
    // RGB in 0..1, NCHW: what the TFLite model was trained on.
    net_.setInput(cv::dnn::blobFromImages(group, 1.0 / 255, cv::Size(), cv::Scalar(), true, false));
    cv::Mat out = net_.forward();
    if (out.dims != 4 || out.size[0] != static_cast<int>(count) || out.size[1] != 1 ||
        out.size[2] != input_size_.height || out.size[3] != input_size_.width ||
        out.type() != CV_32F)
      throw SegmentationError("segmentation model " + path_ +
                              ": output is not N x 1 x H x W float probabilities of the input's "
                              "size (a person-segmentation model is expected)");
    for (size_t i = 0; i < count; ++i) {
      cv::Mat map(input_size_, CV_32FC1, out.ptr<float>(static_cast<int>(i)));
      probabilities.push_back(map.clone());
    }
  }
  return probabilities;
}

cv::Mat PersonNetwork::probability(const cv::Mat& image) {
  const cv::Mat input =
      networkInput(toBgr(image), cv::Rect(0, 0, image.cols, image.rows), input_size_);
  cv::Mat p = run({input}, true).front();
  cv::Mat full;
  cv::resize(p, full, image.size(), 0, 0, cv::INTER_LINEAR);
  return full;
}

}  // namespace lfslam
