// The light-field front-end on the simulator's presets: quality against the ground truth
// (PSNR of the see-through image inside the people, recovered share, static-depth error) and
// speed per stage on OpenCL and the CPU, with OpenCV's StereoSGBM on one pair of the same
// images timed in the same run, and the peak memory.
//
// usage: bench_frontend [--presets A,B,C] [--snapshots N] [--backends opencl,cpu]
//                       [--config FILE (depth: keys)] [--dilation PX] [--write DIR]
//                       [--segmentation truth|dnn] [--threshold P] [--dump DIR]
//                       [--memory tracker|truth|off] [--memory-pose-noise MM,MRAD]
// --dump DIR: every snapshot's outputs (disparity, depth, refocused image, masks, support points,
// prior) as raw bytes, one file each per preset, backend and snapshot, so that two builds can be
// compared with cmp (the pictures of --write quantize the floats).
// --segmentation dnn: the masks come from the DNN segmenter (its defaults) instead of the
// simulator's ground truth; the quality figures are still against the true people and background.
// --memory: lfslamd's static depth memory (static_depth_memory.h) before each measured snapshot.
// tracker (default): the 20 snapshots (2 s) before it run through the same front-end and the
// RGB-D tracker, and the memory gets the tracker's poses and constant-velocity predictions, as
// in lfslamd. truth: only the snapshots 2, 1.5, 1 and 0.5 s before, at the simulator's true
// poses (with --memory-pose-noise: off by Gaussian noise of MM millimetres and MRAD
// milliradians per axis, a fixed seed). off: every snapshot alone. "memory" in the timings is
// the predict() of the measured snapshot.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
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
#include "pipeline/frontend/light_field_frontend.h"
#include "pipeline/frontend/static_depth_memory.h"
#include "pipeline/refocus/see_through_refocus.h"
#include "pipeline/segmentation/dnn/dnn_segmenter.h"
#include "pipeline/tracking/rgbd_tracker.h"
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
  std::unique_ptr<DnnSegmenter> segmenter;
  if (segmentation == "dnn") {
    try {
      segmenter = std::make_unique<DnnSegmenter>(DnnSegmenterOptions{});
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bench_frontend: %s\n", e.what());
      return 2;
    }
  } else if (segmentation != "truth") {
    std::fprintf(stderr, "bench_frontend: --segmentation truth or dnn\n");
    return 2;
  }
  std::printf(
      "# bench_frontend: %d snapshots per preset (the most crowded ones), 5 x 720x540, masks: "
      "%s\n",
      snapshots, segmenter ? ("dnn " + segmenter->modelPath()).c_str() : "ground truth");
  for (const std::string& preset : presets) {
    const sim::Simulator simulator(sim::presetOptions(preset));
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
      fo.mask_dilation_px = dilation;
      fo.mask_threshold = threshold;
      // The simulator's masks are complete in every view; carrying them across only costs.
      fo.completion.enabled = segmenter != nullptr;
      fo.backend = backend == "cpu" ? ComputeBackend::kCpu : ComputeBackend::kOpenCl;
      FrontEndOptions plane_options = fo;
      plane_options.refocus = RefocusMode::kFocalPlane;
      plane_options.backend = ComputeBackend::kCpu;
      std::unique_ptr<LightFieldFrontEnd> frontend, plane;
      try {
        frontend = std::make_unique<LightFieldFrontEnd>(geometry, fo);
        plane = std::make_unique<LightFieldFrontEnd>(geometry, plane_options);
      } catch (const std::exception& e) {
        std::printf("%s %s: skipped (%s)\n", preset.c_str(), backend.c_str(), e.what());
        continue;
      }
      Quality q;
      std::vector<double> t_stage[8], t_memory, t_total, t_sgbm;
      cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(0, 160, 5, 8 * 5 * 5, 32 * 5 * 5);
      sgbm->setMode(cv::StereoSGBM::MODE_HH);
      int written = 0;
      for (const auto& [coverage, index] : by_coverage) {
        const GroundTruthSnapshot truth = simulator.render(index);
        FrontEndInput in;
        for (const Frame& f : truth.snapshot.frames) in.images.push_back(f.image);
        in.dynamic_probability =
            segmenter ? segmenter->dynamicProbability(truth.snapshot) : truth.masks;
        double memory_ms = 0;
        if (memory != "off") {
          // lfslamd's memory at 10 Hz: keyframes every 0.5 s, the last four. truth: the
          // simulator's poses of the snapshots 2, 1.5, 1 and 0.5 s before. tracker: the RGB-D
          // tracker runs over the 2 s before from its own start, on the front-end's outputs,
          // and the memory gets its poses and the constant-velocity prediction, as in lfslamd.
          StaticDepthMemory remembered(geometry, StaticDepthMemoryOptions{});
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
          const bool tracked = memory == "tracker";
          std::unique_ptr<RgbdTracker> tracker;
          if (tracked) {
            TrackerOptions to;
            to.keep_trajectory = false;
            tracker = std::make_unique<RgbdTracker>(
                simulator.calibration().camera(simulator.referenceCamera()).cameraMatrix(), to);
          }
          auto predicted = [&](const GroundTruthSnapshot& s, int i) {
            return tracked ? remembered.predictAt(i * 0.1)
                           : remembered.predict(noisy(s.T_world_ref));
          };
          for (int back = 20; back >= 1; back -= tracked ? 1 : 5) {
            if (index - back < 0) continue;
            const GroundTruthSnapshot earlier = simulator.render(index - back);
            FrontEndInput e;
            for (const Frame& f : earlier.snapshot.frames) e.images.push_back(f.image);
            e.dynamic_probability =
                segmenter ? segmenter->dynamicProbability(earlier.snapshot) : earlier.masks;
            if (remembered.keyframeCount() > 0)
              e.remembered_disparity = predicted(earlier, index - back);
            const FrontEndOutput eo = frontend->process(e);
            if (tracked) {
              cv::Mat seen;
              cv::bitwise_not(eo.unseen, seen);
              const TrackingResult r =
                  tracker->track(eo.refocused, eo.depth, seen, (index - back) * 0.1);
              remembered.update(eo, r.T_world_camera, (index - back) * 0.1,
                                r.state == TrackingState::kLost);
            } else {
              remembered.remember(eo, noisy(earlier.T_world_ref), (index - back) * 0.1);
            }
          }
          const auto t0 = Clock::now();
          if (remembered.keyframeCount() > 0) in.remembered_disparity = predicted(truth, index);
          memory_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        }
        const FrontEndOutput out = frontend->process(in);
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
          cv::cvtColor(out.reference, l, cv::COLOR_BGR2GRAY);
          cv::Mat rmx, rmy, right;
          geometry.undistortMaps(ref + 1, rmx, rmy);
          cv::remap(in.images[static_cast<size_t>(ref + 1)], right, rmx, rmy, cv::INTER_LINEAR);
          cv::cvtColor(right, r, cv::COLOR_BGR2GRAY);
          const auto t0 = Clock::now();
          sgbm->compute(l, r, disp);
          t_sgbm.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        }
        if (backend != backends.front()) continue;  // quality once per preset
        cv::Mat background, background_depth, dynamic;
        cv::remap(truth.background, background, mx, my, cv::INTER_LINEAR);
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
        q.sse_plane += sumSquaredError(plane->process(in).refocused, background, seen, &n);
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
          q.sse_true += sumSquaredError(ideal.image, background, seen & ~ideal.unseen, &n);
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
      std::printf(
          "%s %s (%s): ms median: undistort %.1f masks %.1f descriptors %.1f support %.1f prior "
          "%.1f dense %.1f post %.1f refocus %.1f memory %.1f | depth+refocus %.1f | StereoSGBM "
          "HH pair %.1f | peak RSS %.0f MiB\n",
          preset.c_str(), backend.c_str(), frontend->backendName().c_str(),
          bench::median(t_stage[0]), bench::median(t_stage[1]), bench::median(t_stage[2]),
          bench::median(t_stage[3]), bench::median(t_stage[4]), bench::median(t_stage[5]),
          bench::median(t_stage[6]), bench::median(t_stage[7]), bench::median(t_memory),
          bench::median(t_total), bench::median(t_sgbm), peakRssMiB());
      std::fflush(stdout);
    }
  }
  return 0;
}
