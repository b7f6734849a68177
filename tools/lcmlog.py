# SPDX-License-Identifier: GPL-3.0-or-later
"""Reads LCM log files (lcm-logger's format) directly: Debian 12 has no lcm Python package.

An event is a 28-byte big-endian header (sync word 0xEDA1DA01, event number, utime in
microseconds, channel length, data length), the channel name, then the data. events() yields
them one by one, reading the file in pieces (logs with images run to gigabytes), and raises
LogError at the first thing that is not a whole event, after yielding everything before it:

    try:
        for ev in lcmlog.events(path):
            ...
    except lcmlog.LogError as e:
        if e.offset == 0: ... not an LCM log at all
        else: ... e.g. a recording cut off mid-event: what came before is good

Shared by tools/lcmlog-summary and tools/lfslam-report."""
import collections
import struct

SYNC = 0xEDA1DA01
_HEADER = struct.Struct(">IqqII")
# LCM channel names are short (lcm limits them to 63 bytes); a longer one means a corrupt header,
# and reading a "channel" of gigabytes would be no better.
_MAX_CHANNEL = 1024

Event = collections.namedtuple("Event", "number utime channel data offset")


class LogError(Exception):
    """Not a whole event at byte `offset` of `path`; `truncated`: the file ends inside one."""

    def __init__(self, path, offset, reason, truncated=False):
        super().__init__("%s: %s at byte %d" % (path, reason, offset))
        self.path, self.offset, self.reason, self.truncated = path, offset, reason, truncated


def events(path):
    """Event(number, utime, channel, data, offset) for every event of the log at `path`, in file
    order. OSError if it cannot be opened; LogError as described above (an empty file is one at
    byte 0: it is no log)."""
    with open(path, "rb") as f:
        pos = 0
        while True:
            head = f.read(_HEADER.size)
            if not head:
                if pos == 0:
                    raise LogError(path, 0, "empty file, not an LCM log")
                return
            if len(head) < _HEADER.size:
                if pos == 0:
                    raise LogError(path, 0, "%d bytes, too short for an LCM log" % len(head))
                raise LogError(path, pos, "truncated event header (%d of %d bytes)" %
                               (len(head), _HEADER.size), truncated=True)
            sync, number, utime, clen, dlen = _HEADER.unpack(head)
            if sync != SYNC:
                raise LogError(path, pos, "bad sync word 0x%08x (not an LCM log)" % sync
                               if pos == 0 else "bad sync word 0x%08x (corrupt log)" % sync)
            if clen > _MAX_CHANNEL:
                raise LogError(path, pos, "channel name of %d bytes (corrupt log)" % clen)
            channel = f.read(clen)
            data = f.read(dlen)
            if len(channel) < clen or len(data) < dlen:
                raise LogError(path, pos, "truncated event (%d of %d bytes)" %
                               (_HEADER.size + len(channel) + len(data),
                                _HEADER.size + clen + dlen), truncated=True)
            yield Event(number, utime, channel.decode(errors="replace"), data, pos)
            pos += _HEADER.size + clen + dlen
