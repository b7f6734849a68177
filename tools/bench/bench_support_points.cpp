// SPDX-License-Identifier: GPL-3.0-or-later
// The CPU descriptors (all views) and findSupportPoints() on simulator snapshots, as the
// front-end feeds them (undistorted pinhole images, static masks from the true person masks
// dilated by 3 px): median of the repetitions per snapshot, wall clock and process CPU time (all
// threads; less disturbed by other load on the machine). --dump writes the descriptors' hash
// and every support point exactly (hex floats), to compare two builds' results.
//
// usage: bench_support_points [--preset B] [--snapshots N (most crowded first)] [--reps 5]
//                             [--sampling nearest|bilinear] [--step 1] [--other-views on|off]
//                             [--dump FILE]
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "drivers/sim/simulator.h"
#include "pipeline/core/command_line.h"
#include "pipeline/depth/array_geometry.h"
#include "pipeline/depth/descriptors.h"
#include "pipeline/depth/support_points.h"
#include "tools/bench/bench_util.h"

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

double cpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// FNV-1a over the descriptor bytes of all views.
uint64_t hashDescriptors(const std::vector<lfslam::DescriptorImage>& descriptors) {
  uint64_t h = 1469598103934665603ull;
  for (const cv::Mat& d : descriptors) {
    for (int y = 0; y < d.rows; ++y) {
      const uchar* p = d.ptr<uchar>(y);
      for (size_t i = 0; i < static_cast<size_t>(d.cols) * d.elemSize(); ++i)
        h = (h ^ p[i]) * 1099511628211ull;
    }
  }
  return h;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace lfslam;
  std::string preset = "B", dump;
  int snapshots = 1, reps = 5;
  DepthOptions options;
  auto app = makeCommandLine("bench_support_points",
                             "The CPU descriptors and findSupportPoints() on simulator snapshots.",
                             "  0  done\n  1  a failure\n  2  a bad command line\n");
  app->add_option("--preset", preset, "the preset (default B)")->check(oneOf(sim::presetNames()));
  app->add_option("--snapshots", snapshots, "snapshots, most crowded first (default 1)")
      ->check(positiveInteger());
  app->add_option("--reps", reps, "repetitions per snapshot (default 5)")->check(positiveInteger());
  addChoice(*app, "--sampling", options.sampling,
            std::map<std::string, Sampling>{{"nearest", Sampling::kNearest},
                                            {"bilinear", Sampling::kBilinear}},
            "the matching's sampling");
  app->add_option("--step", options.disp_step, "disparity step, px")->check(positiveNumber());
  app->add_option_function<std::string>(
         "--other-views",
         [&](const std::string& v) { options.support_from_other_views = v == "on"; },
         "support points from the other views too")
      ->check(oneOf({"on", "off"}));
  app->add_option("--dump", dump, "the descriptors' hash and every support point, exactly");
  if (const int status = parseCommandLine(*app, argc, argv); status >= 0) return status;
  const sim::Simulator simulator(sim::presetOptions(preset));
  const ArrayGeometry geometry(simulator.calibration(), simulator.referenceCamera());
  const int K = geometry.viewCount();
  const std::vector<std::pair<double, int>> by_coverage = bench::mostCrowded(simulator, snapshots);
  std::vector<cv::Mat> map_x(static_cast<size_t>(K)), map_y(static_cast<size_t>(K));
  for (int k = 0; k < K; ++k) geometry.undistortMaps(k, map_x[k], map_y[k]);
  const cv::Mat dilate = cv::getStructuringElement(cv::MORPH_ELLIPSE, {7, 7});

  FILE* out = dump.empty() ? nullptr : std::fopen(dump.c_str(), "w");
  std::printf("# bench_support_points: preset %s, %d x %dx%d, %d labels, sampling %s, %d threads\n",
              preset.c_str(), K, geometry.size(0).width, geometry.size(0).height,
              options.labelCount(), toString(options.sampling), cv::getNumThreads());
  std::vector<double> all_desc, all_support, all_cpu_desc, all_cpu_support;
  for (const auto& [coverage, index] : by_coverage) {
    const GroundTruthSnapshot truth = simulator.render(index);
    std::vector<cv::Mat> grays(static_cast<size_t>(K)), masks(static_cast<size_t>(K));
    for (int k = 0; k < K; ++k) {
      cv::Mat undistorted, dynamic;
      cv::remap(truth.snapshot.frames[k].image, undistorted, map_x[k], map_y[k], cv::INTER_LINEAR);
      cv::cvtColor(undistorted, grays[k], cv::COLOR_BGR2GRAY);
      cv::dilate(truth.masks[k], dynamic, dilate);
      cv::remap(255 - dynamic, masks[k], map_x[k], map_y[k], cv::INTER_NEAREST, cv::BORDER_CONSTANT,
                cv::Scalar(0));
    }
    std::vector<DescriptorImage> descriptors(static_cast<size_t>(K));
    std::vector<double> t_desc, t_support, cpu_desc, cpu_support;
    SupportPointSet set;
    for (int r = 0; r < reps; ++r) {
      Clock::time_point t0 = Clock::now();
      double c0 = cpuMs();
      for (int k = 0; k < K; ++k) descriptors[k] = computeDescriptorsCpu(grays[k]);
      t_desc.push_back(msSince(t0));
      cpu_desc.push_back(cpuMs() - c0);
      t0 = Clock::now();
      c0 = cpuMs();
      set = findSupportPoints(geometry, descriptors, masks, options);
      t_support.push_back(msSince(t0));
      cpu_support.push_back(cpuMs() - c0);
    }
    all_desc.insert(all_desc.end(), t_desc.begin(), t_desc.end());
    all_support.insert(all_support.end(), t_support.begin(), t_support.end());
    all_cpu_desc.insert(all_cpu_desc.end(), cpu_desc.begin(), cpu_desc.end());
    all_cpu_support.insert(all_cpu_support.end(), cpu_support.begin(), cpu_support.end());
    std::printf(
        "snapshot %d (coverage %.1f %%): ms median of %d: descriptors %.1f (cpu %.1f, min %.1f), "
        "support %.1f (cpu %.1f, min %.1f) | %d candidates, %zu points (%d reference, %d other "
        "views)\n",
        index, 100 * coverage, reps, median(t_desc), median(cpu_desc),
        *std::min_element(cpu_desc.begin(), cpu_desc.end()), median(t_support), median(cpu_support),
        *std::min_element(cpu_support.begin(), cpu_support.end()), set.candidates,
        set.points.size(), set.from_reference, set.from_other_views);
    if (out) {
      std::fprintf(out, "snapshot %d descriptors %016llx candidates %d removed %d %d\n", index,
                   static_cast<unsigned long long>(hashDescriptors(descriptors)), set.candidates,
                   set.removed_inconsistent, set.removed_duplicate);
      for (const SupportPoint& p : set.points)
        std::fprintf(out, "%a %a %a %d\n", p.u, p.v, p.d, static_cast<int>(p.source));
    }
  }
  std::printf("all: ms median: descriptors %.1f (cpu %.1f), support %.1f (cpu %.1f)\n",
              median(all_desc), median(all_cpu_desc), median(all_support), median(all_cpu_support));
  if (out) std::fclose(out);
  return 0;
}
