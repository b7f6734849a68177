#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""The suite's own rules (docs/testing.md), read from CTest itself: every test has a TIMEOUT (a
hang fails instead of holding CI) and a label, every GoogleTest case reports a GTEST_SKIP as
Skipped, and a test that can skip says so with SKIP_RETURN_CODE 77.

Usage: test_suite.py CTEST BUILD_DIR"""
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import check, finish  # noqa: E402

ctest, build = sys.argv[1], sys.argv[2]
r = subprocess.run([ctest, "--show-only=json-v1"], cwd=build, capture_output=True, text=True,
                   timeout=120)
check(r.returncode == 0, "ctest --show-only=json-v1 runs: " + r.stderr[-300:])
tests = json.loads(r.stdout)["tests"] if r.returncode == 0 else []
check(len(tests) > 300, "the suite lists its tests: %d" % len(tests))
LABELS = {"unit", "system", "netns", "pypi"}


def props(test):
    return {p["name"]: p["value"] for p in test.get("properties", [])}


no_timeout, unlabelled, silent_gtest = [], [], []
for t in tests:
    p = props(t)
    if not p.get("TIMEOUT"):
        no_timeout.append(t["name"])
    labels = p.get("LABELS", [])
    if not labels or not set(labels) <= LABELS:
        unlabelled.append("%s %s" % (t["name"], labels))
    # GoogleTest cases (discovered: --gtest_filter on their command) must turn a skip into Skipped.
    if any(a.startswith("--gtest_filter=") for a in t.get("command", [])) and \
            "SKIP_REGULAR_EXPRESSION" not in p:
        silent_gtest.append(t["name"])
check(not no_timeout, "every test has a TIMEOUT; without: %s" % no_timeout[:10])
check(not unlabelled, "every test is labelled with %s; not: %s" % (sorted(LABELS), unlabelled[:10]))
check(not silent_gtest, "every GoogleTest case reports a skip as Skipped; not: %s" % silent_gtest[:10])
names = [t["name"] for t in tests]
check(len(names) == len(set(names)), "no test name twice")
sys.exit(finish())
