#!/usr/bin/python3
"""A simulated board that stays up (qtrack sim-device, qtrack-sim-board --listen): separate
commands see one board with one state, as with a real device -- upload, then info shows the
model's CRC (the file's CRC-32, computed here), stream flags violations of it, tare re-zeroes
the next stream; an upload killed halfway keeps the previous model; a board stopped under a
running stream is a device that went away (exit 1, the log complete); the one-shot sim:NAME,opts
is untouched. The boards live in a private runtime folder and are stopped at the end.

usage: test_sim_device.py QTRACK
"""
import os
import re
import struct
import subprocess
import sys
import tempfile
import time
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, cobs_enc, finish, limit_model, report  # noqa: E402

QT = sys.argv[1]
tmp = tempfile.mkdtemp(prefix="qtrack-simdev-")
env = dict(os.environ, XDG_RUNTIME_DIR=tmp)


def run(*args, timeout=60):
    p = subprocess.run([QT, *args], capture_output=True, text=True, timeout=timeout, env=env)
    return p.returncode, p.stdout, p.stderr


def rows(path):
    out = []
    for line in open(path).read().splitlines()[1:]:
        f = line.split(",")
        out.append(dict(t=float(f[0]), q=[float(x) for x in f[2:6]], inside=int(f[6]), flags=int(f[8])))
    return out


blob = limit_model(QT, tmp)  # a cone of the first 25 s of a shoulder session: later moves leave it
model = os.path.join(tmp, "m.qvol")
try:
    # 60 s of motion at 10 times real time, then the body lies still (for the tare below): long
    # enough that the stream below sees the moves that leave the model however slowly the
    # commands before it run (a loaded machine under ASan took over 1.5 s for them)
    rc, out, err = run("sim-device", "start", "shoulder", "--speed", "10", "--seed", "1", "--duration", "60")
    t_start = time.time()
    check(rc == 0 and "sim:shoulder is up" in out, "start: %d %s %s" % (rc, out, err))
    rc, out, err = run("sim-device", "start", "shoulder")
    check(rc == 1 and "already runs" in err, "a second start of the same name refused: %r" % err.strip())
    rc, out, err = run("sim-device", "start", "random", "--name", "r2", "--rate", "0")
    check(rc == 2 and "--rate" in err, "a bad option refused before starting: %d %r" % (rc, err.strip()))
    rc, out, _ = run("sim-device", "list")
    # by the device's name: the listed path's random temporary folder may hold "r2" (a CI run's did)
    check("sim:shoulder" in out and "sim:r2" not in out, "list: %r" % out)

    rc, out, _ = run("info", "-d", "sim:shoulder")
    check(rc == 0 and "no model" in out, "info before the upload: %r" % out)
    rc, out, err = run("upload", model, "-d", "sim:shoulder")
    crc = "%08x" % zlib.crc32(blob)
    check(rc == 0 and crc in out, "upload: %r %r" % (out, err))
    rc, out, _ = run("info", "-d", "sim:shoulder")
    check(rc == 0 and "model %d bytes, CRC %s" % (len(blob), crc) in out, "info after the upload (a new command): %r" % out)

    log1 = os.path.join(tmp, "s1.csv")
    rc, _, err = run("stream", "-d", "sim:shoulder", "--duration", "20", "-o", log1)
    r1 = rows(log1) if rc == 0 else []
    check(rc == 0 and len(r1) > 700 and all(r["flags"] & 2 for r in r1) and any(not r["inside"] for r in r1),
          "stream: the uploaded model checked, violations flagged: %d rows %r" % (len(r1), err[-200:]))

    # once the scenario is over the board lies still: a tare then makes the next stream start
    # at the identity, however long the commands take in between
    time.sleep(max(0.0, t_start + 60 / 10 + 0.5 - time.time()))
    rc, out, err = run("tare", "-d", "sim:shoulder")
    check(rc == 0 and "tared" in out, "tare: %r" % err)
    log2 = os.path.join(tmp, "s2.csv")
    rc, _, err = run("stream", "-d", "sim:shoulder", "--duration", "0.2", "-o", log2)
    r2 = rows(log2) if rc == 0 else []
    check(rc == 0 and r2 and abs(r2[0]["q"][0]) > 0.999, "stream after tare: re-zeroed, first q %s" % (r2 and r2[0]["q"]))
    check(r2 and r1 and r2[0]["t"] > r1[-1]["t"], "one board: its time goes on between commands")

    # an upload killed halfway: BEGIN and two chunks of another model, then the tool is gone
    odir = os.path.join(tmp, "o")
    os.makedirs(odir)
    other = limit_model(QT, odir, kind="implicit")
    fd = os.open(os.path.join(tmp, "qtrack", "shoulder.pty"), os.O_RDWR | os.O_NOCTTY)
    half = cobs_enc(b"\x02" + report(0x23, struct.pack("<BII", 1, len(other), zlib.crc32(other))))
    for off in (0, 48):
        half += cobs_enc(b"\x02" + report(0x23, struct.pack("<BIB", 2, off, 48) + other[off:off + 48]))
    os.write(fd, b"\x00" + half)
    time.sleep(0.5)
    os.close(fd)
    rc, out, _ = run("info", "-d", "sim:shoulder")
    check(rc == 0 and "CRC %s" % crc in out and "an upload is open" in out,
          "after an upload killed halfway the old model is active: %r" % out)
    omodel = os.path.join(tmp, "other.qvol")
    open(omodel, "wb").write(other)
    rc, out, err = run("upload", omodel, "-d", "sim:shoulder")
    rc2, info, _ = run("info", "-d", "sim:shoulder")
    check(rc == 0 and "CRC %08x" % zlib.crc32(other) in info, "a later upload goes through: %r %r" % (err, info))

    # a one-shot board with options is its own board, not the one that stays up
    rc, out, _ = run("info", "-d", "sim:shoulder,--seed=3")
    check(rc == 0 and "no model" in out, "sim:NAME,options is a one-shot board: %r" % out)

    # the board stopped under a running stream: a device that went away, the log complete
    log3 = os.path.join(tmp, "s3.csv")
    p = subprocess.Popen([QT, "stream", "-d", "sim:shoulder", "-o", log3], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, env=env)
    time.sleep(2)
    rc, out, _ = run("sim-device", "stop", "shoulder")
    err = p.communicate(timeout=30)[1]
    m = re.search(r"(\d+) samples", err)
    n3 = len(open(log3).read().splitlines()) - 1 if os.path.exists(log3) else -1
    check(rc == 0 and p.returncode == 1 and "went away" in err and m and n3 == int(m.group(1)) and n3 > 0,
          "stopped under a stream: exit %s, %s rows for %s samples: %r" % (p.returncode, n3, m and m.group(1),
                                                                           err.strip()[-160:]))
    rc, out, _ = run("sim-device", "list")
    check("no simulated device" in out, "none left: %r" % out)
finally:
    subprocess.run([QT, "sim-device", "stop", "shoulder"], capture_output=True, env=env)

finish("test_sim_device")
