// SPDX-License-Identifier: GPL-3.0-or-later
// Portable Float Map (PFM) images: the format of disparity ground truth (HCI, Middlebury) and of
// the front-end's float outputs. "Pf" is one channel, "PF" three (RGB in the file, BGR in memory
// like cv::imread); the sign of the scale is the byte order (negative: little-endian), its
// magnitude is ignored as most readers do; rows are stored bottom-to-top.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>

#include <opencv2/core.hpp>

namespace lfslam {

/// A PFM file that cannot be read or written; what() is "FILE: reason".
class PfmError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class PfmByteOrder { kLittleEndian, kBigEndian };

/// Reads a PFM file into CV_32FC1 ("Pf") or CV_32FC3 ("PF", BGR), top row first. Throws
/// PfmError naming the file and the reason (cannot open, not a PFM, bad header, truncated,
/// trailing bytes).
cv::Mat readPfm(const std::filesystem::path& file);
/// As readPfm, from the bytes of a file; `source` names it in messages.
cv::Mat decodePfm(const std::string& bytes, const std::string& source);

/// Writes CV_32FC1 or CV_32FC3 (BGR) as PFM (scale -1 or 1 for the byte order). Throws
/// std::invalid_argument for another type or an empty image, PfmError when the file cannot be
/// written.
void writePfm(const std::filesystem::path& file, const cv::Mat& image,
              PfmByteOrder order = PfmByteOrder::kLittleEndian);
/// The bytes writePfm writes.
std::string encodePfm(const cv::Mat& image, PfmByteOrder order = PfmByteOrder::kLittleEndian);

}  // namespace lfslam
