// SPDX-License-Identifier: GPL-3.0-or-later
// libFuzzer target. Arbitrary bytes as the person-segmentation ONNX model (PersonNetwork: our
// checks, then OpenCV's importer and one forward pass at 32x32).
#include "fuzz/fuzz_target.h"

LFSLAM_FUZZ_TARGET(feedModel)
