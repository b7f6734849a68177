#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""The generated Python LCM types decode what the C++ side writes, and the bot_core types carry
libbot's fingerprints.

Usage: test_lcmtypes.py SAMPLE_WRITER GENERATED_PYTHON_DIR
Reads the LCM log format itself (no lcm Python package on Debian 12), so this checks the
generated classes, not a library's decoder.
"""
import os
import struct
import subprocess
import sys
import tempfile

writer, gen = sys.argv[1], sys.argv[2]
sys.path.insert(0, gen)

from lfslam_lcmtypes.bot_core.image_t import image_t  # noqa: E402
from lfslam_lcmtypes.bot_core.image_metadata_t import image_metadata_t  # noqa: E402
from lfslam_lcmtypes.bot_core.pose_t import pose_t  # noqa: E402
from lfslam_lcmtypes.lfslam.health_t import health_t  # noqa: E402
from lfslam_lcmtypes.lfslam.snapshot_status_t import snapshot_status_t  # noqa: E402
from lfslam_lcmtypes.lfslam.stage_timings_t import stage_timings_t  # noqa: E402
from lfslam_lcmtypes.lfslam.trigger_t import trigger_t  # noqa: E402

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def lcm_hash_update(v, c):
    v = ((v << 8) ^ (v >> 55)) + c
    return ((v + 2**63) % 2**64) - 2**63  # int64 wrap-around, as lcm-gen computes it


def lcm_hash_string(v, s):
    v = lcm_hash_update(v, len(s))
    for ch in s.encode():
        v = lcm_hash_update(v, ch if ch < 128 else ch - 256)
    return v


PRIMITIVES = {"int8_t", "int16_t", "int32_t", "int64_t", "byte", "float", "double", "string", "boolean"}


def struct_base_hash(members):
    """LCM's fingerprint base of a struct: members are (name, type, [(mode, size), ...]),
    mode 0 for a constant dimension and 1 for a variable one. The struct's own name is not
    hashed, so only field names, primitive types and dimensions decide compatibility."""
    v = 0x12345678
    for name, typ, dims in members:
        v = lcm_hash_string(v, name)
        if typ in PRIMITIVES:
            v = lcm_hash_string(v, typ)
        v = lcm_hash_update(v, len(dims))
        for mode, size in dims:
            v = lcm_hash_update(v, mode)
            v = lcm_hash_string(v, size)
    return v % 2**64


# libbot's layouts, written out from its documentation, independent of our .lcm files.
LIBBOT_POSE = [("utime", "int64_t", []), ("pos", "double", [(0, "3")]), ("vel", "double", [(0, "3")]),
               ("orientation", "double", [(0, "4")]), ("rotation_rate", "double", [(0, "3")]),
               ("accel", "double", [(0, "3")])]
LIBBOT_METADATA = [("key", "string", []), ("n", "int32_t", []), ("value", "byte", [(1, "n")])]
LIBBOT_IMAGE = [("utime", "int64_t", []), ("width", "int32_t", []), ("height", "int32_t", []),
                ("row_stride", "int32_t", []), ("pixelformat", "int32_t", []), ("size", "int32_t", []),
                ("data", "byte", [(1, "size")]), ("nmetadata", "int32_t", []),
                ("metadata", "bot_core.image_metadata_t", [(1, "nmetadata")])]

# Published libbot fingerprint bases (from lcm-gen output of libbot's own types): our hash
# implementation must reproduce them before it may judge image_t.
check(struct_base_hash(LIBBOT_POSE) == 0x170b77d82958082f, "hash algorithm reproduces libbot pose_t")
check(struct_base_hash(LIBBOT_METADATA) == 0x4d25b1a682bbfdc7, "hash algorithm reproduces libbot image_metadata_t")


def rotl(h):
    return ((h << 1) + ((h >> 63) & 1)) % 2**64


check(pose_t._get_hash_recursive([]) == rotl(struct_base_hash(LIBBOT_POSE)), "pose_t fingerprint is libbot's")
check(image_metadata_t._get_hash_recursive([]) == rotl(struct_base_hash(LIBBOT_METADATA)),
      "image_metadata_t fingerprint is libbot's")
image_expected = rotl((struct_base_hash(LIBBOT_IMAGE) + image_metadata_t._get_hash_recursive([image_t])) % 2**64)
check(image_t._get_hash_recursive([]) == image_expected, "image_t fingerprint is libbot's")
check(image_t.PIXEL_FORMAT_MJPEG == struct.unpack("<i", b"MJPG")[0], "MJPEG is the MJPG FourCC")
check(image_t.PIXEL_FORMAT_GRAY == struct.unpack("<i", b"GREY")[0], "GRAY is the GREY FourCC")

# Decode the C++ writer's log.
with tempfile.TemporaryDirectory() as tmp:
    log = os.path.join(tmp, "sample.lcmlog")
    subprocess.run([writer, log], check=True)
    data = open(log, "rb").read()
events = {}
pos = 0
while pos < len(data):
    sync, _event, _utime, clen, dlen = struct.unpack(">IqqII", data[pos:pos + 28])
    check(sync == 0xEDA1DA01, "log sync word")
    pos += 28
    channel = data[pos:pos + clen].decode()
    pos += clen
    events[channel] = data[pos:pos + dlen]
    pos += dlen

img = image_t.decode(events["TEST_IMAGE"])
check((img.width, img.height, img.size, bytes(img.data)) == (3, 2, 6, bytes([1, 2, 3, 4, 5, 6])), "image_t")
check(img.metadata[0].key == "seq" and bytes(img.metadata[0].value) == b"42", "image metadata")
pose = pose_t.decode(events["TEST_POSE"])
check(pose.utime == 42 and pose.pos[0] == 1.5 and pose.orientation[0] == 1.0, "pose_t")
trig = trigger_t.decode(events["TEST_TRIGGER"])
check((trig.seq, trig.time_ns) == (7, 123456789), "trigger_t")
status = snapshot_status_t.decode(events["TEST_STATUS"])
check(status.ncameras == 2 and status.cameras[1].problem == 4 and not status.complete, "snapshot_status_t")
timings = stage_timings_t.decode(events["TEST_TIMINGS"])
check(list(timings.stage) == ["undistort", "refocus"] and list(timings.ms) == [1.25, 3.5], "stage_timings_t")
health = health_t.decode(events["TEST_HEALTH"])
check(health.state == "running" and list(health.cause) == ["missing"] and list(health.cause_count) == [3], "health_t")

print("%d passed, %d failed" % (17 - len(failures), len(failures)))
sys.exit(1 if failures else 0)
