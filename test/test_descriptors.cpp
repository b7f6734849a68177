// ELAS-style descriptors: the CPU reference by hand, and the OpenCL kernel bit-identical to it.
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "opencl_test_env.h"
#include "pipeline/depth/descriptors.h"

namespace lfslam {
namespace {

// Number of bytes where two descriptor images differ.
int differingBytes(const cv::Mat& a, const cv::Mat& b) {
  EXPECT_EQ(a.size(), b.size());
  EXPECT_EQ(a.type(), b.type());
  cv::Mat ne;
  cv::compare(a.reshape(1), b.reshape(1), ne, cv::CMP_NE);
  return cv::countNonZero(ne);
}

cv::Mat horizontalRamp(int cols, int rows, int start, int slope) {
  cv::Mat image(rows, cols, CV_8UC1);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x)
      image.at<uchar>(y, x) = cv::saturate_cast<uchar>(start + slope * x);
  }
  return image;
}

const uchar* descriptorAt(const DescriptorImage& d, int x, int y) {
  return d.ptr<uchar>(y) + x * kDescriptorBytes;
}

TEST(Descriptors, LayoutIsSixteenBytesPerPixel) {
  const DescriptorImage d = computeDescriptorsCpu(cv::Mat(5, 7, CV_8UC1, cv::Scalar(9)));
  EXPECT_EQ(d.type(), CV_8UC(16));
  EXPECT_EQ(d.size(), cv::Size(7, 5));
  EXPECT_TRUE(d.isContinuous());
  EXPECT_EQ(cv::countNonZero(d.reshape(1) != 128), 0) << "a flat image has zero gradients";
}

TEST(Descriptors, HorizontalRampByHand) {
  // I = 10 + 3x: du = (1 + 2 + 1) * (3 * 2) = 24 -> 152 inside, dv = 0 -> 128 everywhere.
  // In column 0 the clamped read I(-1) = I(0) halves it: du = 4 * 3 = 12 -> 140.
  const DescriptorImage d = computeDescriptorsCpu(horizontalRamp(16, 8, 10, 3));
  const uchar* inner = descriptorAt(d, 8, 4);
  for (int i = 0; i < 12; ++i) EXPECT_EQ(inner[i], 152) << "du byte " << i;
  for (int i = 12; i < 16; ++i) EXPECT_EQ(inner[i], 128) << "dv byte " << i;
  // At x = 1 the (-1, *) samples land in column 0, the (-2, 0) sample is clamped to column 0.
  const uchar* near_edge = descriptorAt(d, 1, 4);
  for (int i = 0; i < 12; ++i) {
    EXPECT_EQ(near_edge[i], kDuPattern[i].dx < 0 ? 140 : 152) << "du byte " << i;
  }
}

TEST(Descriptors, SteepRampsSaturate) {
  // du = 8 * 40 = 320 -> clamped to 255; the falling ramp gives -320 -> 0.
  const DescriptorImage rising = computeDescriptorsCpu(horizontalRamp(12, 6, 0, 20));
  const DescriptorImage falling = computeDescriptorsCpu(horizontalRamp(12, 6, 255, -20));
  for (int i = 0; i < 12; ++i) {
    EXPECT_EQ(descriptorAt(rising, 5, 3)[i], 255) << i;
    EXPECT_EQ(descriptorAt(falling, 5, 3)[i], 0) << i;
  }
}

TEST(Descriptors, VerticalRampFillsOnlyDv) {
  // Transposed ramp: dv = 24 -> 152, du 128.
  const cv::Mat image = horizontalRamp(16, 8, 10, 3).t();
  const DescriptorImage d = computeDescriptorsCpu(image);
  const uchar* inner = descriptorAt(d, 4, 8);
  for (int i = 0; i < 12; ++i) EXPECT_EQ(inner[i], 128) << "du byte " << i;
  for (int i = 12; i < 16; ++i) EXPECT_EQ(inner[i], 152) << "dv byte " << i;
}

TEST(Descriptors, RejectsNonGrayInput) {
  EXPECT_THROW(computeDescriptorsCpu(cv::Mat(4, 4, CV_8UC3)), cv::Exception);
  EXPECT_THROW(computeDescriptorsCpu(cv::Mat()), cv::Exception);
}

TEST(DescriptorKernel, KernelCacheGoesToThePoclCacheDir) {
  SKIP_WITHOUT_OPENCL();
  ASSERT_FALSE(test_env::kPoclCache.dir.empty());
  ASSERT_STREQ(std::getenv("POCL_CACHE_DIR"), test_env::kPoclCache.dir.c_str());
  const auto context = ComputeContext::create();
  DescriptorKernel kernel(*context);
  kernel.compute(horizontalRamp(8, 8, 0, 1));
  const bool is_pocl =
      context->deviceName().find("Portable Computing Language") != std::string::npos;
  if (is_pocl) {
    EXPECT_FALSE(std::filesystem::is_empty(test_env::kPoclCache.dir))
        << "PoCL cached nothing in " << test_env::kPoclCache.dir;
  }
}

TEST(DescriptorKernel, MatchesTheCpuOnTheHandCheckedRamps) {
  SKIP_WITHOUT_OPENCL();
  const auto context = ComputeContext::create();
  DescriptorKernel kernel(*context);
  for (const cv::Mat& image : {horizontalRamp(16, 8, 10, 3), horizontalRamp(12, 6, 255, -20),
                               cv::Mat(horizontalRamp(16, 8, 10, 3).t())}) {
    EXPECT_EQ(differingBytes(kernel.compute(image), computeDescriptorsCpu(image)), 0);
  }
}

TEST(DescriptorKernel, MatchesTheCpuOnRandomOddSizes) {
  SKIP_WITHOUT_OPENCL();
  const auto context = ComputeContext::create();
  DescriptorKernel kernel(*context);
  cv::RNG rng(20240611);
  for (const cv::Size size : {cv::Size(97, 61), cv::Size(1, 1), cv::Size(2, 3), cv::Size(5, 1),
                              cv::Size(1, 7), cv::Size(131, 4)}) {
    cv::Mat image(size, CV_8UC1);
    rng.fill(image, cv::RNG::UNIFORM, 0, 256);
    EXPECT_EQ(differingBytes(kernel.compute(image), computeDescriptorsCpu(image)), 0)
        << size.width << "x" << size.height;
  }
}

TEST(DescriptorKernel, MatchesTheCpuOnARealImage) {
  SKIP_WITHOUT_OPENCL();
  const std::filesystem::path file =
      std::filesystem::path(LFSLAM_SHARED_DIR) / "data/hci_antinous_row4/input_Cam040.png";
  const cv::Mat gray = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
  if (gray.empty()) GTEST_SKIP() << "missing " << file;
  const auto context = ComputeContext::create();
  DescriptorKernel kernel(*context);
  const DescriptorImage cpu = computeDescriptorsCpu(gray);
  const DescriptorImage gpu = kernel.compute(gray);
  EXPECT_EQ(differingBytes(gpu, cpu), 0) << "on " << context->deviceName();
  // A textured image: plenty of non-zero gradients, some of them saturated.
  EXPECT_GT(cv::countNonZero(cpu.reshape(1) != 128), static_cast<int>(cpu.total()));
  EXPECT_GT(cv::countNonZero(cpu.reshape(1) == 255), 0);
}

}  // namespace
}  // namespace lfslam
