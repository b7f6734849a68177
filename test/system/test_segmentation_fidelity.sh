#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# The ONNX conversion against MediaPipe's own runtime, with fresh reference masks: builds the
# reference venv (tools/model/setup-reference), has MediaPipe segment the committed photos in
# test/data/segmentation/fidelity/ into a temporary folder, then runs the C++ fidelity test
# (OpenCV DNN on models/selfie_segmentation.onnx and the landscape model) against those masks
# instead of the committed ones.
# Exit status: the C++ test's; 77 (skip) when PyPI cannot be reached to build the venv, or when
# the C++ test skips.
# Usage: test/system/test_segmentation_fidelity.sh TEST_DNN_SEGMENTER_BINARY
set -euo pipefail

if [[ $# -ne 1 || ! -x "$1" ]]; then
  echo "usage: $0 TEST_DNN_SEGMENTER_BINARY" >&2
  exit 2
fi
test_bin="$1"
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
images="$repo/test/data/segmentation/fidelity"
filter='*Fidelity*'

rc=0
"$repo/tools/model/setup-reference" || rc=$?
if [[ $rc -eq 77 ]]; then
  echo "SKIP: no MediaPipe reference venv (PyPI cannot be reached)"
  exit 77
elif [[ $rc -ne 0 ]]; then
  echo "FAIL: tools/model/setup-reference exited with $rc" >&2
  exit 1
fi

work="$(mktemp -d "${TMPDIR:-/tmp}/lfslam_fidelity.XXXXXX")"
trap 'rm -rf "$work"' EXIT
shopt -s nullglob
count=0
for image in "$images"/*.png; do
  [[ "$image" == *.mask.png ]] && continue
  cp "$image" "$work/"
  count=$((count + 1))
done
if [[ $count -eq 0 ]]; then
  echo "FAIL: no images in $images" >&2
  exit 1
fi

# MediaPipe's runtime logs to stderr; keep it for a failure.
if ! "$repo/.cache/reference-venv/bin/python" "$repo/tools/model/reference_masks.py" \
    "$work" "$work" >"$work/reference.log" 2>&1; then
  cat "$work/reference.log" >&2
  echo "FAIL: reference_masks.py could not make the MediaPipe masks" >&2
  exit 1
fi
mkdir -p "$work/landscape"
if ! "$repo/.cache/reference-venv/bin/python" "$repo/tools/model/reference_masks.py" \
    --model-selection 1 "$work" "$work/landscape" >>"$work/reference.log" 2>&1; then
  cat "$work/reference.log" >&2
  echo "FAIL: reference_masks.py could not make the MediaPipe landscape masks" >&2
  exit 1
fi
grep '^reference_masks:' "$work/reference.log" || true
same=0
for mask in "$work"/*.mask.png "$work"/landscape/*.mask.png; do
  committed="$images/${mask#"$work"/}"
  cmp -s "$mask" "$committed" && same=$((same + 1))
done
echo "fresh MediaPipe masks: $((2 * count)), byte-identical to the committed ones: $same"

# A filter that matches nothing would pass silently: make sure there is a test to run.
listed="$("$test_bin" --gtest_filter="$filter" --gtest_list_tests)"
if ! grep -q '^  ' <<<"$listed"; then
  echo "FAIL: $test_bin has no test matching $filter" >&2
  exit 1
fi
rc=0
LFSLAM_FIDELITY_DIR="$work" "$test_bin" --gtest_filter="$filter" 2>&1 | tee "$work/gtest.log" ||
  rc=${PIPESTATUS[0]}
if [[ $rc -eq 0 ]] && grep -q '^\[  SKIPPED \]' "$work/gtest.log"; then
  echo "SKIP: the C++ fidelity test skipped (see above)"
  exit 77
fi
exit "$rc"
