#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""lfslam-refocus on the real HCI light field (3 views, CPU backend): it writes every output
with the right sizes, and user errors exit 2 naming the file or option.

Usage: test_lfslam_refocus.py LFSLAM_REFOCUS HCI_DATA_DIR"""
import os
import struct
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import check, finish  # noqa: E402

tool, data = sys.argv[1], sys.argv[2]

def run(args):
    return subprocess.run([tool] + args, capture_output=True, text=True, timeout=300)

camchain = os.path.join(data, "camchain.yaml")
views = [os.path.join(data, "input_Cam%03d.png" % c) for c in range(36, 45)]

with tempfile.TemporaryDirectory() as tmp:
    out = os.path.join(tmp, "out")
    r = run(["--camchain", camchain, "--images"] + views[3:6] +
            ["--cameras", "3,4,5", "--backend", "cpu", "--out", out])
    check(r.returncode == 0, "a 3-view run exits 0: " + r.stderr[-400:])
    for name in ("disparity.pfm", "depth.pfm", "depth_mm.png", "refocused.png", "reference.png",
                 "unseen.png", "support_points.png", "static_mask_cam4.png", "summary.txt"):
        check(os.path.isfile(os.path.join(out, name)), "writes " + name)
    if os.path.isfile(os.path.join(out, "disparity.pfm")):
        raw = open(os.path.join(out, "disparity.pfm"), "rb").read()
        parts = raw.split(b"\n", 3)
        w, h = (int(v) for v in parts[1].split())
        scale = float(parts[2])
        check(parts[0] == b"Pf" and (w, h) == (512, 512) and len(parts[3]) == 4 * w * h,
              "disparity.pfm is a 512x512 float PFM")
        values = struct.unpack(("<" if scale < 0 else ">") + "%df" % (w * h), parts[3])
        valid = sorted(v for v in values if v > 0)
        # HCI: our disparity is d_hci + 5 for the unit baseline, d_hci in -3.13 .. 2.69.
        check(len(valid) > 0.9 * w * h and 1.5 < valid[len(valid) // 2] < 8.0,
              "disparities valid and in the scene's range (median %s)" %
              (valid[len(valid) // 2] if valid else None))

    # --segment: the person network instead of mask files (the statue scene has nobody).
    seg_out = os.path.join(tmp, "seg")
    r = run(["--camchain", camchain, "--images"] + views[3:6] +
            ["--cameras", "3,4,5", "--backend", "cpu", "--segment", "--out", seg_out])
    check(r.returncode == 0, "--segment exits 0: " + r.stderr[-400:])
    for name in ("probability_cam3.png", "probability_cam4.png", "probability_cam5.png",
                 "refocused.png"):
        check(os.path.isfile(os.path.join(seg_out, name)), "--segment writes " + name)

    bad = [
        (["--camchain", camchain, "--images"] + views[3:6] +
         ["--masks", "-", "-", "-", "--segment", "--out", out], "--segment"),
        (["--camchain", os.path.join(tmp, "nope.yaml"), "--images"] + views[3:6] + ["--out", out],
         "nope.yaml"),
        (["--camchain", camchain, "--images"] + views[3:5] + ["--cameras", "3,4,5", "--out", out],
         "--images"),
        (["--camchain", camchain, "--images"] + views[3:6] + ["--cameras", "3,4,12", "--out", out],
         "12"),
        (["--camchain", camchain, "--images", views[3], os.path.join(tmp, "missing.png"), views[5],
          "--cameras", "3,4,5", "--out", out], "missing.png"),
        (["--camchain", camchain, "--images"] + views[3:6] + ["--cameras", "3,4,5", "--backend",
                                                               "cuda", "--out", out], "--backend"),
    ]
    cfg = os.path.join(tmp, "bad.yaml")
    with open(cfg, "w") as f:
        f.write("depth: {disp_stepp: 1}\n")
    bad.append((["--camchain", camchain, "--images"] + views[3:6] +
                ["--cameras", "3,4,5", "--config", cfg, "--out", out], "disp_stepp"))
    for args, needle in bad:
        r = run(args)
        check(r.returncode == 2 and needle in r.stderr,
              "exit 2 naming %s (got %d: %s)" % (needle, r.returncode, r.stderr.strip()[-200:]))

finish()
