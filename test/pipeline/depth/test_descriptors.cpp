// SPDX-License-Identifier: GPL-3.0-or-later
// ELAS-style descriptors: the CPU reference by hand, and the OpenCL kernel bit-identical to it.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/depth/descriptors.h"
#include "test/support/opencl_test_env.h"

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

// descriptors.h's definition read literally: every read clamped to the image.
DescriptorImage descriptorsByDefinition(const cv::Mat& gray) {
  const int w = gray.cols, h = gray.rows;
  auto at = [&](int x, int y) {
    return static_cast<int>(gray.at<uchar>(std::clamp(y, 0, h - 1), std::clamp(x, 0, w - 1)));
  };
  auto gradient = [&](int x, int y, bool horizontal) {
    x = std::clamp(x, 0, w - 1), y = std::clamp(y, 0, h - 1);
    const int d = horizontal ? (at(x + 1, y - 1) + 2 * at(x + 1, y) + at(x + 1, y + 1)) -
                                   (at(x - 1, y - 1) + 2 * at(x - 1, y) + at(x - 1, y + 1))
                             : (at(x - 1, y + 1) + 2 * at(x, y + 1) + at(x + 1, y + 1)) -
                                   (at(x - 1, y - 1) + 2 * at(x, y - 1) + at(x + 1, y - 1));
    return static_cast<uchar>(std::clamp(d + 128, 0, 255));
  };
  DescriptorImage out(gray.size(), CV_8UC(kDescriptorBytes));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      uchar* d = out.ptr<uchar>(y) + x * kDescriptorBytes;
      for (size_t i = 0; i < kDuPattern.size(); ++i)
        d[i] = gradient(x + kDuPattern[i].dx, y + kDuPattern[i].dy, true);
      for (size_t i = 0; i < kDvPattern.size(); ++i)
        d[kDuPattern.size() + i] = gradient(x + kDvPattern[i].dx, y + kDvPattern[i].dy, false);
    }
  }
  return out;
}

TEST(Descriptors, MatchTheDefinitionOnRandomImages) {
  // Sizes around the 16-pixel blocks of the vectorised CPU code, and stripes of rows.
  cv::RNG rng(20261213);
  for (const cv::Size size : {cv::Size(1, 1), cv::Size(2, 3), cv::Size(15, 4), cv::Size(16, 16),
                              cv::Size(17, 5), cv::Size(31, 2), cv::Size(32, 33), cv::Size(33, 1),
                              cv::Size(47, 70), cv::Size(3, 40), cv::Size(720, 9)}) {
    cv::Mat image(size, CV_8UC1);
    rng.fill(image, cv::RNG::UNIFORM, 0, 256);
    EXPECT_EQ(differingBytes(computeDescriptorsCpu(image), descriptorsByDefinition(image)), 0)
        << size.width << "x" << size.height;
  }
  // A view into a larger image (rows not continuous), with saturating steps.
  cv::Mat big(40, 60, CV_8UC1);
  rng.fill(big, cv::RNG::UNIFORM, 0, 2);
  big *= 255;
  const cv::Mat roi = big(cv::Rect(3, 5, 37, 21));
  EXPECT_EQ(differingBytes(computeDescriptorsCpu(roi), descriptorsByDefinition(roi.clone())), 0);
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
      std::filesystem::path(LFSLAM_TEST_DATA) / "hci_antinous_row4/input_Cam040.png";
  const cv::Mat gray = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(gray.empty()) << "cannot read " << file;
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
