#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Every binary answers --version with one line, "NAME VERSION (git DESCRIPTION)", the same
version and description for all of them, and exits 0; and keeps the command-line convention
(pipeline/core/command_line.h): --help on stdout ending with its exit codes, an unknown option
refused with exit 2 and a message that names it; a benchmark's unknown preset likewise.

Usage: test_versions.py BINARY..."""
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import check, finish  # noqa: E402

LINE = re.compile(r"^(\S+) (\d+\.\d+\.\d+) \(git ([^()\s]+)\)\n$")
seen = set()
for binary in sys.argv[1:]:
    r = subprocess.run([binary, "--version"], capture_output=True, text=True, timeout=30)
    m = LINE.match(r.stdout)
    name = os.path.basename(binary)
    check(r.returncode == 0 and m is not None and m.group(1) == name and r.stderr == "",
          "%s --version: exit %d, %r" % (name, r.returncode, r.stdout))
    if m:
        seen.add((m.group(2), m.group(3)))
    r = subprocess.run([binary, "--help"], capture_output=True, text=True, timeout=30)
    check(r.returncode == 0 and re.search(r"\nExit status:\n  0  .*\n  2  ", r.stdout, re.S) is not None,
          "%s --help: exit %d, exit codes listed: %r" % (name, r.returncode, r.stdout[-300:]))
    r = subprocess.run([binary, "--no-such-option=1"], capture_output=True, text=True, timeout=30)
    check(r.returncode == 2 and name + ": " in r.stderr and "--no-such-option" in r.stderr,
          "%s --no-such-option=1: exit %d, %r" % (name, r.returncode, r.stderr[-200:]))
    # A benchmark's bad preset or backend is refused before the run, not thrown in the middle.
    bad = {"bench_frontend": ["--presets", "A,Q"], "bench_tracker": ["--preset", "Q"],
           "bench_simulator": ["Q"], "bench_segmentation": ["--presets", "Q"],
           "bench_support_points": ["--preset", "Q"], "lfslam-sim": ["coverage", "--preset", "Q"]}.get(name)
    if bad:
        r = subprocess.run([binary] + bad, capture_output=True, text=True, timeout=30)
        check(r.returncode == 2 and "got 'Q'" in r.stderr and "CROWD" in r.stderr,
              "%s %s: exit %d, %r" % (name, " ".join(bad), r.returncode, r.stderr[-200:]))
check(len(sys.argv) > 2 and len(seen) == 1, "one version and description for all: %s" % seen)
finish()
