// SPDX-License-Identifier: GPL-3.0-or-later
// Snapshots as lfslam.raw_snapshot_t messages (lcm.publish_raw) and back (driver.kind replay):
// the frames' ids, times, problems, uncompressed pixels and ground-truth masks, exactly.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

#include "lfslam/raw_snapshot_t.hpp"
#include "pipeline/core/snapshot.h"

namespace lfslam {

/// A raw-snapshot message that is not a valid snapshot; what() says why.
class RawSnapshotError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The message of a snapshot. Images must be CV_8UC1 (GRAY) or CV_8UC3 (BGR), masks CV_8UC1;
/// rows are packed (no padding), so a replay gets the same bytes.
lfslam::raw_snapshot_t toRawSnapshotMessage(const Snapshot& snapshot);

/// The snapshot of a decoded message; throws RawSnapshotError when its fields do not agree
/// (camera order, sizes, pixel format, problem codes).
Snapshot fromRawSnapshotMessage(const lfslam::raw_snapshot_t& message);

/// Decodes the bytes of an LCM event into a snapshot. Every length is checked against the
/// buffer before anything is allocated, so arbitrary bytes cost no more memory than their size.
/// Throws RawSnapshotError (what() says why) when they are not a valid lfslam.raw_snapshot_t.
Snapshot decodeRawSnapshot(const void* data, size_t size);

}  // namespace lfslam
