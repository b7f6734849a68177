// SPDX-License-Identifier: GPL-3.0-or-later
// The reader entry points the fuzz targets (fuzz/*.cpp) and their regression test
// (test/fuzz/test_fuzz_regressions.cpp) share, so a kept input replays exactly what the fuzzer ran.
// Each returns true when the reader accepted the input and false when it rejected it with its
// documented error; any other exception escapes (a bug: the fuzzers abort on it with
// LFSLAM_FUZZ_STRICT=1, the regression test fails).
#pragma once

#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>

#include "daemon/daemon_options.h"
#include "daemon/raw_snapshot.h"
#include "drivers/sim/sim_options.h"
#include "pipeline/core/calibration.h"
#include "pipeline/core/config_reader.h"
#include "pipeline/core/pfm.h"
#include "pipeline/dataset/dataset.h"
#include "pipeline/segmentation/dnn/person_network.h"
#include "pipeline/segmentation/segmenter.h"

namespace lfslam::fuzz {

namespace detail {

inline void writeFile(const std::filesystem::path& file, const std::string& bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error(file.string() + ": cannot write the fuzz input");
}

// A folder per process (fuzzers with -jobs and parallel ctest must not share files), removed at
// exit.
inline const std::filesystem::path& scratch() {
  struct Folder {
    std::filesystem::path path =
        std::filesystem::temp_directory_path() / ("lfslam-fuzz-" + std::to_string(getpid()));
    Folder() { std::filesystem::create_directories(path); }
    ~Folder() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  };
  static const Folder folder;
  return folder.path;
}

}  // namespace detail

/// The same text as a daemon config and as a simulator config (both readers finish(), so each
/// also checks for unknown keys). True when either accepted it.
inline bool feedConfig(const std::string& text) {
  bool accepted = false;
  try {
    ConfigReader cfg = ConfigReader::parse(text, "fuzz.yaml");
    readDaemonOptions(cfg);
    accepted = true;
  } catch (const ConfigError&) {
  }
  try {
    ConfigReader cfg = ConfigReader::parse(text, "fuzz.yaml");
    sim::readSimulatorOptions(cfg);
    accepted = true;
  } catch (const ConfigError&) {
  }
  return accepted;
}

/// A Kalibr camchain; an accepted one must also survive its own round trip.
inline bool feedCalibration(const std::string& text) {
  try {
    const Calibration calib = Calibration::parseKalibr(text, "camchain.yaml");
    Calibration::parseKalibr(calib.toKalibrYaml(), "round trip");
    return true;
  } catch (const CalibrationError&) {
    return false;
  }
}

/// The bytes of a PFM file; an accepted one must encode and decode back to its size.
inline bool feedPfm(const std::string& bytes) {
  try {
    const cv::Mat image = decodePfm(bytes, "fuzz.pfm");
    if (decodePfm(encodePfm(image), "round trip").size() != image.size())
      throw std::logic_error("PFM round trip changed the image size");
    return true;
  } catch (const PfmError&) {
    return false;
  }
}

/// The data of an LCM event on the raw-snapshot channel (driver.kind replay); an accepted one is
/// encoded again, and that must decode to the same frames and encode to the same bytes.
inline bool feedRawSnapshot(const std::string& bytes) {
  auto encode = [](const Snapshot& s) {
    const lfslam::raw_snapshot_t msg = toRawSnapshotMessage(s);
    std::string out(static_cast<size_t>(msg.getEncodedSize()), '\0');
    msg.encode(out.data(), 0, static_cast<int>(out.size()));
    return out;
  };
  try {
    const Snapshot s = decodeRawSnapshot(bytes.data(), bytes.size());
    const std::string again = encode(s);
    const Snapshot t = decodeRawSnapshot(again.data(), again.size());
    if (t.seq != s.seq || t.frames.size() != s.frames.size() || encode(t) != again)
      throw std::logic_error("raw snapshot round trip changed the snapshot");
    return true;
  } catch (const RawSnapshotError&) {
    return false;
  }
}

/// The bytes of an ONNX file, loaded (and run once) as the person network at 32x32.
inline bool feedModel(const std::string& bytes) {
  const std::filesystem::path file = detail::scratch() / "model.onnx";
  detail::writeFile(file, bytes);
  try {
    PersonNetwork network(file.string(), cv::Size(32, 32));
    return true;
  } catch (const SegmentationError&) {
    return false;
  }
}

/// The fixed 2-camera dataset folder feedDatasetText fills in.
inline const std::filesystem::path& datasetFolder() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d = detail::scratch() / "dataset";
    std::filesystem::create_directories(d / "cam0");
    std::filesystem::create_directories(d / "cam1");
    // DatasetReader lists cam0's .png names and never opens them.
    for (const char* stem : {"1700000000000000000", "1700000000100000000"}) {
      detail::writeFile(d / "cam0" / (std::string(stem) + ".png"), "");
      detail::writeFile(d / "cam1" / (std::string(stem) + ".png"), "");
    }
    detail::writeFile(d / "camchain.yaml", R"(cam0:
  camera_model: pinhole
  distortion_coeffs: [0.0, 0.0, 0.0, 0.0]
  distortion_model: radtan
  intrinsics: [500.0, 500.0, 320.0, 240.0]
  resolution: [640, 480]
cam1:
  T_cn_cnm1:
  - [1.0, 0.0, 0.0, -0.1]
  - [0.0, 1.0, 0.0, 0.0]
  - [0.0, 0.0, 1.0, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
  camera_model: pinhole
  distortion_coeffs: [0.0, 0.0, 0.0, 0.0]
  distortion_model: radtan
  intrinsics: [500.0, 500.0, 320.0, 240.0]
  resolution: [640, 480]
)");
    return d;
  }();
  return dir;
}

/// The dataset reader's text files: the input up to its first NUL byte is dataset.yaml, the rest
/// groundtruth.txt (no NUL: no groundtruth.txt; an empty first part: no dataset.yaml).
inline bool feedDatasetText(const std::string& input) {
  const std::filesystem::path& dir = datasetFolder();
  const size_t nul = input.find('\0');
  const std::string info = input.substr(0, nul);
  std::filesystem::remove(dir / "dataset.yaml");
  std::filesystem::remove(dir / "groundtruth.txt");
  if (!info.empty()) detail::writeFile(dir / "dataset.yaml", info);
  if (nul != std::string::npos) detail::writeFile(dir / "groundtruth.txt", input.substr(nul + 1));
  try {
    DatasetReader reader(dir);
    return true;
  } catch (const DatasetError&) {
    return false;
  }
}

}  // namespace lfslam::fuzz
