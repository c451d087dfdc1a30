#!/usr/bin/python3
"""End-to-end tests of `qtrack sim` (host/cmd_sim.c over sim/).

usage: test_cli_sim.py QTRACK [--replay SHOULDER_DATA_DIR]
With --replay, plays a real shoulder recording back and checks that the simulated truth
passes through the recorded orientations (tests/data/shoulder).
"""
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, finish  # noqa: E402

QT = sys.argv[1]



def run(*args):
    p = subprocess.run([QT, "sim", *args], capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def load(path):
    with open(path) as f:
        head = f.readline().strip().split(",")
    return head, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


tmp = tempfile.mkdtemp(prefix="qtrack-sim-")
SENSOR = "t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz".split(",")

if len(sys.argv) > 3 and sys.argv[2] == "--replay":
    data = sys.argv[3]
    src = os.path.join(data, "cmu002_02-05-iclone_left.csv")
    check(os.path.exists(src), "the recording %s is there (tests/data)" % src)
    out = os.path.join(tmp, "replay.csv")
    rc, _, err = run("replay", src, "--rate", "60", "--noise", "icm42688", "--increments", "-o", out)
    check(rc == 0, "replay: %s" % err)
    head, rows = load(out)
    _, rec = load(src)
    # reference: slerp of the (normalized, sign-continuous) recording at the output times,
    # written here with the textbook sin formula
    rq = rec[:, 1:5] / np.linalg.norm(rec[:, 1:5], axis=1)[:, None]
    for i in range(1, len(rq)):
        if np.dot(rq[i], rq[i - 1]) < 0:
            rq[i] = -rq[i]
    worst = 1.0
    for t, qo in zip(rows[:, 0], rows[:, 10:14]):
        i = min(max(np.searchsorted(rec[:, 0], t, side="right") - 1, 0), len(rec) - 2)
        u = (t - rec[i, 0]) / (rec[i + 1, 0] - rec[i, 0])
        a0, a1 = rq[i], rq[i + 1]
        th = np.arccos(min(1.0, np.dot(a0, a1)))
        ref = a0 * (1 - u) + a1 * u if th < 1e-6 else (np.sin((1 - u) * th) * a0 + np.sin(u * th) * a1) / np.sin(th)
        ref = ref / np.linalg.norm(ref)
        worst = min(worst, abs(np.dot(ref, qo)))
    check(worst > 1 - 1e-12, "replayed truth is the slerp of the recording (min |dot| %.15f)" % worst)
    check(abs(rows[1, 0] - rows[0, 0] - 1 / 60) < 1e-12, "replay rate")
    check(np.all(np.isfinite(rows)), "finite values")
    finish("test_cli_sim replay")

# --- list and help ---
rc, so, _ = run("--list")
names = [l.split()[0] for l in so.splitlines() if l.startswith("  ")]
for want in ["belt360", "belt720", "rolling-ball", "gimbal", "coning", "spin", "shoulder", "joystick", "random",
             "replay", "ideal", "mpu6050", "icm42688", "bmi270", "lsm6dso"]:
    check(want in names, "--list names %s" % want)
rc, so, _ = run("coning", "--help")
check(rc == 0 and "--half-angle" in so and "--freq" in so, "scenario --help lists its options")
rc, so, _ = run("--help")
check(rc == 0 and "--increments" in so and "--noise" in so, "sim --help")

# --- every scenario and profile runs and writes the documented columns ---
for sc in ["spin", "belt360", "belt720", "rolling-ball", "gimbal", "coning", "shoulder", "joystick", "random"]:
    out = os.path.join(tmp, sc + ".csv")
    rc, _, err = run(sc, "--duration", "3", "--rate", "1000", "--increments", "-o", out)
    check(rc == 0, "%s: %s" % (sc, err))
    head, rows = load(out)
    check(head[:14] == SENSOR and head[14:17] == ["dtx", "dty", "dtz"], "%s header %s" % (sc, head[:17]))
    check(rows.shape[0] == 3001, "%s: 3001 rows for 3 s at 1 kHz, got %d" % (sc, rows.shape[0]))
    check(np.all(np.abs(np.linalg.norm(rows[:, 10:14], axis=1) - 1) < 1e-12), "%s: unit truth" % sc)
    # ideal profile: the increments are consistent with the rates (same motion)
    inc = rows[1:, 14:17]
    mid = 0.5 * (rows[1:, 1:4] + rows[:-1, 1:4]) * 0.001  # trapezoid of the rates
    check(np.max(np.abs(inc - mid)) < 0.01 * max(1e-3, np.max(np.abs(inc))), "%s: increments ~ rates" % sc)
for prof in ["ideal", "mpu6050", "icm42688", "bmi270", "lsm6dso"]:
    rc, so, err = run("random", "--duration", "1", "--noise", prof)
    check(rc == 0 and len(so.splitlines()) == 202, "profile %s: %d %s" % (prof, rc, err))

# --- closed-form properties visible in the CSV ---
_, b = load(os.path.join(tmp, "belt360.csv"))
rc, _, _ = run("belt360", "-o", os.path.join(tmp, "b360.csv"))
_, b = load(os.path.join(tmp, "b360.csv"))
check(np.max(np.abs(b[-1, 10:14] + b[0, 10:14])) < 1e-9, "belt360 ends at -q0")
rc, _, _ = run("belt720", "-o", os.path.join(tmp, "b720.csv"))
_, b = load(os.path.join(tmp, "b720.csv"))
check(np.max(np.abs(b[-1, 10:14] - b[0, 10:14])) < 1e-9, "belt720 ends at +q0")
# scenario options take effect: a 90 deg/s spin about z for 2 s turns 180 deg
rc, so, _ = run("spin", "--rate", "50", "--duration", "2", "--axis", "0,0,1", "--turn-rate", "90")
last = [float(v) for v in so.splitlines()[-1].split(",")]
check(abs(last[10]) < 1e-12 and abs(abs(last[13]) - 1) < 1e-12, "spin 180 deg: %r" % last[10:14])
rc, so, _ = run("spin", "--rate", "50", "--duration", "1", "--rate", "10")
check(len(so.splitlines()) == 12, "--rate 10 for 1 s gives 11 rows")

# --- determinism ---
a = run("shoulder", "--duration", "2", "--noise", "mpu6050", "--seed", "5")[1]
b2 = run("shoulder", "--duration", "2", "--noise", "mpu6050", "--seed", "5")[1]
c = run("shoulder", "--duration", "2", "--noise", "mpu6050", "--seed", "6")[1]
check(a == b2 and a != c, "same seed same file, other seed other file")

# --- saturation is reported, and the gyro clips at the full scale ---
out = os.path.join(tmp, "fast.csv")
rc, _, err = run("spin", "--duration", "1", "--noise", "mpu6050", "--turn-rate", "3000", "--axis", "1,0,0", "-o", out)
_, h = load(out)
check(rc == 0 and "clipped" in err, "clipping reported: %r" % err)
check(abs(np.max(h[1:, 1]) - np.radians(2000)) < 1e-12, "gyro x clips at 2000 deg/s: %.9g" % np.max(h[1:, 1]))

# --- bad options: exit 2, a message, no output file ---
bad = [["nosuch"], ["coning", "--freq"], ["coning", "--freq", "abc"], ["coning", "--nosuch", "1"],
       ["coning", "--noise", "nosuch"], ["coning", "--rate", "-5"], ["coning", "--duration", "0"],
       ["spin", "--axis", "0,0,0"], ["coning", "--mag-disturbance", "1,0,5"], ["replay"],
       ["replay", os.path.join(tmp, "missing.csv")], ["coning", "--seed", "-1"]]
for args in bad:
    out = os.path.join(tmp, "bad.csv")
    rc, _, err = run(*args, "-o", out)
    check(rc in (1, 2) and err.strip() != "", "%s: exit %d, %r" % (args, rc, err))
    check(not os.path.exists(out), "%s: no output left" % args)
bad_csv = os.path.join(tmp, "bad_replay.csv")
with open(bad_csv, "w") as f:
    f.write("t,qw,qx,qy,qz\n0,1,0,0,0\n0.1,1,0,0,x\n")
rc, _, err = run("replay", bad_csv)
check(rc == 2 and (bad_csv + ":3:") in err, "replay bad field: %r" % err)

finish("test_cli_sim")
