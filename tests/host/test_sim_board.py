#!/usr/bin/python3
"""The simulated board (boards/sim, firmware/app) end to end over its byte-stream link,
with a decoder written here from docs/protocol.md (COBS, CRC-16/CCITT-FALSE, the report
layouts): INFO, a limit-model upload in chunks, streaming with violations flagged, a
corrupt upload refused while the previous model stays active, and faults injected into the
sensor stream (NaN, lost samples, saturation) counted while the loop keeps going.

usage: test_sim_board.py QTRACK SIM_BOARD
"""
import math
import os
import re
import struct
import subprocess
import sys
import tempfile
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import IDENTITY, check, cobs_dec, limit_model, cobs_enc, finish, get_feature, model_upload, report, samples, set_feature  # noqa: E402,F401

QT, BOARD = sys.argv[1], sys.argv[2]
tmp = tempfile.mkdtemp(prefix="qtrack-board-")


def run_board(args, host_bytes):
    p = subprocess.run([BOARD, *args], input=host_bytes, capture_output=True)
    frames = [cobs_dec(f) for f in p.stdout.split(b"\x00") if f]
    return p.returncode, frames, p.stderr.decode()


blob = limit_model(QT, tmp)  # the later movements of the session leave it

config = set_feature(report(0x21, struct.pack("<HBB9b", 100, 2, 1, *IDENTITY)))
host = get_feature(0x20) + model_upload(blob) + get_feature(0x23) + config
rc, frames, err = run_board(["shoulder", "--seed", "1", "--duration", "60", "--start-paused"], host)
check(rc == 0, "board exit %d: %s" % (rc, err))
feats = {f[1]: f[1:] for f in frames if f[0] == 0x04}
acks = [f[1:] for f in frames if f[0] == 0x05]
info = feats.get(0x20)
check(info is not None and info[10:13] == b"sim", "INFO names the board: %r" % (info[:40] if info else None))
check(all(a[1] == 0 for a in acks) and len(acks) == 2 + (len(blob) + 47) // 48 + 1,
      "every SET acknowledged: %d acks" % len(acks))
ms = feats.get(0x23)
if ms:
    state, received, expected, crc, length = struct.unpack("<BIIII", ms[1:18])
    check(crc == zlib.crc32(blob) and length == len(blob), "active model CRC/length read back: %08x %d" % (crc, length))
s = samples(frames)
check(len(s) == 6001, "one sample per 10 ms for 60 s: %d" % len(s))
check(all((b["seq"] - a["seq"]) & 0xFFFF == 1 for a, b in zip(s, s[1:])), "sequence numbers continuous")
check(all(x["flags"] & 0x02 for x in s), "model flag on every sample")
inside = [x for x in s if x["flags"] & 0x01]
outside = [x for x in s if not x["flags"] & 0x01]
check(len(inside) > 500 and len(outside) > 500, "both inside (%d) and outside (%d) samples" % (len(inside), len(outside)))
# margins travel in 1/64 deg: a pose just inside may show 0
check(all(x["margin"] >= 0 for x in inside) and all(x["margin"] <= 0 for x in outside), "margin sign = inside flag")
check(all(abs(sum(v * v for v in x["q"]) / 2 ** 28 - 1) < 1e-3 for x in s), "unit quaternions")
check(all(sum(a * b for a, b in zip(x["q"], y["q"])) >= 0 for x, y in zip(s, s[1:])), "hemisphere-consistent stream")
v = int(re.search(r"(\d+) violations", err).group(1))
check(v > 0, "violations counted: %s" % err)

# a corrupt upload (wrong CRC-32) is refused and the previous model stays active
host = model_upload(blob) + model_upload(blob, crc=0x12345678) + get_feature(0x23) + config
rc, frames, err = run_board(["shoulder", "--duration", "2", "--start-paused"], host)
acks = [f[1:] for f in frames if f[0] == 0x05]
check(any(a[0] == 0x23 and a[1] == 1 for a in acks), "commit with a wrong CRC refused")
ms = [f[1:] for f in frames if f[0] == 0x04 and f[1] == 0x23][-1]
state, received, expected, crc, length, err_code = struct.unpack("<BIIIIb", ms[1:19])
check(crc == zlib.crc32(blob) and err_code == -74, "previous model active (%08x), last error %d (QT_E_UP_CRC, err.h)" % (crc, err_code))
check(all(x["flags"] & 0x02 for x in samples(frames)), "still checking against the previous model")

# garbage on the link and faults in the sensor stream: counted, the loop keeps its rate
host = cobs_enc(b"\x07junk") + b"\x01\x02\x03\x00" + set_feature(report(0x21, struct.pack("<HBB9b", 0, 2, 1, *IDENTITY))) + config
rc, frames, err = run_board(["random", "--duration", "6", "--start-paused", "--nan-at", "2", "--gap-at", "3",
                             "--sat-at", "4"], host)
s = samples(frames)
flags = [x["flags"] for x in s]
check(rc == 0 and len(s) == 601 - 5, "samples after 5 lost: %d" % len(s))
check(sum(1 for f in flags if f & 0x20) >= 4, "NaN readings flagged")
check(sum(1 for f in flags if f & 0x40) == 1, "the gap flagged once")
check(sum(1 for f in flags if f & 0x04) == 5, "saturation flagged")
check(int(re.search(r"(\d+) rejected reports", err).group(1)) >= 3, "bad frames counted: %s" % err)
check(all(abs(sum(v * v for v in x["q"]) / 2 ** 28 - 1) < 1e-3 for x in s), "estimate stays a rotation through NaN")

# replay: recorded orientations (t,qw,qx,qy,qz) drive the simulated IMU for the file's span
rec = os.path.join(tmp, "rec.csv")
with open(rec, "w") as f:
    f.write("t,qw,qx,qy,qz\n")
    for k in range(301):  # 3 s at 100 Hz, a turn about z at 30 deg/s
        a = math.radians(30 * k / 100) / 2
        f.write("%.2f,%.9f,0,0,%.9f\n" % (10 + k / 100, math.cos(a), math.sin(a)))
rc, frames, err = run_board(["replay", rec], b"")
check(rc == 0 and len(samples(frames)) == 301, "replay: 301 samples over 3 s: %d %s" % (len(samples(frames)), err))
# gyro only, ideal sensor: the estimate turns as the file does (closed form: 30 deg/s about z,
# on the device's input grid of 2000/32768 deg/s, docs/protocol.md RAW: it fuses what it reports)
LSB = 2000 / 32768
RATE = round(30 / LSB) * LSB  # 30.0293 deg/s
cfg = set_feature(report(0x21, struct.pack("<HBB9b", 100, 0, 1, *IDENTITY)))
rc, frames, err = run_board(["replay", rec, "--noise", "ideal", "--start-paused"], cfg)
s = samples(frames)
worst = 0.0
for x in s:
    q = [v / 16384 for v in x["q"]]
    q0 = [v / 16384 for v in s[0]["q"]]
    # relative turn q0* q, its angle from atan2 (acos near 1 would magnify Q1.14 steps)
    w0, x0, y0, z0 = q0
    w, xx, y, z = q
    r = (w0 * w + x0 * xx + y0 * y + z0 * z, w0 * xx - x0 * w - y0 * z + z0 * y,
         w0 * y + x0 * z - y0 * w - z0 * xx, w0 * z - x0 * y + y0 * xx - z0 * w)
    ang = 2 * math.degrees(math.atan2(math.sqrt(r[1] ** 2 + r[2] ** 2 + r[3] ** 2), abs(r[0])))
    worst = max(worst, abs(ang - RATE * (x["t"] - s[0]["t"]) * 1e-6))
check(len(s) == 301 and worst < 0.05, "replay follows the file: worst %.4f deg" % worst)
bad = os.path.join(tmp, "bad.csv")
open(bad, "w").write("t,qw,qx,qy,qz\n0,1,0,0,0\n0.01,1,0,x,0\n")
rc, frames, err = run_board(["replay", bad], b"")
check(rc == 2 and "bad.csv:3" in err, "replay: a bad field named by file:line: %s" % err.strip())
rc, frames, err = run_board(["replay"], b"")
check(rc == 2 and "replay wants a CSV" in err, "replay without a file")
finish("test_sim_board")
