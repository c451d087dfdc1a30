#!/usr/bin/python3
"""`qtrack demo`, the main job: the simulated board streams a shoulder session, a model is
learned from its first part and uploaded, the rest is checked on the device. Asserts the
summary and the log against the session length.

usage: test_demo.py QTRACK
"""
import os
import re
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, finish  # noqa: E402

QT = sys.argv[1]
log = os.path.join(tempfile.mkdtemp(prefix="qtrack-demo-"), "log.csv")
p = subprocess.run([QT, "demo", "-o", log, "--duration", "40", "--learn", "15"], capture_output=True, text=True,
                   timeout=120)
print(p.stdout)
check(p.returncode == 0, "demo exit %d: %s" % (p.returncode, p.stderr[-500:]))
m = re.search(r"received (\d+) samples \(([0-9.]+) s of device time\), (\d+) lost, (\d+) rejected", p.stdout)
check(m and int(m.group(1)) == 4001 and int(m.group(3)) == 0 and int(m.group(4)) == 0, "all samples, none lost")
check(re.search(r"uploaded: \d+ bytes, CRC [0-9a-f]{8} read back", p.stdout) is not None, "model uploaded and read back")
m = re.search(r"(\d+) samples checked, ([0-9.]+)% inside, (\d+) excursions", p.stdout)
check(m and int(m.group(1)) > 2000 and int(m.group(3)) > 0, "the rest checked, excursions flagged")
rows = open(log).read().splitlines()
check(rows[0] == "t,seq,qw,qx,qy,qz,inside,margin_deg,flags" and len(rows) == 4002, "log: %d rows" % len(rows))
checked = [r for r in rows[1:] if r.split(",")[6] != "-1"]
check(len(checked) == int(m.group(1)) if m else False, "log marks the checked samples")
png = log[:-4] + ".png"
check(os.path.exists(png) and open(png, "rb").read(8) == b"\x89PNG\r\n\x1a\n", "the plot is a PNG")
qv = log[:-4] + ".qvol"
check(os.path.exists(qv) and open(qv, "rb").read(4) == b"QVOL", "the model is saved")
# record: training poses for learn, one row a sample at the device's rate
poses = log[:-4] + "-poses.csv"
p = subprocess.run([QT, "record", "-d", "sim:shoulder", "--duration", "20", "-o", poses], capture_output=True,
                   text=True, timeout=120)
rows = open(poses).read().splitlines() if os.path.exists(poses) else []
check(p.returncode == 0 and rows and rows[0] == "t,qw,qx,qy,qz", "record: exit %d %s" % (p.returncode, p.stderr[-300:]))
vals = [[float(x) for x in r.split(",")] for r in rows[1:]]
check(2001 <= len(vals) <= 2004, "record: %d poses for 20 s at 100 Hz" % len(vals))
check(all(abs(b[0] - a[0] - 0.01) < 1e-6 for a, b in zip(vals, vals[1:])), "record: 10 ms apart")
check(all(abs(sum(x * x for x in v[1:]) - 1) < 1e-3 for v in vals), "record: unit quaternions")
p = subprocess.run([QT, "learn", poses, "--kind", "cone", "-o", log[:-4] + "-rec.qvol"], capture_output=True, text=True)
check(p.returncode == 0, "learn takes the recorded poses: " + p.stderr)
p = subprocess.run([QT, "record", "-d", "sim:shoulder"], capture_output=True, text=True)
check(p.returncode == 2 and "-o POSES.csv" in p.stderr, "record without -o: usage")

# a one-shot simulated board whose scenario ends after 5 s: a normal end (exit 0, said so) and
# a complete log of every sample (5 s at 100 Hz: 501); a device that really goes away mid-stream
# is tested in test_sim_device.py (a board stopped under a running stream)
gone = log[:-4] + "-gone.csv"
p = subprocess.run([QT, "stream", "-d", "sim:shoulder,--duration=5", "-o", gone], capture_output=True, text=True,
                   timeout=60)
rows = open(gone).read().splitlines() if os.path.exists(gone) else []
check(p.returncode == 0 and "the simulated scenario ended after 5.0 s" in p.stderr,
      "scenario end: exit %d %s" % (p.returncode, p.stderr[-200:]))
check(len(rows) == 502 and rows[0].startswith("t,seq,qw") and rows[-1].startswith("5.000000,500,"),
      "scenario end: the log is complete: %d rows, last %r" % (len(rows), rows[-1] if rows else None))

# device names that do not resolve: a clear message and a failing exit, never a hang
for dev, want in [("hid:1209:0001", "no such device"), ("hid:zz", "want hid:VID:PID"),
                  ("serial:/nonexistent/tty", "/nonexistent/tty"), ("bogus:1", "not a device name")]:
    p = subprocess.run([QT, "info", "-d", dev], capture_output=True, text=True, timeout=20)
    check(p.returncode != 0 and want in p.stderr, "info -d %s: %d %s" % (dev, p.returncode, p.stderr.strip()))
p = subprocess.run([QT, "list"], capture_output=True, text=True, timeout=20)
check(p.returncode == 0 and ("no qtrack device" in p.stdout or "1209:0001" in p.stdout), "list: " + p.stdout)

# the live status line: on a terminal (a pty here) rewritten in place, the rate in samples per
# second of device time (the board was asked for 250 Hz and runs at 20 times real time, where
# samples per wall second would read 5000); into a file no carriage returns
import pty  # noqa: E402
mfd, sfd = pty.openpty()
st = subprocess.Popen([QT, "stream", "-d", "sim:shoulder,--rate=250,--speed=20", "--duration", "40", "-o",
                       log[:-4] + "-tty.csv"], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=sfd)
os.close(sfd)
tty = b""
while True:
    try:
        chunk = os.read(mfd, 4096)
    except OSError:  # EIO: the other side closed
        break
    if not chunk:
        break
    tty += chunk
os.close(mfd)
st.wait(timeout=120)
lines = [x for x in tty.decode(errors="replace").split("\r") if " Hz " in x]
rates = [float(re.search(r"([0-9.]+) Hz", x).group(1)) for x in lines]
check(st.returncode == 0 and len(rates) >= 1, "stream on a terminal: %d status lines, exit %s" % (len(rates), st.returncode))
check(rates and all(abs(r - 250) <= 2.5 for r in rates if r > 0) and max(rates) > 0,
      "status line rate is the device's 250 Hz: %s" % rates[:8])
p = subprocess.run([QT, "stream", "-d", "sim:shoulder,--rate=250", "--duration", "5", "-o", log[:-4] + "-pipe.csv"],
                   capture_output=True, text=True, timeout=60)
check(p.returncode == 0 and "\r" not in p.stderr, "stream into a file: no carriage returns: %r" % p.stderr[-200:])
finish("test_demo")
