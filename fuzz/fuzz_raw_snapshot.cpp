// SPDX-License-Identifier: GPL-3.0-or-later
// libFuzzer target. Arbitrary bytes as a raw-snapshot LCM event (decodeRawSnapshot, what
// driver.kind replay runs on every event of its channel), and the round trip of what it accepts.
#include "fuzz/fuzz_target.h"

LFSLAM_FUZZ_TARGET(feedRawSnapshot)
