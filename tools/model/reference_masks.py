#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Writes MediaPipe's own selfie-segmentation masks for a folder of images.

For every NAME.png in INPUT_DIR (NAME.mask.png files are skipped) this runs MediaPipe's runtime
(mediapipe.solutions.selfie_segmentation; model_selection 0, the 256x256 model by default) and
writes OUTPUT_DIR/NAME.mask.png: 8-bit, round(person probability * 255), the image's size.
Each image gets a fresh SelfieSegmentation instance, so no state carries from one image to the
next. These masks are the reference the ONNX conversion (tools/model/tflite_to_onnx.py) is
checked against; they need the venv tools/model/setup-reference creates.

Usage: reference_masks.py [--model-selection 0|1] INPUT_DIR OUTPUT_DIR
"""
import argparse
import os
import sys
import types


def import_mediapipe():
    # `import mediapipe` imports solutions.drawing_utils, which imports matplotlib.pyplot only for
    # plot_landmarks(). The reference venv leaves matplotlib out (about 110 MB with its
    # dependencies); an empty stand-in is enough for segmentation. A real one is used when present.
    try:
        import matplotlib.pyplot  # noqa: F401
    except ImportError:
        stub = types.ModuleType("matplotlib")
        stub.pyplot = types.ModuleType("matplotlib.pyplot")
        sys.modules.setdefault("matplotlib", stub)
        sys.modules.setdefault("matplotlib.pyplot", stub.pyplot)
    import mediapipe
    return mediapipe


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model-selection", type=int, choices=(0, 1), default=0,
                        help="0: the 256x256 model (default); 1: the 256x144 landscape model")
    parser.add_argument("input_dir")
    parser.add_argument("output_dir")
    args = parser.parse_args()

    os.environ.setdefault("GLOG_minloglevel", "2")  # quiet MediaPipe's per-graph log lines
    import cv2
    import numpy as np
    mp = import_mediapipe()

    names = sorted(f for f in os.listdir(args.input_dir)
                   if f.endswith(".png") and not f.endswith(".mask.png"))
    if not names:
        print("reference_masks: no NAME.png images in %s" % args.input_dir, file=sys.stderr)
        return 1
    os.makedirs(args.output_dir, exist_ok=True)
    for name in names:
        path = os.path.join(args.input_dir, name)
        bgr = cv2.imread(path, cv2.IMREAD_COLOR)
        if bgr is None:
            print("reference_masks: cannot read %s" % path, file=sys.stderr)
            return 1
        with mp.solutions.selfie_segmentation.SelfieSegmentation(
                model_selection=args.model_selection) as segmenter:
            result = segmenter.process(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
        prob = result.segmentation_mask
        if prob is None or prob.shape != bgr.shape[:2]:
            print("reference_masks: %s: no mask of the image's size from MediaPipe" % path,
                  file=sys.stderr)
            return 1
        mask = np.rint(np.clip(prob, 0.0, 1.0) * 255.0).astype(np.uint8)
        out = os.path.join(args.output_dir, name[:-len(".png")] + ".mask.png")
        if not cv2.imwrite(out, mask):
            print("reference_masks: cannot write %s" % out, file=sys.stderr)
            return 1
        print("reference_masks: %s (%dx%d, %.1f%% person)"
              % (out, mask.shape[1], mask.shape[0], 100.0 * np.mean(prob > 0.5)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
