// SPDX-License-Identifier: GPL-3.0-or-later
// Replays every input the fuzzers (fuzz/, docs/fuzzing.md) found a bug with through the same entry
// point (fuzz/fuzz_entry.h): each must now be rejected with the reader's documented error, not
// crash or leak another exception. The seed corpora must stay valid inputs, or the fuzzers would
// start from rejected files.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fuzz/fuzz_entry.h"

namespace fs = std::filesystem;

namespace {

struct Target {
  const char* name;
  bool (*feed)(const std::string&);
  bool seeds_valid;  // false: the seeds are deliberately bad inputs (the model's wrong shapes)
};

const Target kTargets[] = {
    {"config", lfslam::fuzz::feedConfig, true},
    {"calibration", lfslam::fuzz::feedCalibration, true},
    {"pfm", lfslam::fuzz::feedPfm, true},
    {"model", lfslam::fuzz::feedModel, false},
    {"dataset_text", lfslam::fuzz::feedDatasetText, true},
    {"raw_snapshot", lfslam::fuzz::feedRawSnapshot, true},
};

std::string readBytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<fs::path> filesIn(const fs::path& dir) {
  std::vector<fs::path> files;
  if (fs::is_directory(dir))
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

TEST(FuzzRegressions, KeptCrashInputsAreRejectedCleanly) {
  int kept = 0;
  for (const Target& t : kTargets) {
    for (const fs::path& file : filesIn(fs::path(LFSLAM_TEST_DATA) / "fuzz_regressions" / t.name)) {
      ++kept;
      bool accepted = true;
      EXPECT_NO_THROW(accepted = t.feed(readBytes(file))) << file;
      EXPECT_FALSE(accepted) << file << ": a malformed input was accepted";
    }
  }
  EXPECT_GT(kept, 0) << "no inputs under test/data/fuzz_regressions";
}

TEST(FuzzRegressions, SeedCorporaAreValid) {
  for (const Target& t : kTargets) {
    const std::vector<fs::path> seeds =
        filesIn(fs::path(LFSLAM_SOURCE_DIR) / "fuzz/corpus" / t.name);
    EXPECT_FALSE(seeds.empty()) << t.name << ": no seeds";
    for (const fs::path& file : seeds) {
      bool accepted = false;
      EXPECT_NO_THROW(accepted = t.feed(readBytes(file))) << file;
      if (t.seeds_valid) {
        EXPECT_TRUE(accepted) << file << ": the seed is rejected";
      }
    }
  }
}

}  // namespace
