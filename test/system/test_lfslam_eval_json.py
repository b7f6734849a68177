#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""lfslam-eval --json is JSON whatever the file names hold: a trajectory whose path has a quote,
a backslash and a tab (legal in a Linux file name) must come back as the same string, with the
figures as numbers and a figure that cannot be computed as null.

Usage: test_lfslam_eval_json.py LFSLAM_EVAL DATA_DIR"""
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import check, finish  # noqa: E402

binary, data = sys.argv[1], sys.argv[2]
with tempfile.TemporaryDirectory() as tmp:
    odd = os.path.join(tmp, 'a "quoted"\\ and\ttabbed')
    os.mkdir(odd)
    gt, est = os.path.join(odd, "gt.txt"), os.path.join(odd, "est.txt")
    shutil.copy(os.path.join(data, "sim_preset_A_groundtruth.txt"), gt)
    with open(gt) as src, open(est, "w") as dst:  # the truth, 1 cm off in x: an ATE of 0.01 m
        for line in src:
            f = line.split()
            if line.startswith("#") or len(f) != 8:
                dst.write(line)
            else:
                dst.write(" ".join([f[0], "%.9f" % (float(f[1]) + 0.01)] + f[2:]) + "\n")
    out = os.path.join(tmp, "eval.json")
    r = subprocess.run([binary, "--gt", gt, "--est", est, "--align", "none", "--json", out],
                       capture_output=True,
                       text=True, timeout=60)
    check(r.returncode == 0, "lfslam-eval exits 0: " + r.stderr[-300:])
    try:
        doc = json.load(open(out))
    except (OSError, ValueError) as e:
        doc = {}
        check(False, "the output parses as JSON: %s" % e)
    check(doc.get("gt") == gt and doc.get("est") == est, "the paths come back as they were: %r" % doc.get("gt"))
    rmse = (doc.get("ate_m") or {}).get("rmse")
    check(isinstance(rmse, float) and math.isfinite(rmse) and abs(rmse - 0.01) < 1e-6,
          "ATE is a number, 0.01 m: %s" % doc.get("ate_m"))
    check(doc.get("matched", 0) > 0, "poses matched: %s" % doc.get("matched"))
finish()
