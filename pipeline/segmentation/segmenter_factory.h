// SPDX-License-Identifier: GPL-3.0-or-later
// The segmenter backends by name: one place that knows them all.
#pragma once

#include <memory>

#include "pipeline/depth/array_geometry.h"
#include "pipeline/segmentation/segmenter.h"

namespace lfslam {

/// The backend `options.kind` names. Throws std::invalid_argument for an unknown kind or bad
/// options, and SegmentationError (DatasetError for mask folders) when its model or files are
/// unusable: at start-up, never mid-run. `geometry`: the array the snapshots come from; "fused"
/// needs it (and a SnapshotPipeline to give it the remembered background).
std::unique_ptr<Segmenter> makeSegmenter(const SegmentationOptions& options,
                                         const ArrayGeometry* geometry = nullptr);

/// Loads and checks what the backend `options.kind` needs (its model, its folder) without an
/// array, throwing what makeSegmenter() would: `lfslamd --check-config`.
void checkSegmenter(const SegmentationOptions& options);

}  // namespace lfslam
