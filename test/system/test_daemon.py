#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""lfslamd end to end on the simulated array, with the bus written to a file (no network):
bad configs fail with file/key/reason, a run publishes every message type, systemd
notifications arrive at a socket this test owns, the watchdog stops being fed when the pipeline
stalls, and SIGTERM stops the daemon cleanly.

Usage: test_daemon.py LFSLAMD GENERATED_PYTHON_DIR"""
import os
import socket
import struct
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import check, finish, read_log  # noqa: E402

lfslamd, gen = sys.argv[1], sys.argv[2]
sys.path.insert(0, gen)
from lfslam_lcmtypes.bot_core.pose_t import pose_t  # noqa: E402
from lfslam_lcmtypes.lfslam.health_t import health_t  # noqa: E402
from lfslam_lcmtypes.lfslam.snapshot_status_t import snapshot_status_t  # noqa: E402
from lfslam_lcmtypes.lfslam.stage_timings_t import stage_timings_t  # noqa: E402
from lfslam_lcmtypes.bot_core.image_t import image_t  # noqa: E402

# A 5-camera Kalibr calibration (720x540) for the driver.kind aravis configs.
RADTAN5 = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "calibration",
                       "radtan5.yaml")
FIVE = "[{id: fake:A}, {id: fake:B}, {id: fake:C}, {id: fake:D}, {id: fake:E}]"


# A small, fast simulated array so that the test runs in seconds.
SIM = """preset: B
array: {width: 240, height: 180, fx: 297, fy: 297}
room: {texel: 0.012}
"""

def config(tmp, extra="", url=None, driver_extra=""):
    sim = os.path.join(tmp, "sim.yaml")
    with open(sim, "w") as f:
        f.write(SIM)
    log = os.path.join(tmp, "bus.lcmlog")
    path = os.path.join(tmp, "lfslamd.yaml")
    with open(path, "w") as f:
        f.write("driver: {kind: sim, sim_config: %s%s}\n" % (sim, driver_extra))
        f.write("trigger: {rate_hz: 10, realtime: false}\n")
        f.write('lcm: {url: "%s", image_encoding: jpeg}\n' % (url or ("file://%s?mode=w" % log)))
        f.write(extra)
    return path, log

def run(args, env=None, timeout=120):
    return subprocess.run([lfslamd] + args, capture_output=True, text=True, timeout=timeout, env=env)

with tempfile.TemporaryDirectory() as tmp:
    # --- configuration errors: message names file, key and reason; exit 2 --------------------
    bad_cases = [
        ("trigger: {rate_hz: -5}\n", "trigger.rate_hz", "must be in"),
        ("trigger: {rate_hz: fast}\n", "trigger.rate_hz", "expected a number"),
        ("pipeline: {mode: magic}\n", "pipeline.mode", "one of"),
        ("pipeline: {backend: cuda}\n", "pipeline.backend", "one of"),
        ("segmentation: {kind: magic}\n", "segmentation.kind", "one of"),
        ("segmentation: {threshold: 2}\n", "segmentation.threshold", "must be in"),
        ("segmentation: {kind: mask_files}\n", "segmentation.mask_folder", "needs a dataset"),
        ("segmentation: {dnn: {detector: yolo}}\n", "segmentation.dnn.detector", "one of"),
        ("segmentation: {dnn: {network_width: 250}}\n", "segmentation.dnn.network_width",
         "multiple of 16"),
        ("depth: {disp_max: 100, disp_min: 120}\n", "depth.disp_max", "larger than disp_min"),
        ("depth: {cost: mean}\n", "depth.cost", "one of"),
        ("depth: {sigmaa: 1}\n", "depth.sigmaa", "unknown key"),
        ("lcm: {urll: x}\n", "lcm.urll", "unknown key"),
        ("driver: {kind: lidar}\n", "driver.kind", "one of"),
        ("driver: {kind: aravis}\n", "driver.aravis.cameras", "needs the cameras"),
        ("sync: {late_after_periods: 3, deadline_periods: 2}\n", "sync.deadline_periods", "greater"),
        ("trigger: {rate_hz: 100}\n", "trigger.rate_hz", "simulated cameras' transfer"),
        ("trigger: {rate_hz: 40}\nsync: {late_after_periods: 0.3}\n", "trigger.rate_hz",
         "or raise sync.late_after_periods"),
        ("trigger: {source: software}\n", "trigger.source", "needs driver: aravis"),
        ("trigger: {source: free_run}\n", "trigger.source", "needs driver: aravis"),
        ("driver: {kind: aravis, calibration: %s, aravis: {cameras: %s, master_trigger: Line0}}\n"
         "trigger: {source: software}\n" % (RADTAN5, FIVE), "trigger.source",
         "does not match driver.aravis.master_trigger"),
        ("driver: {kind: aravis, calibration: %s, aravis: {cameras: %s, master_trigger: free_run}}\n" %
         (RADTAN5, FIVE), "trigger.source", "needs gpio, software or free_run"),
        ("trigger: {free_run: {margin_ms: -1}}\n", "trigger.free_run.margin_ms", "must be in"),
        ("sync: {silent_after_s: 0}\n", "sync.silent_after_s", "must be in"),
        ("driver: {kind: aravis, aravis: {cameras: [{id: fake:A}]}}\n", "driver.calibration",
         "needs the array's Kalibr camchain.yaml"),
        ("driver: {kind: aravis, calibration: /nonexistent.yaml, aravis: {cameras: [{id: fake:A}]}}\n",
         "driver.calibration", "/nonexistent.yaml"),
        ("driver: {kind: aravis, calibration: %s, aravis: {cameras: [{id: fake:A}]}}\n" % RADTAN5,
         "driver.calibration", "has 5 cameras, driver.aravis.cameras 1"),
        ("driver: {kind: aravis, calibration: %s, aravis: {width: 640, cameras: %s}}\n" %
         (RADTAN5, FIVE), "driver.calibration", "is 720x540"),
        ("driver: {calibration: %s}\n" % RADTAN5, "driver.calibration", "renders with its own"),
        ("trigger: {source: gpio}\n", "trigger.gpio.line", "needs the line"),
        ("trigger: {source: gpio, realtime: false, gpio: {line: 3}}\n", "trigger.realtime",
         "needs source fake"),
        ("trigger: {source: gpio, rate_hz: 400, gpio: {line: 3, pulse_width_us: 2500}}\n",
         "trigger.gpio.pulse_width_us", "shorter than the trigger period"),
        ("trigger: {gpio: {pulse_width_us: 0}}\n", "trigger.gpio.pulse_width_us", "must be in"),
        ("trigger: {gpio: {realtime_priority: 100}}\n", "trigger.gpio.realtime_priority",
         "must be in"),
        ("trigger: {gpio: {line: -2}}\n", "trigger.gpio.line", "must be >= 0"),
        ("trigger: {gpio: {chip: ''}}\n", "trigger.gpio.chip", "must name a chip"),
        ("trigger: {gpio: {active_low: maybe}}\n", "trigger.gpio.active_low", "expected"),
        ("trigger: {gpio: {pin: 3}}\n", "trigger.gpio.pin", "unknown key"),
    ]
    for i, (text, key, reason) in enumerate(bad_cases):
        path = os.path.join(tmp, "bad%d.yaml" % i)
        with open(path, "w") as f:
            f.write(text)
        for args in (["--check-config", path], ["--config", path]):
            r = run(args)
            check(r.returncode == 2, "%s exits 2 for %s (got %d)" % (args[0], key, r.returncode))
            check(path in r.stderr and key in r.stderr and reason in r.stderr,
                  "%s names file, key and reason: %s" % (key, r.stderr.strip()))
    # A bad segmentation model fails --check-config (the unit's ExecStartPre) and the start,
    # naming the file; --set overrides a key of the file.
    good, _ = config(tmp)
    garbage = os.path.join(tmp, "garbage.onnx")
    with open(garbage, "w") as f:
        f.write("not a model")
    for model, reason in ((os.path.join(tmp, "none.onnx"), "no such file"),
                          (garbage, "not an ONNX model")):
        for args in (["--check-config", good], ["--config", good, "--max-snapshots", "2"]):
            r = run(args + ["--set", "segmentation.kind=dnn", "--set", "segmentation.dnn.model=" + model])
            check(r.returncode == 2 and model in r.stderr and reason in r.stderr,
                  "%s with a bad model exits 2 naming it: %d %s" % (args[0], r.returncode, r.stderr.strip()))
    r = run(["--check-config", good, "--set", "segmentation.kind=dnn"])
    check(r.returncode == 0, "the converted default model passes --check-config: " + r.stderr)
    r = run(["--check-config", good, "--set", "trigger.rate_hz=-1"])
    check(r.returncode == 2 and "trigger.rate_hz" in r.stderr, "--set values are checked like the file's")
    # source gpio: --check-config checks the config alone; the start opens the chip and fails
    # naming it, the line and the reason.
    gpio = ["--set", "trigger.source=gpio", "--set", "trigger.realtime=true",
            "--set", "trigger.gpio.chip=lfslam-no-such-chip", "--set", "trigger.gpio.line=17"]
    r = run(["--check-config", good] + gpio)
    check(r.returncode == 0, "a gpio trigger config passes --check-config: " + r.stderr)
    r = run(["--config", good, "--max-snapshots", "2"] + gpio)
    check(r.returncode == 1 and "chip 'lfslam-no-such-chip', line 17" in r.stderr
          and "no such chip" in r.stderr, "a missing GPIO chip fails the start naming it: %d %s"
          % (r.returncode, r.stderr.strip()))
    r = run(["--check-config", good, "--set", "novalue"])
    check(r.returncode == 2 and "KEY=VALUE" in r.stderr, "--set without = is rejected")
    r = run(["--check-config", os.path.join(tmp, "missing.yaml")])
    check(r.returncode == 2 and "cannot open" in r.stderr, "missing config file")
    bad_sim, _ = config(tmp)
    with open(bad_sim, "a") as f:
        f.write("pipeline: {reference_camera: 7}\n")
    r = run(["--config", bad_sim, "--max-snapshots", "3"])
    check(r.returncode == 2 and "pipeline.reference_camera" in r.stderr, "reference camera outside the array")
    r = run(["--config"])
    check(r.returncode == 2, "--config without a file")
    good, _ = config(tmp)
    for args, what in ((["--duration", "-5"], "--duration: expected a number >= 0"),
                       (["--duration", "5x"], "--duration: expected a number >= 0"),
                       (["--max-snapshots", "2.5"], "--max-snapshots: expected a whole number")):
        r = run(["--config", good] + args)
        check(r.returncode == 2 and what in r.stderr, "%s rejected: %s" % (" ".join(args), r.stderr.strip()))

    # --- the default config is complete and valid ----------------------------------------------
    r = run(["--print-default-config"])
    default = os.path.join(tmp, "default.yaml")
    with open(default, "w") as f:
        f.write(r.stdout)
    r = run(["--check-config", default])
    check(r.returncode == 0, "--print-default-config output passes --check-config: " + r.stderr)

    # --- poses written as TUM files, with the simulator's truth beside them --------------------
    path, log = config(tmp)
    est, gt = os.path.join(tmp, "est.txt"), os.path.join(tmp, "gt.txt")
    r = run(["--config", path, "--max-snapshots", "8", "--set", "tracking.trajectory=" + est,
             "--set", "tracking.groundtruth=" + gt])
    check(r.returncode == 0, "run with the trajectory files exits 0: " + r.stderr[-300:])
    rows = [[l.split() for l in open(f) if l.strip() and not l.startswith("#")]
            if os.path.exists(f) else [] for f in (est, gt)]
    check(len(rows[0]) >= 2 and len(rows[0]) == len(rows[1]) and
          all(len(x) == 8 for x in rows[0] + rows[1]) and
          [x[0] for x in rows[0]] == [x[0] for x in rows[1]],
          "TUM estimate and truth, one line each per tracked snapshot, same stamps (%d, %d)" %
          (len(rows[0]), len(rows[1])))
    # A full disk (/dev/full: every write fails with ENOSPC): reported once, counted, and the
    # poses still go out on LCM.
    path, log = config(tmp)
    r = run(["--config", path, "--max-snapshots", "10", "--set", "tracking.trajectory=/dev/full"])
    poses = [e.data for e in read_log(log) if e.channel == "LFSLAM_POSE"]
    last = health_t.decode([e.data for e in read_log(log) if e.channel == "LFSLAM_HEALTH"][-1])
    lost = dict(zip(last.condition, last.condition_count)).get("trajectory_lines_lost", -1)
    check(r.returncode == 0 and r.stderr.count("tracking.trajectory: /dev/full: write failed "
                                               "(No space left on device)") == 1,
          "a full disk is reported once and the run goes on: " + r.stderr[-300:])
    check(len(poses) == last.processed and lost == last.processed and lost > 0,
          "every pose published, every lost line counted (%d poses, %d lost, %d processed)" %
          (len(poses), lost, last.processed))
    path, log = config(tmp)
    r = run(["--check-config", path, "--set", "tracking.groundtruth=/x", "--set", "driver.kind=aravis",
             "--set", "trigger.source=gpio", "--set", "trigger.gpio.line=1", "--set", "trigger.realtime=true",
             "--set", "driver.aravis.cameras=" + FIVE, "--set", "driver.calibration=" + RADTAN5])
    check(r.returncode == 2 and "tracking.groundtruth" in r.stderr,
          "the true poses need the simulated array: " + r.stderr.strip()[-200:])
    r = run(["--config", path, "--max-snapshots", "2", "--set",
             "tracking.trajectory=" + os.path.join(tmp, "no", "dir", "t.txt")])
    check(r.returncode == 2 and "tracking.trajectory" in r.stderr, "an unwritable trajectory file: " + r.stderr.strip()[-200:])

    # --- the DNN segmenter in the daemon: a config switch, and the stage is timed --------------
    path, log = config(tmp)
    r = run(["--config", path, "--max-snapshots", "6", "--set", "segmentation.kind=dnn"])
    check(r.returncode == 0, "run with segmentation dnn exits 0: " + r.stderr[-500:])
    check("segmentation dnn (" in r.stderr and "selfie_segmentation" in r.stderr,
          "the log names the segmenter and its model: " + r.stderr[-300:])
    dnn_events = read_log(log)
    check(any(e.channel == "LFSLAM_REFOCUSED" for e in dnn_events), "refocused images with the DNN masks")
    check("segmentation " in r.stdout and "errors              0" in r.stdout,
          "no errors with the DNN segmenter: " + r.stdout)

    # --- the fused segmenter end to end: network alone until the memory has a background, then
    # the cues; the mask IoU against the simulator's truth is in health ------------------------
    path, log = config(tmp)
    # Unpaced, every snapshot in order (not the newest only): the memory needs tracked ones.
    r = run(["--config", path, "--max-snapshots", "12", "--set", "segmentation.kind=fused",
             "--set", "pipeline.overflow=drop_oldest"])
    check(r.returncode == 0, "run with segmentation fused exits 0: " + r.stderr[-500:])
    check("segmentation fused (dnn" in r.stderr, "the log names the fused segmenter: " + r.stderr[-300:])
    healths = [health_t.decode(e.data) for e in read_log(log) if e.channel == "LFSLAM_HEALTH"]
    counts = dict(zip(healths[-1].condition, healths[-1].condition_count)) if healths else {}
    check(0 < counts.get("segmentation_network_only", 0) < healths[-1].processed,
          "the first snapshots fall back to the network and say so, the later ones do not (%s of %s)" %
          (counts.get("segmentation_network_only"), healths[-1].processed if healths else None))
    check(0 <= counts.get("segmentation_mask_iou_permille", -1) <= 1000,
          "health reports the mask IoU against the simulator's truth: %s" % counts)
    r = run(["--check-config", path, "--set", "segmentation.kind=fused"])
    check(r.returncode == 0, "a fused config passes --check-config: " + r.stderr.strip()[-200:])
    r = run(["--check-config", path, "--set", "segmentation.kind=fused",
             "--set", "segmentation.dnn.model=" + os.path.join(tmp, "no-model.onnx")])
    check(r.returncode == 2 and "no-model.onnx" in r.stderr,
          "--check-config of a fused config checks its network's model: " + r.stderr.strip()[-200:])
    r = run(["--check-config", path, "--set", "segmentation.kind=fused", "--set", "tracking.enabled=false"])
    check(r.returncode == 2 and "segmentation.kind" in r.stderr and "fused needs tracking" in r.stderr,
          "fused without tracking is refused with the reason: " + r.stderr.strip()[-200:])
    for key, bad, reason in (("segmentation.fused.front_ratio", "0.9", "must exceed 1"),
                             ("segmentation.fused.appearance", "maybe", "appearance"),
                             ("pipeline.memory_forget_lost_s", "-1", "memory_forget_lost_s")):
        r = run(["--check-config", path, "--set", "segmentation.kind=fused", "--set", key + "=" + bad])
        check(r.returncode == 2 and key.split(".")[-1] in r.stderr and reason in r.stderr,
              key + "=" + bad + " is refused naming the key: " + r.stderr.strip()[-200:])

    # --- a run: every message type on the bus, all snapshots complete ------------------------
    path, log = config(tmp)
    r = run(["--config", path, "--max-snapshots", "25"])
    check(r.returncode == 0, "run exits 0: " + r.stderr[-500:])
    check("snapshots           25 (complete 25, incomplete 0)" in r.stdout, "summary: " + r.stdout)
    events = read_log(log)
    by_channel = {}
    for e in events:
        by_channel.setdefault(e.channel, []).append(e.data)
    for ch in ("LFSLAM_TRIGGER", "LFSLAM_SNAPSHOT", "LFSLAM_REFOCUSED", "LFSLAM_REFERENCE", "LFSLAM_DEPTH",
               "LFSLAM_POSE",
               "LFSLAM_TIMINGS", "LFSLAM_HEALTH"):
        check(ch in by_channel, "channel %s published" % ch)
    statuses = [snapshot_status_t.decode(d) for d in by_channel.get("LFSLAM_SNAPSHOT", [])]
    check([s.seq for s in statuses] == list(range(25)), "snapshot statuses in order, once each")
    check(all(s.complete and s.ncameras == 5 for s in statuses), "all snapshots complete")
    img = image_t.decode(by_channel["LFSLAM_REFOCUSED"][0])
    check(img.pixelformat == image_t.PIXEL_FORMAT_MJPEG and img.size > 1000, "refocused image is a JPEG")
    health = health_t.decode(by_channel["LFSLAM_HEALTH"][-1])
    # Unpaced, acquisition may outrun the pipeline: the ring buffer then drops, and counts it.
    check(len(by_channel["LFSLAM_REFOCUSED"]) == health.processed, "one refocused image per processed snapshot")
    check(health.processed + health.dropped_by_ring_buffer == 25,
          "every snapshot processed or counted as dropped (%d + %d)" % (health.processed, health.dropped_by_ring_buffer))
    meta = {m.key: bytes(m.value).decode() for m in img.metadata}
    check(meta.get("seq", "x").isdigit() and int(meta["seq"]) < 25 and meta.get("trigger_time_ns", "x").isdigit(),
          "image metadata carries seq and time: %s" % meta)
    check(health.snapshots == 25 and health.state == "stopped", "the last health message has the final counts")
    check(health.version.startswith("lfslamd ") and "(git " in health.version and
          health.version in r.stderr, "health and the start log carry the version: %r" % health.version)
    # Statuses and triggers go through the publishing thread: all of them, before the last health.
    check(health.acquisition_messages_dropped == 0 and len(by_channel["LFSLAM_TRIGGER"]) == 25,
          "every trigger and status published (%d dropped)" % health.acquisition_messages_dropped)
    check(health.ncameras == 5 and all(c.state == "ok" and c.frames == 25 and c.bad_frames == 0 and
                                       c.last_frame_age_s >= 0 for c in health.cameras) and
          health.trigger.startswith("fake"),
          "health has each camera's frames and state, and the trigger: %s" %
          [(c.name, c.state, c.frames) for c in health.cameras])
    check(len(by_channel.get("LFSLAM_DEPTH", [])) == health.processed, "one depth map per processed snapshot")
    check(len(by_channel.get("LFSLAM_POSE", [])) == health.processed, "one pose per processed snapshot")
    if by_channel.get("LFSLAM_POSE"):
        pose = pose_t.decode(by_channel["LFSLAM_POSE"][-1])
        norm = sum(v * v for v in pose.orientation) ** 0.5
        check(abs(norm - 1) < 1e-6 and all(abs(v) < 50 for v in pose.pos),
              "the pose is a unit quaternion and a position in the room: %s %s" % (pose.pos, pose.orientation))
    # The counts, not just the names (lfslamd sends every name): all five cameras delivered, the
    # masks are the simulator's, and B has people whose background no view sees now and then.
    conditions = dict(zip(health.condition, health.condition_count))
    never = ("reference_missing", "too_few_views", "views_missing", "reference_all_dynamic",
             "segmentation_network_only")
    check(all(conditions.get(name, -1) == 0 for name in never) and
          0 < conditions.get("unseen_background", 0) <= health.processed and
          conditions.get("segmentation_mask_iou_permille") == 1000,
          "health counts the front-end conditions that happened: %s" % conditions)
    states = ("tracking_tracking", "tracking_recovered", "tracking_relocalized", "tracking_lost")
    check(sum(conditions.get(name, 0) for name in states) == health.processed,
          "one tracking state per processed snapshot: %s, processed %d" % (
              {n: conditions.get(n) for n in states}, health.processed))
    if by_channel.get("LFSLAM_DEPTH"):
        dm = image_t.decode(by_channel["LFSLAM_DEPTH"][-1])
        dmeta = {m.key: bytes(m.value).decode() for m in dm.metadata}
        check(dm.pixelformat == image_t.PIXEL_FORMAT_LE_GRAY16 and dm.width == 240 and dm.height == 180 and
              dm.row_stride == 480 and dm.size == 240 * 180 * 2 and dmeta.get("unit") == "mm",
              "depth is LE_GRAY16 millimetres, 240x180")
        mm = struct.unpack("<%dH" % (240 * 180), bytes(dm.data))
        valid = [v for v in mm if v > 0]
        # The simulated room: everything between 0.5 m and 13 m.
        check(len(valid) > 0.5 * len(mm) and 500 <= sorted(valid)[len(valid) // 2] <= 13000,
              "depth map mostly valid with room-sized values (median %s mm)" %
              (sorted(valid)[len(valid) // 2] if valid else None))
    timings = [stage_timings_t.decode(d) for d in by_channel.get("LFSLAM_TIMINGS", [])]
    check(timings and {"segmentation", "descriptors", "support", "prior", "dense", "refocus"} <= set(timings[0].stage),
          "timings name every front-end stage")
    # With tracking on, the static depth memory predicts from the second tracked snapshot on.
    memory_ms = [dict(zip(t.stage, t.ms)).get("memory", -1) for t in timings]
    check(len(memory_ms) > 2 and 0 <= memory_ms[0] < 0.05 and all(m > 0.05 for m in memory_ms[2:]),
          "the static depth memory runs once there is a tracked snapshot: %s" % memory_ms)

    # --- fresh results: paced at 40 Hz with the person network (about 90 ms a snapshot here, 300
    # under ASan), far faster than the pipeline, the default overflow (latest) takes the newest
    # snapshot each time and counts the older ones as skipped; latency percentiles. 40 Hz keeps
    # the simulated cameras' 8-12 ms transfer inside the period (the synchronizer's contract),
    # and late_after_periods 0.8 inside the late window ------------------------------------------
    path, log = config(tmp)
    r = run(["--config", path, "--max-snapshots", "30", "--set", "trigger.realtime=true",
             "--set", "trigger.rate_hz=40", "--set", "sync.late_after_periods=0.8",
             "--set", "segmentation.kind=dnn"])
    check(r.returncode == 0, "paced run exits 0: " + r.stderr[-500:])
    events = read_log(log)
    health = [health_t.decode(e.data) for e in events if e.channel == "LFSLAM_HEALTH"][-1]
    timings = [stage_timings_t.decode(e.data) for e in events if e.channel == "LFSLAM_TIMINGS"]
    seqs = [t.seq for t in timings]
    # Every snapshot is complete, except that the first may lose its frames when the second
    # pulse fires after the first one's deadline (a loaded machine: the simulated cameras render
    # it late): a camera is armed on its second frame, and its first then comes too late.
    statuses = [snapshot_status_t.decode(e.data) for e in events if e.channel == "LFSLAM_SNAPSHOT"]
    incomplete = [st.seq for st in statuses if not st.complete]
    check(len(statuses) == 30 and incomplete in ([], [0]) and
          health.frames_after_deadline <= (5 if incomplete else 0),
          "paced on the wall clock, every snapshot is complete (the first may not be): "
          "incomplete %s of %d, %d frames after the deadline"
          % (incomplete, len(statuses), health.frames_after_deadline))
    check(seqs == sorted(set(seqs)) and len(seqs) == health.processed,
          "the pipeline takes the snapshots in order, once each: %s" % seqs)
    check(health.processed + health.dropped_by_ring_buffer == 30 and
          0 < health.skipped_for_newer <= health.dropped_by_ring_buffer,
          "older snapshots are skipped for newer ones and counted as drops: processed %d, "
          "dropped %d, skipped %d" % (health.processed, health.dropped_by_ring_buffer,
                                      health.skipped_for_newer))
    latencies = sorted(t.latency_ms for t in timings)
    check(latencies and latencies[0] - 1 <= health.latency_p50_ms <= health.latency_p95_ms <=
          latencies[-1] + 1 and 0 < health.stages_p50_ms < health.latency_p50_ms,
          "health's latency percentiles lie within the published latencies (%s .. %s ms): p50 %.1f, "
          "p95 %.1f, stages p50 %.1f" % (latencies[0] if latencies else None,
                                         latencies[-1] if latencies else None,
                                         health.latency_p50_ms, health.latency_p95_ms,
                                         health.stages_p50_ms))
    check("skipped for a newer snapshot: %d)" % health.skipped_for_newer in r.stdout and
          "trigger to publish p50 %.0f ms" % health.latency_p50_ms in r.stdout,
          "the summary gives the skipped snapshots and the latency: " + r.stdout)

    # --- raw images: RGB with the row stride of the image ------------------------------------
    path, log = config(tmp, url="file://%s?mode=w" % os.path.join(tmp, "raw.lcmlog"))
    with open(path) as f:
        text = f.read().replace("image_encoding: jpeg", "image_encoding: raw")
    with open(path, "w") as f:
        f.write(text)
    r = run(["--config", path, "--max-snapshots", "3"])
    raw = [image_t.decode(e.data) for e in read_log(os.path.join(tmp, "raw.lcmlog")) if e.channel == "LFSLAM_REFOCUSED"]
    check(r.returncode == 0 and len(raw) >= 1, "raw run publishes refocused images")
    if raw:
        m = raw[0]
        check(m.pixelformat == image_t.PIXEL_FORMAT_RGB and m.width == 240 and m.height == 180 and
              m.row_stride == 240 * 3 and m.size == 240 * 180 * 3, "raw image is RGB, 240x180, stride 720")

    # --- faults show up as their causes, counted, and the run goes on ------------------------
    path, log = config(tmp, driver_extra=", faults: [{camera: 1, drop: 0.2}, {camera: 3, bad_status: 0.2}]")
    r = run(["--config", path, "--max-snapshots", "40"])
    check(r.returncode == 0, "fault run exits 0: " + r.stderr[-300:])
    health = health_t.decode([e.data for e in read_log(log) if e.channel == "LFSLAM_HEALTH"][-1])
    causes = dict(zip(health.cause, health.cause_count))
    check(health.snapshots == 40 and health.incomplete > 0, "faults make incomplete snapshots")
    check(causes.get("bad_status", 0) > 0 and causes.get("id_gap", 0) + causes.get("missing", 0) > 0,
          "drops and bad status are counted by cause: %s" % causes)
    statuses = [snapshot_status_t.decode(e.data) for e in read_log(log) if e.channel == "LFSLAM_SNAPSHOT"]
    check([s.seq for s in statuses] == list(range(40)), "every snapshot published once, in order, despite faults")
    check(all(c.problem == 0 for s in statuses for c in s.cameras if c.camera in (0, 2, 4)),
          "cameras without faults stay clean")
    bad = [c for s in statuses for c in s.cameras if c.problem == 3]
    check(bad and all(c.camera == 3 and c.buffer_status == 1 for c in bad),
          "bad-status frames carry the driver's status (missing packets)")

    # --- systemd: READY, STATUS, WATCHDOG on progress only, STOPPING on SIGTERM --------------
    sock_path = os.path.join(tmp, "notify.sock")
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(sock_path)
    sock.settimeout(0.2)
    path, log = config(tmp, "pipeline: {stall_after: 15}\nrun: {health_period_s: 0.2}\n")
    with open(path) as f:
        text = f.read().replace("realtime: false", "realtime: true")
    with open(path, "w") as f:
        f.write(text)
    env = dict(os.environ, NOTIFY_SOCKET=sock_path, WATCHDOG_USEC="200000")
    proc = subprocess.Popen([lfslamd, "--config", path], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)
    messages = []  # (time, text)
    deadline = time.monotonic() + 60  # generous: sanitizer builds render slowly
    stalled_since = None
    while time.monotonic() < deadline:
        try:
            messages.append((time.monotonic(), sock.recv(4096).decode()))
        except socket.timeout:
            pass
        # The pipeline stalls after 15 snapshots (1.5 s at 10 Hz); watch 1.5 s more.
        statuses = [m for _, m in messages if m.startswith("STATUS=") and "processed 15," in m]
        if statuses and stalled_since is None:
            stalled_since = time.monotonic()
        if stalled_since and time.monotonic() - stalled_since > 1.5:
            break
    check(any(m == "READY=1" for _, m in messages), "READY=1 sent")
    check(any(m.startswith("STATUS=") for _, m in messages), "STATUS= sent")
    pings = [t for t, m in messages if m == "WATCHDOG=1"]
    check(len(pings) >= 3, "watchdog fed while the pipeline runs (%d pings)" % len(pings))
    check(stalled_since is not None, "pipeline stall observed in STATUS")
    if stalled_since is not None:
        late_pings = [t for t in pings if t > stalled_since + 0.5]
        check(not late_pings, "no watchdog pings once the pipeline is stalled (%d)" % len(late_pings))
    t0 = time.monotonic()
    proc.terminate()
    try:
        out, err = proc.communicate(timeout=10)
        stop_s = time.monotonic() - t0
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        stop_s = 99
    while True:
        try:
            messages.append((time.monotonic(), sock.recv(4096).decode()))
        except socket.timeout:
            break
    check(any(m == "STOPPING=1" for _, m in messages), "STOPPING=1 on SIGTERM")
    check(proc.returncode == 0, "clean exit on SIGTERM (%s): %s" % (proc.returncode, err[-300:]))
    check(stop_s < 2.0, "stopped within 2 s of SIGTERM (%.2f s)" % stop_s)

finish()
