// SPDX-License-Identifier: GPL-3.0-or-later
// The DNN person segmenter on the simulator's presets: mask IoU against the ground truth per
// preset (the pipeline's threshold), and the time per snapshot of 5 x 720x540 views, split into
// detection and network.
//
// usage: bench_segmentation [--presets A,B,C] [--snapshots N] [--model FILE]
//                           [--network WxH] [--detector hog|none] [--detector-scale S]
//                           [--full-frame 0|1] [--batch 0|1] [--threshold P] [--write DIR]
//                           [--distances 1.5,2,3,...]
// --distances: instead of the presets, one person standing at each distance (m) in front of the
// array (preset STATIC's room): what the segmenter finds at which distance.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/sim/simulator.h"
#include "pipeline/core/command_line.h"
#include "pipeline/segmentation/dnn/dnn_segmenter.h"
#include "tools/bench/bench_util.h"

namespace {

using Clock = std::chrono::steady_clock;

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / static_cast<double>(v.size());
}

// Pixel counts of found people against the true ones, pooled over views and snapshots.
struct MaskScore {
  long inter = 0, uni = 0, truth = 0, found = 0;
  void add(const cv::Mat& probability, const cv::Mat& truth_mask, double threshold) {
    const cv::Mat is_found = probability >= threshold, is_person = truth_mask > 127;
    inter += cv::countNonZero(is_found & is_person);
    uni += cv::countNonZero(is_found | is_person);
    truth += cv::countNonZero(is_person);
    found += cv::countNonZero(is_found);
  }
  double iou() const { return uni ? double(inter) / uni : NAN; }
  double recall() const { return truth ? double(inter) / truth : NAN; }
  double precision() const { return found ? double(inter) / found : NAN; }
};

}  // namespace

int main(int argc, char** argv) {
  using namespace lfslam;
  std::vector<std::string> presets = {"A", "B", "C"};
  int snapshots = 10;
  double threshold = 0.7;
  DnnSegmenterOptions options;
  std::string write_dir;
  std::vector<double> distances;
  auto app =
      makeCommandLine("bench_segmentation",
                      "The DNN person segmenter on the simulator's presets: mask IoU and time.",
                      "  0  done\n  1  a failure\n  2  a bad command line or model\n");
  app->add_option_function<std::string>(
         "--presets", [&](const std::string& v) { presets = bench::split(v); },
         "comma-separated presets (default A,B,C)")
      ->check(bench::listOf(sim::presetNames()));
  app->add_option("--snapshots", snapshots, "the most crowded snapshots per preset (default 10)")
      ->check(positiveInteger());
  app->add_option("--model", options.model, "the ONNX model");
  app->add_option_function<std::string>(
      "--network",
      [&](const std::string& v) {
        if (std::sscanf(v.c_str(), "%dx%d", &options.network_width, &options.network_height) != 2)
          throw CLI::ValidationError("--network", "expected WxH, got '" + v + "'");
      },
      "the network's input, WxH");
  app->add_option("--detector", options.detector, "hog or none")->check(oneOf({"hog", "none"}));
  app->add_option("--detector-scale", options.detector_scale, "the detector's image scale")
      ->check(positiveNumber());
  app->add_option_function<std::string>(
         "--full-frame", [&](const std::string& v) { options.full_frame = v == "1"; },
         "0: the network on the detector's crops only")
      ->check(oneOf({"0", "1"}));
  app->add_option_function<std::string>(
         "--batch", [&](const std::string& v) { options.batch = v == "1"; },
         "0: one network call per input")
      ->check(oneOf({"0", "1"}));
  app->add_option("--threshold", threshold, "the masks' probability threshold")
      ->check(CLI::Range(0.0, 1.0));
  app->add_option_function<std::string>(
      "--distances",
      [&](const std::string& v) {
        for (std::string d : bench::split(v)) {
          if (!positiveNumber()(d).empty())
            throw CLI::ValidationError("--distances",
                                       "expected distances like 1.5,2,3, got '" + v + "'");
          distances.push_back(std::stod(d));
        }
      },
      "one person at each distance, m (instead of the presets)");
  app->add_option("--write", write_dir, "pictures of the masks");
  if (const int status = parseCommandLine(*app, argc, argv); status >= 0) return status;
  std::unique_ptr<DnnSegmenter> segmenter;
  try {
    segmenter = std::make_unique<DnnSegmenter>(options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_segmentation: %s\n", e.what());
    return 2;
  }
  std::printf(
      "# bench_segmentation: %s, network %dx%d, full_frame %d, detector %s (scale %.2f), "
      "batch %d, threshold %.2f, %d threads\n",
      segmenter->modelPath().c_str(), options.network_width, options.network_height,
      options.full_frame, options.detector.c_str(), options.detector_scale, options.batch,
      threshold, cv::getNumThreads());
  if (!distances.empty()) {
    std::printf("%-10s %10s %8s %8s %8s %8s\n", "distance_m", "height_px", "IoU", "recall",
                "precis.", "crops");
    for (double d : distances) {
      sim::SimulatorOptions so = sim::presetOptions("STATIC");
      sim::PersonScript person;
      person.kind = "stand";
      person.time = 0;
      person.distance = d;
      person.lateral = 0.2;
      person.duration = 1000;
      so.people = {person};
      const sim::Simulator simulator(so);
      const GroundTruthSnapshot truth = simulator.render(5);
      const std::vector<cv::Mat> p = segmenter->dynamicProbability(truth.snapshot);
      MaskScore score;
      for (size_t k = 0; k < p.size(); ++k) score.add(p[k], truth.masks[k], threshold);
      const size_t ref = static_cast<size_t>(simulator.referenceCamera());
      const cv::Rect body = cv::boundingRect(truth.masks[ref] > 127);
      std::printf("%-10.1f %10d %8.3f %8.3f %8.3f %8d\n", d, body.height, score.iou(),
                  score.recall(), score.precision(), segmenter->lastStats().detections);
      if (!write_dir.empty()) {
        std::filesystem::create_directories(write_dir);
        cv::Mat overlay = truth.snapshot.frames[ref].image.clone();
        overlay.setTo(cv::Scalar(0, 0, 255), p[ref] >= threshold);
        cv::imwrite(write_dir + "/distance_" + std::to_string(d) + ".png", overlay);
      }
    }
    return 0;
  }
  std::printf(
      "# %d snapshots per preset (the most crowded ones); IoU of the dynamic masks "
      "against the ground truth, all views\n",
      snapshots);
  std::printf("%-6s %8s %8s %8s %8s %10s %10s %10s %10s %8s\n", "preset", "coverage", "IoU",
              "recall", "precis.", "ms_total", "ms_median", "ms_detect", "ms_network", "crops");
  for (const std::string& preset : presets) {
    const sim::Simulator simulator(sim::presetOptions(preset));
    const std::vector<std::pair<double, int>> by_coverage =
        bench::mostCrowded(simulator, snapshots);
    MaskScore score;
    std::vector<MaskScore> per_view;
    std::vector<double> total, detect, network, coverage;
    double crops = 0;
    int written = 0;
    for (const auto& [cov, index] : by_coverage) {
      const GroundTruthSnapshot truth = simulator.render(index);
      const auto t0 = Clock::now();
      const std::vector<cv::Mat> p = segmenter->dynamicProbability(truth.snapshot);
      total.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      detect.push_back(segmenter->lastStats().detector_ms);
      network.push_back(segmenter->lastStats().network_ms);
      crops += segmenter->lastStats().detections;
      coverage.push_back(cov);
      per_view.resize(p.size());
      for (size_t k = 0; k < p.size(); ++k) {
        score.add(p[k], truth.masks[k], threshold);
        per_view[k].add(p[k], truth.masks[k], threshold);
      }
      if (!write_dir.empty() && written < 3) {
        // Every view: found in red, the true people outlined in green, detections in blue.
        std::filesystem::create_directories(write_dir);
        std::vector<cv::Mat> row;
        for (size_t k = 0; k < p.size(); ++k) {
          const cv::Mat& image = truth.snapshot.frames[k].image;
          cv::Mat overlay = image.clone();
          overlay.setTo(cv::Scalar(0, 0, 255), p[k] >= threshold);
          cv::addWeighted(image, 0.5, overlay, 0.5, 0, overlay);
          std::vector<std::vector<cv::Point>> contours;
          cv::findContours(truth.masks[k] > 127, contours, cv::RETR_EXTERNAL,
                           cv::CHAIN_APPROX_SIMPLE);
          cv::drawContours(overlay, contours, -1, cv::Scalar(0, 255, 0), 3);
          for (const cv::Rect& box : segmenter->detectPeople(image))
            cv::rectangle(overlay, box, cv::Scalar(255, 0, 0), 3);
          cv::resize(overlay, overlay, {}, 0.4, 0.4, cv::INTER_AREA);
          row.push_back(overlay);
        }
        cv::Mat sheet;
        cv::hconcat(row, sheet);
        cv::imwrite(write_dir + "/" + preset + "_" + std::to_string(index) + ".png", sheet);
        ++written;
      }
    }
    std::printf("%-6s %8.3f %8.3f %8.3f %8.3f %10.1f %10.1f %10.1f %10.1f %8.1f\n", preset.c_str(),
                mean(coverage), score.iou(), score.recall(), score.precision(), mean(total),
                bench::median(total), mean(detect), mean(network),
                crops / std::max<size_t>(total.size(), 1));
    std::printf("%-6s IoU per view:", "");
    for (const MaskScore& v : per_view) std::printf(" %.3f", v.iou());
    std::printf("\n");
    std::fflush(stdout);
  }
  return 0;
}
