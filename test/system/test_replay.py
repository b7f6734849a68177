#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""lfslamd record and replay, with the bus written to log files (no network): a live run on the
simulated array with lcm.publish_raw records every snapshot's raw frames; driver.kind replay on
that log reproduces the live run's outputs (reference and refocused images, depth maps, poses,
snapshot statuses) byte for byte, at either pace; recordings that cannot be replayed fail with
the file and the reason (exit 2, --check-config too); a truncated or corrupt log is counted and
reported, and what came before it is replayed; a dataset folder replays as well.

Usage: test_replay.py LFSLAMD LFSLAM_SIM GENERATED_PYTHON_DIR"""
import os
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import check, finish, read_log, run_timed  # noqa: E402

lfslamd, lfslam_sim, gen = sys.argv[1], sys.argv[2], sys.argv[3]
sys.path.insert(0, gen)
from lfslam_lcmtypes.lfslam.raw_snapshot_t import raw_snapshot_t  # noqa: E402
from lfslam_lcmtypes.lfslam.raw_frame_t import raw_frame_t  # noqa: E402
from lfslam_lcmtypes.lfslam.health_t import health_t  # noqa: E402

N = 8  # snapshots of the live run
SIM = """preset: B
array: {width: 240, height: 180, fx: 297, fy: 297}
room: {texel: 0.012}
"""
# Outputs a replay must reproduce exactly. Raw images and float depth, so that equal bytes mean
# equal pixels; utime and metadata come from the recorded trigger times, so they match too.
COMPARED = ("LFSLAM_REFERENCE", "LFSLAM_REFOCUSED", "LFSLAM_DEPTH", "LFSLAM_POSE", "LFSLAM_SNAPSHOT")


def by_channel(path):
    out = {}
    for e in read_log(path):
        out.setdefault(e.channel, []).append(e.data)
    return out


def run(args, timeout=300):
    return run_timed([lfslamd] + args, timeout)


with tempfile.TemporaryDirectory() as tmp:
    sim = os.path.join(tmp, "sim.yaml")
    with open(sim, "w") as f:
        f.write(SIM)
    live_log = os.path.join(tmp, "live.lcmlog")
    cfg = os.path.join(tmp, "lfslamd.yaml")
    with open(cfg, "w") as f:
        f.write("driver: {kind: sim, sim_config: %s}\n" % sim)
        # Unpaced, and a first-in-first-out ring buffer that holds the whole run: the live
        # pipeline drops nothing, so its tracker sees the same snapshots as the replay's.
        f.write("trigger: {rate_hz: 10, realtime: false}\n")
        f.write("pipeline: {queue_capacity: %d, overflow: drop_oldest}\n" % (N + 2))
        f.write('lcm: {url: "file://%s?mode=w", image_encoding: raw, depth_encoding: float32, '
                'publish_raw: true}\n' % live_log)

    def replay(source, out, *extra):
        return ["--config", cfg, "--set", "driver.kind=replay", "--set", "driver.replay.source=" + source,
                "--set", "lcm.url=file://%s?mode=w" % out, "--set", "lcm.publish_raw=false"] + list(extra)

    # --- the live run, recorded with its raw snapshots -----------------------------------------
    r = run(["--config", cfg, "--max-snapshots", str(N)])
    print("live run: %.1f s" % r.wall_s)
    check(r.returncode == 0, "live run exits 0: " + r.stderr[-500:])
    check("dropped (ring buffer) 0" in r.stdout and "processed           %d" % N in r.stdout,
          "the live run processes every snapshot: " + r.stdout)
    live = by_channel(live_log)
    raws = [raw_snapshot_t.decode(d) for d in live.get("LFSLAM_RAW", [])]
    check([m.seq for m in raws] == list(range(N)), "one raw snapshot per snapshot, in order")
    if raws:
        m = raws[0]
        fr = m.frames[0]
        check(m.ncameras == 5 and all(f.camera == k for k, f in enumerate(m.frames)),
              "raw snapshot: 5 frames in array order")
        check(fr.width == 240 and fr.height == 180 and fr.pixelformat == raw_frame_t.PIXEL_FORMAT_BGR
              and fr.size == 240 * 180 * 3 and len(fr.data) == fr.size,
              "raw frame: uncompressed BGR 240x180")
        check(all(f.mask_width == 240 and f.mask_height == 180 and f.mask_size == 240 * 180 for f in m.frames),
              "raw frames carry the simulator's person masks")
        # utime on the epoch (bot_core), the trigger time on CLOCK_MONOTONIC: both near now.
        now_us, mono_ns = time.time() * 1e6, time.clock_gettime_ns(time.CLOCK_MONOTONIC)
        check(0 < mono_ns - m.trigger_time_ns < 600e9 and m.assembled_ns >= m.trigger_time_ns and
              0 < now_us - m.utime < 600e6, "raw snapshot times: utime %d on the epoch, trigger %d "
              "and assembled %d on CLOCK_MONOTONIC" % (m.utime, m.trigger_time_ns, m.assembled_ns))
    for ch in COMPARED:
        check(len(live.get(ch, [])) == N, "live %s: %d messages" % (ch, len(live.get(ch, []))))

    # --- replays reproduce the live outputs byte for byte ---------------------------------------
    for pace in ("fast", "original"):
        out = os.path.join(tmp, "replay-%s.lcmlog" % pace)
        r = run(replay(live_log, out, "--set", "driver.replay.pace=" + pace))
        print("replay, pace %s: %.1f s" % (pace, r.wall_s))
        check(r.returncode == 0, "replay (%s) exits 0 at the end of the log: %s" % (pace, r.stderr[-500:]))
        check("LCM log %s, channel LFSLAM_RAW: %d snapshots" % (live_log, N) in r.stdout and
              "malformed 0" in r.stdout and "processed           %d" % N in r.stdout and
              "dropped (ring buffer) 0" in r.stdout, "replay (%s) summary: %s" % (pace, r.stdout))
        rep = by_channel(out)
        for ch in COMPARED:
            same = rep.get(ch, []) == live.get(ch, [])
            check(same, "replay (%s) %s identical to the live run's (%d vs %d messages)" %
                  (pace, ch, len(rep.get(ch, [])), len(live.get(ch, []))))
        check("LFSLAM_RAW" not in rep and "LFSLAM_TRIGGER" not in rep, "a replay has no trigger")
        health = health_t.decode(rep["LFSLAM_HEALTH"][-1]) if rep.get("LFSLAM_HEALTH") else None
        check(health is not None and health.snapshots == N and health.complete == N and
              health.processed == N and health.errors == 0, "replay health counts the snapshots")

    # --- pacing: a recording at 1 Hz, so that even a slow machine replays it faster unpaced ----
    sparse_log = os.path.join(tmp, "sparse.lcmlog")
    r = run(["--config", cfg, "--max-snapshots", "4", "--set", "trigger.rate_hz=1",
             "--set", "lcm.url=file://%s?mode=w" % sparse_log])
    check(r.returncode == 0, "the 1 Hz recording exits 0: " + r.stderr[-300:])
    recorded = [raw_snapshot_t.decode(d).trigger_time_ns for d in by_channel(sparse_log).get("LFSLAM_RAW", [])]
    check(len(recorded) == 4, "4 raw snapshots recorded at 1 Hz: %d" % len(recorded))
    published = {}
    for pace in ("original", "fast"):
        out = os.path.join(tmp, "sparse-%s.lcmlog" % pace)
        r = run(replay(sparse_log, out, "--set", "driver.replay.pace=" + pace))
        check(r.returncode == 0, "sparse replay (%s) exits 0: %s" % (pace, r.stderr[-300:]))
        # The log's own event stamps: when each snapshot's status was written.
        published[pace] = [e.utime for e in read_log(out) if e.channel == "LFSLAM_SNAPSHOT"]
    if len(recorded) == 4 and all(len(p) == 4 for p in published.values()):
        offsets = [(t - recorded[0]) / 1e9 for t in recorded]
        def lag(pace):  # how far each snapshot came out after the first, in seconds
            return [(u - published[pace][0]) / 1e6 for u in published[pace]]
        print("1 Hz replay: recorded %s s, published after original %s, fast %s" %
              tuple(["%.2f" % x for x in v] for v in (offsets, lag("original"), lag("fast"))))
        check(all(l >= o - 0.02 for l, o in zip(lag("original"), offsets)),
              "pace original publishes no snapshot before its recorded offset: %s vs %s" %
              (lag("original"), offsets))
        check(lag("fast")[-1] < offsets[-1] - 0.5,
              "pace fast does not wait for the recorded spacing: the last after %.2f s of %.0f" %
              (lag("fast")[-1], offsets[-1]))
    else:
        check(False, "sparse replays published every snapshot: %s" % {p: len(v) for p, v in published.items()})

    # --- recordings that cannot be replayed: file and reason, exit 2 ----------------------------
    garbage = os.path.join(tmp, "garbage.lcmlog")
    with open(garbage, "w") as f:
        f.write("this is not an LCM log\n" * 10)
    empty = os.path.join(tmp, "empty.lcmlog")
    open(empty, "w").close()
    sim3 = os.path.join(tmp, "sim3.yaml")
    with open(sim3, "w") as f:
        f.write(SIM.replace("fy: 297}", "fy: 297, cameras: 3}"))
    sim_small = os.path.join(tmp, "sim_small.yaml")
    with open(sim_small, "w") as f:
        f.write(SIM.replace("width: 240, height: 180", "width: 200, height: 150"))
    no_raw = os.path.join(tmp, "replay-fast.lcmlog")  # the replay's own output: no RAW channel
    missing = os.path.join(tmp, "missing.lcmlog")
    errors = [
        ([missing], missing, "no such file"),
        ([garbage], garbage, "not an LCM log"),
        ([empty], empty, "not an LCM log"),
        ([tmp], tmp, "dataset"),  # a folder that is no dataset
        ([live_log, "--set", "driver.replay.channel=NOPE"], "NOPE", "the log's channels: LFSLAM_DEPTH"),
        ([no_raw], "lcm.publish_raw: true", "no raw snapshot on channel LFSLAM_RAW"),
        ([live_log, "--set", "driver.sim_config=" + sim3], live_log, "5 cameras, but the calibration has 3"),
        ([live_log, "--set", "driver.sim_config=" + sim_small], live_log,
         "image is 240x180, but the calibration's is 200x150"),
    ]
    for source_args, named, reason in errors:
        args = replay(source_args[0], os.path.join(tmp, "err.lcmlog"), *source_args[1:])
        for mode in ("--check-config", "--config"):
            a = list(args)
            a[0] = mode
            r = run(a + (["--max-snapshots", "1"] if mode == "--config" else []))
            check(r.returncode == 2 and named in r.stderr and reason in r.stderr and
                  "driver.replay.source" in r.stderr,
                  "%s: %s fails naming it (%s): %d %s" % (mode, named, reason, r.returncode, r.stderr.strip()[-300:]))
    r = run(["--check-config", cfg] + replay(live_log, os.path.join(tmp, "x.lcmlog"))[2:])
    check(r.returncode == 0, "--check-config accepts a good replay: " + r.stderr)
    # A robot's config replays as it is: its GPIO trigger is not opened.
    gpio = ["--set", "trigger.source=gpio", "--set", "trigger.gpio.chip=lfslam-no-such-chip",
            "--set", "trigger.gpio.line=3", "--set", "trigger.realtime=true"]
    r = run(replay(live_log, os.path.join(tmp, "gpio.lcmlog"), "--set", "driver.replay.pace=fast",
                   "--max-snapshots", "1") + gpio)
    check(r.returncode == 0 and "processed           1" in r.stdout,
          "a replay with a gpio trigger config opens no line: %d %s" % (r.returncode, r.stderr[-300:]))
    for sets, key, reason in (
            (["driver.kind=replay"], "driver.replay.source", "needs the recording"),
            (["driver.kind=replay", "driver.replay.source=" + live_log, "driver.replay.pace=slow"],
             "driver.replay.pace", "one of"),
):
        a = ["--check-config", cfg]
        for s in sets:
            a += ["--set", s]
        r = run(a)
        check(r.returncode == 2 and key in r.stderr and reason in r.stderr,
              "%s rejected: %s" % (key, r.stderr.strip()))

    # --- a truncated log: what came before the cut replays, the cut is counted ------------------
    events = read_log(live_log)
    raw_at = [e.data_offset for e in events if e.channel == "LFSLAM_RAW"]
    cut = os.path.join(tmp, "cut.lcmlog")
    with open(live_log, "rb") as f:
        data = f.read()
    with open(cut, "wb") as f:
        f.write(data[:raw_at[3] + 1000])  # inside the 4th raw snapshot's data
    out = os.path.join(tmp, "replay-cut.lcmlog")
    r = run(replay(cut, out, "--set", "driver.replay.pace=fast"))
    check(r.returncode == 0 and "3 snapshots" in r.stdout and "malformed 1 (truncated)" in r.stdout and
          "the log ends inside an event" in r.stdout and "processed           3" in r.stdout,
          "a truncated log: 3 snapshots replayed, the cut counted: %d %s %s" %
          (r.returncode, r.stdout[-600:], r.stderr[-300:]))
    check("malformed event(s) skipped" in r.stderr, "the log says so: " + r.stderr[-300:])
    rep = by_channel(out)
    check(rep.get("LFSLAM_REFOCUSED") == live["LFSLAM_REFOCUSED"][:3], "the 3 snapshots as in the live run")
    health = health_t.decode(rep["LFSLAM_HEALTH"][-1]) if rep.get("LFSLAM_HEALTH") else None
    check(health is not None and health.errors == 1 and "truncated" in health.last_error,
          "health reports the truncated log: %s" % (health.last_error if health else None))
    # Cut inside an event header, an event whose header claims more than the file has (its data
    # length, 4 bytes before the channel name LFSLAM_RAW), and one with a channel length of 0.
    for name, body, what in (("cut-header", data[:raw_at[2] - 30], "inside an event header"),
                             ("bad-length", data[:raw_at[1] - 14] + b"\x7f\xff\xff\xff" + data[raw_at[1] - 10:],
                              "the log ends inside an event"),
                             ("bad-channel-length", data[:raw_at[1] - 18] + b"\0\0\0\0" + data[raw_at[1] - 14:],
                              "impossible lengths")):
        path = os.path.join(tmp, name + ".lcmlog")
        with open(path, "wb") as f:
            f.write(body)
        r = run(replay(path, os.path.join(tmp, "o.lcmlog"), "--set", "driver.replay.pace=fast"))
        check(r.returncode == 0 and "malformed 1 (truncated)" in r.stdout and what in r.stdout,
              "%s: counted and reported: %d %s %s" % (name, r.returncode, r.stdout[-400:], r.stderr[-300:]))
    # A corrupt raw snapshot inside the log (its fingerprint): skipped and counted, the rest replays.
    bad = bytearray(data)
    bad[raw_at[2]] ^= 0xFF
    path = os.path.join(tmp, "corrupt.lcmlog")
    with open(path, "wb") as f:
        f.write(bytes(bad))
    r = run(replay(path, os.path.join(tmp, "o.lcmlog"), "--set", "driver.replay.pace=fast",
                   "--max-snapshots", "4"))  # seq 0, 1, 3, 4
    check(r.returncode == 0 and "4 snapshots" in r.stdout and "malformed 1," in r.stdout and
          "fingerprint differs" in r.stdout, "a corrupt event is skipped and counted: %d %s" %
          (r.returncode, r.stdout[-400:]))

    # --- a dataset folder in the simulator's layout ---------------------------------------------
    ds = os.path.join(tmp, "dataset")
    s = subprocess.run([lfslam_sim, "simulate", "--config", sim, "--snapshots", "3", "--out", ds],
                       capture_output=True, text=True, timeout=300)
    check(s.returncode == 0, "lfslam-sim writes a dataset: " + s.stderr[-300:])
    out = os.path.join(tmp, "replay-dataset.lcmlog")
    r = run(replay(ds, out, "--set", "driver.replay.pace=fast"))
    rep = by_channel(out)
    check(r.returncode == 0 and "dataset %s: 3 snapshots" % ds in r.stdout and
          "processed           3" in r.stdout and "errors              0" in r.stdout,
          "a dataset replays with its masks (segmentation ground_truth): %d %s %s" %
          (r.returncode, r.stdout[-500:], r.stderr[-300:]))
    check(len(rep.get("LFSLAM_REFOCUSED", [])) == 3 and len(rep.get("LFSLAM_DEPTH", [])) == 3,
          "the dataset's snapshots are refocused")
    shutil.rmtree(ds, ignore_errors=True)

finish()
