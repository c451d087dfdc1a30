"""Shared helpers of the host tests: counted checks and a summary exit; the device link
(COBS frames, CRC-16/CCITT-FALSE, report layouts) written from docs/protocol.md."""
import struct
import sys
import zlib

failures = 0
checks = 0
verbose = False  # a test that reports its measures sets it: every check printed, "ok" or "FAIL"


def check(cond, what):
    """Counts a check; prints what failed (with verbose, what passed too)."""
    global failures, checks
    checks += 1
    if not cond:
        failures += 1
        print("FAIL:", what, flush=True)
    elif verbose:
        print("ok   " + what, flush=True)


def finish(name):
    print("%s: %d checks, %d failed" % (name, checks, failures))
    sys.exit(1 if failures else 0)


def crc16(b):
    c = 0xFFFF
    for x in b:
        c ^= x << 8
        for _ in range(8):
            c = ((c << 1) ^ 0x1021) & 0xFFFF if c & 0x8000 else (c << 1) & 0xFFFF
    return c


def cobs_enc(data):
    out, block = bytearray(), bytearray()
    for x in data:
        if x == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(x)
            if len(block) == 254:
                out += b"\xff" + block
                block = bytearray()
    out += bytes([len(block) + 1]) + block
    return bytes(out) + b"\x00"


def cobs_dec(frame):
    out, i = bytearray(), 0
    while i < len(frame):
        code = frame[i]
        i += 1
        out += frame[i:i + code - 1]
        i += code - 1
        if code != 0xFF and i < len(frame):
            out.append(0)
    return bytes(out)


IDENTITY = (1, 0, 0, 0, 1, 0, 0, 0, 1)  # the CONFIG report's mount matrix, body = chip


def report(rid, body):
    b = bytes([rid]) + body
    b = b + bytes(62 - len(b))
    return b + struct.pack("<H", crc16(b))


def set_feature(r):
    return cobs_enc(b"\x02" + r)


def get_feature(rid):
    return cobs_enc(bytes([0x03, rid]))


def samples(frames):
    out = []
    for f in frames:
        if f[0] != 0x01 or len(f) < 2 or f[1] != 0x01:  # input frames of the SAMPLES report (not RAW, SEGMENTS)
            continue
        r = f[1:]
        check(len(r) == 64 and struct.unpack("<H", r[62:64])[0] == crc16(r[:62]), "input report CRC")
        n, seq, t0, status = r[1], *struct.unpack("<HIH", r[2:10])
        for k in range(n):
            dt, qw, qx, qy, qz, margin, flags = struct.unpack("<HhhhhhB", r[10 + 13 * k:23 + 13 * k])
            out.append(dict(seq=(seq + k) & 0xFFFF, t=t0 + dt, q=(qw, qx, qy, qz), margin=margin / 64.0, flags=flags,
                            status=status))
    return out


def model_upload(blob, crc=None, chunk=48):
    crc = zlib.crc32(blob) if crc is None else crc
    b = set_feature(report(0x23, struct.pack("<BII", 1, len(blob), crc)))
    for off in range(0, len(blob), chunk):
        part = blob[off:off + chunk]
        b += set_feature(report(0x23, struct.pack("<BIB", 2, off, len(part)) + part))
    return b + set_feature(report(0x23, b"\x03"))


def limit_model(qt, tmp, kind="cone"):
    """A limit model of the first 25 s of a shoulder session (flexion only), a cone unless
    kind says otherwise: the later movements of the session leave it. Returns the model
    file's bytes."""
    import os
    import subprocess
    sim = os.path.join(tmp, "sh.csv")
    subprocess.run([qt, "sim", "shoulder", "--seed", "1", "--duration", "25", "--rate", "50", "--noise", "icm42688",
                    "-o", sim], check=True, capture_output=True)
    model = os.path.join(tmp, "m.qvol")
    subprocess.run([qt, "learn", sim, "--kind", kind, "-o", model], check=True, capture_output=True)
    return open(model, "rb").read()


# ---- orientation paths (scipy), for the tests and benchmarks that replay motion ----
def rot(wxyz):
    """scipy Rotations of rows w, x, y, z"""
    import numpy as np
    from scipy.spatial.transform import Rotation
    a = np.atleast_2d(wxyz)
    return Rotation.from_quat(np.c_[a[:, 1], a[:, 2], a[:, 3], a[:, 0]])


def wxyz(r):
    """rows w, x, y, z of scipy Rotations"""
    import numpy as np
    q = r.as_quat()
    return np.c_[q[:, 3], q[:, :3]]


def write_path(path, t, q):
    """a t,qw,qx,qy,qz file (qtrack sim replay's, the simulated board's replay)"""
    with open(path, "w") as f:
        f.write("t,qw,qx,qy,qz\n")
        for ti, qi in zip(t, q):
            f.write("%.6f,%.9f,%.9f,%.9f,%.9f\n" % (ti, *qi))
