// SPDX-License-Identifier: GPL-3.0-or-later
// libFuzzer target. Arbitrary bytes as a PFM file (decodePfm), and the round trip of what it
// accepts.
#include "fuzz/fuzz_target.h"

LFSLAM_FUZZ_TARGET(feedPfm)
