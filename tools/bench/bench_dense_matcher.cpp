// SPDX-License-Identifier: GPL-3.0-or-later
// Prints how long the dense MAP matching takes per call (median of N) on the CPU reference and
// the OpenCL kernel, for nearest / bilinear sampling, the variance / median costs and all rays /
// the halves (occlusion), on 5 synthetic 720x540 views of a slanted textured plane (the
// light-field authors' rig: fx 890, 0.165 m baseline), with a prior near the truth and a few grid
// candidates per cell.
//   bench_dense_matcher [N=5] [threads=0: OpenCV's default] [device=auto]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <exception>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/command_line.h"
#include "pipeline/depth/dense_matcher.h"

namespace {

using namespace lfslam;

constexpr int kViews = 5, kWidth = 720, kHeight = 540;
constexpr double kFocal = 890, kBaseline = 0.165;

Calibration rig() {
  std::vector<CameraModel> cams(kViews);
  std::vector<Eigen::Isometry3d> T(kViews, Eigen::Isometry3d::Identity());
  for (int k = 0; k < kViews; ++k) {
    CameraModel& c = cams[static_cast<size_t>(k)];
    c.label = "cam" + std::to_string(k);
    c.resolution = {kWidth, kHeight};
    c.fx = c.fy = kFocal;
    c.cx = (kWidth - 1) / 2.0;
    c.cy = (kHeight - 1) / 2.0;
    T[static_cast<size_t>(k)].translation() = Eigen::Vector3d(-kBaseline * k, 0, 0);
  }
  return Calibration(cams, T);
}

// The plane n . X = offset (camera 0's frame), 3.5 m ahead, turned 35 degrees about y.
struct Plane {
  Eigen::Vector3d n, u_axis, v_axis;
  double offset;
};

Plane slantedPlane() {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d n = R * Eigen::Vector3d::UnitZ();
  return {n, R * Eigen::Vector3d::UnitX(), R * Eigen::Vector3d::UnitY(),
          n.dot(Eigen::Vector3d(2 * kBaseline, 0, 3.5))};
}

// Ray parameter of camera k's pixel (x, y) on the plane (rays with z = 1 in camera k).
double rayHit(const Plane& p, int k, double x, double y, Eigen::Vector3d* point) {
  const Eigen::Vector3d origin(kBaseline * k, 0, 0);
  const Eigen::Vector3d dir((x - (kWidth - 1) / 2.0) / kFocal, (y - (kHeight - 1) / 2.0) / kFocal,
                            1);
  const double t = (p.offset - p.n.dot(origin)) / p.n.dot(dir);
  if (point) *point = origin + t * dir;
  return t;
}

std::vector<cv::Mat> renderViews(const Plane& plane) {
  cv::Mat texture(1024, 1024, CV_32FC1);
  cv::RNG rng(7);
  rng.fill(texture, cv::RNG::UNIFORM, 0.0, 255.0);
  cv::GaussianBlur(texture, texture, cv::Size(0, 0), 1.0);
  texture = (texture - 127.5) * 3.0 + 127.5;
  const double texels_per_m = 200;
  std::vector<cv::Mat> views;
  for (int k = 0; k < kViews; ++k) {
    cv::Mat map_x(kHeight, kWidth, CV_32FC1), map_y(kHeight, kWidth, CV_32FC1);
    for (int y = 0; y < kHeight; ++y) {
      for (int x = 0; x < kWidth; ++x) {
        Eigen::Vector3d X;
        rayHit(plane, k, x, y, &X);
        map_x.at<float>(y, x) = static_cast<float>(X.dot(plane.u_axis) * texels_per_m + 512);
        map_y.at<float>(y, x) = static_cast<float>(X.dot(plane.v_axis) * texels_per_m + 512);
      }
    }
    cv::Mat view;
    cv::remap(texture, view, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
    view.convertTo(view, CV_8UC1);
    views.push_back(view);
  }
  return views;
}

// Mean near the truth (+-0.5 px, smooth), per cell the labels around the truth at its corners
// (+-1) and two decoys: what an ELAS prior of a plane looks like.
DisparityPrior makePrior(const ArrayGeometry& g, const Plane& plane, const DepthOptions& o) {
  const int ref = g.referenceView();
  cv::Mat truth(kHeight, kWidth, CV_32FC1);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      truth.at<float>(y, x) =
          static_cast<float>(g.disparityScale() / rayHit(plane, ref, x, y, nullptr));
    }
  }
  DisparityPrior p;
  p.mean = truth.clone();
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      p.mean.at<float>(y, x) += 0.5f * std::sin(x / 23.0f) * std::cos(y / 31.0f);
    }
  }
  p.grid_cols = (kWidth + o.grid_size - 1) / o.grid_size;
  p.grid_rows = (kHeight + o.grid_size - 1) / o.grid_size;
  p.grid = cv::Mat::zeros(p.grid_cols * p.grid_rows, 1 + kMaxGridCandidates, CV_16SC1);
  cv::RNG rng(3);
  for (int cy = 0; cy < p.grid_rows; ++cy) {
    for (int cx = 0; cx < p.grid_cols; ++cx) {
      std::vector<int> labels = {rng.uniform(0, o.labelCount()), rng.uniform(0, o.labelCount())};
      for (const int y : {cy * o.grid_size, std::min((cy + 1) * o.grid_size, kHeight) - 1}) {
        for (const int x : {cx * o.grid_size, std::min((cx + 1) * o.grid_size, kWidth) - 1}) {
          const int l =
              static_cast<int>(std::lround((truth.at<float>(y, x) - o.disp_min) / o.disp_step));
          for (int dl = -1; dl <= 1; ++dl)
            labels.push_back(std::clamp(l + dl, 0, o.labelCount() - 1));
        }
      }
      std::sort(labels.begin(), labels.end());
      labels.erase(std::unique(labels.begin(), labels.end()), labels.end());
      short* row = p.grid.ptr<short>(cy * p.grid_cols + cx);
      row[0] = static_cast<short>(labels.size());
      for (size_t i = 0; i < labels.size(); ++i) row[1 + i] = static_cast<short>(labels[i]);
    }
  }
  return p;
}

double processCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

// Median wall time and median process CPU time (all threads, PoCL's too) of n calls, ms.
struct Timing {
  double wall = NAN, cpu = NAN;
};

template <typename F>
Timing median(int n, F&& f) {
  std::vector<double> wall, cpu;
  for (int i = 0; i < n; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = processCpuMs();
    f();
    cpu.push_back(processCpuMs() - c0);
    wall.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  return {wall[wall.size() / 2], cpu[cpu.size() / 2]};
}

}  // namespace

int main(int argc, char** argv) {
  auto app =
      makeCommandLine("bench_dense_matcher",
                      "The dense matcher's variants on a synthetic slanted plane, CPU and OpenCL.",
                      "  0  done\n  1  a failure\n  2  a bad command line\n");
  int runs = 5, threads = 0;
  std::string device = "auto";
  app->add_option("RUNS", runs, "runs per variant, the median kept (default 5)")
      ->check(positiveInteger());
  app->add_option("THREADS", threads, "OpenCV threads (0: all cores)")->check(nonNegativeInteger());
  app->add_option("DEVICE", device, "the OpenCL device: auto, cpu, gpu or a name");
  if (const int status = parseCommandLine(*app, argc, argv); status >= 0) return status;
  if (threads > 0) cv::setNumThreads(threads);

  const Calibration calib = rig();
  const ArrayGeometry g(calib, kViews / 2);
  const Plane plane = slantedPlane();
  std::vector<DescriptorImage> descriptors;
  for (const cv::Mat& view : renderViews(plane)) descriptors.push_back(computeDescriptorsCpu(view));
  const std::vector<cv::Mat> masks(kViews, cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(255)));
  DepthOptions o;  // 0..150 step 1, the authors' parameters
  const DisparityPrior prior = makePrior(g, plane, o);
  double lo, hi;
  cv::minMaxLoc(prior.mean, &lo, &hi);
  double cells = 0;
  for (int c = 0; c < prior.grid.rows; ++c) cells += prior.grid.at<short>(c, 0);

  std::unique_ptr<ComputeContext> context;
  std::unique_ptr<DenseMatchKernel> kernel;
  try {
    context = ComputeContext::create({device, ""});
    kernel = std::make_unique<DenseMatchKernel>(*context);
  } catch (const std::exception& e) {
    std::printf("no OpenCL: %s\n", e.what());
  }
  std::printf(
      "bench_dense_matcher: %d views %dx%d, disparity %.0f..%.0f step %.0f, plane %.1f..%.1f "
      "px, %.1f grid labels per cell, %d threads (%u cores), N = %d\n",
      kViews, kWidth, kHeight, o.disp_min, o.disp_max, o.disp_step, lo, hi, cells / prior.grid.rows,
      cv::getNumThreads(), std::thread::hardware_concurrency(), runs);
  if (context) std::printf("OpenCL device: %s\n", context->deviceName().c_str());
  std::printf("ms per call, wall (process CPU time, all threads)\n");
  std::printf("%-9s %-8s %-7s %20s %20s %12s  %s\n", "sampling", "cost", "rays", "cpu reference",
              "opencl", "cl 1st call", "cl == cpu");
  for (const Sampling sampling : {Sampling::kNearest, Sampling::kBilinear}) {
    for (const MatchCost cost : {MatchCost::kVariance, MatchCost::kMedian}) {
      for (const OcclusionHandling occlusion :
           {OcclusionHandling::kAll, OcclusionHandling::kHalves}) {
        o.sampling = sampling;
        o.cost = cost;
        o.occlusion = occlusion;
        DenseDisparity cpu;
        const Timing cpu_t =
            median(runs, [&] { cpu = matchDenseCpu(g, descriptors, masks, prior, o); });
        Timing cl_t, first_t;
        std::string equal = "-";
        if (kernel) {
          DenseDisparity cl;
          first_t = median(1, [&] { cl = kernel->match(g, descriptors, masks, prior, o); });
          cl_t = median(runs, [&] { cl = kernel->match(g, descriptors, masks, prior, o); });
          const int differing = cv::countNonZero(cl.disparity != cpu.disparity);
          equal = differing == 0 ? "bit for bit" : std::to_string(differing) + " px differ";
        }
        std::printf("%-9s %-8s %-7s %9.1f (%8.1f) %9.1f (%8.1f) %12.1f  %s\n", toString(sampling),
                    toString(cost), toString(occlusion), cpu_t.wall, cpu_t.cpu, cl_t.wall, cl_t.cpu,
                    first_t.wall, equal.c_str());
      }
    }
  }
  return 0;
}
