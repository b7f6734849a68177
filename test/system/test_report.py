#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""tools/lfslam-report on a real recording: lfslamd on the simulated array with the bus written
to a log file (lcm.url file://, no network), a one-slot ring buffer and a camera that drops
frames, so that the report has drops of both kinds to show. The report's PNG must decode to
the documented size; its --json figures must equal an independent count of the log (test/
checks.read_log, not tools/lcmlog.py) and tools/lcmlog-summary's, and its drops the last health
message's counters; its trajectory error lfslam-eval's. Bad inputs exit 2 naming the file and the reason; a truncated or corrupt
log still gives a report, with the problem and its byte offset.

Usage: test_report.py LFSLAMD LFSLAM_EVAL TOOLS_DIR GENERATED_PYTHON_DIR"""
import json
import math
import os
import statistics
import struct
import subprocess
import sys
import tempfile
import time
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import check, finish, read_log, run_timed  # noqa: E402

lfslamd, lfslam_eval, tools, gen = sys.argv[1:5]
report = os.path.join(tools, "lfslam-report")
sys.path.insert(0, gen)
from lfslam_lcmtypes.lfslam.health_t import health_t  # noqa: E402
from lfslam_lcmtypes.lfslam.snapshot_status_t import snapshot_status_t  # noqa: E402
from lfslam_lcmtypes.lfslam.stage_timings_t import stage_timings_t  # noqa: E402

N = 30
SIM = """preset: B
array: {width: 240, height: 180, fx: 297, fy: 297}
room: {texel: 0.012}
"""
WIDTH, HEIGHT = 1400, 1200  # tools/lfslam-report: 3 x 2 panels of 7 x 4 in at 100 dpi


def png_size(path):
    """(width, height) from a PNG's IHDR, after checking the signature and the chunk's CRC."""
    with open(path, "rb") as f:
        head = f.read(33)
    if len(head) < 33 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    if zlib.crc32(head[12:29]) != struct.unpack(">I", head[29:33])[0]:
        return None
    return struct.unpack(">II", head[16:24])


def run_report(log, *extra):
    return run_timed([report, log] + list(extra), timeout=120)


with tempfile.TemporaryDirectory() as tmp:
    sim = os.path.join(tmp, "sim.yaml")
    with open(sim, "w") as f:
        f.write(SIM)
    log = os.path.join(tmp, "run.lcmlog")
    gt = os.path.join(tmp, "groundtruth.txt")
    est = os.path.join(tmp, "trajectory.txt")
    cfg = os.path.join(tmp, "lfslamd.yaml")
    with open(cfg, "w") as f:
        # Camera 2 drops a fifth of its frames: incomplete snapshots (missing, id_gap). Paced at
        # 20 Hz into a ring buffer of one: the pipeline falls behind and the ring buffer drops.
        f.write("driver: {kind: sim, sim_config: %s, faults: [{camera: 2, drop: 0.2}]}\n" % sim)
        f.write("trigger: {rate_hz: 20, realtime: true}\n")
        f.write("pipeline: {queue_capacity: 1}\n")
        f.write("tracking: {groundtruth: %s, trajectory: %s}\n" % (gt, est))
        f.write('lcm: {url: "file://%s?mode=w", image_encoding: jpeg}\n' % log)
    t0 = time.monotonic()
    r = subprocess.run([lfslamd, "--config", cfg, "--max-snapshots", str(N)], capture_output=True,
                       text=True, timeout=120)
    print("recording: %.1f s" % (time.monotonic() - t0))
    check(r.returncode == 0, "lfslamd exits 0: " + r.stderr[-500:])
    events = read_log(log)
    counts = {}
    for e in events:
        counts[e.channel] = counts.get(e.channel, 0) + 1
    healths = [health_t.decode(e.data) for e in events if e.channel == "LFSLAM_HEALTH"]
    statuses = [snapshot_status_t.decode(e.data) for e in events if e.channel == "LFSLAM_SNAPSHOT"]
    timings = [stage_timings_t.decode(e.data) for e in events if e.channel == "LFSLAM_TIMINGS"]
    last = healths[-1] if healths else None
    check(last is not None and last.snapshots == N, "the recording ends with the run's health")
    if last is None:
        finish()
    print("recorded: %s; snapshots %d, incomplete %d, dropped %d, processed %d" %
          (counts, last.snapshots, last.incomplete, last.dropped_by_ring_buffer, last.processed))
    # Otherwise the drop figures below would compare zeros.
    check(last.incomplete > 0 and last.dropped_by_ring_buffer > 0,
          "the run has incomplete snapshots and ring-buffer drops to report")

    # --- the report ------------------------------------------------------------------------------
    png, js = os.path.join(tmp, "report.png"), os.path.join(tmp, "report.json")
    r = run_report(log, "--out", png, "--json", js, "--gt", gt)
    print("report: %.2f s, %d bytes" % (r.wall_s, os.path.getsize(png) if os.path.exists(png) else 0))
    check(r.returncode == 0 and r.stderr == "", "the report exits 0 quietly: " + r.stderr[-800:])
    check(os.path.exists(png) and png_size(png) == (WIDTH, HEIGHT),
          "a PNG of %dx%d: %s" % (WIDTH, HEIGHT, png_size(png) if os.path.exists(png) else "none"))
    check(os.path.exists(png) and os.path.getsize(png) > 50000,
          "the PNG has six panels of plots in it, not an empty canvas (%d bytes)" %
          (os.path.getsize(png) if os.path.exists(png) else 0))
    fig = json.load(open(js)) if os.path.exists(js) else {}
    check({k: v["messages"] for k, v in fig.get("channels", {}).items()} == counts,
          "messages per channel equal an independent count of the log")
    check(fig.get("events") == len(events) and fig.get("log_problem") is None,
          "every event read, no problem reported")
    summary = subprocess.run([os.path.join(tools, "lcmlog-summary"), log], capture_output=True,
                             text=True)
    listed = {}
    for line in summary.stdout.splitlines()[1:]:
        f = line.split()
        listed[f[0]] = int(f[1])
    check(summary.returncode == 0 and listed == counts, "tools/lcmlog-summary counts the same: " +
          summary.stdout + summary.stderr)
    h = fig.get("health") or {}
    check(h.get("drops") == {"ring_buffer": last.dropped_by_ring_buffer, "incomplete": last.incomplete},
          "drops by cause are the last health message's: %s" % h.get("drops"))
    check(h.get("frame_problems") == dict(zip(last.cause, last.cause_count)) and
          sum(h["frame_problems"].values()) > 0,
          "frames per problem are the last health message's: %s" % h.get("frame_problems"))
    check(h.get("processed") == last.processed and h.get("snapshots") == N, "processed and snapshots")
    s = fig.get("snapshot_status") or {}
    # lcmtypes/lfslam_camera_frame_status_t.lcm: PROBLEM_* bit numbers.
    bits = {"missing": 1, "late": 2, "bad_status": 3, "id_gap": 4, "timestamp": 5}
    check(s.get("snapshots") == len(statuses) and
          s.get("incomplete") == sum(1 for m in statuses if not m.complete) > 0 and
          s.get("snapshots_with_problem") ==
          {k: sum(1 for m in statuses if m.problems & (1 << b)) for k, b in bits.items()},
          "the snapshot statuses counted per problem: %s" % s)
    t = fig.get("timings") or {}
    check(t.get("snapshots") == len(timings) == last.processed, "one timings message per processed snapshot")
    if timings:
        want = {st: round(statistics.median(m.ms[m.stage.index(st)] for m in timings), 3)
                for st in timings[0].stage}
        check(t.get("median_ms") == want and "dense" in want and "tracking" in want,
              "stage medians: %s" % t.get("median_ms"))
        lat = sorted(m.latency_ms for m in timings)
        p95 = round(lat[max(1, math.ceil(0.95 * len(lat))) - 1], 3)
        check(t.get("latency_p95_ms") == p95 and t.get("latency_p95_ms") >= t.get("latency_median_ms"),
              "latency p95 %s (want %s), median %s" % (t.get("latency_p95_ms"), p95, t.get("latency_median_ms")))
    tr = fig.get("trajectory") or {}
    check(tr.get("poses") == counts.get("LFSLAM_POSE") and tr.get("gt_matched") == tr.get("poses"),
          "every pose drawn and matched with its truth: %s" % tr)
    # The poses aligned onto the truth as lfslam-eval does it (se3), on the same poses written
    # by tracking.trajectory: the same ATE.
    ev = subprocess.run([lfslam_eval, "--gt", gt, "--est", est], capture_output=True, text=True)
    ate = [line.split("rmse")[1].split()[0] for line in ev.stdout.splitlines() if "ate (m" in line]
    check(ev.returncode == 0 and ate and tr.get("ate_rmse_m") is not None and
          abs(float(ate[0]) - tr["ate_rmse_m"]) < 1e-5,
          "the report's ATE is lfslam-eval's: %s vs %s" % (tr.get("ate_rmse_m"), ate))
    cams = fig.get("cameras") or []
    check(len(cams) == 5 and [c["frames"] for c in cams] == [c.frames for c in last.cameras],
          "the five cameras' health: %s" % cams)
    check("dropped by the ring buffer %d" % last.dropped_by_ring_buffer in r.stdout and
          all("%s %d" % kv in r.stdout for kv in zip(last.cause, last.cause_count) if kv[1]),
          "the text summary gives the drops: " + r.stdout)

    # --- a truncated log: still a report, the cut event named by its offset ----------------------
    data = open(log, "rb").read()
    cut_at = events[-1].offset
    truncated = os.path.join(tmp, "truncated.lcmlog")
    with open(truncated, "wb") as f:
        f.write(data[:cut_at + 40])
    r = run_report(truncated, "--out", os.path.join(tmp, "t.png"), "--json", os.path.join(tmp, "t.json"))
    tf = json.load(open(os.path.join(tmp, "t.json"))) if r.returncode == 0 else {}
    check(r.returncode == 0 and png_size(os.path.join(tmp, "t.png")) == (WIDTH, HEIGHT) and
          "truncated event" in r.stderr and "at byte %d" % cut_at in r.stderr and truncated in r.stderr,
          "a truncated log is reported with its offset and still gives a report: " + r.stderr)
    check(tf.get("events") == len(events) - 1 and (tf.get("log_problem") or {}).get("offset") == cut_at,
          "the truncated log's report has every whole event: %s" % tf.get("log_problem"))
    summary = subprocess.run([os.path.join(tools, "lcmlog-summary"), truncated], capture_output=True, text=True)
    check(summary.returncode == 0 and "truncated event" in summary.stdout and
          "at byte %d" % cut_at in summary.stdout, "lcmlog-summary reports the cut: " + summary.stdout)

    # A corrupt header in the middle: the events before it are reported on.
    middle = events[len(events) // 2].offset
    corrupt = os.path.join(tmp, "corrupt.lcmlog")
    with open(corrupt, "wb") as f:
        f.write(data[:middle] + b"\0\0\0\0" + data[middle + 4:])
    r = run_report(corrupt, "--out", os.path.join(tmp, "c.png"), "--json", os.path.join(tmp, "c.json"))
    cf = json.load(open(os.path.join(tmp, "c.json"))) if r.returncode == 0 else {}
    check(r.returncode == 0 and "bad sync word" in r.stderr and "at byte %d" % middle in r.stderr and
          cf.get("events") == len(events) // 2, "a corrupt event ends the log: " + r.stderr)

    # --- inputs that give no report: exit 2, the file and the reason -----------------------------
    garbage = os.path.join(tmp, "garbage.lcmlog")
    with open(garbage, "w") as f:
        f.write("this is not an LCM log\n" * 10)
    empty = os.path.join(tmp, "empty.lcmlog")
    open(empty, "w").close()
    foreign = os.path.join(tmp, "foreign.lcmlog")  # a valid log of someone else's messages
    with open(foreign, "wb") as f:
        for k in range(3):
            f.write(struct.pack(">IqqII", 0xEDA1DA01, k, 1000 * k, 5, 16) + b"OTHER" + bytes(16))
    missing = os.path.join(tmp, "missing.lcmlog")
    no_types = os.path.join(tmp, "no-types")
    cases = [
        ([missing], missing, "no such file"),
        ([tmp], tmp, "not a file"),
        ([garbage], garbage, "(not an LCM log) at byte 0"),
        ([empty], empty, "empty file, not an LCM log"),
        ([foreign], foreign, "no lfslam messages"),
        ([log, "--types", no_types], no_types, "no such directory"),
        ([log, "--types", tmp], tmp, "no lfslam_lcmtypes/lfslam/health_t.py"),
        ([log, "--gt", missing], missing, "--gt"),
        ([log, "--out", os.path.join(tmp, "no", "dir", "r.png")], os.path.join(tmp, "no", "dir"), "--out"),
    ]
    for args, named, reason in cases:
        out = os.path.join(tmp, "bad.png")
        r = run_report(*args, *([] if "--out" in args else ["--out", out]))
        check(r.returncode == 2 and named in r.stderr and reason in r.stderr and
              "Traceback" not in r.stderr,
              "%s: exit 2 naming %s and '%s': %d %s" % (" ".join(args[1:]) or "log", named, reason,
                                                       r.returncode, r.stderr.strip()))
    check(not os.path.exists(os.path.join(tmp, "bad.png")), "no PNG from a bad input")

finish()
