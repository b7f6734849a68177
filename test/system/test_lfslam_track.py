#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""lfslam-track end to end: a small simulated dataset (lfslam-sim), the tracker under the lfslam
and raw front-ends, lfslam-eval's ATE against the dataset's ground truth, and user errors.
Usage: test_lfslam_track.py LFSLAM_SIM LFSLAM_TRACK LFSLAM_EVAL"""
import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import check, finish  # noqa: E402

sim, track, evaluate = sys.argv[1:4]

def run(args):
    return subprocess.run(args, capture_output=True, text=True, timeout=600)

with tempfile.TemporaryDirectory() as tmp:
    config = os.path.join(tmp, "sim.yaml")
    with open(config, "w") as f:
        # Quarter size, so that the test takes seconds: preset B's path and people.
        f.write("preset: B\narray: {width: 360, height: 270, fx: 445, fy: 445}\n"
                "room: {texel: 0.008}\n")
    data = os.path.join(tmp, "data")
    r = run([sim, "simulate", "--config", config, "--snapshots", "30", "--out", data])
    check(r.returncode == 0, "lfslam-sim simulate: " + r.stderr[-300:])
    for front_end in ("lfslam", "raw"):
        est = os.path.join(tmp, front_end + ".txt")
        r = run([track, "--dataset", data, "--out", est, "--input", front_end])
        check(r.returncode == 0, "lfslam-track --input %s exits 0: %s" % (front_end, r.stderr[-300:]))
        check("lost" not in r.stdout, "no tracking loss with --input %s: %s" % (front_end, r.stdout))
        lines = [l for l in open(est).read().splitlines() if l and not l.startswith("#")] \
            if os.path.exists(est) else []
        check(len(lines) == 30 and all(len(l.split()) == 8 for l in lines),
              "one TUM pose per snapshot (%d)" % len(lines))
        figures = os.path.join(tmp, front_end + ".json")
        r = run([evaluate, "--gt", os.path.join(data, "groundtruth.txt"), "--est", est,
                 "--json", figures])
        check(r.returncode == 0, "lfslam-eval exits 0: " + r.stderr[-300:])
        if os.path.exists(figures):
            ate = json.load(open(figures))["ate_m"]["rmse"]
            print("%s: ATE rmse %.4f m over 30 snapshots" % (front_end, ate))
            check(ate < 0.05, "%s: ATE %.4f m below 5 cm on a short path" % (front_end, ate))

    # fused: the segmenter with the memory and the tracker's poses, through the pipeline lfslamd
    # holds (the network's model is installed by tools/setup).
    est = os.path.join(tmp, "fused.txt")
    figures = os.path.join(tmp, "fused-summary.json")
    r = run([track, "--dataset", data, "--out", est, "--segmentation", "fused", "--summary", figures])
    check(r.returncode == 0, "lfslam-track --segmentation fused exits 0: " + r.stderr[-300:])
    check("segmentation fused" in r.stdout, "the summary names fused: " + r.stdout[-300:])
    summary = json.load(open(figures)) if os.path.exists(figures) else {}
    check(summary.get("snapshots") == 30 and summary.get("tracked") == 30,
          "fused: 30 snapshots tracked: %s" % summary)
    ev = os.path.join(tmp, "fused-ate.json")
    r = run([evaluate, "--gt", os.path.join(data, "groundtruth.txt"), "--est", est, "--json", ev])
    if r.returncode == 0 and os.path.exists(ev):
        ate = json.load(open(ev))["ate_m"]["rmse"]
        print("fused: ATE rmse %.4f m over 30 snapshots" % ate)
        check(ate < 0.05, "fused: ATE %.4f m below 5 cm on a short path" % ate)
    else:
        check(False, "lfslam-eval on fused: " + r.stderr[-300:])

    # The cache: a second run reads the front-end's outputs back and tracks them the same; the
    # peer (RgbdOdometry) on the cached lfslam inputs; the map trajectory and the summary.
    cache = os.path.join(tmp, "cache")
    outputs = {}
    for name, extra in (("first", []), ("cached", ["--seed", "7"]),
                        ("peer", ["--tracker", "rgbd-odometry"])):
        est = os.path.join(tmp, name + ".txt")
        args = [track, "--dataset", data, "--out", est, "--cache", cache, "--summary",
                est + ".json"] + extra
        if name != "peer":
            args += ["--map-out", est + ".map"]
        r = run(args)
        check(r.returncode == 0, "lfslam-track %s exits 0: %s" % (name, r.stderr[-300:]))
        outputs[name] = [l for l in open(est).read().splitlines() if not l.startswith("#")] \
            if os.path.exists(est) else []
        summary = json.load(open(est + ".json")) if os.path.exists(est + ".json") else {}
        check(summary.get("snapshots") == 30 and summary.get("losses") == 0,
              "%s: summary of 30 snapshots, no loss: %s" % (name, summary))
        check(summary.get("cached") == (0 if name == "first" else 30),
              "%s: %s snapshots from the cache" % (name, summary.get("cached")))
        off = sum(c for state, c in summary.get("states", {}).items() if state != "tracking")
        check(len(summary.get("not_tracking", [None])) == off and all(
            s != "tracking" for _, s in summary.get("not_tracking", [])),
              "%s: the snapshots not tracked are listed: %s" % (name, summary))
        check(len(summary.get("loops_closed_at", [None])) == summary.get("loops_closed", 0),
              "%s: each closed loop has its snapshot: %s" % (name, summary))
        if name != "peer":
            check(os.path.exists(est + ".map") and len(
                [l for l in open(est + ".map") if not l.startswith("#")]) == 30,
                  "%s: a map trajectory of 30 poses" % name)
    check(outputs["first"] == outputs["cached"] and len(outputs["first"]) == 30,
          "tracking the cached front-end outputs gives the same trajectory")
    r = run([evaluate, "--gt", os.path.join(data, "groundtruth.txt"), "--est",
             os.path.join(tmp, "peer.txt"), "--json", os.path.join(tmp, "peer.json")])
    if r.returncode == 0:
        ate = json.load(open(os.path.join(tmp, "peer.json")))["ate_m"]["rmse"]
        print("rgbd-odometry: ATE rmse %.4f m over 30 snapshots" % ate)
        check(ate < 0.05, "rgbd-odometry: ATE %.4f m below 5 cm" % ate)
    else:
        check(False, "lfslam-eval on the peer: " + r.stderr[-300:])

    for args, needle in (([track, "--dataset", os.path.join(tmp, "none"), "--out",
                           os.path.join(tmp, "x.txt")], "none"),
                         ([track, "--dataset", data], "--out"),
                         ([track, "--dataset", data, "--out", os.path.join(tmp, "x.txt"),
                           "--input", "magic"], "--input"),
                         ([track, "--dataset", data, "--out", os.path.join(tmp, "x.txt"),
                           "--tracker", "magic"], "--tracker"),
                         ([track, "--dataset", data, "--out", os.path.join(tmp, "x.txt"),
                           "--tracker", "rgbd-odometry", "--map-out", "m.txt"], "--map-out"),
                         ([track, "--dataset", data, "--out", os.path.join(tmp, "x.txt"),
                           "--seed", "7x"], "--seed: expected a whole number >= 0, got '7x'"),
                         ([track, "--dataset", data, "--out", os.path.join(tmp, "x.txt"),
                           "--snapshots=-1"], "--snapshots: expected a whole number >= 0, got '-1'"),
                         ([track, "--dataset", data, "--out", os.path.join(tmp, "x.txt"),
                           "--segmentation", "fused", "--cache", cache], "no --cache"),
                         ([track, "--dataset", data, "--out", os.path.join(tmp, "x.txt"),
                           "--segmentation", "fused", "--input", "raw"], "--input lfslam")):
        r = run(args)
        check(r.returncode == 2 and needle in r.stderr,
              "exit 2 naming %s: %d %s" % (needle, r.returncode, r.stderr.strip()[:200]))

finish()
