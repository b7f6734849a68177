# SPDX-License-Identifier: GPL-3.0-or-later
"""The pass/fail bookkeeping of the Python end-to-end tests: check() each expectation, then
finish() prints the counts and exits 1 if any failed. read_log(): the events of an LCM log.
run_timed(): a command's result with its wall time."""
import collections
import struct
import subprocess
import sys
import time

_passed = _failed = 0


def check(cond, what):
    global _passed, _failed
    if cond:
        _passed += 1
    else:
        _failed += 1
        print("FAIL:", what)


def finish():
    print("%d checks passed, %d failed" % (_passed, _failed))
    sys.exit(1 if _failed else 0)


Event = collections.namedtuple("Event", "channel utime data offset data_offset")


def read_log(path):
    """Every whole event of an LCM log, as Event(channel, utime, data, offset, data_offset), offset
    where the event starts and data_offset where its data does; stops at a truncated one. Written
    apart from tools/lcmlog.py on purpose: the tests count logs with it to check the tools."""
    data = open(path, "rb").read()
    events, pos = [], 0
    while pos + 28 <= len(data):
        sync, _n, utime, clen, dlen = struct.unpack(">IqqII", data[pos:pos + 28])
        assert sync == 0xEDA1DA01, "%s: bad sync word at byte %d" % (path, pos)
        start = pos + 28 + clen
        if start + dlen > len(data):
            break
        events.append(Event(data[pos + 28:start].decode(), utime, data[start:start + dlen], pos, start))
        pos = start + dlen
    return events


def run_timed(cmd, timeout):
    """subprocess.run of cmd with its output captured, and its wall time in seconds as .wall_s."""
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    r.wall_s = time.monotonic() - t0
    return r
