// SPDX-License-Identifier: GPL-3.0-or-later
// Prints how long one see-through refocus takes on the CPU reference and on the OpenCL kernel:
// 5 views of 720x540 BGR (the authors' rig: fx 890, 0.165 m baseline), the reference 30 %
// dynamic (a band of people), the other views with the band where parallax puts it, and a
// background disparity of about 3 m with noise. Median of N calls after one warm-up each.
//   bench_refocus [N=30] [threads=0 (OpenCV's default)] [device=auto]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/command_line.h"
#include "pipeline/refocus/see_through_refocus.h"

namespace {

lfslam::Calibration makeRig(int cameras, cv::Size size, double fx, double baseline) {
  std::vector<lfslam::CameraModel> cams(static_cast<size_t>(cameras));
  std::vector<Eigen::Isometry3d> T(static_cast<size_t>(cameras), Eigen::Isometry3d::Identity());
  for (int k = 0; k < cameras; ++k) {
    lfslam::CameraModel& c = cams[static_cast<size_t>(k)];
    c.label = "cam" + std::to_string(k);
    c.resolution = size;
    c.fx = c.fy = fx;
    c.cx = size.width / 2.0;
    c.cy = size.height / 2.0;
    T[static_cast<size_t>(k)].translation() = Eigen::Vector3d(-baseline * k, 0, 0);
  }
  return lfslam::Calibration(cams, T);
}

template <typename F>
double medianMs(int n, F&& call) {
  call();  // warm-up: kernel build, buffer allocation, caches
  std::vector<double> ms;
  for (int i = 0; i < n; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    call();
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::nth_element(ms.begin(), ms.begin() + n / 2, ms.end());
  return ms[static_cast<size_t>(n / 2)];
}

}  // namespace

int main(int argc, char** argv) {
  auto app = lfslam::makeCommandLine("bench_refocus",
                                     "The see-through refocus with its z-buffers, CPU and OpenCL.",
                                     "  0  done\n  1  a failure\n  2  a bad command line\n");
  int n = 30, threads = 0;
  std::string device = "auto";
  app->add_option("CALLS", n, "calls per backend, the median kept (default 30)")
      ->check(lfslam::positiveInteger());
  app->add_option("THREADS", threads, "OpenCV threads (0: all cores)")
      ->check(lfslam::nonNegativeInteger());
  app->add_option("DEVICE", device, "the OpenCL device: auto, cpu, gpu or a name");
  if (const int status = lfslam::parseCommandLine(*app, argc, argv); status >= 0) return status;
  if (threads > 0) cv::setNumThreads(threads);

  constexpr int kViews = 5, kReference = 2;
  const cv::Size size(720, 540);
  const lfslam::Calibration calib = makeRig(kViews, size, 890, 0.165);
  const lfslam::ArrayGeometry geometry(calib, kReference);
  const float background_d = static_cast<float>(geometry.disparityOf(3.0));
  const float person_d = static_cast<float>(geometry.disparityOf(1.5));

  cv::RNG rng(1);
  std::vector<cv::Mat> images(kViews), masks(kViews);
  const int band = static_cast<int>(0.3 * size.width);  // 30 % of the reference's pixels
  const int band_x = (size.width - band) / 2;
  for (int k = 0; k < kViews; ++k) {
    cv::Mat noise(size, CV_8UC3);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
    cv::GaussianBlur(noise, images[static_cast<size_t>(k)], cv::Size(0, 0), 2);
    // The band of people moves by its own disparity from view to view.
    const int shift = static_cast<int>(std::lround(person_d * (kReference - k)));
    masks[static_cast<size_t>(k)] = cv::Mat(size, CV_8UC1, cv::Scalar(255));
    masks[static_cast<size_t>(k)](cv::Rect(band_x + shift, 0, band, size.height) &
                                  cv::Rect(cv::Point(), size)) = 0;
  }
  cv::Mat disparity(size, CV_32FC1);
  rng.fill(disparity, cv::RNG::UNIFORM, background_d - 2, background_d + 2);

  lfslam::SeeThroughImage out;
  const double cpu_ms =
      medianMs(n, [&] { out = lfslam::refocusSeeThroughCpu(geometry, images, masks, disparity); });
  const double dynamic = 1.0 - cv::countNonZero(masks[kReference]) / double(size.area());
  const double unseen = cv::countNonZero(out.unseen) / double(size.area());

  std::printf(
      "bench_refocus: %d views %dx%d BGR, reference %.0f %% dynamic (%.1f %% unseen), "
      "median of %d calls\n",
      kViews, size.width, size.height, 100 * dynamic, 100 * unseen, n);
  std::printf("cpu reference      %7.2f ms/call (%d OpenCV threads, %u cores)\n", cpu_ms,
              cv::getNumThreads(), std::thread::hardware_concurrency());
  // The visibility test (the front-end's default): its z-buffers, and the refocus with them.
  lfslam::SeeThroughOptions visibility;
  const double nearest_ms =
      medianMs(n, [&] { visibility.nearest = lfslam::nearestDisparities(geometry, disparity); });
  const double cpu_visibility_ms = medianMs(n, [&] {
    out = lfslam::refocusSeeThroughCpu(geometry, images, masks, disparity, visibility);
  });
  std::printf("z-buffers          %7.2f ms/call (nearestDisparities, every view)\n", nearest_ms);
  std::printf("cpu, visibility    %7.2f ms/call (the refocus alone)\n", cpu_visibility_ms);
  try {
    lfslam::ComputeOptions co;
    co.device = device;
    auto context = lfslam::ComputeContext::create(co);
    lfslam::SeeThroughRefocusKernel kernel(*context);
    lfslam::SeeThroughImage cl_out;
    const double cl_ms =
        medianMs(n, [&] { cl_out = kernel.refocus(geometry, images, masks, disparity); });
    std::printf("opencl             %7.2f ms/call (%s)\n", cl_ms, context->deviceName().c_str());
    const double cl_visibility_ms = medianMs(
        n, [&] { cl_out = kernel.refocus(geometry, images, masks, disparity, visibility); });
    std::printf("opencl, visibility %7.2f ms/call, max |cpu - opencl| %.0f\n", cl_visibility_ms,
                cv::norm(cl_out.image, out.image, cv::NORM_INF));
  } catch (const lfslam::ComputeError& e) {
    std::printf("opencl             unavailable: %s\n", e.what());
  }
  return 0;
}
