// SPDX-License-Identifier: GPL-3.0-or-later
// One libFuzzer target around a fuzz_entry.h reader. A documented rejection is a normal outcome;
// ASan/UBSan reports, aborts, hangs and non-std exceptions are the crashes. Other std::exception
// types (a reader leaking e.g. std::out_of_range instead of its own error) are tolerated unless
// LFSLAM_FUZZ_STRICT=1, which turns them into crashes too.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>

#include "fuzz/fuzz_entry.h"

namespace lfslam::fuzz {

inline int runOne(bool (*feed)(const std::string&), const uint8_t* data, size_t size) {
  static const bool strict = [] {
    const char* s = std::getenv("LFSLAM_FUZZ_STRICT");
    return s != nullptr && std::string(s) == "1";
  }();
  try {
    feed(std::string(reinterpret_cast<const char*>(data), size));
  } catch (const std::exception& e) {
    if (strict) {
      std::fprintf(stderr, "undocumented exception: %s\n", e.what());
      std::abort();
    }
  }
  return 0;
}

}  // namespace lfslam::fuzz

// One thread and no OpenCV log lines: deterministic runs and readable fuzzer output.
#define LFSLAM_FUZZ_TARGET(feed)                                            \
  extern "C" int LLVMFuzzerInitialize(int*, char***) {                      \
    cv::setNumThreads(1);                                                   \
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);  \
    return 0;                                                               \
  }                                                                         \
  extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) { \
    return lfslam::fuzz::runOne(lfslam::fuzz::feed, data, size);            \
  }
