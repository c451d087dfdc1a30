#!/usr/bin/python3
"""The simulated board (boards/sim, firmware/app) end to end over its byte-stream link,
with a decoder written here from docs/protocol.md (COBS, CRC-16/CCITT-FALSE, the report
layouts): INFO, a limit-model upload in chunks, streaming with violations flagged, a
corrupt upload refused while the previous model stays active, and faults injected into the
sensor stream (NaN, lost samples, saturation) counted while the loop keeps going.

usage: test_sim_board.py QTRACK SIM_BOARD
"""
import os
import re
import struct
import subprocess
import sys
import tempfile
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, cobs_dec, cone_model, cobs_enc, finish, get_feature, model_upload, report, samples, set_feature  # noqa: E402,F401

QT, BOARD = sys.argv[1], sys.argv[2]
tmp = tempfile.mkdtemp(prefix="qtrack-board-")


def run_board(args, host_bytes):
    p = subprocess.run([BOARD, *args], input=host_bytes, capture_output=True)
    frames = [cobs_dec(f) for f in p.stdout.split(b"\x00") if f]
    return p.returncode, frames, p.stderr.decode()


blob = cone_model(QT, tmp)  # the later movements of the session leave it

config = set_feature(report(0x21, struct.pack("<HBB", 100, 2, 1)))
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
check(crc == zlib.crc32(blob) and err_code == -24, "previous model active (%08x), last error %d" % (crc, err_code))
check(all(x["flags"] & 0x02 for x in samples(frames)), "still checking against the previous model")

# garbage on the link and faults in the sensor stream: counted, the loop keeps its rate
host = cobs_enc(b"\x07junk") + b"\x01\x02\x03\x00" + set_feature(report(0x21, struct.pack("<HBB", 0, 2, 1))) + config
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
finish("test_sim_board")
