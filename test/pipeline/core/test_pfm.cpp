// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/core/pfm.h"

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

namespace lfslam {
namespace {

const std::filesystem::path kHciDisparity =
    std::filesystem::path(LFSLAM_TEST_DATA) / "hci_antinous_row4/gt_disp_lowres.pfm";

std::filesystem::path tempFile(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("lfslam_test_pfm_" + std::to_string(::getpid()) + "_" + name);
}

// Expects decoding `bytes` to throw PfmError naming the source and containing `reason`.
void expectPfmError(const std::string& bytes, const std::string& reason) {
  try {
    decodePfm(bytes, "broken.pfm");
    FAIL() << "no PfmError for a file that should fail with '" << reason << "'";
  } catch (const PfmError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("broken.pfm: ", 0), 0u) << what;
    EXPECT_NE(what.find(reason), std::string::npos) << what;
  }
}

cv::Mat rampImage(int rows, int cols, int channels) {
  cv::Mat m(rows, cols, CV_MAKETYPE(CV_32F, channels));
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      for (int ch = 0; ch < channels; ++ch)
        m.ptr<float>(r)[c * channels + ch] = r * 1000.5f - c * 0.25f + ch * 1e-3f - 7;
  return m;
}

void expectIdentical(const cv::Mat& a, const cv::Mat& b) {
  ASSERT_EQ(a.type(), b.type());
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
}

TEST(Pfm, RoundTripsOneAndThreeChannelsInBothByteOrders) {
  for (int channels : {1, 3}) {
    for (PfmByteOrder order : {PfmByteOrder::kLittleEndian, PfmByteOrder::kBigEndian}) {
      const cv::Mat image = rampImage(7, 5, channels);
      const std::filesystem::path file = tempFile("round_trip.pfm");
      writePfm(file, image, order);
      expectIdentical(readPfm(file), image);
      std::filesystem::remove(file);
    }
  }
}

TEST(Pfm, WritesTheHeaderRowsBottomToTopAndRgbOrder) {
  cv::Mat image(2, 1, CV_32FC3);
  image.at<cv::Vec3f>(0, 0) = {1, 2, 3};  // BGR, top row
  image.at<cv::Vec3f>(1, 0) = {4, 5, 6};  // bottom row
  const std::string bytes = encodePfm(image, PfmByteOrder::kBigEndian);
  const std::string header = "PF\n1 2\n1\n";
  ASSERT_EQ(bytes.size(), header.size() + 2 * 3 * 4);
  EXPECT_EQ(bytes.substr(0, header.size()), header);
  // First stored pixel: the bottom row, as R G B = 6 5 4, big-endian (6.0f = 0x40c00000).
  const unsigned char first[4] = {0x40, 0xc0, 0x00, 0x00};
  EXPECT_EQ(bytes.substr(header.size(), 4), std::string(reinterpret_cast<const char*>(first), 4));
  const std::string little = encodePfm(cv::Mat(1, 1, CV_32FC1, cv::Scalar(6)));
  EXPECT_EQ(little.substr(0, 10), "Pf\n1 1\n-1\n");
  const unsigned char six_le[4] = {0x00, 0x00, 0xc0, 0x40};
  EXPECT_EQ(little.substr(10), std::string(reinterpret_cast<const char*>(six_le), 4));
}

TEST(Pfm, ReadsBigEndianWrittenByHand) {
  // 2x1 "Pf" with a positive scale (big-endian) and rows bottom-to-top: bottom = 1.5, top = -2.
  const unsigned char data[] = {0x3f, 0xc0, 0x00, 0x00, 0xc0, 0x00, 0x00, 0x00};
  const std::string bytes = "Pf\n1 2\n1.0\n" + std::string(reinterpret_cast<const char*>(data), 8);
  const cv::Mat m = decodePfm(bytes, "hand.pfm");
  ASSERT_EQ(m.type(), CV_32FC1);
  ASSERT_EQ(m.size(), cv::Size(1, 2));
  EXPECT_EQ(m.at<float>(0, 0), -2.0f);
  EXPECT_EQ(m.at<float>(1, 0), 1.5f);
}

TEST(Pfm, AcceptsFreeFormHeaderWhitespaceAndCrLf) {
  const std::string data(4, '\0');  // one 0.0f
  EXPECT_EQ(decodePfm("Pf 1   1\t-2.5\n" + data, "a.pfm").at<float>(0, 0), 0.0f);
  EXPECT_EQ(decodePfm("Pf\r\n1 1\r\n-1\r\n" + data, "b.pfm").at<float>(0, 0), 0.0f);
}

TEST(Pfm, ReadsTheHciGroundTruthTopRowFirst) {
  const cv::Mat d = readPfm(kHciDisparity);
  ASSERT_EQ(d.type(), CV_32FC1);
  ASSERT_EQ(d.size(), cv::Size(512, 512));
  double lo = 0, hi = 0;
  cv::minMaxLoc(d, &lo, &hi);
  EXPECT_NEAR(lo, -3.1308, 1e-4);
  EXPECT_NEAR(hi, 2.6887, 1e-4);
  // The wall (far, negative disparity) is at the top of the image, the bust's base (near) at the
  // bottom: an unflipped read swaps them. Values from an independent reader.
  EXPECT_NEAR(d.at<float>(0, 0), -3.1308222f, 1e-6);
  EXPECT_NEAR(d.at<float>(100, 300), 2.2920473f, 1e-6);
  EXPECT_NEAR(d.at<float>(256, 256), 0.5735275f, 1e-6);
  EXPECT_LT(cv::mean(d.rowRange(0, 10))[0], -3.0);
  EXPECT_GT(cv::mean(d.rowRange(502, 512))[0], 1.5);
}

TEST(Pfm, RejectsBrokenFilesWithTheReason) {
  const std::string pixel(4, '\0');
  expectPfmError("", "not a PFM file");
  expectPfmError("P6\n1 1\n255\n...", "not a PFM file");
  expectPfmError("\x89PNG\r\n", "not a PFM file");
  expectPfmError("Pf", "truncated header");
  expectPfmError("Pf\n1", "truncated header: no height");
  expectPfmError("Pfx 1 1 -1\n" + pixel, "expected whitespace before width");
  expectPfmError("Pf\n-1 1\n-1\n" + pixel, "width '-1' is not a positive integer");
  expectPfmError("Pf\n1 0\n-1\n", "height is 0");
  expectPfmError("Pf\n99999999 1\n-1\n", "width 99999999 too large");
  expectPfmError("Pf\n1 1\n0\n" + pixel, "scale '0' is not a finite non-zero number");
  expectPfmError("Pf\n1 1\nabc\n" + pixel, "scale 'abc'");
  expectPfmError("Pf\n1 1\n-1", "truncated: no pixel data");
  expectPfmError("Pf\n2 2\n-1\n" + pixel, "truncated: 4 bytes of pixel data, 16 expected");
  expectPfmError("PF\n1 1\n-1\n" + pixel, "truncated: 4 bytes of pixel data, 12 expected");
  expectPfmError("Pf\n1 1\n-1\n" + pixel + pixel, "4 unexpected bytes after the pixel data");
}

TEST(Pfm, FileErrorsNameTheFile) {
  const std::filesystem::path missing = tempFile("does_not_exist.pfm");
  try {
    readPfm(missing);
    FAIL() << "no PfmError";
  } catch (const PfmError& e) {
    EXPECT_NE(std::string(e.what()).find(missing.string() + ": cannot open"), std::string::npos);
  }
  const std::filesystem::path truncated = tempFile("truncated.pfm");
  std::ofstream(truncated, std::ios::binary) << "Pf\n4 4\n-1\n0123";
  try {
    readPfm(truncated);
    FAIL() << "no PfmError";
  } catch (const PfmError& e) {
    EXPECT_NE(std::string(e.what()).find(truncated.string() + ": truncated"), std::string::npos)
        << e.what();
  }
  std::filesystem::remove(truncated);
  EXPECT_THROW(writePfm(std::filesystem::path("/nonexistent_dir/x.pfm"),
                        cv::Mat(1, 1, CV_32FC1, cv::Scalar(0))),
               PfmError);
}

TEST(Pfm, RefusesToWriteOtherTypes) {
  EXPECT_THROW(encodePfm(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(encodePfm(cv::Mat(2, 2, CV_8UC1)), std::invalid_argument);
  EXPECT_THROW(encodePfm(cv::Mat(2, 2, CV_32FC2)), std::invalid_argument);
  EXPECT_THROW(encodePfm(cv::Mat(2, 2, CV_64FC1)), std::invalid_argument);
}

}  // namespace
}  // namespace lfslam
