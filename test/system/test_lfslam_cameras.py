#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""lfslam-cameras against five arv-fake-gv-camera-0.8 processes: list, features, set, profile and
grab, and their errors. Run by test/support/run_in_netns.sh inside a private network namespace (lo only,
127.0.0.2..6): list broadcasts. Exits 77 (skip) outside such a namespace.

Usage: test_lfslam_cameras.py LFSLAM_CAMERAS
"""
import ctypes
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time

FAKE = "arv-fake-gv-camera-0.8"
CAMERAS = [f"127.0.0.{k + 2}" for k in range(5)]
failures = []


def check(ok, what):
    if not ok:
        failures.append(what)
        print("FAIL:", what)


def die_with_parent():
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def listening(ip):
    a, b, c, d = (int(x) for x in ip.split("."))
    want = f"{d:02X}{c:02X}{b:02X}{a:02X}:0F74"
    with open("/proc/net/udp") as f:
        return want in f.read()


def run(*args, timeout=60):
    p = subprocess.run([tool, *args], capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout, p.stderr


CONFIG = """driver:
  kind: aravis
  aravis:
    cameras: [{CAMERAS}]
    master: 2
    profile: aravis_fake
    master_trigger: {TRIGGER}
    width: 320
    height: 120
    exposure_us: 10000
    features: [{FEATURES}]
trigger:
  source: {SOURCE}
  rate_hz: 2.5
sync:
  late_after_periods: 0.8
  deadline_periods: 2.5
  timestamp_tolerance_ms: 180
"""


def config(directory, name, trigger="Software", source="software", features=""):
    path = os.path.join(directory, name)
    with open(path, "w") as f:
        f.write(CONFIG.replace("{CAMERAS}", ", ".join("{id: %s}" % c for c in CAMERAS))
                .replace("{TRIGGER}", trigger).replace("{SOURCE}", source)
                .replace("{FEATURES}", features))
    return path


def main():
    names = [n for _, n in socket.if_nameindex()]
    if names != ["lo"]:
        print(f"SKIP: interfaces {names}: not a loopback-only namespace (test/support/run_in_netns.sh)")
        return 77
    fakes = []
    try:
        for k, ip in enumerate(CAMERAS):
            fakes.append(subprocess.Popen([FAKE, "-i", ip, "-s", f"LFC{k}"],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                          preexec_fn=die_with_parent))
        deadline = time.monotonic() + 5
        while not all(listening(ip) for ip in CAMERAS) and time.monotonic() < deadline:
            time.sleep(0.02)
        check(all(listening(ip) for ip in CAMERAS), "the fakes did not start")

        rc, out, err = run("list")
        check(rc == 0, f"list: rc {rc}: {err}")
        for k, ip in enumerate(CAMERAS):
            check(re.search(rf"^Aravis-Fake-LFC{k}\s+Aravis\s+Fake\s+LFC{k}\s+{re.escape(ip)}\s+"
                            r"GigEVision$", out, re.M) is not None, f"list: no LFC{k}:\n{out}")

        rc, out, err = run("features", CAMERAS[1])
        check(rc == 0, f"features: rc {rc}: {err}")
        check("AcquisitionControl:" in out and re.search(r"^\s+TriggerSoftware = \(command\)$",
                                                         out, re.M) is not None,
              f"features: no tree:\n{out}")
        rc, out, err = run("features", CAMERAS[1], "Width", "PixelFormat")
        check(rc == 0 and out == "Width = 512\nPixelFormat = Mono8\n",
              f"features NAME: rc {rc}: {out!r} {err}")
        rc, out, err = run("features", CAMERAS[1], "NoSuchFeature")
        check(rc == 1 and f"camera {CAMERAS[1]}: no feature NoSuchFeature" in err,
              f"features missing: rc {rc}: {err}")

        rc, out, err = run("set", CAMERAS[1], "Width=400", "GainRaw=3")
        check(rc == 0 and out == "Width = 400\nGainRaw = 3\n", f"set: rc {rc}: {out!r} {err}")
        rc, out, err = run("features", CAMERAS[1], "Width")
        check(out == "Width = 400\n", f"set did not stick: {out!r}")
        rc, out, err = run("set", CAMERAS[1], "PixelFormat=Mono12p")
        check(rc == 1 and f"camera {CAMERAS[1]}: cannot set PixelFormat to 'Mono12p'" in err,
              f"set refused: rc {rc}: {err}")
        rc, out, err = run("set", CAMERAS[1], "Width")
        check(rc == 1 and "NAME=VALUE" in err, f"set without =: rc {rc}: {err}")

        with tempfile.TemporaryDirectory() as d:
            rc, out, err = run("profile", config(d, "software.yaml"))
            check(rc == 0 and "5 cameras configured" in out, f"profile: rc {rc}: {out} {err}")
            check(out.count("TriggerSource=Software TriggerMode=On") == 5 and
                  "(index 2, master)" in out, f"profile writes:\n{out}")
            rc, out, err = run("features", CAMERAS[1], "Width", "TriggerMode", "TriggerSource")
            check(out == "Width = 320\nTriggerMode = On\nTriggerSource = Software\n",
                  f"profile not applied: {out!r}")

            bad = config(d, "bad.yaml", features='{name: NoSuchFeature, value: "1"}')
            rc, out, err = run("profile", bad)
            check(rc == 1 and f"camera {CAMERAS[0]} (index 0): no feature NoSuchFeature" in err,
                  f"profile error: rc {rc}: {err}")
            line = config(d, "line.yaml", trigger="Line0", source="gpio")
            rc, out, err = run("grab", line)
            check(rc == 1 and "master_trigger Line0" in err, f"grab Line0: rc {rc}: {err}")
            rc, out, err = run("grab", config(d, "mismatch.yaml", source="free_run"))
            check(rc == 1 and "does not match" in err, f"grab mismatch: rc {rc}: {err}")

            # 12: a fake that is slow to be learned (its first frames disagree) still shows up.
            rc, out, err = run("grab", config(d, "software.yaml"), "--snapshots", "12")
            print(out, end="")
            check(rc == 0, f"grab: rc {rc}: {err}")
            m = re.search(r"^snapshots: (\d+), complete (\d+), incomplete (\d+)$", out, re.M)
            check(m is not None and int(m.group(1)) == 12 and int(m.group(2)) >= 6,
                  f"grab: snapshots:\n{out}")
            check(re.search(r"^exposure stamp spread .*: median [\d.]+ ms, max [\d.]+ ms$", out,
                            re.M) is not None, "grab: no spread")
            for ip in CAMERAS:
                check(re.search(rf"^camera {re.escape(ip)}: frames 12, bad 0 .* in snapshots: ok "
                                r"\d+, missing", out, re.M) is not None,
                      f"grab: camera {ip}:\n{out}")
    finally:
        for p in fakes:
            p.kill()
            p.wait()
    if failures:
        print(f"{len(failures)} check(s) failed")
        return 1
    print("lfslam-cameras: all checks passed")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    tool = sys.argv[1]
    sys.exit(main())
