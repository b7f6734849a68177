#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""tools/lfslam-spy as a person would use it, on a virtual screen: in a network namespace of its
own (the udpm multicast stays on its loopback), Xvfb (-nolisten tcp), lfslam-spy on the
namespace's udpm bus with its viewers opened by --open, this script publishing bot_core.image_t
over udpm (RGB refocused frames, LE_GRAY16 depth in mm, then a malformed frame, then a new one).
Screenshots (xwd) must show the frames pixel for pixel, the depth stretched min..max with unknown
pixels marked, the malformed frame as red error text, and lcm-spy must survive it all.

With LFSLAMD, then lfslamd itself on the simulated array publishes on the same bus (raw
encoding), and the refocused frame on screen must be, pixel for pixel, the one a parallel udpm
subscriber in this script decoded for the utime in the viewer's title.

Skips (77) without Xvfb, xwd, xdotool, java or permission for a network namespace.
Usage: test_spy.py LFSLAM_SPY BUILD_DIR GENERATED_PYTHON_DIR SCREENSHOT.png [LFSLAMD]
Environment: LFSLAM_SPY_DOCS_PNG=PATH also writes the screenshot there (docs/images)."""
import math
import os
import re
import select
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import zlib

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "test",
                                "system"))
from checks import check, finish  # noqa: E402

spy, build, gen, out_png = sys.argv[1:5]
lfslamd = sys.argv[5] if len(sys.argv) > 5 else None
W, H = 160, 120
GROUP, PORT = "239.255.76.67", 7667
URL = "udpm://%s:%d?ttl=0" % (GROUP, PORT)
T0 = time.time()


def skip(why):
    print("SKIP:", why)
    sys.exit(77)


# --- into a network namespace with multicast on loopback only --------------------------------
if os.environ.get("LFSLAM_SPY_NETNS") != "1":
    for tool in ("Xvfb", "xwd", "xdotool", "java", "unshare", "ip"):
        if not shutil.which(tool):
            skip(tool + " not installed (tools/setup)")
    inner = "ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec \"$@\""
    for flags in (["-n"], ["-r", "-n"]):
        if subprocess.run(["unshare"] + flags + ["bash", "-c", inner, "_", "true"],
                          capture_output=True).returncode == 0:
            env = dict(os.environ, LFSLAM_SPY_NETNS="1")
            r = subprocess.run(["unshare"] + flags + ["bash", "-c", inner, "_", sys.executable,
                                os.path.abspath(__file__)] + sys.argv[1:], env=env)
            sys.exit(r.returncode)
    skip("no permission for a network namespace (unshare -n / -rn)")

ifaces = sorted(name for _, name in socket.if_nameindex())  # this namespace's, not sysfs's
if ifaces != ["lo"]:
    print("FAIL: not alone in a network namespace, interfaces", ifaces)
    sys.exit(1)

sys.path.insert(0, gen)
from lfslam_lcmtypes.bot_core.image_t import image_t  # noqa: E402
from lfslam_lcmtypes.bot_core.image_metadata_t import image_metadata_t  # noqa: E402


# --- the images and what the viewer must draw for them --------------------------------------
def pattern(variant):
    """RGB bytes: gradients, a checkerboard and a disc; variant 1 is another picture."""
    px = bytearray(W * H * 3)
    for y in range(H):
        for x in range(W):
            r, g = x * 255 // (W - 1), y * 255 // (H - 1)
            b = 230 if ((x // 20) + (y // 20)) % 2 else 40
            if (x - 80) ** 2 + (y - 60) ** 2 < 30 ** 2:
                r, g, b = 250, 250, 250
            if variant:
                r, g, b = 255 - g, b, r
            px[(y * W + x) * 3:(y * W + x) * 3 + 3] = bytes((r, g, b))
    return bytes(px)


def depth_mm():
    """LE_GRAY16 millimetres, 0 (unknown) in a block; and the grey the viewer stretches it to."""
    raw, shown = bytearray(), bytearray()
    for y in range(H):
        for x in range(W):
            v = 0 if 10 <= x < 40 and 10 <= y < 30 else 500 + 20 * x + 5 * y
            raw += struct.pack("<H", v)
            if v == 0:
                shown += bytes((0, 0, 0x60))
            else:
                g = math.floor(255.0 * (v - 500) / (4275 - 500) + 0.5)
                shown += bytes((g, g, g))
    return bytes(raw), bytes(shown)


def meta(key, value):
    m = image_metadata_t()
    m.key, m.value = key, value.encode()
    m.n = len(m.value)
    return m


def image(utime, fmt, data, stride, width=W, height=H, unit=None, seq=0):
    m = image_t()
    m.utime, m.width, m.height, m.row_stride, m.pixelformat = utime, width, height, stride, fmt
    m.data, m.size = data, len(data)
    m.metadata = [meta("seq", str(seq))] + ([meta("unit", unit)] if unit else [])
    m.nmetadata = len(m.metadata)
    return m.encode()


frame_a, frame_b = pattern(0), pattern(1)
depth_raw, depth_shown = depth_mm()
RGB, LE16 = image_t.PIXEL_FORMAT_RGB, image_t.PIXEL_FORMAT_LE_GRAY16
bus = {"LFSLAM_REFOCUSED": image(1000111, RGB, frame_a, W * 3, seq=7),
       "LFSLAM_DEPTH": image(1000111, LE16, depth_raw, W * 2, unit="mm", seq=7)}


# --- an LCM udpm publisher (short messages: one datagram, "LC02") -----------------------------
class Publisher(threading.Thread):
    def __init__(self):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
        self.sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        self.sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
        self.seq, self.lock, self.stop = 0, threading.Lock(), threading.Event()

    def run(self):
        while not self.stop.wait(0.1):
            with self.lock:
                msgs = list(bus.items())
            for channel, payload in msgs:
                datagram = struct.pack(">II", 0x4C433032, self.seq) + channel.encode() + b"\0" + payload
                assert len(datagram) < 65000, "one datagram per message"
                self.sock.sendto(datagram, (GROUP, PORT))
                self.seq += 1


class Receiver(threading.Thread):
    """A udpm subscriber for lfslamd's images: short ("LC02") and fragmented ("LC03") messages."""

    def __init__(self):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)  # DEPTH: fragments
        self.sock.bind(("", PORT))
        self.sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                             socket.inet_aton(GROUP) + socket.inet_aton("127.0.0.1"))
        self.sock.settimeout(0.2)
        self.frames, self.utimes, self.partial = {}, {}, {}
        self.channels = set()
        self.stop = threading.Event()

    def handle(self, channel, payload):
        channel = channel.decode()
        self.channels.add(channel)
        if channel not in ("LFSLAM_REFOCUSED", "LFSLAM_DEPTH"):
            return
        m = image_t.decode(bytes(payload))
        self.utimes.setdefault(channel, []).append(m.utime)
        if channel != "LFSLAM_REFOCUSED" or m.row_stride * m.height != len(m.data):
            return
        data = bytes(m.data)
        if m.pixelformat == image_t.PIXEL_FORMAT_GRAY:
            rgb = bytearray(3 * len(data))
            rgb[0::3] = rgb[1::3] = rgb[2::3] = data
        elif m.pixelformat == image_t.PIXEL_FORMAT_RGB:
            rgb = data
        else:
            return
        self.frames[m.utime] = (m.width, m.height, bytes(rgb))

    def run(self):
        while not self.stop.is_set():
            try:
                d = self.sock.recv(70000)
            except socket.timeout:
                continue
            magic, seq = struct.unpack(">II", d[:8])
            if magic == 0x4C433032:
                channel, payload = d[8:].split(b"\0", 1)
                self.handle(channel, payload)
            elif magic == 0x4C433033:
                size, offset, no, n = struct.unpack(">IIHH", d[8:20])
                body = d[20:]
                if no == 0:
                    channel, body = body.split(b"\0", 1)
                    self.partial[seq] = [channel, bytearray(size), 0, n]
                part = self.partial.get(seq)
                if part is None:
                    continue
                part[1][offset:offset + len(body)] = body
                part[2] += 1
                if part[2] == part[3]:
                    del self.partial[seq]
                    self.handle(part[0], part[1])


# --- the screen -------------------------------------------------------------------------------
def screenshot():
    """xwd -root as (width, height, rows of RGB bytes)."""
    data = subprocess.run(["xwd", "-root", "-silent"], env=xenv, capture_output=True,
                          check=True, timeout=20).stdout
    f = struct.unpack(">25I", data[:100])
    header, fmt, depth, w, h, byte_order, bpp, bpl, ncolors = (f[0], f[2], f[3], f[4], f[5], f[7],
                                                               f[11], f[12], f[19])
    assert fmt == 2 and bpp == 32 and depth == 24, "xwd: ZPixmap 24/32 expected, got %s" % (f,)
    pos = header + 12 * ncolors
    rows = []
    for y in range(h):
        src = data[pos + y * bpl:pos + y * bpl + 4 * w]
        if byte_order:  # MSBFirst: x R G B
            src = bytes(b for i in range(0, len(src), 4) for b in (src[i + 3], src[i + 2], src[i + 1], src[i]))
        row = bytearray(3 * w)
        row[0::3], row[1::3], row[2::3] = src[2::4], src[1::4], src[0::4]
        rows.append(bytes(row))
    return w, h, rows


def find(shot, rgb, w=W, h=H):
    """Top-left corners where the w x h RGB image appears exactly."""
    _, sh, rows = shot
    first = rgb[:3 * w]
    hits = []
    for y in range(sh - h + 1):
        x = rows[y].find(first)
        while x >= 0:
            if x % 3 == 0 and all(rows[y + k][x:x + 3 * w] == rgb[3 * w * k:3 * w * (k + 1)]
                                  for k in range(1, h)):
                hits.append((x // 3, y))
            x = rows[y].find(first, x + 1)
    return hits


def write_png(path, shot):
    """The screenshot as PNG, cropped to what is not black (the windows)."""
    _, _, rows = shot
    h = max(y for y, r in enumerate(rows) if r.strip(b"\0")) + 1
    w = (max(len(r.rstrip(b"\0")) for r in rows) + 2) // 3
    rows = [r[:3 * w] for r in rows[:h]]
    raw = b"".join(b"\0" + r for r in rows)

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def xdo(*args):
    return subprocess.run(["xdotool"] + list(args), env=xenv, capture_output=True, text=True,
                          timeout=10).stdout.split()


def window(title_regex, timeout=30):
    end = time.time() + timeout
    while time.time() < end:
        ids = xdo("search", "--name", title_regex)
        if ids:
            return ids[0]
        if spy_proc.poll() is not None:
            return None
        time.sleep(0.2)
    return None


def table_rows(shot, x0, x1, y1):
    """The y of the grid lines under the rows of lcm-spy's channel table (and under its header,
    where that is one colour across): the longest run of uniform lines 16 px apart (JTable's row
    height) in the window at the top left."""
    _, _, rows = shot
    lines = [y for y in range(1, y1) if len(set(rows[y][3 * x:3 * x + 3] for x in range(x0, x1))) == 1
             and rows[y][3 * x0:3 * x0 + 3] not in (b"\xff\xff\xff", rows[y - 1][3 * x0:3 * x0 + 3])]
    best, run = [], []
    for y in lines:
        run = run + [y] if run and y - run[-1] == 16 else [y]
        best = run if len(run) > len(best) else best
    return best


def red_text_in(shot, x0, y0, x1, y1):
    """Pixels of the viewer's red error colour (255, 90, 90) inside a rectangle."""
    _, _, rows = shot
    n = 0
    for y in range(max(0, y0), min(len(rows), y1)):
        r = rows[y]
        for x in range(max(0, x0), min(len(r) // 3, x1)):
            if r[3 * x] > 200 and 60 < r[3 * x + 1] < 130 and 60 < r[3 * x + 2] < 130:
                n += 1
    return n


tmp = tempfile.mkdtemp(prefix="lfslam-spy-test-")
rfd, wfd = os.pipe()
xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(wfd), "-nolisten", "tcp", "-screen", "0", "1280x800x24"],
                        pass_fds=(wfd,), stdout=subprocess.DEVNULL, stderr=open(os.path.join(tmp, "xvfb.log"), "w"))
os.close(wfd)
display = b""
end = time.time() + 15
while not display.endswith(b"\n") and time.time() < end:
    if select.select([rfd], [], [], 0.5)[0]:
        chunk_ = os.read(rfd, 16)
        if not chunk_:
            break
        display += chunk_
if not display.strip():
    xvfb.kill()
    print("FAIL: Xvfb did not start:", open(os.path.join(tmp, "xvfb.log")).read()[-500:])
    sys.exit(1)
xenv = dict(os.environ, DISPLAY=":" + display.decode().strip())
xenv.pop("WAYLAND_DISPLAY", None)

publisher = Publisher()
publisher.start()
spy_log = os.path.join(tmp, "spy.log")
spy_proc = subprocess.Popen([spy, "--build-dir", build, "--open", "LFSLAM_REFOCUSED,LFSLAM_DEPTH",
                             "--lcm-url=" + URL], env=xenv, stdout=open(spy_log, "w"),
                            stderr=subprocess.STDOUT, start_new_session=True)
try:
    # 1. Both viewers open by themselves, sized to their images; move them apart.
    refocused = window("^LFSLAM_REFOCUSED  utime 1000111 ")
    depth = window("^LFSLAM_DEPTH  utime 1000111 ")
    check(refocused is not None and depth is not None,
          "both viewers opened, titled with channel and utime (after %.1f s)" % (time.time() - T0))
    # lcm-java never sizes its socket's receive buffer; lfslam-spy asks for 32 MiB, which the
    # kernel caps at net.core.rmem_max (docs/spy.md).
    with open("/proc/sys/net/core/rmem_max") as f:
        granted = min(32 << 20, int(f.read()))
    with open(spy_log) as f:
        spy_out = f.read()
    check("lfslam-spy: receive buffer %d bytes (asked %d)" % (granted, 32 << 20) in spy_out,
          "the spy's multicast socket got the receive buffer the kernel allows (%d bytes): %s" %
          (granted, spy_out[-400:]))
    if refocused and depth:
        # As a person would arrange them: lcm-spy's channel list on top, the viewers below it.
        main = window("^LCM Spy$", 5)
        if main:
            xdo("windowsize", main, "720", "200")
            xdo("windowmove", main, "0", "0")
        xdo("windowmove", refocused, "0", "210")
        width = int(dict(kv.split("=") for kv in xdo("getwindowgeometry", "--shell", refocused))["WIDTH"])
        xdo("windowmove", depth, str(width + 10), "210")
        time.sleep(2)  # lcm-spy's rates settle (they are computed once a second)
        title = " ".join(xdo("getwindowname", refocused))
        check("160x120" in title and "RGB" in title and "seq 7" in title,
              "the title has size, format and seq: " + title)
        shot, hits_a, hits_d = None, [], []
        end = time.time() + 10
        while time.time() < end and not (hits_a and hits_d):
            time.sleep(0.5)
            shot = screenshot()
            hits_a, hits_d = find(shot, frame_a), find(shot, depth_shown)
        check(len(hits_a) == 1, "the RGB frame on screen pixel for pixel, once: %s" % hits_a)
        check(len(hits_d) == 1, "the depth on screen stretched min..max, unknown marked: %s" % hits_d)
        write_png(out_png, shot)

        # 2. A malformed frame (size does not match 160x120 RGB): the image goes, red text comes.
        with publisher.lock:
            bus["LFSLAM_REFOCUSED"] = image(2000222, RGB, frame_a[:1000], W * 3, seq=8)
        check(window("^LFSLAM_REFOCUSED  utime 2000222 ", 10) is not None, "the malformed frame's title")
        time.sleep(0.5)
        shot = screenshot()
        write_png(out_png[:-4] + "_malformed.png", shot)
        ax, ay = hits_a[0] if hits_a else (20, 380)
        check(not find(shot, frame_a), "the old frame is not shown for a malformed one")
        check(red_text_in(shot, ax - 120, ay - 60, ax + 400, ay) > 30,
              "red error text above where the frame was")
        check(spy_proc.poll() is None, "lcm-spy still running after the malformed frame")

        # 3. The next good frame shows again.
        with publisher.lock:
            bus["LFSLAM_REFOCUSED"] = image(3000333, RGB, frame_b, W * 3, seq=9)
        check(window("^LFSLAM_REFOCUSED  utime 3000333 ", 10) is not None, "the next frame's title")
        hits_b, end = [], time.time() + 5
        while time.time() < end and not hits_b:
            time.sleep(0.3)
            hits_b = find(screenshot(), frame_b)
        check(len(hits_b) == 1, "the next good frame on screen: %s" % hits_b)

        # 4. lfslamd on the simulated array, on the same bus: what the viewer shows is the frame
        # a parallel subscriber decoded for the utime in its title.
        if lfslamd and os.path.exists(lfslamd):
            publisher.stop.set()
            publisher.join()
            receiver = Receiver()
            receiver.start()
            sim = os.path.join(tmp, "sim.yaml")
            with open(sim, "w") as f:
                f.write("preset: B\narray: {width: 240, height: 180, fx: 297, fy: 297}\n"
                        "room: {texel: 0.012}\n")
            cfg = os.path.join(tmp, "lfslamd.yaml")
            with open(cfg, "w") as f:
                f.write("driver: {kind: sim, sim_config: %s}\n" % sim)
                f.write("trigger: {rate_hz: 5, realtime: true}\n")
                f.write('lcm: {url: "%s", image_encoding: raw}\n' % URL)
            daemon = subprocess.Popen([lfslamd, "--config", cfg, "--max-snapshots", "150"],
                                      stdout=subprocess.DEVNULL,
                                      stderr=open(os.path.join(tmp, "lfslamd.log"), "w"))
            try:
                match, laid_out, end = None, False, time.time() + 30
                while time.time() < end and match is None and daemon.poll() is None:
                    time.sleep(0.3)
                    t1 = " ".join(xdo("getwindowname", refocused)).split()
                    frame = receiver.frames.get(int(t1[2])) if len(t1) > 2 and t1[2].isdigit() else None
                    if frame is None:
                        continue
                    if not laid_out:  # the viewers grew to lfslamd's size: side by side again
                        time.sleep(0.5)
                        width = int(dict(kv.split("=") for kv in
                                         xdo("getwindowgeometry", "--shell", refocused))["WIDTH"])
                        xdo("windowmove", depth, str(width + 10), "210")
                        laid_out = True
                        continue
                    shot = screenshot()
                    if " ".join(xdo("getwindowname", refocused)).split()[:3] != t1[:3]:
                        continue  # a newer frame arrived while the screen was read
                    hits = find(shot, frame[2], frame[0], frame[1])
                    if hits:
                        match = (t1, hits)
                check(match is not None, "lfslamd's refocused frame on screen pixel for pixel, as "
                      "a parallel subscriber decoded it (%d frames received)" % len(receiver.frames))
                end = time.time() + 10  # depth may come later; either side may lose a fragment
                while time.time() < end:
                    dtitle = " ".join(xdo("getwindowname", depth)).split()
                    if len(dtitle) > 2 and dtitle[2].isdigit() and \
                            int(dtitle[2]) in receiver.utimes.get("LFSLAM_DEPTH", []):
                        break
                    time.sleep(0.3)
                check(len(dtitle) > 4 and dtitle[2].isdigit()
                      and int(dtitle[2]) in receiver.utimes.get("LFSLAM_DEPTH", [])
                      and dtitle[4] in ("LE_GRAY16", "FLOAT_GRAY32"),
                      "the depth viewer shows lfslamd's depth: %s" % " ".join(dtitle))
                if match:  # both viewers on lfslamd's images now: the screenshot for the docs
                    write_png(out_png, screenshot())

                # A person's double-click (xdotool, real X events) on LFSLAM_REFERENCE's row of
                # lcm-spy's table (sorted by channel) opens its viewer.
                ref = None
                for _ in range(10):
                    names = sorted(receiver.channels)
                    lines = table_rows(screenshot(), 3, 300, 200)
                    if len(lines) in (len(names), len(names) + 1) and "LFSLAM_REFERENCE" in names:
                        bottoms = lines[len(lines) - len(names):]
                        y = bottoms[names.index("LFSLAM_REFERENCE")] - 8
                        xdo("mousemove", "--sync", "60", str(y))
                        xdo("click", "--repeat", "2", "--delay", "120", "1")
                        ref = window("^LFSLAM_REFERENCE  utime ", 10)
                        break
                    time.sleep(0.5)
                check(ref is not None, "a double-click on LFSLAM_REFERENCE's row opens its viewer "
                      "(%d grid lines, channels %s)" % (len(lines), names))
                if ref:
                    xdo("windowmove", ref, "730", "0")  # out of the way of the others
            finally:
                receiver.stop.set()
                daemon.terminate()
                daemon.wait(20)

            # 5. lfslamd's default encoding, JPEG (MJPEG): decoded, no error text.
            daemon = subprocess.Popen([lfslamd, "--config", cfg, "--max-snapshots", "150",
                                       "--set", "lcm.image_encoding=jpeg"], stdout=subprocess.DEVNULL,
                                      stderr=open(os.path.join(tmp, "lfslamd-jpeg.log"), "w"))
            try:
                jpeg_window = window("^LFSLAM_REFOCUSED  utime [0-9]+  240x180  MJPEG ", 20)
                check(jpeg_window is not None, "lfslamd's JPEG frames in the viewer's title")
                time.sleep(0.5)
                g = dict(kv.split("=") for kv in xdo("getwindowgeometry", "--shell", refocused))
                x, y, w, h = (int(g[k]) for k in ("X", "Y", "WIDTH", "HEIGHT"))
                shot = screenshot()
                colours = {shot[2][yy][3 * xx:3 * xx + 3] for yy in range(y, min(y + h, shot[1]))
                           for xx in range(x, min(x + w, shot[0]))}
                check(red_text_in(shot, x, y, x + w, y + 60) < 5 and len(colours) > 500,  # text lines: top
                      "the JPEG frame shown without error text (%d colours in the viewer)" % len(colours))
            finally:
                daemon.terminate()
                daemon.wait(20)

            # 6. The main job (deploy/lfslamd-sim.yaml: 720x540 at 10 Hz, 0.8 MB depth images) for
            # 30 s: the depth viewer's count (the title's #N) grows by every LFSLAM_DEPTH message
            # lfslamd published. The kernel caps the spy's receive buffer at net.core.rmem_max.
            with open("/proc/sys/net/core/rmem_max") as f:
                rmem_max = int(f.read())
            if os.environ.get("LFSLAM_SANITIZED"):
                print("note: a sanitizer build: the full-size count is left out (it measures the "
                      "spy's reception, not lfslamd's memory, and the sanitizer slows lfslamd 3-10 x)")
            elif rmem_max < (4 << 20):
                print("note: net.core.rmem_max %d is below 4 MiB: the full-size count is left out "
                      "(docs/bringup.md, \"The LCM bus\")" % rmem_max)
            else:
                def depth_count():
                    t = " ".join(xdo("getwindowname", depth)).split()
                    return int(t[-1][1:]) if t and t[-1][:1] == "#" and t[-1][1:].isdigit() else None
                before = depth_count()
                main_cfg = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(spy))),
                                        "deploy", "lfslamd-sim.yaml")
                r = subprocess.run([lfslamd, "--config", main_cfg, "--duration", "30",
                                    "--set", "lcm.url=" + URL], capture_output=True, text=True,
                                   timeout=180)
                m = re.search(r"processed +([0-9]+)", r.stdout)
                # The last messages' way through the spy (its viewer polls every 40 ms).
                end, after = time.time() + 15, None
                while time.time() < end:
                    after = depth_count()
                    if m is None or after is None or before is None or \
                            after - before >= int(m.group(1)):
                        break
                    time.sleep(0.5)
                got = after - before if after is not None and before is not None else None
                print("main job, 30 s: lfslam-spy received %s of the %s LFSLAM_DEPTH messages "
                      "lfslamd published" % (got, m.group(1) if m else "?"))
                check(r.returncode == 0 and m is not None and int(m.group(1)) > 0 and
                      got == int(m.group(1)),
                      "a 30 s main-job run: lfslam-spy received %s of the %s LFSLAM_DEPTH messages "
                      "(receive buffer capped at %d bytes)" % (got, m.group(1) if m else "?", rmem_max))
        else:
            print("note: no lfslamd given or built; its part is left out")
        if os.environ.get("LFSLAM_SPY_DOCS_PNG"):
            shutil.copyfile(out_png, os.environ["LFSLAM_SPY_DOCS_PNG"])
finally:
    publisher.stop.set()
    alive = spy_proc.poll() is None
    if alive:
        os.killpg(spy_proc.pid, 15)
        try:
            spy_proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(spy_proc.pid, 9)
    xvfb.terminate()
    xvfb.wait(10)

log = open(spy_log).read()
shutil.copyfile(spy_log, out_png + ".log")  # lcm-spy's output, beside the screenshot
check(alive, "lcm-spy ran to the end: " + log[-1500:])
# Java stack traces: ours fail the test; lcm-spy's own (its channel table is updated from the LCM
# thread, a race of lcm-spy's) are only shown.
traces = [t for t in log.split("\nException in thread ")[1:]] + \
    ([log] if log.startswith("Exception in thread ") else [])
ours = [t for t in traces if "lfslam.spy" in t]
check(not ours, "nothing thrown by the viewer in lcm-spy: " + (ours[0][:1500] if ours else ""))
for t in traces:
    if t not in ours:
        print("note: lcm-spy itself threw:", t[:600])
print("screenshot: %s; %.1f s" % (out_png, time.time() - T0))
shutil.rmtree(tmp, ignore_errors=True)
finish()
