// SPDX-License-Identifier: GPL-3.0-or-later
// libFuzzer target. Arbitrary bytes as lfslamd's and the simulator's YAML config
// (readDaemonOptions, readSimulatorOptions and readDepthOptions through ConfigReader).
#include "fuzz/fuzz_target.h"

LFSLAM_FUZZ_TARGET(feedConfig)
