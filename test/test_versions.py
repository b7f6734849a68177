#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Every installed binary answers --version with one line, "NAME VERSION (git DESCRIPTION)",
the same version and description for all of them, and exits 0.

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
check(len(sys.argv) > 2 and len(seen) == 1, "one version and description for all: %s" % seen)
finish()
