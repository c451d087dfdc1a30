#!/usr/bin/python3
"""qtrack calibrate-mag (host/magcal.c) on simulated distortion with known truth, and the
settings file that qtrack fuse reads: the fitted hard iron matches the one applied, the
fitted soft iron inverts the applied matrix (up to the field radius), the heading error
falls, and malformed settings files are refused with file:line.

usage: test_magcal.py QTRACK
"""
import os
import re
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, finish  # noqa: E402

QT = sys.argv[1]
tmp = tempfile.mkdtemp(prefix="qtrack-magcal-")



def run(*a):
    p = subprocess.run([QT, *a], capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


hard = np.array([20.0, -15.0, 8.0])
soft = np.array([[1.1, 0.05, 0.0], [0.05, 0.9, 0.02], [0.0, 0.02, 1.0]])
rec = os.path.join(tmp, "rec.csv")
rc, _, err = run("sim", "random", "--duration", "120", "--rate", "50", "--noise", "icm42688", "--hard-iron",
                 ",".join(map(str, hard)), "--soft-iron", ",".join(map(str, soft.ravel())), "-o", rec)
check(rc == 0, "sim: %s" % err)
cal = os.path.join(tmp, "cal.txt")
rc, so, err = run("calibrate-mag", rec, "-o", cal)
check(rc == 0 and "hard iron" in so, "calibrate-mag: %s %s" % (so, err))
txt = open(cal).read()
h = np.array([float(v) for v in re.search(r"mag_hard (\S+)", txt).group(1).split(",")])
s = np.array([float(v) for v in re.search(r"mag_soft (\S+)", txt).group(1).split(",")]).reshape(3, 3)
print("fitted hard iron", h, "\nsoft iron x applied\n", s @ soft)
check(np.max(np.abs(h - hard)) < 0.3, "hard iron %s vs %s" % (h, hard))
prod = s @ soft
scale = np.mean(np.diag(prod))
check(np.max(np.abs(prod / scale - np.eye(3))) < 0.01, "soft iron inverts the applied matrix: %s" % prod)
check(abs(scale - 1) < 0.05, "field radius kept (scale %.3f)" % scale)

heads = {}
for name, extra in [("raw", []), ("calibrated", ["--settings", cal])]:
    for fixed in ([], ["--fixed"]):
        est = os.path.join(tmp, "e.csv")
        rc, _, err = run("fuse", rec, "-o", est, *extra, *fixed)
        check(rc == 0, "fuse %s: %s" % (name, err))
        rc, so, _ = run("eval-orientation", est, rec, "--keep-heading-offset")
        heads[(name, bool(fixed))] = float(re.search(r"heading ([0-9.]+)", so).group(1))
print("heading RMSE: %s" % heads)
check(heads[("calibrated", False)] < 0.7 * heads[("raw", False)], "calibration lowers the heading error")
check(abs(heads[("calibrated", True)] - heads[("calibrated", False)]) < 0.05, "fixed path reads the calibration too")

for bad, where in [("tau_acc 3\nnosuch 1\n", ":2:"), ("mag_hard 1,2\n", ":1:"), ("tau_mag -1\n", ":1:"),
                   ("mag_soft 1,0,0,0,1,0,0,0,x\n", ":1:")]:
    p = os.path.join(tmp, "bad.txt")
    open(p, "w").write(bad)
    rc, _, err = run("fuse", rec, "--settings", p, "-o", os.path.join(tmp, "x.csv"))
    check(rc == 2 and (p + where) in err, "bad settings %r: %d %r" % (bad, rc, err))
    check(not os.path.exists(os.path.join(tmp, "x.csv")), "no output after bad settings")
short = os.path.join(tmp, "short.csv")
open(short, "w").write("t,mx,my,mz\n0,1,2,3\n")
rc, _, err = run("calibrate-mag", short)
check(rc == 2 and "at least 50" in err, "too few samples: %r" % err)
finish("test_magcal")
