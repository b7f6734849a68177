// SPDX-License-Identifier: GPL-3.0-or-later
// libFuzzer target. A dataset folder's text files, dataset.yaml and groundtruth.txt, NUL-separated
// (DatasetReader).
#include "fuzz/fuzz_target.h"

LFSLAM_FUZZ_TARGET(feedDatasetText)
