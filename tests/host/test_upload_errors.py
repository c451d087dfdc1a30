#!/usr/bin/python3
"""Every reason a device refuses a limit-model upload reaches the user: `qtrack upload`
prints the device's own reason (the MODEL state's last-error byte, numbered as in
include/qtrack/err.h and docs/protocol.md), the previous model stays active, and a device
that does not answer is told apart from one that refuses.

Model-level reasons: corrupted model files sent with --unchecked to the simulated board
(it checks them itself). Upload-protocol reasons: a relay between the tool (on a pty,
serial:PATH) and the simulated board rewrites one upload report on its way to the device
(resealing its CRC-16), as a faulty link or a buggy host would.

usage: test_upload_errors.py QTRACK SIM_BOARD
"""
import os
import select
import struct
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, cobs_dec, cobs_enc, crc16, finish, limit_model  # noqa: E402

QT, BOARD = sys.argv[1], sys.argv[2]
tmp = tempfile.mkdtemp(prefix="qtrack-uperr-")
blob = limit_model(QT, tmp)
good = os.path.join(tmp, "good.qvol")
open(good, "wb").write(blob)
SIM = "sim:shoulder,--start-paused"


def qtrack(*args, timeout=60):
    p = subprocess.run([QT, *args], capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout + p.stderr


# -- the model's own checks, on the device (the header layout of docs/model-format.md) --
def spoiled(name, edit):
    b = bytearray(blob)
    b = edit(b)
    path = os.path.join(tmp, name + ".qvol")
    open(path, "wb").write(bytes(b))
    return path


def setb(i, v):
    def f(b):
        b[i] = v
        return b
    return f


cases = [
    ("magic", setb(0, ord("X")), "not a limit model (bad magic)", -81),
    ("version", setb(4, 9), "unknown model format version", -82),
    ("kind", setb(5, 9), "unknown model kind", -83),
    ("reserved", setb(6, 1), "model parameter out of range", -86),
    ("short", lambda b: b[:10], "model truncated", -80),
    ("trailing", lambda b: b + b"\x00", "model payload size does not match its parameters", -84),
    ("payload", lambda b: b[:40] + bytes([b[40] ^ 0xFF]) + b[41:], "model CRC mismatch", -85),
]
for name, edit, reason, code in cases:
    path = spoiled(name, edit)
    rc, out = qtrack("upload", path, "-d", SIM)
    check(rc == 2 and "not a valid model" in out and reason in out,
          "%s: refused on the host without --unchecked: %d %s" % (name, rc, out.strip()))
    rc, out = qtrack("upload", path, "--unchecked", "-d", SIM)
    check(rc == 1 and "refused the upload (COMMIT)" in out and reason in out and "(error %d)" % code in out,
          "%s: the device's reason printed: %d %s" % (name, rc, out.strip()))

# a valid model larger than the device's buffer (a 16-cell grid: 6 x 16^2 x 4 bytes + header)
poses = os.path.join(tmp, "sh.csv")
big = os.path.join(tmp, "big.qvol")
subprocess.run([QT, "learn", poses, "--cells", "16", "-o", big], check=True, capture_output=True)
check(os.path.getsize(big) > 4096, "the 16-cell grid is larger than the sim board's 4 KiB: %d" % os.path.getsize(big))
rc, out = qtrack("upload", big, "-d", SIM)
check(rc == 1 and "refused the upload (BEGIN)" in out and "larger than the device takes" in out and "(error -71)" in out,
      "too large for the device: %d %s" % (rc, out.strip()))


# -- the upload protocol's checks, through a relay that rewrites one report ---------------
class Relay:
    """tool <-> pty <-> this relay <-> qtrack-sim-board (stdin/stdout). Host frames pass
    whole; `edit(op, body)` may rewrite a MODEL set report's fields (body = bytes 1..61)."""

    def __init__(self, edit):
        self.edit = edit
        self.m, s = os.openpty()
        self.path = os.ttyname(s)
        self.board = subprocess.Popen([BOARD, "shoulder", "--start-paused"], stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        self.stop = False
        self.t = threading.Thread(target=self.run, daemon=True)
        self.t.start()

    def host_frame(self, raw):
        f = cobs_dec(raw) if raw else b""
        if len(f) == 65 and f[0] == 0x02 and f[1] == 0x23:
            r = bytearray(f[1:])
            new = self.edit(r[1], bytes(r[1:62]))
            if new is not None:
                r[1:62] = new
                r[62:64] = struct.pack("<H", crc16(bytes(r[:62])))
                return cobs_enc(b"\x02" + bytes(r))
        return raw + b"\x00"

    def run(self):
        buf = b""
        out = self.board.stdout.fileno()
        while not self.stop:
            r, _, _ = select.select([self.m, out], [], [], 0.1)
            if self.m in r:
                try:
                    buf += os.read(self.m, 4096)
                except OSError:  # no tool on the pty just now
                    buf = b""
                    time.sleep(0.05)
                while b"\x00" in buf:
                    raw, buf = buf.split(b"\x00", 1)
                    try:
                        self.board.stdin.write(self.host_frame(raw))
                        self.board.stdin.flush()
                    except BrokenPipeError:
                        return
            if out in r:
                d = os.read(out, 4096)
                if not d:
                    return
                os.write(self.m, d)

    def close(self):
        self.stop = True
        self.t.join(2)
        self.board.kill()
        self.board.wait()


def begin(edit_total=None, edit_crc=None):
    def f(op, body):
        if op != 1:
            return None
        total, crc = struct.unpack("<II", body[1:9])
        if edit_total:
            total = edit_total(total)
        if edit_crc:
            crc ^= 0xDEADBEEF
        return body[:1] + struct.pack("<II", total, crc) + body[9:]
    return f


def first_chunk_offset(op, body):
    if op == 2 and struct.unpack("<I", body[1:5])[0] == 0:
        return body[:1] + struct.pack("<I", 48) + body[5:]
    return None


def begin_to_abort(op, body):
    return bytes([4]) + bytes(len(body) - 1) if op == 1 else None


proto_cases = [
    ("no BEGIN (turned into ABORT)", begin_to_abort, "(chunk at 0)", "upload step without BEGIN", -70),
    ("chunk out of order", first_chunk_offset, "(chunk at 0)", "upload chunk out of order", -72),
    ("total too short", begin(edit_total=lambda t: t - 10), "(chunk at", "a chunk beyond its total", -71),
    ("total too long", begin(edit_total=lambda t: t + 1), "(COMMIT)", "committed before it was complete", -73),
    ("CRC-32 announced wrong", begin(edit_crc=True), "(COMMIT)", "do not match the CRC-32 announced", -74),
]
for name, edit, step, reason, code in proto_cases:
    r = Relay(edit)
    try:
        rc, out = qtrack("upload", good, "-d", "serial:" + r.path)
        check(rc == 1 and step in out and reason in out and "(error %d)" % code in out,
              "%s: %d %s" % (name, rc, out.strip()))
        rc, out = qtrack("info", "-d", "serial:" + r.path)
        check(rc == 0 and "no model" in out and "last upload refused" in out and reason in out,
              "%s: info shows no model and the reason: %s" % (name, out.strip()))
    finally:
        r.close()

# a device that does not answer at all is not said to refuse
m, s = os.openpty()
rc, out = qtrack("upload", good, "-d", "serial:" + os.ttyname(s), timeout=120)
check(rc == 1 and "refused" not in out and ("did not answer" in out or "no answer" in out),
      "a silent device: %d %s" % (rc, out.strip()))
os.close(m), os.close(s)

finish("test_upload_errors")
