#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""lfslamd with driver aravis against five arv-fake-gv-camera-0.8 (real GVCP/GVSP on loopback), in
a private network namespace, through tools/run-gige-fakes: the software trigger, the free-running
master, a camera killed and started again, and packet loss. Each run is checked in its LCM
recording: snapshots, per-camera health, fault states.
Usage: test_daemon_gige.py SOURCE_DIR BUILD_DIR LCMTYPES_PYTHON_DIR  (exit 77: cannot run here)"""
import os
import shutil
import subprocess
import sys
import tempfile

source, build, lcmtypes = sys.argv[1:4]
sys.path.insert(0, lcmtypes)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import check, finish, read_log  # noqa: E402
from lfslam_lcmtypes.lfslam.health_t import health_t  # noqa: E402
from lfslam_lcmtypes.lfslam.snapshot_status_t import snapshot_status_t  # noqa: E402

if not shutil.which("arv-fake-gv-camera-0.8") or not shutil.which("lcm-logger"):
    print("SKIP: arv-fake-gv-camera-0.8 or lcm-logger missing")
    sys.exit(77)
if subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode != 0:
    print("SKIP: no private network namespace here (unshare -n needs root or user namespaces)")
    sys.exit(77)


def rig(tmp, name, *args):
    """Runs tools/run-gige-fakes; returns (exit status, output, statuses, health messages)."""
    out = os.path.join(tmp, name)
    env = dict(os.environ, LFSLAM_OUT=out, LFSLAM_BUILD_DIR=build)
    r = subprocess.run([os.path.join(source, "tools", "run-gige-fakes"), "--no-setup"] + list(args),
                       cwd=source, env=env, capture_output=True, text=True, timeout=150)
    log = os.path.join(out, "lfslamd.lcmlog")
    events = read_log(log) if os.path.exists(log) else []
    statuses = [snapshot_status_t.decode(e.data) for e in events if e.channel == "LFSLAM_SNAPSHOT"]
    health = [(e.utime, health_t.decode(e.data)) for e in events if e.channel == "LFSLAM_HEALTH"]
    return r.returncode, r.stdout + r.stderr, statuses, health


with tempfile.TemporaryDirectory() as tmp:
    # --- software trigger: TriggerSoftware to every fake at 5 Hz ------------------------------
    rc, text, statuses, health = rig(tmp, "software", "--max-snapshots", "40")
    check(rc == 0, "software trigger: lfslamd exits 0: " + text[-400:])
    check([s.seq for s in statuses] == list(range(40)), "40 snapshot statuses, in order (%d)" % len(statuses))
    complete = sum(s.complete for s in statuses)
    # The fakes stamp a frame when their process wakes and skip one now and then without
    # advancing their id; on a busy host (CI's other jobs, sanitizers) that makes a share of the
    # snapshots incomplete, which the synchronizer reports rather than guess.
    check(complete >= 20, "software trigger: most snapshots complete (%d of 40)" % complete)
    check(all(f.camera == k for s in statuses for k, f in enumerate(s.cameras)), "slot k holds camera k")
    last = health[-1][1] if health else None
    check(last is not None and last.trigger == "software:127.0.0.3" and last.ncameras == 5 and
          [c.name for c in last.cameras] == ["127.0.0.%d" % i for i in range(1, 6)] and
          all(c.frames >= 30 for c in last.cameras),
          "health names the trigger and counts each camera's frames: %s" %
          ([(c.name, c.frames) for c in last.cameras] if last else None))

    # --- free-running master: its frames are the triggers ------------------------------------
    # ... with the master's exposure copied to the slaves every 0.2 s (the fakes have no auto
    # exposure, but the copying runs against them all the same).
    rc, text, statuses, health = rig(tmp, "free_run", "--free-run", "--max-snapshots", "30",
                                     "--set", "driver.aravis.exposure_mode=master_auto",
                                     "--set", "driver.aravis.exposure_sync_period_s=0.2")
    check("exposure sync" not in text, "the exposure copy runs without errors: " + text[-300:])
    complete = sum(s.complete for s in statuses)
    check(rc == 0 and len(statuses) == 30 and complete >= 6,
          "free_run: 30 snapshots, many complete (%d): %s" % (complete, text[-300:]))
    check(health and health[-1][1].trigger == "free_run:127.0.0.3", "free_run trigger in health")

    # --- a camera killed mid-run and started again --------------------------------------------
    rc, text, statuses, health = rig(tmp, "kill", "--kill", "1:3:5", "--max-snapshots", "125")
    check(rc == 0, "killed camera: lfslamd keeps running and exits 0: " + text[-400:])
    states = [h.cameras[1].state for _, h in health if h.ncameras == 5]
    check("lost" in states or "silent" in states, "the killed camera is reported: %s" % states)
    check(states and states[-1] == "ok", "and is ok again at the end: %s" % states)
    last = health[-1][1]
    check(last.cameras[1].losses >= 1 and last.cameras[1].reconnects >= 1,
          "its loss and its reconnection are counted (losses %d, reconnects %d)" %
          (last.cameras[1].losses, last.cameras[1].reconnects))
    times = [t for t, _ in health]
    gaps = [(b - a) / 1e6 for a, b in zip(times, times[1:])]
    check(gaps and max(gaps) < 2.5, "health keeps flowing through the loss (largest gap %.1f s)" %
          (max(gaps) if gaps else -1))
    tail = statuses[-10:]
    back = [s for s in tail if s.cameras[1].problem == 0]
    check(len(tail) == 10 and len(back) >= 3,
          "the array is back: the restarted camera is in the last 10 snapshots (%d)" % len(back))
    check("camera 127.0.0.2: reconnected" in text, "the reconnection is logged")

    # --- packet loss on one camera --------------------------------------------------------------
    rc, text, statuses, health = rig(tmp, "loss", "--loss", "3:20", "--max-snapshots", "30")
    last = health[-1][1] if health else None
    check(rc == 0 and len(statuses) == 30, "packet loss: no crash, 30 snapshots (exit %d, %d): %s" %
          (rc, len(statuses), text[-1500:]))
    check(last is not None and last.cameras[3].bad_frames > 0 and last.cameras[3].failed_buffers > 0 and
          last.cameras[0].completed_buffers >= 20,
          "the lossy camera's incomplete frames are counted (bad %s, missing packets %s)" %
          ((last.cameras[3].bad_frames, last.cameras[3].missing_packets) if last else None))
    check(all(not s.cameras[3].problem == 0 or s.cameras[3].buffer_status == 0 for s in statuses),
          "an incomplete frame is never used as a good one")
    # (id gaps are not judged here: on a host loaded by other work one run of twelve still
    # counted 65402 on the lossy camera, a frame about 133 ids older than the newest; the
    # reordering within 8 ids is tested in test_frame_id_counter.)
finish()
