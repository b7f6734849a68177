// SPDX-License-Identifier: GPL-3.0-or-later
// driver.kind replay: snapshots from a recording, in recording order, instead of the trigger,
// the cameras and the synchronizer. A recording is an LCM log with lfslam.raw_snapshot_t events
// (lcm.publish_raw, lcm-logger) or a dataset folder in the simulator's layout (pipeline/dataset).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>

#include "pipeline/core/calibration.h"
#include "pipeline/core/snapshot.h"

namespace lfslam {

class DatasetReader;

/// A recording that cannot be replayed; what() names the file or folder and the reason.
class ReplayError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What a replay read so far.
struct ReplayStats {
  uint64_t events = 0;        ///< LCM events read (every channel); dataset: snapshots read.
  uint64_t snapshots = 0;     ///< Snapshots handed out by next().
  uint64_t other_events = 0;  ///< Events on other channels (skipped).
  uint64_t malformed = 0;     ///< Events or snapshots that could not be read (skipped).
  bool truncated = false;     ///< The log ends inside an event (or in bytes that are none).
  std::string last_problem;   ///< The last malformed one: where and why.
};

class ReplaySource {
 public:
  /// Opens `source` (a dataset folder, or an LCM log whose raw snapshots are on `channel`) and
  /// reads its first snapshot. Throws ReplayError naming the source and the reason: missing,
  /// unreadable, no LCM log, no raw snapshot on `channel` (the message lists the log's channels).
  ReplaySource(const std::string& source, const std::string& channel);
  ~ReplaySource();
  ReplaySource(const ReplaySource&) = delete;
  ReplaySource& operator=(const ReplaySource&) = delete;

  /// "LCM log FILE, channel C" or "dataset FOLDER".
  std::string describe() const;
  /// A dataset folder's calibration and reference camera; nullptr for a log (whose snapshots
  /// carry no calibration: the config's is used).
  const Calibration* calibration() const;
  int reference() const;
  /// The first snapshot (what next() returns first).
  const Snapshot& first() const { return *first_; }
  /// The next snapshot, the first one included; nothing at the end. Malformed events and
  /// snapshots are skipped and counted (stats()), a truncated end ends the replay.
  std::optional<Snapshot> next();
  const ReplayStats& stats() const { return stats_; }

 private:
  std::optional<Snapshot> readLog();
  std::optional<Snapshot> readDataset();
  void malformed(const std::string& why);
  struct Log;
  std::string source_, channel_;
  std::unique_ptr<Log> log_;
  std::unique_ptr<DatasetReader> dataset_;
  int dataset_index_ = 0;
  std::optional<Snapshot> first_;  // read ahead by the constructor, handed out first
  bool first_taken_ = false;
  std::set<std::string> channels_;  // seen in the log (for the wrong-channel message)
  ReplayStats stats_;
};

}  // namespace lfslam
