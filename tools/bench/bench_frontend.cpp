// SPDX-License-Identifier: GPL-3.0-or-later
// The light-field front-end on the simulator's presets: quality against the ground truth
// (PSNR of the see-through image inside the people, recovered share, static-depth error) and
// speed per stage on OpenCL and the CPU, with OpenCV's StereoSGBM on one pair of the same
// images timed in the same run, and the peak memory.
//
// usage: bench_frontend [--presets A,B,C] [--snapshots N] [--backends opencl,cpu]
//                       [--config FILE (depth: keys)] [--dilation PX] [--write DIR]
//                       [--segmentation truth|dnn|fused] [--grey on|off] [--threshold P]
//                       [--dump DIR] [--seed N]
//                       [--memory tracker|truth|off] [--memory-pose-noise MM,MRAD]
// --write DIR: the first snapshot's pictures per preset; with fused, every snapshot's cue sheet.
// --dump DIR: every snapshot's outputs (disparity, depth, refocused image, masks, support points,
// prior) as raw bytes, one file each per preset, backend and snapshot, so that two builds can be
// compared with cmp (the pictures of --write quantize the floats).
// --segmentation dnn: the masks come from the DNN segmenter (its defaults) instead of the
// simulator's ground truth; fused: from the fused segmenter (network, remembered background,
// last snapshot's people; it needs --memory tracker or truth for its history). The quality
// figures are still against the true people and background; the mask IoU is printed per preset
// (the reference view, all views as the segmenter gave them, and the front-end's completed and
// dilated masks). --grey on: the views as Mono8 cameras give them. --seed N: the presets with
// another seed (textures, furniture, noise): scenes nothing was tuned on.
// --memory: lfslamd's static depth memory (static_depth_memory.h) before each measured snapshot.
// tracker (default): the 20 snapshots (2 s) before it run through the same front-end and the
// RGB-D tracker, and the memory gets the tracker's poses and constant-velocity predictions, as
// in lfslamd. truth: only the snapshots 2, 1.5, 1 and 0.5 s before, at the simulator's true
// poses (with --memory-pose-noise: off by Gaussian noise of MM millimetres and MRAD
// milliradians per axis, a fixed seed), the measured one predicted from them by constant
// velocity as lfslamd does; the masks line counts the snapshots the tracker lost, the 2 s
// before included. off: every snapshot alone. "memory" in the timings is
// the predict() of the measured snapshot.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "drivers/sim/simulator.h"
#include "pipeline/core/config_reader.h"
#include "pipeline/core/image.h"
#include "pipeline/frontend/light_field_frontend.h"
#include "pipeline/frontend/static_depth_memory.h"
#include "pipeline/refocus/see_through_refocus.h"
#include "pipeline/segmentation/fused/fused_segmenter.h"
#include "pipeline/snapshot/snapshot_pipeline.h"
#include "tools/bench/bench_util.h"

namespace lfslam {
namespace {

using Clock = std::chrono::steady_clock;

double sumSquaredError(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask, int* count) {
  double sse = 0;
  int n = 0;
  for (int v = 0; v < a.rows; ++v)
    for (int u = 0; u < a.cols; ++u) {
      if (!mask.at<uchar>(v, u)) continue;
      const cv::Vec3b p = a.at<cv::Vec3b>(v, u), q = b.at<cv::Vec3b>(v, u);
      for (int c = 0; c < 3; ++c) sse += (p[c] - q[c]) * (p[c] - q[c]) / 3.0;
      ++n;
    }
  *count = n;
  return sse;
}

double psnrOf(double sse, int n) {
  return n > 0 ? 10 * std::log10(255.0 * 255.0 / std::max(sse / n, 1e-12)) : NAN;
}

double peakRssMiB() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;
}

cv::Mat bgr(const cv::Mat& image) {
  if (image.channels() == 3) return image;
  cv::Mat out;
  cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  return out;
}

// Intersection over union of found and true people, summed over masks.
struct MaskScore {
  long intersection = 0, found = 0, truth = 0;
  void add(const cv::Mat& found_mask, const cv::Mat& true_mask) {
    const cv::Mat t = true_mask > 0, f = found_mask > 0;
    intersection += cv::countNonZero(t & f);
    found += cv::countNonZero(f);
    truth += cv::countNonZero(t);
  }
  double iou() const {
    const long united = found + truth - intersection;
    return united > 0 ? static_cast<double>(intersection) / united : 1.0;
  }
  double falseShare(long pixels) const {  // found but not true, of all pixels
    return pixels > 0 ? static_cast<double>(found - intersection) / pixels : 0.0;
  }
};

// The fused segmenter's cues on one snapshot, for docs/segmentation.md: the reference view, each
// cue's mask, the fused mask and the truth, in one picture.
void writeCueSheet(const std::string& path, const cv::Mat& reference, const FusedSegmenterReport& r,
                   const cv::Mat& truth) {
  const cv::Size size(360, 270);
  const cv::Mat empty = cv::Mat::zeros(size, CV_8UC1);
  auto orEmpty = [&](const cv::Mat& m) { return m.empty() ? empty : m; };
  const std::pair<const char*, cv::Mat> sources[9] = {
      {"reference view", reference},
      {"network", orEmpty(r.network)},
      {"geometric cue", orEmpty(r.geometric)},
      {"appearance cue", orEmpty(r.appearance)},
      {"measured in front", orEmpty(r.in_front)},
      {"carried", orEmpty(r.carried)},
      {"verified static", orEmpty(r.verified_static)},
      {"fused", orEmpty(r.fused)},
      {"truth", truth}};
  cv::Mat rows[3];
  for (int row = 0; row < 3; ++row) {
    cv::Mat panels[3];
    for (int col = 0; col < 3; ++col) {
      const auto& [title, image] = sources[row * 3 + col];
      cv::resize(bgr(image), panels[col], size, 0, 0, cv::INTER_AREA);
      cv::putText(panels[col], title, {8, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 255),
                  2, cv::LINE_AA);
    }
    cv::hconcat(panels, 3, rows[row]);
  }
  cv::Mat sheet;
  cv::vconcat(rows, 3, sheet);
  cv::imwrite(path, sheet);
}

struct Quality {
  double sse_see = 0, sse_plane = 0, sse_inpaint = 0, sse_true = 0;
  int n = 0;
  long dynamic = 0, recovered = 0, recoverable = 0, depth_total = 0, depth_bad = 0;
  std::vector<double> coverage;
};

// The bytes of `m` (row by row) into `path`, after its type and size.
void dumpMat(const std::string& path, const cv::Mat& m) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw std::runtime_error("cannot write " + path);
  const int header[3] = {m.type(), m.rows, m.cols};
  bool ok = std::fwrite(header, sizeof header, 1, f) == 1;
  for (int r = 0; r < m.rows && ok; ++r)
    ok = std::fwrite(m.ptr(r), m.elemSize(), m.cols, f) == static_cast<size_t>(m.cols);
  // A short dump (a full disk) would compare unequal for the wrong reason: it is an error.
  if (std::fclose(f) != 0 || !ok) throw std::runtime_error("write failed: " + path);
}

// What the front-end computed for one snapshot, for a byte-for-byte comparison of two builds.
void dumpOutput(const std::string& stem, const FrontEndOutput& out) {
  dumpMat(stem + "disparity.bin", out.disparity);
  dumpMat(stem + "depth.bin", out.depth);
  dumpMat(stem + "refocused.bin", out.refocused);
  dumpMat(stem + "unseen.bin", out.unseen);
  dumpMat(stem + "rays.bin", out.rays);
  for (size_t k = 0; k < out.static_masks.size(); ++k)
    dumpMat(stem + "static" + std::to_string(k) + ".bin", out.static_masks[k]);
  dumpMat(stem + "prior_mean.bin", out.prior.mean);
  dumpMat(stem + "prior_grid.bin", out.prior.grid);
  const SupportPointSet& s = out.support;
  cv::Mat points(static_cast<int>(s.points.size()), 4, CV_32FC1);
  for (int i = 0; i < points.rows; ++i) {
    const SupportPoint& p = s.points[static_cast<size_t>(i)];
    points.at<float>(i, 0) = p.u;
    points.at<float>(i, 1) = p.v;
    points.at<float>(i, 2) = p.d;
    points.at<float>(i, 3) = static_cast<float>(p.source);
  }
  dumpMat(stem + "support.bin", points);
  const cv::Mat counts = (cv::Mat_<int>(1, 8) << s.candidates, s.from_reference, s.from_other_views,
                          s.removed_inconsistent, s.removed_duplicate, out.prior.grid_cols,
                          out.prior.grid_rows, static_cast<int>(out.prior.triangles.size()));
  dumpMat(stem + "counts.bin", counts);
}

}  // namespace
}  // namespace lfslam

int main(int argc, char** argv) {
  using namespace lfslam;
  std::vector<std::string> presets = {"A", "B", "C"}, backends = {"opencl", "cpu"};
  int snapshots = 10, dilation = FrontEndOptions().mask_dilation_px;
  double pose_noise_mm = 0, pose_noise_mrad = 0;
  double threshold = FrontEndOptions().mask_threshold;
  std::string config, write_dir, dump_dir, segmentation = "truth", memory = "tracker";
  bool grey = false;
  uint64_t seed = 0;  // 0: the presets' own
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--presets")
      presets = bench::split(v);
    else if (a == "--snapshots")
      snapshots = std::max(1, std::stoi(v));
    else if (a == "--backends")
      backends = bench::split(v);
    else if (a == "--config")
      config = v;
    else if (a == "--write")
      write_dir = v;
    else if (a == "--dilation")
      dilation = std::stoi(v);
    else if (a == "--segmentation")
      segmentation = v;
    else if (a == "--threshold")
      threshold = std::stod(v);
    else if (a == "--seed" && !v.empty() && v.find_first_not_of("0123456789") == std::string::npos)
      seed = std::stoull(v);
    else if (a == "--grey" && (v == "on" || v == "off"))
      grey = v == "on";
    else if (a == "--dump")
      dump_dir = v;
    else if (a == "--memory" && (v == "tracker" || v == "truth" || v == "off"))
      memory = v;
    else if (a == "--memory-pose-noise" &&
             std::sscanf(v.c_str(), "%lf,%lf", &pose_noise_mm, &pose_noise_mrad) == 2)
      continue;
    else {
      std::fprintf(stderr, "unknown option or value: %s %s\n", a.c_str(), v.c_str());
      return 2;
    }
  }
  if (!dump_dir.empty()) {
    std::error_code error;
    std::filesystem::create_directories(dump_dir, error);
    if (error || !std::filesystem::is_directory(dump_dir)) {
      std::fprintf(stderr, "bench_frontend: --dump %s: cannot create the folder\n",
                   dump_dir.c_str());
      return 2;
    }
  }
  DepthOptions depth;
  if (!config.empty()) {
    try {
      ConfigReader cfg = ConfigReader::loadFile(config);
      ConfigReader d = cfg.child("depth");
      depth = readDepthOptions(d);
      cfg.finish();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bench_frontend: %s\n", e.what());
      return 2;
    }
  }
  SegmentationOptions seg_options;
  seg_options.threshold = threshold;
  seg_options.dilation_px = dilation;
  if (segmentation == "truth")
    seg_options.kind = "ground_truth";
  else if (segmentation == "dnn" || segmentation == "fused")
    seg_options.kind = segmentation;
  else {
    std::fprintf(stderr, "bench_frontend: --segmentation truth, dnn or fused\n");
    return 2;
  }
  std::printf(
      "# bench_frontend: %d snapshots per preset (the most crowded ones), 5 x 720x540%s, masks: "
      "%s, memory: %s\n",
      snapshots, grey ? " grey" : "", seg_options.kind.c_str(), memory.c_str());
  for (const std::string& preset : presets) {
    sim::SimulatorOptions sim_options = sim::presetOptions(preset);
    if (seed > 0) sim_options.seed = seed;  // other textures, furniture and noise
    const sim::Simulator simulator(sim_options);
    const ArrayGeometry geometry(simulator.calibration(), simulator.referenceCamera());
    const int ref = geometry.referenceView();
    // The most crowded snapshots of the run: the hard cases.
    const std::vector<std::pair<double, int>> by_coverage =
        bench::mostCrowded(simulator, snapshots);
    cv::Mat mx, my;
    geometry.undistortMaps(ref, mx, my);

    for (const std::string& backend : backends) {
      FrontEndOptions fo;
      fo.depth = depth;
      fo.backend = backend == "cpu" ? ComputeBackend::kCpu : ComputeBackend::kOpenCl;
      applySegmentationOptions(seg_options, fo);
      FrontEndOptions plane_options = fo;
      plane_options.refocus = RefocusMode::kFocalPlane;
      plane_options.backend = ComputeBackend::kCpu;
      // lfslamd's pipeline; one per measured snapshot, so that each starts from nothing.
      SnapshotPipelineOptions po;
      po.frontend = fo;
      po.segmentation = seg_options;
      po.tracking = memory == "tracker";
      po.tracker.keep_trajectory = false;
      po.memory = memory != "off";
      std::unique_ptr<SnapshotPipeline> pipeline;
      std::unique_ptr<LightFieldFrontEnd> plane;
      try {
        pipeline = std::make_unique<SnapshotPipeline>(simulator.calibration(),
                                                      simulator.referenceCamera(), po);
        plane = std::make_unique<LightFieldFrontEnd>(geometry, plane_options);
      } catch (const std::exception& e) {
        std::printf("%s %s: skipped (%s)\n", preset.c_str(), backend.c_str(), e.what());
        continue;
      }
      const std::string backend_name = pipeline->frontend().backendName();
      Quality q;
      MaskScore ref_mask, all_masks, frontend_masks;
      std::vector<double> t_stage[8], t_memory, t_total, t_sgbm, t_segmentation;
      int tracked_snapshots = 0, lost_snapshots = 0;  // with --memory tracker, all of them
      auto countTracking = [&](const SnapshotResult& r) {
        if (!r.tracked) return;
        ++tracked_snapshots;
        if (r.tracking.state == TrackingState::kLost) ++lost_snapshots;
      };
      cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(0, 160, 5, 8 * 5 * 5, 32 * 5 * 5);
      sgbm->setMode(cv::StereoSGBM::MODE_HH);
      int written = 0;
      for (const auto& [coverage, index] : by_coverage) {
        const GroundTruthSnapshot truth = simulator.render(index);
        FrontEndInput in;
        for (const Frame& f : truth.snapshot.frames) in.images.push_back(f.image);
        in.dynamic_probability = truth.masks;
        if (!pipeline)
          pipeline = std::make_unique<SnapshotPipeline>(simulator.calibration(),
                                                        simulator.referenceCamera(), po);
        // The snapshot as lfslamd gets it: at its time, with the simulator's masks (which only
        // --segmentation truth reads), grey with --grey.
        auto asLive = [&](const GroundTruthSnapshot& t, int i) {
          Snapshot s = t.snapshot;
          s.trigger_time_ns = static_cast<int64_t>(i) * 100'000'000;
          for (size_t k = 0; k < s.frames.size(); ++k) {
            s.frames[k].truth_mask = t.masks[k];
            if (grey) cv::cvtColor(s.frames[k].image, s.frames[k].image, cv::COLOR_BGR2GRAY);
          }
          return s;
        };
        cv::RNG rng(static_cast<uint64_t>(index) + 1);
        auto noisy = [&](const Eigen::Isometry3d& T) {
          if (pose_noise_mm <= 0 && pose_noise_mrad <= 0) return T;
          Eigen::Vector3d w, t;
          for (int a = 0; a < 3; ++a) {
            w[a] = rng.gaussian(pose_noise_mrad * 1e-3);
            t[a] = rng.gaussian(pose_noise_mm * 1e-3);
          }
          Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
          if (w.norm() > 0)
            d.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
          d.translation() = t;
          return Eigen::Isometry3d(T * d);
        };
        // lfslamd's memory at 10 Hz: keyframes every 0.5 s, the last four. tracker: the 2 s
        // before run through the pipeline (segmenter, front-end, tracker, memory) from its own
        // start, as in lfslamd. truth: the snapshots 2, 1.5, 1 and 0.5 s before, at the
        // simulator's (noisy) poses.
        const bool tracked = memory == "tracker";
        if (memory != "off")
          for (int back = 20; back >= 1; back -= tracked ? 1 : 5) {
            if (index - back < 0) continue;
            const GroundTruthSnapshot earlier = simulator.render(index - back);
            const Eigen::Isometry3d pose = noisy(earlier.T_world_ref);
            countTracking(
                pipeline->process(asLive(earlier, index - back), tracked ? nullptr : &pose));
          }
        const Snapshot live = asLive(truth, index);
        if (grey)
          for (size_t k = 0; k < in.images.size(); ++k) in.images[k] = live.frames[k].image;
        const SnapshotResult result = pipeline->process(live);
        countTracking(result);
        const auto* fused = dynamic_cast<const FusedSegmenter*>(&pipeline->segmenter());
        const std::optional<FusedSegmenterReport> cues =
            fused ? std::optional(fused->lastReport()) : std::nullopt;
        pipeline.reset();  // the next measured snapshot starts from nothing
        FrontEndOutput out = result.frontend;
        out.reference = bgr(out.reference);
        out.refocused = bgr(out.refocused);
        const double memory_ms = result.timings.memory;
        t_segmentation.push_back(result.timings.segmentation);
        for (size_t k = 0; k < truth.masks.size(); ++k) {
          const cv::Mat found = result.dynamic_probability[k].empty()
                                    ? cv::Mat::zeros(truth.masks[k].size(), CV_8UC1)
                                    : dynamicMask(result.dynamic_probability[k], threshold);
          all_masks.add(found, truth.masks[k]);
          if (static_cast<int>(k) == ref) ref_mask.add(found, truth.masks[k]);
          cv::Mat kx, ky, true_pinhole;
          geometry.undistortMaps(static_cast<int>(k), kx, ky);
          cv::remap(truth.masks[k], true_pinhole, kx, ky, cv::INTER_NEAREST);
          frontend_masks.add(~out.static_masks[k], true_pinhole);
        }
        if (!dump_dir.empty()) {
          try {
            dumpOutput(dump_dir + "/" + preset + "_" + backend + "_" + std::to_string(index) + "_",
                       out);
          } catch (const std::exception& e) {
            std::fprintf(stderr, "bench_frontend: --dump: %s\n", e.what());
            return 1;
          }
        }
        const FrontEndTimings& t = out.timings;
        const double stages[8] = {t.undistort, t.masks, t.descriptors, t.support,
                                  t.prior,     t.dense, t.postprocess, t.refocus};
        for (int s = 0; s < 8; ++s) t_stage[s].push_back(stages[s]);
        t_memory.push_back(memory_ms);
        t_total.push_back(t.total() + memory_ms);
        // StereoSGBM (HH, block 5, 160 disparities) on the reference and its right neighbour,
        // undistorted (not rectified: timing only), in the same run.
        {
          cv::Mat l, r, disp;
          l = toGray(out.reference);
          cv::Mat rmx, rmy, right;
          geometry.undistortMaps(ref + 1, rmx, rmy);
          cv::remap(in.images[static_cast<size_t>(ref + 1)], right, rmx, rmy, cv::INTER_LINEAR);
          r = toGray(right);
          const auto t0 = Clock::now();
          sgbm->compute(l, r, disp);
          t_sgbm.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        }
        if (backend != backends.front()) continue;  // quality once per preset
        cv::Mat background, background_depth, dynamic;
        cv::remap(truth.background, background, mx, my, cv::INTER_LINEAR);
        if (grey) background = bgr(toGray(background));
        cv::remap(truth.background_depth, background_depth, mx, my, cv::INTER_NEAREST);
        cv::remap(truth.masks[static_cast<size_t>(ref)], dynamic, mx, my, cv::INTER_NEAREST);
        // The truth beside the outputs, for analyses of the dumps.
        const std::string truth_stem =
            dump_dir + "/" + preset + "_" + backend + "_" + std::to_string(index) + "_truth_";
        if (!dump_dir.empty()) {
          dumpMat(truth_stem + "depth.bin", background_depth);
          dumpMat(truth_stem + "dynamic.bin", dynamic);
          dumpMat(truth_stem + "background.bin", background);
        }
        const cv::Mat seen = dynamic & ~out.unseen;
        q.coverage.push_back(coverage);
        q.dynamic += cv::countNonZero(dynamic);
        q.recovered += cv::countNonZero(seen);
        int n = 0;
        q.sse_see += sumSquaredError(out.refocused, background, seen, &n);
        q.n += n;
        q.sse_plane += sumSquaredError(bgr(plane->process(in).refocused), background, seen, &n);
        {
          // The ceiling of the method here: the see-through refocus at the true static depth.
          cv::Mat true_disparity(background_depth.size(), CV_32FC1);
          for (int i = 0; i < static_cast<int>(true_disparity.total()); ++i) {
            const float z = background_depth.at<float>(i);
            true_disparity.at<float>(i) = z > 0 ? static_cast<float>(geometry.disparityOf(z)) : -1;
          }
          std::vector<cv::Mat> views(in.images.size());
          for (size_t k = 0; k < views.size(); ++k) {
            cv::Mat kx, ky;
            geometry.undistortMaps(static_cast<int>(k), kx, ky);
            cv::remap(in.images[k], views[k], kx, ky, cv::INTER_LINEAR);
          }
          SeeThroughOptions see;
          if (fo.visibility_test) {
            see.nearest = nearestDisparities(geometry, true_disparity);
            see.visibility_margin = fo.visibility_margin;
          }
          const SeeThroughImage ideal =
              refocusSeeThroughCpu(geometry, views, out.static_masks, true_disparity, see);
          if (!dump_dir.empty()) {  // the refocus at the true depth
            dumpMat(truth_stem + "rays.bin", ideal.rays);
            dumpMat(truth_stem + "refocused.bin", ideal.image);
          }
          q.sse_true += sumSquaredError(bgr(ideal.image), background, seen & ~ideal.unseen, &n);
          q.recoverable += cv::countNonZero(dynamic & ~ideal.unseen);
        }
        cv::Mat inpainted;
        cv::inpaint(out.reference, dynamic, inpainted, 5, cv::INPAINT_TELEA);
        q.sse_inpaint += sumSquaredError(inpainted, background, seen, &n);
        for (int v = 0; v < seen.rows; ++v)
          for (int u = 0; u < seen.cols; ++u) {
            const float z = background_depth.at<float>(v, u);
            if (!seen.at<uchar>(v, u) || !(z > 0)) continue;
            ++q.depth_total;
            const float e = out.depth.at<float>(v, u);
            if (!(e > 0) || std::abs(e - z) > 0.05f * z) ++q.depth_bad;
          }
        // Every snapshot's cue sheet (P_fused_cues.png, then _1, _2, ...).
        if (!write_dir.empty() && cues) {
          std::filesystem::create_directories(write_dir);
          writeCueSheet(write_dir + "/" + preset + "_fused_cues" +
                            (written == 0 ? std::string() : "_" + std::to_string(written)) + ".png",
                        out.reference, *cues, dynamic);
        }
        if (!write_dir.empty() && written++ == 0) {
          std::filesystem::create_directories(write_dir);
          const std::string stem = write_dir + "/" + preset + "_";
          cv::imwrite(stem + "reference.png", out.reference);
          cv::imwrite(stem + "mask.png", dynamic);
          cv::imwrite(stem + "refocused.png", out.refocused);
          cv::imwrite(stem + "background.png", background);
          cv::Mat d8;
          out.disparity.convertTo(d8, CV_8U, 255.0 / std::max(1.0f, depth.disp_max * 0.6f));
          cv::applyColorMap(d8, d8, cv::COLORMAP_TURBO);
          d8.setTo(cv::Scalar::all(0), out.disparity < 0);
          cv::imwrite(stem + "disparity.png", d8);
          // Static-depth error inside the people: green within 5 %, red beyond, blue invalid.
          cv::Mat err = out.reference.clone() / 3;
          for (int v = 0; v < seen.rows; ++v)
            for (int u = 0; u < seen.cols; ++u) {
              const float z = background_depth.at<float>(v, u), e = out.depth.at<float>(v, u);
              if (!seen.at<uchar>(v, u) || !(z > 0)) continue;
              err.at<cv::Vec3b>(v, u) = !(e > 0)                      ? cv::Vec3b(255, 0, 0)
                                        : std::abs(e - z) > 0.05f * z ? cv::Vec3b(0, 0, 255)
                                                                      : cv::Vec3b(0, 200, 0);
            }
          cv::imwrite(stem + "depth_error.png", err);
          cv::Mat colour_error;
          cv::absdiff(out.refocused, background, colour_error);
          colour_error.setTo(cv::Scalar::all(0), ~seen);
          cv::imwrite(stem + "colour_error_x4.png", colour_error * 4);
          cv::Mat sp = out.reference.clone();
          for (const SupportPoint& p : out.support.points)
            cv::circle(sp, {cvRound(p.u), cvRound(p.v)}, 2,
                       p.source == SupportSource::kReference    ? cv::Scalar(0, 255, 0)
                       : p.source == SupportSource::kOtherViews ? cv::Scalar(0, 0, 255)
                                                                : cv::Scalar(255, 0, 0),
                       cv::FILLED);
          cv::imwrite(stem + "support.png", sp);
          cv::Mat prior8;
          out.prior.mean.convertTo(prior8, CV_8U, 255.0 / std::max(1.0f, depth.disp_max * 0.6f));
          cv::applyColorMap(prior8, prior8, cv::COLORMAP_TURBO);
          cv::imwrite(stem + "prior.png", prior8);
          std::printf(
              "support: %zu points, %d from the reference, %d from other views, %d "
              "inconsistent and %d duplicates removed\n",
              out.support.points.size(), out.support.from_reference, out.support.from_other_views,
              out.support.removed_inconsistent, out.support.removed_duplicate);
          // One picture for the README: what goes in, what comes out, and the truth.
          cv::Mat mask_bgr, panels[6];
          cv::cvtColor(dynamic, mask_bgr, cv::COLOR_GRAY2BGR);
          const cv::Mat sources[6] = {out.reference, mask_bgr,   d8,
                                      out.refocused, background, inpainted};
          const char* titles[6] = {"reference view",     "people (mask)",     "static disparity",
                                   "lfslam see-through", "truth (no people)", "cv::inpaint"};
          for (int p = 0; p < 6; ++p) {
            cv::resize(sources[p], panels[p], {360, 270}, 0, 0, cv::INTER_AREA);
            cv::putText(panels[p], titles[p], {8, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.6,
                        cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
            cv::putText(panels[p], titles[p], {8, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.6,
                        cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
          }
          cv::Mat top, bottom, sheet;
          cv::hconcat(panels, 3, top);
          cv::hconcat(panels + 3, 3, bottom);
          cv::vconcat(top, bottom, sheet);
          cv::imwrite(stem + "sheet.jpg", sheet, {cv::IMWRITE_JPEG_QUALITY, 88});
        }
      }
      if (backend == backends.front()) {
        std::printf(
            "%s quality: coverage median %.1f %%, recovered %.1f %% of people pixels (%.1f %% at "
            "the "
            "true depth); PSNR "
            "inside people: see-through %.1f dB (at the true depth %.1f dB), focal plane %.1f dB, "
            "inpaint %.1f dB; static "
            "depth error > 5 %%: %.1f %% of %ld px\n",
            preset.c_str(), 100 * bench::median(q.coverage),
            q.dynamic ? 100.0 * q.recovered / q.dynamic : 0.0,
            q.dynamic ? 100.0 * q.recoverable / q.dynamic : 0.0, psnrOf(q.sse_see, q.n),
            psnrOf(q.sse_true, q.n), psnrOf(q.sse_plane, q.n), psnrOf(q.sse_inpaint, q.n),
            q.depth_total ? 100.0 * q.depth_bad / q.depth_total : 0.0, q.depth_total);
      }
      if (backend == backends.front()) {
        const long pixels = static_cast<long>(by_coverage.size()) * geometry.size(ref).area();
        std::printf(
            "%s masks (%s): IoU reference %.3f (false %.2f %% of its pixels), all views %.3f, "
            "front-end masks %.3f; segmentation ms median %.1f; tracking lost %d of %d "
            "snapshots\n",
            preset.c_str(), seg_options.kind.c_str(), ref_mask.iou(),
            100 * ref_mask.falseShare(pixels), all_masks.iou(), frontend_masks.iou(),
            bench::median(t_segmentation), lost_snapshots, tracked_snapshots);
      }
      std::printf(
          "%s %s (%s): ms median: undistort %.1f masks %.1f descriptors %.1f support %.1f prior "
          "%.1f dense %.1f post %.1f refocus %.1f memory %.1f | depth+refocus %.1f | StereoSGBM "
          "HH pair %.1f | peak RSS %.0f MiB\n",
          preset.c_str(), backend.c_str(), backend_name.c_str(), bench::median(t_stage[0]),
          bench::median(t_stage[1]), bench::median(t_stage[2]), bench::median(t_stage[3]),
          bench::median(t_stage[4]), bench::median(t_stage[5]), bench::median(t_stage[6]),
          bench::median(t_stage[7]), bench::median(t_memory), bench::median(t_total),
          bench::median(t_sgbm), peakRssMiB());
      std::fflush(stdout);
    }
  }
  return 0;
}
