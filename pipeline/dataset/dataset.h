// SPDX-License-Identifier: GPL-3.0-or-later
// Dataset folders in the layout of the light-field authors' tools, plus our ground truth:
//   camchain.yaml                      Kalibr calibration of the array
//   dataset.yaml                       reference camera, snapshot count, depth scale, source
//   camN/<19-digit ns>.png             images
//   segmasks/camN/<sec>.<nsec>.bmp     person masks (255 = dynamic)
//   depth/camN/<ns>.png                z-depth, uint16, metres * 5000 (TUM RGB-D), 0 = unknown
//   background/<ns>.png                reference view without people
//   background_depth/<ns>.png          z-depth of the static scene in the reference view
//   groundtruth.txt                    TUM: t tx ty tz qx qy qz qw of the reference camera in the
//   world coverage.txt                       t fraction: share of the reference view covered by
//   people
#pragma once

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "pipeline/core/calibration.h"
#include "pipeline/dataset/ground_truth.h"

namespace lfslam {

/// A dataset folder that cannot be read or written; what() names the path and the reason.
class DatasetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Metres per unit of the 16-bit depth PNGs is 1 / kDepthScale (TUM RGB-D's factor).
inline constexpr double kDepthScale = 5000.0;

/// "<sec>.<nsec>" with nine decimals, as TUM files and segmasks name times.
std::string secondsString(int64_t ns);
/// Parses "<sec>[.<fraction>]" into ns; throws std::invalid_argument.
int64_t parseSeconds(const std::string& text);
/// The 19-digit (zero-padded) ns file stem.
std::string nanosecondStem(int64_t ns);
/// TUM line "t tx ty tz qx qy qz qw" of a pose at time ns.
std::string tumLine(int64_t ns, const Eigen::Isometry3d& T_world_cam);

/// Writes snapshots into a dataset folder.
class DatasetWriter {
 public:
  /// Creates the folders and writes camchain.yaml. `source` is recorded in dataset.yaml.
  DatasetWriter(std::filesystem::path dir, const Calibration& calibration, int reference,
                std::string source);
  ~DatasetWriter();
  /// Writes every file of one snapshot (in parallel) and appends its ground-truth lines.
  void write(const GroundTruthSnapshot& snapshot);
  /// Flushes the text files and writes dataset.yaml; called by the destructor if not before.
  void finish();
  int written() const { return written_; }

 private:
  std::filesystem::path dir_;
  int cameras_;
  int reference_;
  std::string source_;
  std::ofstream groundtruth_, coverage_;
  int written_ = 0;
  bool finished_ = false;
};

/// Reads a dataset folder: the authors' layout (camN/ images, optional segmasks/ and
/// groundtruth.txt) and our additions when present.
class DatasetReader {
 public:
  explicit DatasetReader(std::filesystem::path dir);
  int size() const { return static_cast<int>(timestamps_.size()); }
  const Calibration& calibration() const { return calibration_; }
  int reference() const { return reference_; }
  int64_t timestampNs(int index) const { return timestamps_.at(static_cast<size_t>(index)); }
  /// Snapshot `index`: images always; depth, masks, background and pose where the dataset has
  /// them (empty Mats otherwise). Throws DatasetError naming the file that is missing or bad.
  GroundTruthSnapshot read(int index) const;
  /// True when groundtruth.txt has a pose for every snapshot.
  bool hasPoses() const { return poses_.size() == timestamps_.size(); }

 private:
  std::filesystem::path dir_;
  Calibration calibration_;
  int reference_ = 0;
  std::vector<int64_t> timestamps_;
  std::vector<Eigen::Isometry3d> poses_;
};

}  // namespace lfslam
