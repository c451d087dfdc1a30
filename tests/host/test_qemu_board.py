#!/usr/bin/python3
"""A bare-metal image under qemu-system-arm against the host build of the same firmware (the
simulated board, of the same path): both get the same recorded IMU samples and the same
host frames; their link output must agree frame for frame (all but INFO, which names the
board), and their output quaternions bit for bit: the float path (mps2-an386, Cortex-M4F; its
filter uses only IEEE-exact operations, no libm) and the fixed-point path (microbit, Cortex-M0,
Q1.30 traces).
Scenarios: shoulder with a learned limit model uploaded, coning in 6D, two IMUs (a thorax and an
arm, the relative pose, SEGMENTS reports and the joint constraint) in 6D.

usage: test_qemu_board.py QTRACK SIM_BOARD IMAGE MACHINE float|fixed
"""
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import IDENTITY, check, cobs_dec, limit_model, cobs_enc, finish, get_feature, model_upload, report, samples, set_feature  # noqa: E402

QT, BOARD, IMAGE, MACHINE, PATH = sys.argv[1:6]
NAME = ("qemu-" + MACHINE).encode()
FMT = "f" if PATH == "float" else "i"
TOL = 0  # both paths bit for bit: the float filter uses IEEE-exact operations only (no libm)
QEMU = shutil.which("qemu-system-arm")
if not os.path.exists(IMAGE) or not QEMU:
    print("FAIL: need %s (make boards; make test does it) and qemu-system-arm (tools/deps.sh test)" % IMAGE)
    sys.exit(1)
tmp = tempfile.mkdtemp(prefix="qtrack-qemu-")


def frames_of(b):
    return [cobs_dec(f) for f in b.split(b"\x00") if f]


def run_pair(name, board_args, host):
    d = os.path.join(tmp, name)
    os.mkdir(d)
    imu, hostf, tr_h, tr_q, uart = (os.path.join(d, n) for n in ("imu.bin", "host.bin", "tr_host.bin", "tr_qemu.bin",
                                                                  "uart.bin"))
    open(hostf, "wb").write(host)
    p = subprocess.run([BOARD, *board_args, "--start-paused", "--imu-out", imu, "--trace", tr_h], input=host,
                       capture_output=True, timeout=300)
    check(p.returncode == 0, "%s: simulated board exit %d %s" % (name, p.returncode, p.stderr))
    q = subprocess.run([QEMU, "-M", MACHINE, "-icount", "shift=0", "-display", "none", "-monitor", "none",
                        "-serial", "file:" + uart, "-semihosting-config",
                        "enable=on,target=native,arg=qtrack,arg=%s,arg=%s,arg=%s" % (imu, hostf, tr_q), "-kernel", IMAGE],
                       capture_output=True, timeout=300)
    check(q.returncode == 0, "%s: QEMU exit %d %s" % (name, q.returncode, q.stderr + q.stdout))
    print("%s: %s / %s" % (name, p.stderr.decode().strip(), (q.stdout + q.stderr).decode().strip()))
    fh, fq = frames_of(p.stdout), frames_of(open(uart, "rb").read() if os.path.exists(uart) else b"")
    a = open(tr_h, "rb").read()
    b = open(tr_q, "rb").read() if os.path.exists(tr_q) else b""
    th = struct.unpack("<%d%s" % (len(a) // 4, FMT), a)
    tq = struct.unpack("<%d%s" % (len(b) // 4, FMT), b)
    if PATH == "fixed":  # the integer path against the float one on the same samples
        fl = BOARD.replace("-fixed", "")
        tr_f = os.path.join(d, "tr_float.bin")
        subprocess.run([fl, *board_args, "--start-paused", "--imu-in", imu, "--trace", tr_f], input=host,
                       capture_output=True, timeout=300, check=True)
        c = open(tr_f, "rb").read()
        tf = struct.unpack("<%df" % (len(c) // 4), c)
        check(all(math.isfinite(v) for v in tf), "%s: float trace finite" % name)
        worst = 0.0
        for k in range(0, min(len(tf), len(tq)) - 3, 4):
            a, b = tf[k:k + 4], [v / 2 ** 30 for v in tq[k:k + 4]]
            w = sum(a[i] * b[i] for i in range(4))  # the angle of a* b, 2 atan2(|vec|, |w|): norm-blind
            v = (a[0] * b[1] - a[1] * b[0] - a[2] * b[3] + a[3] * b[2], a[0] * b[2] + a[1] * b[3] - a[2] * b[0] - a[3] * b[1],
                 a[0] * b[3] - a[1] * b[2] + a[2] * b[1] - a[3] * b[0])
            worst = max(worst, 2 * math.degrees(math.atan2(math.sqrt(sum(c * c for c in v)), abs(w))))
        # bound: as before (0.1 deg, twice the 0.049 the BROAD test once read through acos; the filters
        # agree to 0.009 deg there now, docs/fusion.md); the joint's float/fixed rounding comes on top
        check(len(tf) == len(tq) and worst < 0.1, "%s: fixed vs float path: worst %.4f deg" % (name, worst))
        print("%s: fixed vs float path on the same samples: worst %.4f deg" % (name, worst))
    return fh, fq, th, tq, (q.stdout + q.stderr).decode()


def compare(name, fh, fq, th, tq):
    info_h = [f for f in fh if f[:2] == b"\x04\x20"]
    info_q = [f for f in fq if f[:2] == b"\x04\x20"]
    check(len(info_q) == len(info_h) and all(f[11:11 + len(NAME)] == NAME for f in info_q),
          "%s: INFO names the QEMU board" % name)
    rest_h = [f for f in fh if f[:2] != b"\x04\x20"]
    rest_q = [f for f in fq if f[:2] != b"\x04\x20"]
    same = sum(1 for x, y in zip(rest_h, rest_q) if x == y)
    check(len(rest_h) == len(rest_q) and same == len(rest_h),
          "%s: link output frame for frame: %d/%d identical (%d from QEMU)" % (name, same, len(rest_h), len(rest_q)))
    dmax = max((abs(x - y) for x, y in zip(th, tq)), default=float("inf"))
    check(len(th) == len(tq) and len(th) > 0 and dmax <= TOL,
          "%s: output quaternions within %g: %d/%d values, max diff %.3g" % (name, TOL, len(tq), len(th), dmax))
    print("%s: %d frames, %d identical; %d quaternions, max |diff| %.3g" % (name, len(rest_h), same, len(th) // 4,
                                                                          dmax))


# shoulder, with a grid (the default kind) of the first 25 s of the session uploaded, and a
# junk frame: the grid's locate and judge run on the board (fixed point on the M0) and must
# match the host to the bit (inside flag and margin are in every sample report)
blob = limit_model(QT, tmp, kind="grid")  # the later movements of the session leave it
host = (cobs_enc(b"\x07junk") + get_feature(0x20) + model_upload(blob) + get_feature(0x23) +
        set_feature(report(0x21, struct.pack("<HBB9b", 100, 2, 1, *IDENTITY))))
fh, fq, th, tq, out = run_pair("shoulder", ["shoulder", "--seed", "1", "--duration", "60"], host)
compare("shoulder", fh, fq, th, tq)
s = samples(fq)
check(len(s) == 6001 and all(x["flags"] & 0x02 for x in s), "shoulder: 6001 samples checked against the model")
n_out = sum(1 for x in s if not x["flags"] & 0x01)
check(500 < n_out < 5500, "shoulder: violations flagged by the QEMU image (%d of %d outside)" % (n_out, len(s)))
ms = [f for f in fq if f[:2] == b"\x04\x23"]
check(ms and struct.unpack("<I", ms[-1][11:15])[0] == zlib.crc32(blob), "shoulder: QEMU holds the uploaded model")
check(" 1 rejected reports" in out, "shoulder: the junk frame counted: " + out)

# coning in 6D at 200 Hz, against the shoulder's cone (coning leaves it: the cone's path runs)
host = model_upload(limit_model(QT, tmp)) + set_feature(report(0x21, struct.pack("<HBB9b", 200, 1, 1, *IDENTITY)))
fh, fq, th, tq, out = run_pair("coning", ["coning", "--seed", "2", "--duration", "30"], host)
compare("coning", fh, fq, th, tq)
s = samples(fq)
check(len(s) == 6001 and all(x["flags"] & 0x02 for x in s), "coning: 200 Hz for 30 s, every sample checked")

# two IMUs in 6D: the recording carries both sensors' samples (the reference's of each instant
# first); CONFIG turns the relative pose, the SEGMENTS reports and the joint centre on (the
# simulated shoulder's geometry): the joint constraint runs in float on both (soft-float on the M0)
cfg2 = struct.pack("<HBB9bBB9b6h", 100, 1, 1 | 4, *IDENTITY, 0, 1, *IDENTITY, 180, 100, -100, -150, 0, 0)
host = get_feature(0x20) + set_feature(report(0x21, cfg2))
fh, fq, th, tq, out = run_pair("two-imu", ["shoulder", "--two-imu", "--trunk-turn", "180", "--walk", "1.8", "--seed", "4",
                                           "--duration", "40", "--rest-start", "3"], host)
compare("two-imu", fh, fq, th, tq)
s = samples(fq)
segs = [f for f in fq if f[:2] == b"\x01\x03"]
check(len(s) == 4301 and not any(x["flags"] & 0x80 for x in s), "two-imu: 4301 instants, none with a sensor lost")
check(len(segs) >= 4301 // 2, "two-imu: the SEGMENTS reports streamed (%d)" % len(segs))

# faults: NaN readings, lost samples, saturation (made by the simulated board and carried
# by the recording), a malformed frame and a corrupt model upload after a good one; both
# builds count them alike, keep the previous model and keep going
host = (model_upload(blob) + model_upload(blob, crc=0x12345678) + cobs_enc(b"\x01\x02\x03") +
        get_feature(0x23) + get_feature(0x25) + set_feature(report(0x21, struct.pack("<HBB9b", 100, 2, 1, *IDENTITY))))
fh, fq, th, tq, out = run_pair("faults", ["random", "--seed", "3", "--duration", "6", "--nan-at", "2", "--gap-at", "3",
                                          "--sat-at", "4"], host)
compare("faults", fh, fq, th, tq)
s = samples(fq)
flags = [x["flags"] for x in s]
check(len(s) == 601 - 5, "faults: 5 samples lost, the rest streamed: %d" % len(s))
check(sum(1 for f in flags if f & 0x20) >= 4 and sum(1 for f in flags if f & 0x40) == 1 and
      sum(1 for f in flags if f & 0x04) == 5, "faults: NaN, gap and saturation flagged")
check(all(f & 0x02 for f in flags), "faults: the previous model stays active")
ms = [f for f in fq if f[:2] == b"\x04\x23"]
check(ms and struct.unpack("<I", ms[-1][11:15])[0] == zlib.crc32(blob) and struct.unpack("<b", ms[-1][19:20])[0] == -74,
      "faults: corrupt upload refused, previous model kept")
check(" 1 rejected reports" in out, "faults: the malformed frame counted: " + out)

# bad input: missing files end the run with a message and a failing exit; a recording cut
# inside a record streams the whole records only
qemu = [QEMU, "-M", MACHINE, "-icount", "shift=0", "-display", "none", "-monitor", "none", "-serial", "null",
        "-kernel", IMAGE, "-semihosting-config"]
q = subprocess.run(qemu + ["enable=on,target=native,arg=qtrack,arg=/nonexistent/imu.bin,arg=/nonexistent/h.bin"],
                   capture_output=True, timeout=60)
check(q.returncode != 0 and b"cannot open" in q.stdout + q.stderr, "missing files: exit %d" % q.returncode)
d = os.path.join(tmp, "coning")
cut = os.path.join(tmp, "cut.bin")
open(cut, "wb").write(open(os.path.join(d, "imu.bin"), "rb").read()[:44 * 10 + 20])
q = subprocess.run(qemu + ["enable=on,target=native,arg=qtrack,arg=%s,arg=%s" % (cut, os.path.join(d, "host.bin"))],
                   capture_output=True, timeout=60)
check(q.returncode == 0 and b": 10 samples" in q.stdout + q.stderr, "cut recording: %r" % (q.stdout + q.stderr))

# the watchdog: a loop stuck after 100 samples is ended by it (QEMU models the CMSDK watchdog
# of mps2-an386, not the nRF51 WDT of the micro:bit, whose image still drives it)
if MACHINE == "mps2-an386":
    q = subprocess.run(qemu + ["enable=on,target=native,arg=qtrack,arg=%s,arg=%s,arg=hang=100" % (
        os.path.join(d, "imu.bin"), os.path.join(d, "host.bin"))], capture_output=True, timeout=120)
    check(q.returncode != 0 and b"watchdog expired" in q.stdout + q.stderr, "watchdog: exit %d %r" % (
        q.returncode, q.stdout + q.stderr))
else:
    print("watchdog: not modelled by QEMU for", MACHINE)
finish("test_qemu_board")
