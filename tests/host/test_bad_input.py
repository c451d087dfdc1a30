#!/usr/bin/python3
"""Bad input from a hostile or careless user (issue 16), each case as a regression test: no
crash, nothing lost or overwritten, no hang, no silent wrong result, and a message that says
what is wrong. Runs in the host and the host-asan builds.

usage: test_bad_input.py QTRACK SIM_BOARD
"""
import math
import os
import re
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, finish, limit_model  # noqa: E402

QT, BOARD = sys.argv[1], sys.argv[2]
tmp = tempfile.mkdtemp(prefix="qtrack-bad-")


def P(name):
    return os.path.join(tmp, name)


def run(*args, timeout=60, **kw):
    p = subprocess.run([QT, *args], capture_output=True, text=True, timeout=timeout, **kw)
    return p.returncode, p.stdout, p.stderr


def write(name, text, mode="w"):
    with open(P(name), mode) as f:
        f.write(text)
    return P(name)


POSES = "t,qw,qx,qy,qz\n" + "".join("%g,%.6f,%.6f,0,0\n" % (0.01 * k, math.cos(0.001 * k), math.sin(0.001 * k))
                                     for k in range(300))
limit_model(QT, tmp)  # m.qvol, a cone learned from sh.csv (a simulated shoulder session)
model, poses = P("m.qvol"), P("sh.csv")

# 1. learn with no poses: a header only, every quaternion field empty, an empty first file
hdr = write("header_only.csv", "t,qw,qx,qy,qz\n")
empty = write("empty_q.csv", "t,qw,qx,qy,qz\n0,,,,\n1,,,,\n")
for files, what in [([hdr], "a header only"), ([empty], "empty quaternion fields"), ([hdr, poses], "an empty first file")]:
    out = P("x.qvol")
    rc, _, err = run("learn", *files, "-o", out)
    check(rc == 2 and "no poses" in err and not os.path.exists(out), "learn on %s: exit %d %r" % (what, rc, err.strip()))
rc, _, err = run("check", model, hdr)
check(rc == 2 and "no poses" in err, "check on a header only: %d %r" % (rc, err.strip()))
rc, _, err = run("eval-limits", model, hdr)
check(rc == 2 and "no held-out poses" in err, "eval-limits on a header only: %d %r" % (rc, err.strip()))

# 2. -o through special files: a FIFO stays a FIFO (its reader gets the output), a link stays
#    a link (its target gets the output), a device stays a device
fifo = P("fifo")
os.mkfifo(fifo)
got = {}
t = threading.Thread(target=lambda: got.setdefault("data", open(fifo).read()))
t.start()
rc, _, err = run("integrate", write("spin.csv", "t,gx,gy,gz\n0,0,0,0\n0.01,1,0,0\n"), "-o", fifo)
t.join(10)
check(rc == 0 and stat.S_ISFIFO(os.lstat(fifo).st_mode) and got.get("data", "").startswith("t,qw"),
      "-o FIFO: written through, still a FIFO: %d %r" % (rc, err))
target = write("target.csv", "old\n")
link = P("link.csv")
os.symlink(target, link)
rc, _, err = run("integrate", P("spin.csv"), "-o", link)
check(rc == 0 and os.path.islink(link) and open(target).read().startswith("t,qw"),
      "-o symlink: the link kept, its target written: %d %r" % (rc, err))
if os.geteuid() == 0 or os.access("/dev/null", os.W_OK):
    rc, _, err = run("integrate", P("spin.csv"), "-o", "/dev/null")
    check(rc == 0 and stat.S_ISCHR(os.stat("/dev/null").st_mode), "-o /dev/null stays a device: %d %r" % (rc, err))

# 3. the output is one of the inputs: refused, the input untouched
same = write("same.csv", open(P("spin.csv")).read())
before = open(same).read()
rc, _, err = run("integrate", same, "-o", same)
check(rc == 2 and "is also an input" in err and open(same).read() == before, "integrate X -o X refused: %r" % err)
pc = write("P.csv", POSES)
rc, _, err = run("learn", pc, "-o", pc)
check(rc == 2 and "is also an input" in err and open(pc).read() == POSES, "learn P -o P refused: %r" % err)

# 4. serial: a regular file is no serial port, and is not written
victim = write("victim.txt", "precious\n")
rc, _, err = run("info", "-d", "serial:" + victim)
check(rc == 2 and "not a serial port" in err and open(victim).read() == "precious\n",
      "serial:FILE refused, the file untouched: %d %r" % (rc, err.strip()))

# 5. stream/record ended by SIGTERM or SIGHUP: the log complete, as with Ctrl-C
for sig in (signal.SIGTERM, signal.SIGHUP, signal.SIGINT):
    log = P("sig%d.csv" % sig)
    p = subprocess.Popen([QT, "stream", "-d", "sim:shoulder,--realtime,--duration=60", "-o", log],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    time.sleep(2.5)
    p.send_signal(sig)
    err = p.communicate(timeout=30)[1]
    m = re.search(r"(\d+) samples, (\d+) lost", err)
    rows = open(log).read().splitlines() if os.path.exists(log) else []
    check(p.returncode == 0 and m and len(rows) == int(m.group(1)) + 1 and int(m.group(1)) > 50
          and not [f for f in os.listdir(tmp) if ".tmp" in f],
          "stream ended by signal %d: exit %s, log rows %d, summary %r" % (sig, p.returncode, len(rows),
                                                                          m and m.group(0)))

# 6, 9. a line far beyond any CSV row; /dev/zero as a CSV
big = P("bigline.csv")
with open(big, "w") as f:
    f.write("t,qw,qx,qy,qz\n0,1,0,0,0\n" + "1" * 3000000 + "\n1,1,0,0,0\n")
rc, _, err = run("check", model, big)
check(rc == 2 and ":3: line too long" in err, "a 3 MB line: %d %r" % (rc, err.strip()))
t0 = time.time()
rc, _, err = run("check", model, "/dev/zero", timeout=20)
check(rc == 2 and "NUL byte" in err and time.time() - t0 < 10, "check /dev/zero: %d %r in %.1f s" % (rc, err.strip(),
                                                                                                  time.time() - t0))
asan = b"__asan_init" in open(QT, "rb").read()
if not asan:  # AddressSanitizer reserves terabytes of address space: no address-space limit under it
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (256 << 20, 256 << 20))
    rc, _, err = run("check", model, big, preexec_fn=limit)
    check(rc == 2 and "line too long" in err, "a long line under a 256 MB limit: %d %r" % (rc, err.strip()))

# 7. a device that stops sending while its port stays open: the simulated board on a pty that
#    answers INFO but never streams (paused, no CONFIG comes)
import pty  # noqa: E402
mfd, sfd = pty.openpty()
board = subprocess.Popen([BOARD, "shoulder", "--start-paused"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                         stderr=subprocess.DEVNULL)
stop = []


def relay():
    import select
    while not stop:
        r, _, _ = select.select([mfd, board.stdout], [], [], 0.1)
        try:
            if mfd in r:
                board.stdin.write(os.read(mfd, 4096))
                board.stdin.flush()
            if board.stdout in r:
                d = os.read(board.stdout.fileno(), 4096)
                if not d:
                    return
                os.write(mfd, d)
        except OSError:
            time.sleep(0.05)


rt = threading.Thread(target=relay, daemon=True)
rt.start()
log = P("stall.csv")
t0 = time.time()
rc, _, err = run("stream", "-d", "serial:" + os.ttyname(sfd), "--duration", "5", "--stall", "2", "-o", log, timeout=60)
stop.append(1)
board.kill()
check(rc == 1 and "sent nothing for 2 s" in err and os.path.exists(log) and time.time() - t0 < 20,
      "a stalled device ends the stream: %d %r" % (rc, err.strip()[-200:]))

# 8. a port that streams junk: the answer deadline holds
t0 = time.time()
rc, _, err = run("info", "-d", "serial:/dev/zero", timeout=60)
check(rc == 1 and time.time() - t0 < 10, "info -d serial:/dev/zero: exit %d after %.1f s" % (rc, time.time() - t0))

# 12. a magnetometer glitch: the robust fit keeps the hard iron, and says it left a sample out
mag = P("mag.csv")
subprocess.run([QT, "sim", "random", "--duration", "60", "--hard-iron", "10,-5,3", "--noise", "icm42688", "-o", mag],
               check=True, capture_output=True)
lines = open(mag).read().splitlines()
cols = lines[0].split(",")
row = lines[5000].split(",")
row[cols.index("mx")] = "1000"
lines[5000] = ",".join(row)
glitch = write("glitch.csv", "\n".join(lines) + "\n")
rc, out, err = run("calibrate-mag", glitch, "-o", P("set.txt"))
m = re.search(r"hard iron ([-\d.]+), ([-\d.]+), ([-\d.]+) uT", out)
hard = [float(x) for x in m.groups()] if m else [999] * 3
check(rc == 0 and max(abs(a - b) for a, b in zip(hard, (10, -5, 3))) < 0.5 and "1 sample far off" in err,
      "calibrate-mag with one glitch in 12001: %s %r" % (hard, err.strip()))

# 14. scenario options out of range
for args in (["random", "--bandwidth", "0"], ["belt360", "--turn-time", "0"], ["belt360", "--turn-time", "-1"],
             ["shoulder", "--speed", "0"]):
    rc, _, err = run("sim", *args, "-o", P("s.csv"))
    check(rc == 2 and "out of range" in err and not os.path.exists(P("s.csv")), "sim %s: %d %r" % (args, rc, err.strip()))

# 15. a byte-order mark: the t column is read as t
bom = write("bom.csv", "\ufefft,qw,qx,qy,qz\n5,1,0,0,0\n7,1,0,0,0\n")
rc, _, err = run("check", model, bom, "-o", P("bom_out.csv"))
ts = [r.split(",")[0] for r in open(P("bom_out.csv")).read().splitlines()[1:]] if rc == 0 else []
check(rc == 0 and ts == ["5", "7"], "check on a BOM file uses its t column: %s %r" % (ts, err))

# 16. quaternions: zero refused, huge normalized safely, the same way everywhere
zero = write("zero.csv", "t,qw,qx,qy,qz\n0,1,0,0,0\n1,0,0,0,0\n")
rc, _, err = run("eval-orientation", zero, zero)
check(rc == 2 and "quaternion is zero" in err, "eval-orientation with a zero quaternion: %d %r" % (rc, err.strip()))
rc, _, err = run("learn", zero, "-o", P("z.qvol"))
check(rc == 2 and "quaternion is zero" in err, "learn with a zero quaternion: %d %r" % (rc, err.strip()))
hugeq = write("huge.csv", "t,qw,qx,qy,qz\n0,1e300,1e300,0,0\n")
unitq = write("unit.csv", "t,qw,qx,qy,qz\n0,0.70710678118654752,0.70710678118654752,0,0\n")
rc1, _, _ = run("check", model, hugeq, "-o", P("h1.csv"))
rc2, _, _ = run("check", model, unitq, "-o", P("h2.csv"))
check(rc1 == 0 and rc2 == 0 and open(P("h1.csv")).read() == open(P("h2.csv")).read(),
      "(1e300, 1e300, 0, 0) is checked as (0.707, 0.707, 0, 0)")

rc1, _, _ = run("learn", poses, "--reference", "1e300,1e300,0,0", "-o", P("r1.qvol"))
rc2, _, _ = run("learn", poses, "--reference", "0.70710678118654752,0.70710678118654752,0,0", "-o", P("r2.qvol"))
check(rc1 == 0 and rc2 == 0 and open(P("r1.qvol"), "rb").read() == open(P("r2.qvol"), "rb").read(),
      "learn --reference 1e300,1e300,0,0 is (0.707, 0.707, 0, 0), not the identity")
rc, _, err = run("learn", poses, "--reference", "0,0,0,0", "-o", P("r3.qvol"))
check(rc == 2 and "not zero" in err, "learn --reference 0,0,0,0 refused: %r" % err.strip())

# 17. learn options that changed nothing, or repeated columns
for args, want in ((["--dilate", "300"], "out of range"), (["--dilate", "40"], "wider than --pool"),
                   (["--columns", "qw,qw,qw,qw"], "four different names")):
    rc, _, err = run("learn", poses, *args, "-o", P("o.qvol"))
    check(rc == 2 and want in err, "learn %s: %d %r" % (args, rc, err.strip()))

# 18. a report lost on a full disk is a failure
for args in (["eval-limits", model, poses], ["eval-orientation", poses, poses], ["descriptor"]):
    with open("/dev/full", "w") as full:
        p = subprocess.run([QT, *args], stdout=full, stderr=subprocess.PIPE, text=True, timeout=60)
    check(p.returncode == 1 and "cannot write the output" in p.stderr, "%s > /dev/full: %d" % (args[0], p.returncode))

# messages: what the header holds, CR-only line ends
for name, text, want in (("quoted.csv", '"t","qw","qx","qy","qz"\n0,1,0,0,0\n', "quoted"),
                         ("semi.csv", "t;qw;qx;qy;qz\n0;1;0;0;0\n", "semicolons"),
                         ("space.csv", "t, qw, qx, qy, qz\n0,1,0,0,0\n", "spaces"),
                         ("upper.csv", "T,QW,QX,QY,QZ\n0,1,0,0,0\n", "lower case"),
                         ("cr.csv", "t,qw,qx,qy,qz\r0,1,0,0,0\r1,1,0,0,0\r", "CR-only")):
    rc, _, err = run("check", model, write(name, text))
    check(rc == 2 and want in err, "%s: %r" % (name, err.strip()))
# upload of what is not a model, a device that does not answer
rc, _, err = run("upload", P("nonexistent.qvol"), "-d", "sim:shoulder")
check(rc == 2 and "cannot open" in err, "upload /nonexistent: %r" % err.strip())
rc, _, err = run("upload", tmp, "-d", "sim:shoulder")
check(rc == 2 and "directory" in err, "upload DIR: %r" % err.strip())
# output paths checked before the work
for o, want in ((tmp + "/", "a directory"), ("", "empty file name"), (P("nodir/x.csv"), "no such directory")):
    t0 = time.time()
    rc, _, err = run("sim", "random", "--duration", "3000", "-o", o)
    check(rc == 2 and want in err and time.time() - t0 < 5, "-o %r: %d %r (%.1f s)" % (o, rc, err.strip(), time.time() - t0))
rc, _, err = run("demo", "-o", P("nodir/x.csv"))
check(rc == 2 and "no such directory" in err, "demo -o nodir/x: %r" % err.strip())
# model refusals name the field and the values
blob = open(model, "rb").read()
for name, b, want in (("empty.qvol", b"", "an empty file"), ("trail.qvol", blob + b"\0", "bytes follow it"),
                      ("resv.qvol", blob[:6] + b"\x01" + blob[7:], "reserved header bytes 6-7 are 01 00")):
    open(P(name), "wb").write(b)
    rc, _, err = run("check", P(name), poses)
    check(rc == 2 and want in err, "%s: %r" % (name, err.strip()))
# exit codes: a malformed device name is a usage error; the error paths of check, plot and
# eval-orientation exit 2 (and do not leak under ASan)
rc, _, err = run("info", "-d", "bogus:1")
check(rc == 2, "info -d bogus:1: exit %d" % rc)
bad = write("badnum.csv", "t,qw,qx,qy,qz\n0,1,0,zz,0\n")
for args in (["check", model, bad], ["plot", bad, "-o", P("p.png")], ["eval-orientation", bad, poses]):
    rc, _, err = run(*args)
    check(rc == 2 and "badnum.csv:2:" in err and "LeakSanitizer" not in err, "%s on a bad file: %d %r" % (args[0], rc, err[-300:]))
# fuse --settings bad: nothing on standard output
rc, out, err = run("fuse", write("imu.csv", "t,gx,gy,gz,ax,ay,az\n0,0,0,0,0,0,9.81\n0.01,0,0,0,0,0,9.81\n"),
                   "--settings", write("bad.set", "tau_acc banana\n"))
check(rc == 2 and out == "" and "bad.set" in err, "fuse --settings bad: %d, stdout %r" % (rc, out[:40]))
# progress into a file: lines, no carriage returns
rc, _, err = run("sim", "random", "--duration", "1100", "-o", P("long.csv"), timeout=300)
check(rc == 0 and "\r" not in err and "100%" in err, "sim progress into a file: %r" % err[-120:])

finish("test_bad_input")
