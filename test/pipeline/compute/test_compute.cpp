// SPDX-License-Identifier: GPL-3.0-or-later
// The OpenCL layer on whatever platform the machine has (PoCL in CI); skips without one.
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "pipeline/compute/compute_context.h"
#include "test/support/opencl_test_env.h"

namespace lfslam {
namespace {

constexpr const char* kAddOne = R"(
__kernel void add_one(__global int* data) { data[get_global_id(0)] += 1; }
)";

TEST(ComputeContext, CreatesAContextAndNamesTheDevice) {
  SKIP_WITHOUT_OPENCL();
  const auto context = ComputeContext::create();
  EXPECT_FALSE(context->deviceName().empty());
  EXPECT_NE(context->deviceName().find('('), std::string::npos) << "DEVICE (PLATFORM)";
}

TEST(ComputeContext, PicksPoclCpuByPlatformAndType) {
  SKIP_WITHOUT_OPENCL();
  ComputeOptions options;
  options.platform = "portable computing";  // PoCL's platform name, matched case-insensitively.
  options.device = "cpu";
  try {
    const auto context = ComputeContext::create(options);
    EXPECT_EQ(context->device().getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_CPU,
              static_cast<cl_device_type>(CL_DEVICE_TYPE_CPU));
  } catch (const ComputeError& e) {
    GTEST_SKIP() << "no PoCL CPU device: " << e.what();
  }
}

TEST(ComputeContext, KernelRoundTrip) {
  SKIP_WITHOUT_OPENCL();
  const auto context = ComputeContext::create();
  cv::Mat data(1, 1000, CV_32SC1);
  for (int i = 0; i < data.cols; ++i) data.at<int>(i) = i * 7 - 300;
  cl::Buffer buffer = context->upload(data);
  cl::Kernel kernel = context->kernel(context->program("add_one", kAddOne), "add_one");
  setArgs(kernel, buffer);
  context->enqueue(kernel, cl::NDRange(data.total()));
  cv::Mat back(data.size(), data.type());
  context->download(buffer, back);
  for (int i = 0; i < data.cols; ++i) ASSERT_EQ(back.at<int>(i), i * 7 - 300 + 1) << i;
}

TEST(ComputeContext, ImageRoundTrip) {
  SKIP_WITHOUT_OPENCL();
  const auto context = ComputeContext::create();
  cv::Mat image(37, 53, CV_8UC4);
  cv::randu(image, 0, 256);
  const cv::Mat roi = image(cv::Rect(3, 2, 40, 30));  // Not continuous: upload must copy.
  cl::Image2D device_image = context->uploadImage(roi);
  cv::Mat back(roi.size(), roi.type());
  context->downloadImage(device_image, back);
  EXPECT_EQ(cv::norm(roi, back, cv::NORM_INF), 0.0);
  EXPECT_THROW(context->uploadImage(cv::Mat(4, 4, CV_16SC1)), ComputeError);
}

TEST(ComputeContext, CachesProgramsPerSourceAndOptions) {
  SKIP_WITHOUT_OPENCL();
  const auto context = ComputeContext::create();
  const cl::Program a = context->program("add_one", kAddOne);
  const cl::Program b = context->program("add_one again", kAddOne);
  const cl::Program c = context->program("add_one", kAddOne, "-DUNUSED=1");
  EXPECT_EQ(a(), b());
  EXPECT_NE(a(), c());
}

TEST(ComputeContext, BuildErrorCarriesTheNameAndTheCompilerLog) {
  SKIP_WITHOUT_OPENCL();
  const auto context = ComputeContext::create();
  try {
    context->program("broken_kernel", "__kernel void broken(__global int* d) { d[0] = oops; }");
    FAIL() << "a kernel with an undeclared identifier built";
  } catch (const ComputeError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("broken_kernel"), std::string::npos) << what;
    EXPECT_NE(what.find("CL_BUILD_PROGRAM_FAILURE"), std::string::npos) << what;
    EXPECT_NE(what.find("oops"), std::string::npos) << "no compiler log in: " << what;
  }
}

TEST(ComputeContext, UnknownKernelNameIsAnError) {
  SKIP_WITHOUT_OPENCL();
  const auto context = ComputeContext::create();
  const cl::Program program = context->program("add_one", kAddOne);
  EXPECT_THROW(context->kernel(program, "no_such_kernel"), ComputeError);
}

TEST(ComputeContext, ImpossibleSelectionsGiveClearErrors) {
  SKIP_WITHOUT_OPENCL();
  ComputeOptions options;
  options.device = "no-such-device-xyz";
  try {
    ComputeContext::create(options);
    FAIL() << "selected a device that does not exist";
  } catch (const ComputeError& e) {
    EXPECT_NE(std::string(e.what()).find("no device matching 'no-such-device-xyz' (have: "),
              std::string::npos)
        << e.what();
  }
  options = {};
  options.platform = "no-such-platform";
  try {
    ComputeContext::create(options);
    FAIL() << "selected a platform that does not exist";
  } catch (const ComputeError& e) {
    EXPECT_NE(std::string(e.what()).find("no OpenCL platform matching 'no-such-platform'"),
              std::string::npos)
        << e.what();
  }
}

TEST(ComputeContext, GpuSelectionFailsClearlyWithoutAGpu) {
  SKIP_WITHOUT_OPENCL();
  ComputeOptions options;
  options.device = "gpu";
  try {
    const auto context = ComputeContext::create(options);
    EXPECT_NE(context->device().getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_GPU, 0u);
  } catch (const ComputeError& e) {
    EXPECT_NE(std::string(e.what()).find("no device matching 'gpu'"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace lfslam
