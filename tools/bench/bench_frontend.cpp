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
#include <map>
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
#include "pipeline/core/command_line.h"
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
  double sse_all = 0;  // see-through over every people pixel some view sees, holes filled
  int n_all = 0;
  long black = 0;  // people pixels left black in the see-through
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

constexpr const char* kExitCodes =
    "  0  done\n"
    "  1  a --dump file that cannot be written\n"
    "  2  a bad command line, config or --dump folder\n";

// Where the static depth memory's poses come from before each measured snapshot.
enum class MemoryPoses { kTracker, kTruth, kOff };
const std::map<std::string, MemoryPoses> kMemoryPoses = {
    {"tracker", MemoryPoses::kTracker}, {"truth", MemoryPoses::kTruth}, {"off", MemoryPoses::kOff}};

struct Args {
  std::vector<std::string> presets = {"A", "B", "C"}, backends = {"opencl", "cpu"};
  int snapshots = 10, dilation = FrontEndOptions().mask_dilation_px;
  double pose_noise_mm = 0, pose_noise_mrad = 0;
  double threshold = FrontEndOptions().mask_threshold;
  std::string config, write_dir, dump_dir, segmentation = "truth";
  MemoryPoses memory = MemoryPoses::kTracker;
  bool grey = false;
  uint64_t seed = 0;  // 0: the presets' own
};

void addOptions(CLI::App& app, Args& a) {
  app.add_option_function<std::string>(
         "--presets", [&a](const std::string& v) { a.presets = bench::split(v); },
         "comma-separated presets (default A,B,C)")
      ->check(bench::listOf(sim::presetNames()));
  app.add_option_function<int>(
         "--snapshots", [&a](int n) { a.snapshots = std::max(1, n); },
         "the most crowded snapshots per preset (default 10)")
      ->check(nonNegativeInteger());
  app.add_option_function<std::string>(
         "--backends", [&a](const std::string& v) { a.backends = bench::split(v); },
         "comma-separated, opencl and cpu (default both)")
      ->check(bench::listOf({"opencl", "cpu"}));
  app.add_option("--config", a.config, "a config whose depth: keys the front-end uses");
  app.add_option("--dilation", a.dilation, "the people masks' dilation, px")
      ->check(nonNegativeInteger());
  app.add_option("--segmentation", a.segmentation, "where the masks come from (default truth)")
      ->check(oneOf({"truth", "dnn", "fused"}));
  app.add_option("--threshold", a.threshold, "the masks' probability threshold")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--seed", a.seed, "the presets with another seed (0: their own)")
      ->check(nonNegativeInteger());
  app.add_option_function<std::string>(
         "--grey", [&a](const std::string& v) { a.grey = v == "on"; },
         "the views as Mono8 cameras give them")
      ->check(oneOf({"on", "off"}));
  addChoice(app, "--memory", a.memory, kMemoryPoses,
            "the static depth memory before each measured snapshot: at the tracker's poses "
            "(default), at the true ones, or off");
  app.add_option_function<std::string>(
      "--memory-pose-noise",
      [&a](const std::string& v) {
        if (std::sscanf(v.c_str(), "%lf,%lf", &a.pose_noise_mm, &a.pose_noise_mrad) != 2)
          throw CLI::ValidationError("--memory-pose-noise", "expected MM,MRAD, got '" + v + "'");
      },
      "--memory truth: Gaussian pose noise, MM,MRAD per axis");
  app.add_option("--write", a.write_dir, "the first snapshot's pictures per preset (and cues)");
  app.add_option("--dump", a.dump_dir, "every snapshot's outputs as raw bytes");
}

// One preset's scene and its most crowded snapshots, shared by the backends.
struct Scene {
  Scene(const Args& args, const std::string& name)
      : preset(name),
        simulator(options(args, name)),
        geometry(simulator.calibration(), simulator.referenceCamera()),
        ref(geometry.referenceView()),
        by_coverage(bench::mostCrowded(simulator, args.snapshots)) {
    geometry.undistortMaps(ref, mx, my);
  }
  static sim::SimulatorOptions options(const Args& args, const std::string& name) {
    sim::SimulatorOptions o = sim::presetOptions(name);
    if (args.seed > 0) o.seed = args.seed;  // other textures, furniture and noise
    return o;
  }
  std::string preset;
  sim::Simulator simulator;
  ArrayGeometry geometry;
  int ref;
  std::vector<std::pair<double, int>> by_coverage;  // the hard cases
  cv::Mat mx, my;                                   // the reference's undistortion
};

// What one backend's run over a preset measures.
struct Figures {
  Quality q;
  MaskScore ref_mask, all_masks, frontend_masks;
  std::vector<double> t_stage[8], t_memory, t_total, t_sgbm, t_segmentation;
  int tracked_snapshots = 0, lost_snapshots = 0;  // with --memory tracker, all of them
  void countTracking(const SnapshotResult& r) {
    if (!r.tracked) return;
    ++tracked_snapshots;
    if (r.tracking.state == TrackingState::kLost) ++lost_snapshots;
  }
};

// The snapshot as lfslamd gets it: at its time, with the simulator's masks (which only
// --segmentation truth reads), grey with --grey.
Snapshot asLive(const GroundTruthSnapshot& t, int i, bool grey) {
  Snapshot s = t.snapshot;
  s.trigger_time_ns = static_cast<int64_t>(i) * 100'000'000;
  for (size_t k = 0; k < s.frames.size(); ++k) {
    s.frames[k].truth_mask = t.masks[k];
    if (grey) cv::cvtColor(s.frames[k].image, s.frames[k].image, cv::COLOR_BGR2GRAY);
  }
  return s;
}

// --memory-pose-noise: T off by Gaussian noise.
Eigen::Isometry3d noisy(const Args& args, cv::RNG& rng, const Eigen::Isometry3d& T) {
  if (args.pose_noise_mm <= 0 && args.pose_noise_mrad <= 0) return T;
  Eigen::Vector3d w, t;
  for (int a = 0; a < 3; ++a) {
    w[a] = rng.gaussian(args.pose_noise_mrad * 1e-3);
    t[a] = rng.gaussian(args.pose_noise_mm * 1e-3);
  }
  Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
  if (w.norm() > 0) d.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  d.translation() = t;
  return Eigen::Isometry3d(T * d);
}

// The measured snapshot through `pipeline` (made here when null, reset after: the next measured
// snapshot starts from nothing) after lfslamd's memory at 10 Hz (keyframes every 0.5 s, the last
// four). tracker: the 2 s before run through the pipeline (segmenter, front-end, tracker,
// memory) from its own start, as in lfslamd. truth: the snapshots 2, 1.5, 1 and 0.5 s before,
// at the simulator's (noisy) poses.
SnapshotResult measure(const Args& args, const Scene& scene, const SnapshotPipelineOptions& po,
                       int index, const Snapshot& live, std::unique_ptr<SnapshotPipeline>& pipeline,
                       Figures& fig, std::optional<FusedSegmenterReport>& cues) {
  if (!pipeline)
    pipeline = std::make_unique<SnapshotPipeline>(scene.simulator.calibration(),
                                                  scene.simulator.referenceCamera(), po);
  cv::RNG rng(static_cast<uint64_t>(index) + 1);
  const bool tracked = args.memory == MemoryPoses::kTracker;
  if (args.memory != MemoryPoses::kOff)
    for (int back = 20; back >= 1; back -= tracked ? 1 : 5) {
      if (index - back < 0) continue;
      const GroundTruthSnapshot earlier = scene.simulator.render(index - back);
      const Eigen::Isometry3d pose = noisy(args, rng, earlier.T_world_ref);
      fig.countTracking(
          pipeline->process(asLive(earlier, index - back, args.grey), tracked ? nullptr : &pose));
    }
  const SnapshotResult result = pipeline->process(live);
  fig.countTracking(result);
  const auto* fused = dynamic_cast<const FusedSegmenter*>(&pipeline->segmenter());
  cues = fused ? std::optional(fused->lastReport()) : std::nullopt;
  pipeline.reset();
  return result;
}

// The segmenter's masks and the front-end's (completed, dilated) against the truth.
void scoreMasks(const Args& args, const Scene& scene, const SnapshotResult& result,
                const FrontEndOutput& out, const GroundTruthSnapshot& truth, Figures& fig) {
  for (size_t k = 0; k < truth.masks.size(); ++k) {
    const cv::Mat found = result.dynamic_probability[k].empty()
                              ? cv::Mat::zeros(truth.masks[k].size(), CV_8UC1)
                              : dynamicMask(result.dynamic_probability[k], args.threshold);
    fig.all_masks.add(found, truth.masks[k]);
    if (static_cast<int>(k) == scene.ref) fig.ref_mask.add(found, truth.masks[k]);
    cv::Mat kx, ky, true_pinhole;
    scene.geometry.undistortMaps(static_cast<int>(k), kx, ky);
    cv::remap(truth.masks[k], true_pinhole, kx, ky, cv::INTER_NEAREST);
    fig.frontend_masks.add(~out.static_masks[k], true_pinhole);
  }
}

// The stages' times, and StereoSGBM (HH, block 5, 160 disparities) on the reference and its
// right neighbour, undistorted (not rectified: timing only), in the same run.
void timeStages(const Scene& scene, const FrontEndOutput& out, double memory_ms,
                const std::vector<cv::Mat>& images, cv::StereoSGBM& sgbm, Figures& fig) {
  const FrontEndTimings& t = out.timings;
  const double stages[8] = {t.undistort, t.masks, t.descriptors, t.support,
                            t.prior,     t.dense, t.postprocess, t.refocus};
  for (int s = 0; s < 8; ++s) fig.t_stage[s].push_back(stages[s]);
  fig.t_memory.push_back(memory_ms);
  fig.t_total.push_back(t.total() + memory_ms);
  cv::Mat disp, rmx, rmy, right;
  const cv::Mat l = toGray(out.reference);
  scene.geometry.undistortMaps(scene.ref + 1, rmx, rmy);
  cv::remap(images[static_cast<size_t>(scene.ref + 1)], right, rmx, rmy, cv::INTER_LINEAR);
  const cv::Mat r = toGray(right);
  const auto t0 = Clock::now();
  sgbm.compute(l, r, disp);
  fig.t_sgbm.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
}

// The truth of the reference view, undistorted, and what the quality figures compare.
struct Truth {
  cv::Mat background, background_depth, dynamic, seen, inpainted;
};

// The see-through refocus at the true static depth: the method's ceiling here.
SeeThroughImage refocusAtTrueDepth(const Scene& scene, const FrontEndOptions& fo,
                                   const FrontEndOutput& out, const std::vector<cv::Mat>& images,
                                   const cv::Mat& background_depth) {
  const ArrayGeometry& geometry = scene.geometry;
  cv::Mat true_disparity(background_depth.size(), CV_32FC1);
  for (int i = 0; i < static_cast<int>(true_disparity.total()); ++i) {
    const float z = background_depth.at<float>(i);
    true_disparity.at<float>(i) = z > 0 ? static_cast<float>(geometry.disparityOf(z)) : -1;
  }
  std::vector<cv::Mat> views(images.size());
  for (size_t k = 0; k < views.size(); ++k) {
    cv::Mat kx, ky;
    geometry.undistortMaps(static_cast<int>(k), kx, ky);
    cv::remap(images[k], views[k], kx, ky, cv::INTER_LINEAR);
  }
  SeeThroughOptions see;
  if (fo.visibility_test) {
    see.nearest = nearestDisparities(geometry, true_disparity);
    see.visibility_margin = fo.visibility_margin;
  }
  return refocusSeeThroughCpu(geometry, views, out.static_masks, true_disparity, see);
}

// PSNR inside the people (see-through, focal plane, the true depth, inpainting) and the static
// depth error, into fig.q; the truth's pictures beside the dumps.
Truth scoreQuality(const Args& args, const Scene& scene, const FrontEndOptions& fo,
                   const FrontEndOutput& out, const FrontEndInput& in,
                   const GroundTruthSnapshot& truth, double coverage, LightFieldFrontEnd& plane,
                   const std::string& truth_stem, Figures& fig) {
  Truth t;
  cv::remap(truth.background, t.background, scene.mx, scene.my, cv::INTER_LINEAR);
  if (args.grey) t.background = bgr(toGray(t.background));
  cv::remap(truth.background_depth, t.background_depth, scene.mx, scene.my, cv::INTER_NEAREST);
  cv::remap(truth.masks[static_cast<size_t>(scene.ref)], t.dynamic, scene.mx, scene.my,
            cv::INTER_NEAREST);
  if (!args.dump_dir.empty()) {  // the truth beside the outputs, for analyses of the dumps
    dumpMat(truth_stem + "depth.bin", t.background_depth);
    dumpMat(truth_stem + "dynamic.bin", t.dynamic);
    dumpMat(truth_stem + "background.bin", t.background);
  }
  Quality& q = fig.q;
  t.seen = t.dynamic & ~out.unseen;
  q.coverage.push_back(coverage);
  q.dynamic += cv::countNonZero(t.dynamic);
  q.recovered += cv::countNonZero(t.seen);
  int n = 0;
  q.sse_see += sumSquaredError(out.refocused, t.background, t.seen, &n);
  q.n += n;
  q.sse_plane += sumSquaredError(bgr(plane.process(in).refocused), t.background, t.seen, &n);
  const SeeThroughImage ideal = refocusAtTrueDepth(scene, fo, out, in.images, t.background_depth);
  if (!args.dump_dir.empty()) {
    dumpMat(truth_stem + "rays.bin", ideal.rays);
    dumpMat(truth_stem + "refocused.bin", ideal.image);
  }
  q.sse_true += sumSquaredError(bgr(ideal.image), t.background, t.seen & ~ideal.unseen, &n);
  q.recoverable += cv::countNonZero(t.dynamic & ~ideal.unseen);
  q.sse_all += sumSquaredError(out.refocused, t.background, t.dynamic & ~ideal.unseen, &n);
  q.n_all += n;
  cv::Mat black;
  cv::inRange(out.refocused, cv::Scalar::all(0), cv::Scalar::all(0), black);
  q.black += cv::countNonZero(black & t.dynamic);
  cv::inpaint(out.reference, t.dynamic, t.inpainted, 5, cv::INPAINT_TELEA);
  q.sse_inpaint += sumSquaredError(t.inpainted, t.background, t.seen, &n);
  for (int v = 0; v < t.seen.rows; ++v)
    for (int u = 0; u < t.seen.cols; ++u) {
      const float z = t.background_depth.at<float>(v, u);
      if (!t.seen.at<uchar>(v, u) || !(z > 0)) continue;
      ++q.depth_total;
      const float e = out.depth.at<float>(v, u);
      if (!(e > 0) || std::abs(e - z) > 0.05f * z) ++q.depth_bad;
    }
  return t;
}

// A disparity map in colour (TURBO), scaled to 0.6 x disp_max.
cv::Mat colourDisparity(const cv::Mat& disparity, const DepthOptions& depth) {
  cv::Mat d8;
  disparity.convertTo(d8, CV_8U, 255.0 / std::max(1.0f, depth.disp_max * 0.6f));
  cv::applyColorMap(d8, d8, cv::COLORMAP_TURBO);
  return d8;
}

// One picture for the README: what goes in, what comes out, and the truth.
void writeReadmeSheet(const std::string& path, const FrontEndOutput& out, const Truth& t,
                      const cv::Mat& d8) {
  cv::Mat mask_bgr, panels[6];
  cv::cvtColor(t.dynamic, mask_bgr, cv::COLOR_GRAY2BGR);
  const cv::Mat sources[6] = {out.reference, mask_bgr,     d8,
                              out.refocused, t.background, t.inpainted};
  const char* titles[6] = {"reference view",     "people (mask)",     "static disparity",
                           "lfslam see-through", "truth (no people)", "cv::inpaint"};
  for (int p = 0; p < 6; ++p) {
    cv::resize(sources[p], panels[p], {360, 270}, 0, 0, cv::INTER_AREA);
    cv::putText(panels[p], titles[p], {8, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0),
                3, cv::LINE_AA);
    cv::putText(panels[p], titles[p], {8, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.6,
                cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  cv::Mat top, bottom, sheet;
  cv::hconcat(panels, 3, top);
  cv::hconcat(panels + 3, 3, bottom);
  cv::vconcat(top, bottom, sheet);
  cv::imwrite(path, sheet, {cv::IMWRITE_JPEG_QUALITY, 88});
}

// --write: the first measured snapshot's pictures (stem + reference.png, ...).
void writePictures(const std::string& stem, const DepthOptions& depth, const FrontEndOutput& out,
                   const Truth& t) {
  cv::imwrite(stem + "reference.png", out.reference);
  cv::imwrite(stem + "mask.png", t.dynamic);
  cv::imwrite(stem + "refocused.png", out.refocused);
  cv::imwrite(stem + "background.png", t.background);
  cv::Mat d8 = colourDisparity(out.disparity, depth);
  d8.setTo(cv::Scalar::all(0), out.disparity < 0);
  cv::imwrite(stem + "disparity.png", d8);
  // Static-depth error inside the people: green within 5 %, red beyond, blue invalid.
  cv::Mat err = out.reference.clone() / 3;
  for (int v = 0; v < t.seen.rows; ++v)
    for (int u = 0; u < t.seen.cols; ++u) {
      const float z = t.background_depth.at<float>(v, u), e = out.depth.at<float>(v, u);
      if (!t.seen.at<uchar>(v, u) || !(z > 0)) continue;
      err.at<cv::Vec3b>(v, u) = !(e > 0)                      ? cv::Vec3b(255, 0, 0)
                                : std::abs(e - z) > 0.05f * z ? cv::Vec3b(0, 0, 255)
                                                              : cv::Vec3b(0, 200, 0);
    }
  cv::imwrite(stem + "depth_error.png", err);
  cv::Mat colour_error;
  cv::absdiff(out.refocused, t.background, colour_error);
  colour_error.setTo(cv::Scalar::all(0), ~t.seen);
  cv::imwrite(stem + "colour_error_x4.png", colour_error * 4);
  cv::Mat sp = out.reference.clone();
  for (const SupportPoint& p : out.support.points)
    cv::circle(sp, {cvRound(p.u), cvRound(p.v)}, 2,
               p.source == SupportSource::kReference    ? cv::Scalar(0, 255, 0)
               : p.source == SupportSource::kOtherViews ? cv::Scalar(0, 0, 255)
                                                        : cv::Scalar(255, 0, 0),
               cv::FILLED);
  cv::imwrite(stem + "support.png", sp);
  cv::imwrite(stem + "prior.png", colourDisparity(out.prior.mean, depth));
  std::printf(
      "support: %zu points, %d from the reference, %d from other views, %d inconsistent and %d "
      "duplicates removed\n",
      out.support.points.size(), out.support.from_reference, out.support.from_other_views,
      out.support.removed_inconsistent, out.support.removed_duplicate);
  writeReadmeSheet(stem + "sheet.jpg", out, t, d8);
}

void printFigures(const Scene& scene, const std::string& backend, const std::string& backend_name,
                  bool quality, const SegmentationOptions& seg, const Figures& fig) {
  const char* preset = scene.preset.c_str();
  if (quality) {
    const Quality& q = fig.q;
    std::printf(
        "%s quality: coverage median %.1f %%, recovered %.1f %% of people pixels (%.1f %% at the "
        "true depth); PSNR inside people: see-through %.1f dB (at the true depth %.1f dB), focal "
        "plane %.1f dB, inpaint %.1f dB; static depth error > 5 %%: %.1f %% of %ld px\n",
        preset, 100 * bench::median(q.coverage), q.dynamic ? 100.0 * q.recovered / q.dynamic : 0.0,
        q.dynamic ? 100.0 * q.recoverable / q.dynamic : 0.0, psnrOf(q.sse_see, q.n),
        psnrOf(q.sse_true, q.n), psnrOf(q.sse_plane, q.n), psnrOf(q.sse_inpaint, q.n),
        q.depth_total ? 100.0 * q.depth_bad / q.depth_total : 0.0, q.depth_total);
    std::printf(
        "%s holes: see-through over every people pixel some view sees at the true depth (the "
        "unseen ones filled) %.1f dB; people pixels left black %ld\n",
        preset, psnrOf(q.sse_all, q.n_all), q.black);
    const long pixels =
        static_cast<long>(scene.by_coverage.size()) * scene.geometry.size(scene.ref).area();
    std::printf(
        "%s masks (%s): IoU reference %.3f (false %.2f %% of its pixels), all views %.3f, "
        "front-end masks %.3f; segmentation ms median %.1f; tracking lost %d of %d snapshots\n",
        preset, seg.kind.c_str(), fig.ref_mask.iou(), 100 * fig.ref_mask.falseShare(pixels),
        fig.all_masks.iou(), fig.frontend_masks.iou(), bench::median(fig.t_segmentation),
        fig.lost_snapshots, fig.tracked_snapshots);
  }
  auto m = [&](int s) { return bench::median(fig.t_stage[s]); };
  std::printf(
      "%s %s (%s): ms median: undistort %.1f masks %.1f descriptors %.1f support %.1f prior "
      "%.1f dense %.1f post %.1f refocus %.1f memory %.1f | depth+refocus %.1f | StereoSGBM "
      "HH pair %.1f | peak RSS %.0f MiB\n",
      preset, backend.c_str(), backend_name.c_str(), m(0), m(1), m(2), m(3), m(4), m(5), m(6), m(7),
      bench::median(fig.t_memory), bench::median(fig.t_total), bench::median(fig.t_sgbm),
      peakRssMiB());
  std::fflush(stdout);
}

// One backend over a preset's snapshots: quality (on the first backend only), masks and times.
void runBackend(const Args& args, const Scene& scene, const DepthOptions& depth,
                const SegmentationOptions& seg, const std::string& backend) {
  FrontEndOptions fo;
  fo.depth = depth;
  fo.backend = backend == "cpu" ? ComputeBackend::kCpu : ComputeBackend::kOpenCl;
  applySegmentationOptions(seg, fo);
  FrontEndOptions plane_options = fo;
  plane_options.refocus = RefocusMode::kFocalPlane;
  plane_options.backend = ComputeBackend::kCpu;
  // lfslamd's pipeline; one per measured snapshot, so that each starts from nothing.
  SnapshotPipelineOptions po;
  po.frontend = fo;
  po.segmentation = seg;
  po.tracking = args.memory == MemoryPoses::kTracker;
  po.tracker.keep_trajectory = false;
  po.memory = args.memory != MemoryPoses::kOff;
  std::unique_ptr<SnapshotPipeline> pipeline;
  std::unique_ptr<LightFieldFrontEnd> plane;
  try {
    pipeline = std::make_unique<SnapshotPipeline>(scene.simulator.calibration(),
                                                  scene.simulator.referenceCamera(), po);
    plane = std::make_unique<LightFieldFrontEnd>(scene.geometry, plane_options);
  } catch (const std::exception& e) {
    std::printf("%s %s: skipped (%s)\n", scene.preset.c_str(), backend.c_str(), e.what());
    return;
  }
  const std::string backend_name = pipeline->frontend().backendName();
  const bool quality = backend == args.backends.front();  // quality once per preset
  Figures fig;
  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(0, 160, 5, 8 * 5 * 5, 32 * 5 * 5);
  sgbm->setMode(cv::StereoSGBM::MODE_HH);
  int written = 0;
  for (const auto& [coverage, index] : scene.by_coverage) {
    const GroundTruthSnapshot truth = scene.simulator.render(index);
    const Snapshot live = asLive(truth, index, args.grey);
    std::optional<FusedSegmenterReport> cues;
    const SnapshotResult result = measure(args, scene, po, index, live, pipeline, fig, cues);
    FrontEndInput in;  // for the focal plane and the refocus at the true depth
    for (const Frame& f : live.frames) in.images.push_back(f.image);
    in.dynamic_probability = truth.masks;
    FrontEndOutput out = result.frontend;
    out.reference = bgr(out.reference);
    out.refocused = bgr(out.refocused);
    fig.t_segmentation.push_back(result.timings.segmentation);
    scoreMasks(args, scene, result, out, truth, fig);
    const std::string stem =
        args.dump_dir + "/" + scene.preset + "_" + backend + "_" + std::to_string(index) + "_";
    if (!args.dump_dir.empty()) dumpOutput(stem, out);
    timeStages(scene, out, result.timings.memory, in.images, *sgbm, fig);
    if (!quality) continue;
    const Truth t =
        scoreQuality(args, scene, fo, out, in, truth, coverage, *plane, stem + "truth_", fig);
    // Every snapshot's cue sheet (P_fused_cues.png, then _1, _2, ...).
    if (!args.write_dir.empty() && cues) {
      std::filesystem::create_directories(args.write_dir);
      writeCueSheet(args.write_dir + "/" + scene.preset + "_fused_cues" +
                        (written == 0 ? std::string() : "_" + std::to_string(written)) + ".png",
                    out.reference, *cues, t.dynamic);
    }
    if (!args.write_dir.empty() && written++ == 0) {
      std::filesystem::create_directories(args.write_dir);
      writePictures(args.write_dir + "/" + scene.preset + "_", depth, out, t);
    }
  }
  printFigures(scene, backend, backend_name, quality, seg, fig);
}

}  // namespace
}  // namespace lfslam

int main(int argc, char** argv) {
  using namespace lfslam;
  auto app = makeCommandLine(
      "bench_frontend",
      "The light-field front-end on the simulator's presets: quality against the ground truth "
      "and speed per stage, with StereoSGBM timed in the same run (see the file's header).",
      kExitCodes);
  Args args;
  addOptions(*app, args);
  if (const int status = parseCommandLine(*app, argc, argv); status >= 0) return status;
  if (!args.dump_dir.empty()) {
    std::error_code error;
    std::filesystem::create_directories(args.dump_dir, error);
    if (error || !std::filesystem::is_directory(args.dump_dir)) {
      std::fprintf(stderr, "bench_frontend: --dump %s: cannot create the folder\n",
                   args.dump_dir.c_str());
      return 2;
    }
  }
  DepthOptions depth;
  if (!args.config.empty()) {
    try {
      ConfigReader cfg = ConfigReader::loadFile(args.config);
      ConfigReader d = cfg.child("depth");
      depth = readDepthOptions(d);
      cfg.finish();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bench_frontend: %s\n", e.what());
      return 2;
    }
  }
  SegmentationOptions seg;
  seg.threshold = args.threshold;
  seg.dilation_px = args.dilation;
  seg.kind = args.segmentation == "truth" ? "ground_truth" : args.segmentation;
  std::printf(
      "# bench_frontend: %d snapshots per preset (the most crowded ones), 5 x 720x540%s, masks: "
      "%s, memory: %s\n",
      args.snapshots, args.grey ? " grey" : "", seg.kind.c_str(),
      choiceName(kMemoryPoses, args.memory).c_str());
  try {
    for (const std::string& preset : args.presets) {
      const Scene scene(args, preset);
      for (const std::string& backend : args.backends) runBackend(args, scene, depth, seg, backend);
    }
  } catch (const std::exception& e) {  // a --dump file, a preset
    std::fprintf(stderr, "bench_frontend: %s\n", e.what());
    return 1;
  }
  return 0;
}
