// SPDX-License-Identifier: GPL-3.0-or-later
// Shared by the OpenCL tests: a private PoCL kernel cache and skipping without a platform.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "pipeline/compute/compute_context.h"

namespace lfslam::test_env {

// PoCL caches kernels under $HOME by default; a fresh temp dir keeps the tests off the home
// directory. It must be set before main(), i.e. before the ICD loader initialises PoCL, so
// each test program holds one static instance (kPoclCache below).
struct PoclCacheDir {
  std::filesystem::path dir;
  PoclCacheDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "lfslam_pocl_XXXXXX").string();
    if (mkdtemp(tmpl.data()) != nullptr) {
      dir = tmpl;
      setenv("POCL_CACHE_DIR", tmpl.c_str(), 1);
    }
  }
  ~PoclCacheDir() {
    std::error_code ec;
    if (!dir.empty()) std::filesystem::remove_all(dir, ec);
  }
};
inline const PoclCacheDir kPoclCache;

}  // namespace lfslam::test_env

#define SKIP_WITHOUT_OPENCL() \
  if (!::lfslam::hasOpenClPlatform()) GTEST_SKIP() << "no OpenCL platform on this machine"
