#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""The layers of the source tree (docs/architecture.md, "Rule of direction"): an include goes down
only. pipeline/ (the method) includes nothing of drivers/ (cameras, triggers) or daemon/ (LCM,
systemd); drivers/ includes nothing of daemon/. Also checked: that the scan sees the tree (a
rule over no files cannot fail), and that a planted upward include is caught.

Usage: test_layers.py SOURCE_DIR"""
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import check, finish  # noqa: E402

INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
# Each layer and the folders above it, which it must not include.
ABOVE = {"pipeline": ("drivers/", "daemon/", "tools/"), "drivers": ("daemon/", "tools/")}


def upward(layer, path, text):
    return ["%s includes %s" % (path, inc) for inc in INCLUDE.findall(text)
            if inc.startswith(ABOVE[layer])]


root = sys.argv[1]
offences, scanned = [], {layer: 0 for layer in ABOVE}
for layer in ABOVE:
    for folder, _, files in os.walk(os.path.join(root, layer)):
        for name in files:
            if name.endswith((".h", ".cpp", ".cl")):
                path = os.path.join(folder, name)
                with open(path, encoding="utf-8", errors="replace") as f:
                    offences += upward(layer, os.path.relpath(path, root), f.read())
                scanned[layer] += 1
check(scanned["pipeline"] > 50 and scanned["drivers"] > 15, "the scan sees the sources: %s" % scanned)
check(upward("pipeline", "planted.cpp", '#include "drivers/trigger.h"\n') != [],
      "an upward include is caught")
check(not offences, "includes go down the layers only:\n  " + "\n  ".join(offences))
finish()
