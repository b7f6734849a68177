"""The pass/fail bookkeeping of the Python end-to-end tests: check() each expectation, then
finish() prints the counts and exits 1 if any failed."""
import sys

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


def read_log(path):
    """(channel, utime, data, offset) of every whole event of an LCM log, stopping at a truncated
    one; offset: where the event starts. Written apart from tools/lcmlog.py on purpose: the tests
    count a log with it to check the tools that use lcmlog.py."""
    import struct
    data = open(path, "rb").read()
    events, pos = [], 0
    while pos + 28 <= len(data):
        sync, _n, utime, clen, dlen = struct.unpack(">IqqII", data[pos:pos + 28])
        assert sync == 0xEDA1DA01, "%s: bad sync word at byte %d" % (path, pos)
        if pos + 28 + clen + dlen > len(data):
            break
        events.append((data[pos + 28:pos + 28 + clen].decode(), utime,
                       data[pos + 28 + clen:pos + 28 + clen + dlen], pos))
        pos += 28 + clen + dlen
    return events
