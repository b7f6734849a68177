// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/core/pfm.h"

#include <bit>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include <opencv2/imgproc.hpp>

namespace lfslam {
namespace {

constexpr bool kHostLittleEndian = std::endian::native == std::endian::little;

bool isSpace(char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; }

// Walks the ASCII header; every failure names the file and what was expected.
class HeaderParser {
 public:
  HeaderParser(const std::string& bytes, const std::string& source)
      : bytes_(bytes), source_(source) {}

  [[noreturn]] void fail(const std::string& reason) const {
    throw PfmError(source_ + ": " + reason);
  }

  // Whitespace-separated token (at least one whitespace character before it).
  std::string token(const char* what) {
    if (pos_ >= bytes_.size()) fail(std::string("truncated header: no ") + what);
    if (!isSpace(bytes_[pos_])) fail(std::string("bad header: expected whitespace before ") + what);
    while (pos_ < bytes_.size() && isSpace(bytes_[pos_])) ++pos_;
    const size_t begin = pos_;
    while (pos_ < bytes_.size() && !isSpace(bytes_[pos_]) && pos_ - begin < 64) ++pos_;
    if (pos_ == begin) fail(std::string("truncated header: no ") + what);
    return bytes_.substr(begin, pos_ - begin);
  }

  int dimension(const char* what) {
    const std::string t = token(what);
    constexpr int kMaxDimension = 1 << 20;
    long long value = 0;
    for (char c : t) {
      if (!std::isdigit(static_cast<unsigned char>(c)))
        fail(std::string("bad header: ") + what + " '" + t + "' is not a positive integer");
      value = value * 10 + (c - '0');
      if (value > kMaxDimension) fail(std::string("bad header: ") + what + " " + t + " too large");
    }
    if (value == 0) fail(std::string("bad header: ") + what + " is 0");
    return static_cast<int>(value);
  }

  double scale() {
    const std::string t = token("scale");
    char* end = nullptr;
    const double value = std::strtod(t.c_str(), &end);
    if (end != t.c_str() + t.size() || !std::isfinite(value) || value == 0)
      fail("bad header: scale '" + t + "' is not a finite non-zero number");
    return value;
  }

  // The single whitespace character that ends the header ("\r\n" counts as one).
  size_t dataStart() {
    if (pos_ >= bytes_.size()) fail("truncated: no pixel data after the header");
    if (!isSpace(bytes_[pos_])) fail("bad header: no whitespace after the scale");
    if (bytes_[pos_] == '\r' && pos_ + 1 < bytes_.size() && bytes_[pos_ + 1] == '\n') ++pos_;
    return pos_ + 1;
  }

 private:
  const std::string& bytes_;
  const std::string& source_;
  size_t pos_ = 2;  // after the magic
};

uint32_t byteSwap(uint32_t v) {
  return (v >> 24) | ((v >> 8) & 0xff00u) | ((v << 8) & 0xff0000u) | (v << 24);
}

}  // namespace

cv::Mat decodePfm(const std::string& bytes, const std::string& source) {
  HeaderParser header(bytes, source);
  if (bytes.size() < 2 || bytes[0] != 'P' || (bytes[1] != 'f' && bytes[1] != 'F'))
    header.fail("not a PFM file (it does not start with \"Pf\" or \"PF\")");
  const int channels = bytes[1] == 'F' ? 3 : 1;
  const int width = header.dimension("width");
  const int height = header.dimension("height");
  const bool file_little_endian = header.scale() < 0;
  const size_t start = header.dataStart();

  const uint64_t expected = uint64_t{4} * channels * static_cast<uint64_t>(width) * height;
  const uint64_t available = bytes.size() - start;
  if (available < expected) {
    header.fail("truncated: " + std::to_string(available) + " bytes of pixel data, " +
                std::to_string(expected) + " expected for " + std::to_string(width) + "x" +
                std::to_string(height) + "x" + std::to_string(channels));
  }
  if (available > expected) {
    header.fail(std::to_string(available - expected) +
                " unexpected bytes after the pixel data (bad size in the header?)");
  }

  cv::Mat image(height, width, CV_MAKETYPE(CV_32F, channels));
  const size_t row_bytes = size_t{4} * channels * width;
  const bool swap = file_little_endian != kHostLittleEndian;
  for (int r = 0; r < height; ++r) {
    // The file's first row is the image's bottom row.
    uint8_t* dst = image.ptr<uint8_t>(height - 1 - r);
    std::memcpy(dst, bytes.data() + start + r * row_bytes, row_bytes);
    if (swap) {
      auto* words = reinterpret_cast<uint32_t*>(dst);
      for (size_t i = 0; i < row_bytes / 4; ++i) words[i] = byteSwap(words[i]);
    }
  }
  if (channels == 3) cv::cvtColor(image, image, cv::COLOR_RGB2BGR);
  return image;
}

cv::Mat readPfm(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw PfmError(file.string() + ": cannot open the file");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) throw PfmError(file.string() + ": read error");
  return decodePfm(bytes.str(), file.string());
}

std::string encodePfm(const cv::Mat& image, PfmByteOrder order) {
  if (image.empty()) throw std::invalid_argument("writePfm: empty image");
  if (image.type() != CV_32FC1 && image.type() != CV_32FC3)
    throw std::invalid_argument("writePfm: image must be CV_32FC1 or CV_32FC3");
  cv::Mat rgb;  // a new buffer: cvtColor into a header sharing `image` would change the input
  if (image.channels() == 3)
    cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB);
  else
    rgb = image;
  const bool little = order == PfmByteOrder::kLittleEndian;
  std::string out = std::string(rgb.channels() == 3 ? "PF" : "Pf") + "\n" +
                    std::to_string(rgb.cols) + " " + std::to_string(rgb.rows) + "\n" +
                    (little ? "-1" : "1") + "\n";
  const size_t header = out.size();
  const size_t row_bytes = size_t{4} * rgb.channels() * rgb.cols;
  out.resize(header + row_bytes * rgb.rows);
  const bool swap = little != kHostLittleEndian;
  for (int r = 0; r < rgb.rows; ++r) {
    char* dst = out.data() + header + r * row_bytes;
    std::memcpy(dst, rgb.ptr<uint8_t>(rgb.rows - 1 - r), row_bytes);
    if (swap) {
      for (size_t i = 0; i < row_bytes; i += 4) {
        uint32_t w;
        std::memcpy(&w, dst + i, 4);
        w = byteSwap(w);
        std::memcpy(dst + i, &w, 4);
      }
    }
  }
  return out;
}

void writePfm(const std::filesystem::path& file, const cv::Mat& image, PfmByteOrder order) {
  const std::string bytes = encodePfm(image, order);
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) throw PfmError(file.string() + ": cannot open the file for writing");
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw PfmError(file.string() + ": write error");
}

}  // namespace lfslam
