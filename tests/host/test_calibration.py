#!/usr/bin/python3
"""A board's journey from raw readings to numbers one can trust (issue 17), against
references that do not come from the code under test:

- raw logs: `stream --raw` of the simulated board, fused on the host, equals the board's own
  fused stream within the report's resolution (Q1.14), float and fixed point;
- calibrate-acc on the simulator's six-face recordings returns the accelerometer errors the
  simulator drew (qtrack sim --errors) within 2 mg and 0.2%, for every noise profile, and
  calibrate-gyro the gyro bias it drew; the guided `calibrate --acc` on a device that stays up
  uploads it, and `config` shows it back, across commands;
- the magnetometer calibration uploaded to the device gives the heading the host computes
  with the same settings, and a better one than without;
- the MPU-6050 shoulder session of 10 minutes fused on the device: inclination <= 2 deg and
  9D total <= 4 deg after a 5 s rest at power-up; with motion from t = 0, <= 4 / 8 deg after
  60 s (the true orientation is the simulator's);
- settings: rate, mode and mount persist across commands; a mirror is no mount; the mount
  turns the raw axes as stated;
- bad calibration reports (CRC, version, range, a get-only field) are refused by the device
  with the reason readable, the calibration in force kept; a bad settings file is refused by
  the host before the device is touched.

usage: test_calibration.py QTRACK SIM_BOARD
"""
import csv
import math
import os
import re
import struct
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import IDENTITY, check, cobs_dec, cobs_enc, finish, get_feature, report, set_feature  # noqa: E402

QT, BOARD = sys.argv[1], sys.argv[2]
tmp = tempfile.mkdtemp(prefix="qtrack-calib-")
env = dict(os.environ, XDG_RUNTIME_DIR=tmp)
P = lambda n: os.path.join(tmp, n)  # noqa: E731


def run(*args, timeout=300):
    p = subprocess.run([QT, *args], capture_output=True, text=True, timeout=timeout, env=env)
    return p.returncode, p.stdout, p.stderr


def table(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def settings(path):
    out = {}
    for line in open(path):
        if line.strip() and not line.startswith("#"):
            k, v = line.split()
            out[k] = [float(x) for x in v.split(",")]
    return out


def quat(r):
    return [float(r[k]) for k in ("qw", "qx", "qy", "qz")]


def rmse(est, truth, since=0.0):
    """RMSE (deg) of total and inclination, BROAD definitions, written here (numpy-free):
    e = q_est q_true^-1, the mean heading offset removed; rows matched by t (a device's log
    may lack a sample its link lost)."""
    errs = []
    at = {round(float(b["t"]), 4): b for b in truth}
    for a in est:
        b = at.get(round(float(a["t"]), 4))
        if b is None or float(b["t"]) < since:
            continue
        w1, x1, y1, z1 = quat(a)
        w2, x2, y2, z2 = quat(b)
        x2, y2, z2 = -x2, -y2, -z2
        e = (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
             w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)
        n = math.sqrt(sum(c * c for c in e))
        errs.append([c / n for c in e])
    h = [2 * math.atan2(e[3], e[0]) for e in errs]
    off = math.atan2(sum(math.sin(x) for x in h), sum(math.cos(x) for x in h))
    c, s = math.cos(-off / 2), math.sin(-off / 2)
    tot = inc = 0.0
    for e in errs:
        w, x, y, z = c * e[0] - s * e[3], c * e[1] - s * e[2], c * e[2] + s * e[1], c * e[3] + s * e[0]
        tot += (2 * math.acos(min(1.0, abs(w)))) ** 2
        inc += (2 * math.acos(min(1.0, math.sqrt(w * w + z * z)))) ** 2
    return math.degrees(math.sqrt(tot / len(errs))), math.degrees(math.sqrt(inc / len(errs)))


def max_lsb(a_rows, b_rows):
    """largest component difference, in Q1.14 steps, sign-aligned"""
    worst = 0.0
    for a, b in zip(a_rows, b_rows):
        qa, qb = quat(a), quat(b)
        sg = 1 if sum(x * y for x, y in zip(qa, qb)) >= 0 else -1
        worst = max(worst, max(abs(x - sg * y) for x, y in zip(qa, qb)) * 16384)
    return worst


# ---- 1. a raw log replays the device ----
for fixed in ("", ",--fixed"):
    for mode in ("9d", "6d"):
        log = P("raw%s%s.csv" % (fixed, mode))
        dev = "sim:shoulder,--start-paused,--noise=mpu6050,--duration=60,--mode=%s%s" % (mode, fixed)
        rc, _, err = run("stream", "-d", dev, "--raw", "-o", log)
        rows = table(log) if rc == 0 else []
        rc2, _, e2 = run("fuse", log, "--mode", mode, *(["--fixed"] if fixed else []), "-o", P("host.csv"))
        host = table(P("host.csv")) if rc2 == 0 else []
        d = max_lsb(rows, host) if rows and host else 99
        # the log prints the device's Q1.14 with 5 decimals: half of 1e-5 on top of one step
        check(len(rows) == 6001 and len(rows) == len(host) and d <= 1 + 0.5e-5 * 16384,
              "raw %s%s: the host's fusion of the raw log equals the device's, %.2f Q1.14 steps at most over %d "
              "samples (%s %s)" % (mode, fixed or " float", d, len(rows), err[-120:], e2[-120:]))
        print("raw replay %s %s: %d samples, largest difference %.2f Q1.14 steps" % (mode, fixed or "float",
                                                                                     len(rows), d))

# ---- 2. accelerometer and gyro calibration against the simulator's drawn errors ----
for prof in ("mpu6050", "icm42688", "bmi270", "lsm6dso"):
    for seed in (1, 2, 3):
        rec, errs, out = P("sf.csv"), P("err.txt"), P("acc.txt")
        run("sim", "six-face", "--noise", prof, "--seed", str(seed), "--rate", "100", "--errors", errs, "-o", rec)
        rc, so, se = run("calibrate-acc", rec, "-o", out)
        if rc != 0:
            check(False, "calibrate-acc %s seed %d: %s" % (prof, seed, se))
            continue
        got, want = settings(out), settings(errs)
        do = max(abs(a - b) for a, b in zip(got["acc_offset"], want["acc_offset"])) / 9.80665e-3
        ds = max(abs(a / b - 1) for a, b in zip(got["acc_scale"], want["acc_scale"])) * 100
        check(do <= 2 and ds <= 0.2, "calibrate-acc %s seed %d: offset within %.2f mg (<= 2), scale within %.3f%% "
                                     "(<= 0.2)" % (prof, seed, do, ds))
        print("calibrate-acc %s seed %d: offset error %.2f mg, scale error %.3f%%" % (prof, seed, do, ds))
    # gyro: the first pose of the six-face session is held 5 s
    rc, so, se = run("calibrate-gyro", rec, "--still", "3", "-o", P("gyro.txt"))
    got = settings(P("gyro.txt")) if rc == 0 else {"gyro_bias": [9, 9, 9]}
    dg = max(abs(a - b) for a, b in zip(got["gyro_bias"], want["gyro_bias"])) * 180 / math.pi
    check(dg <= 0.02, "calibrate-gyro %s: bias within %.4f deg/s (<= 0.02): %s" % (prof, dg, se))

# the gyro's scale and axes from the turns between the faces, gone round twice (Tedaldi et al.): the
# fitted G times the drawn errors (sim --errors: the matrix that undoes them) is a rotation (the frame:
# the accelerometer's own misalignment, ~0.5 deg, which gravity cannot see) times a symmetric matrix
# that must be within 0.3% of the identity (the chips come 0.4-1.7% off; a calibration worth making
# takes most of it away); once round, the axes are not fitted and the tool says why
import numpy as np  # noqa: E402


def polar_parts(G, Gt):
    """(rotation angle deg, largest entry of the symmetric part minus I) of G Gt^-1"""
    U, S, Vt = np.linalg.svd(G @ np.linalg.inv(Gt))
    R, Psym = U @ Vt, Vt.T @ np.diag(S) @ Vt
    return math.degrees(math.acos(max(-1, min(1, (np.trace(R) - 1) / 2)))), np.abs(Psym - np.eye(3)).max()


for prof in ("mpu6050", "icm42688", "bmi270", "lsm6dso"):
    for seed in (1, 2, 3):
        rec, errs, out = P("sf2r.csv"), P("err2r.txt"), P("acc2r.txt")
        run("sim", "six-face", "--rounds", "2", "--noise", prof, "--seed", str(seed), "--rate", "100",
            "--errors", errs, "-o", rec)
        rc, so, se = run("calibrate-acc", rec, "-o", out)
        got, want = settings(out) if rc == 0 else {}, settings(errs)
        if "gyro_matrix" not in got:
            check(False, "calibrate-acc %s seed %d twice round: no gyro_matrix: %s %s" % (prof, seed, so, se))
            continue
        Gt = np.array(want["gyro_matrix"]).reshape(3, 3)
        rot_deg, sym = polar_parts(np.array(got["gyro_matrix"]).reshape(3, 3), Gt)
        _, sym0 = polar_parts(np.eye(3), Gt)
        check(sym <= 0.003 and rot_deg <= 1.5,
              "calibrate-acc %s seed %d: the gyro's axes within %.3f%% (<= 0.3; uncalibrated %.2f%%), its frame %.2f deg "
              "from the package's (<= 1.5)" % (prof, seed, 100 * sym, 100 * sym0, rot_deg))
        print("calibrate-acc %s seed %d twice round: gyro axes error %.3f%% (uncalibrated %.2f%%), frame %.2f deg"
              % (prof, seed, 100 * sym, 100 * sym0, rot_deg))
rc, so, se = run("calibrate-acc", P("sf.csv"), "-o", P("once.txt"))
check(rc == 0 and "gyro axes not fitted" in so and "round the six faces twice" in so and
      "gyro_matrix" not in open(P("once.txt")).read(), "once round: offset and scale only, and why: %r" % so)

# the fit in use: an MPU-6050 turned at random for two minutes, the gyro alone integrated (qtrack fuse
# --mode gyro from the simulator's first pose, its true bias given): the orientation error at the end
# with the fitted axes against without them
run("sim", "six-face", "--rounds", "2", "--noise", "mpu6050", "--seed", "5", "--rate", "100",
    "--errors", P("e5.txt"), "-o", P("sf5.csv"))
run("calibrate-acc", P("sf5.csv"), "-o", P("c5.txt"))
run("sim", "random", "--noise", "mpu6050", "--seed", "5", "--rate", "200", "--duration", "120", "--increments", "-o",
    P("r5.csv"))
truth = table(P("r5.csv"))
ends = {}
for name, keys in (("without", ()), ("with", ("gyro_matrix",))):
    with open(P("s5.txt"), "w") as f:
        f.write("gyro_bias %s\n" % ",".join("%.9g" % v for v in settings(P("e5.txt"))["gyro_bias"]))
        for k in keys:
            f.write("%s %s\n" % (k, ",".join("%.9g" % v for v in settings(P("c5.txt"))[k])))
    rc, so, se = run("fuse", P("r5.csv"), "--mode", "gyro", "--settings", P("s5.txt"), "-o", P("f5.csv"))
    est = table(P("f5.csv")) if rc == 0 else []

    def qmul(a, b):
        return [a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3], a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1], a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]]

    def conj(a):
        return [a[0], -a[1], -a[2], -a[3]]
    # the error in the world frame, est truth*, against its value at the start (the gyro alone keeps
    # the start's offset): the turn accumulated since
    world = [qmul(quat(e), conj(quat(t))) for e, t in zip(est, truth)]
    errs_deg = [2 * math.degrees(math.atan2(math.sqrt(sum(x * x for x in d[1:])), abs(d[0])))
                for d in (qmul(conj(world[0]), w) for w in world)] if world else []
    ends[name] = max(errs_deg[-200:]) if errs_deg else 999
check(ends["with"] <= 0.25 * ends["without"],
      "the fitted gyro axes in use: 2 min of random turns integrated, %.2f deg off at the end against %.2f without "
      "(<= a quarter)" % (ends["with"], ends["without"]))
print("gyro integration, 2 min random, mpu6050: %.2f deg with the fitted axes, %.2f without" % (ends["with"], ends["without"]))

# a recording without the six faces: refused, naming what is missing
run("sim", "shoulder", "--duration", "20", "--rate", "50", "-o", P("sh.csv"))
rc, so, se = run("calibrate-acc", P("sh.csv"), "-o", P("x.txt"))
check(rc == 2 and "six faces" in se and not os.path.exists(P("x.txt")), "no six faces: refused, nothing written: %r"
      % se.strip())

# the guided flow on a device that stays up: waits for the tool, uploads, kept across commands
run("sim", "six-face", "--noise", "mpu6050", "--seed", "2", "--rate", "100", "--errors", errs, "-o", P("sf2.csv"))
want = settings(errs)
rc, so, se = run("sim-device", "start", "six-face", "--noise", "mpu6050", "--seed", "2", "--speed", "20",
                 "--start-paused")
check(rc == 0, "sim-device start six-face: %s" % se)
rc, so, se = run("calibrate", "--acc", "-d", "sim:six-face", "-o", P("guided.txt"))
check(rc == 0 and "uploaded" in so and "faces 6 of 6" in se, "calibrate --acc: %d %r %r" % (rc, so[-200:], se[-200:]))
rc, so, se = run("info", "-d", "sim:six-face")
check(rc == 0 and "calibration: accelerometer" in so, "info names the calibration in force: %r" % so)
rc, so, se = run("config", "-d", "sim:six-face")
m = re.search(r"acc_offset ([-0-9.]+),([-0-9.]+),([-0-9.]+)\nacc_scale ([-0-9.]+),([-0-9.]+),([-0-9.]+)", so)
if m:
    off, sc = [float(x) for x in m.groups()[:3]], [float(x) for x in m.groups()[3:]]
    do = max(abs(a - b) for a, b in zip(off, want["acc_offset"])) / 9.80665e-3
    ds = max(abs(a / b - 1) for a, b in zip(sc, want["acc_scale"])) * 100
    check(do <= 2 and ds <= 0.2, "the device holds the guided calibration: %.2f mg, %.3f%%" % (do, ds))
else:
    check(False, "config shows the calibration: %r" % so)
# an offline fit uploaded from the command that made it: the gyro part joins the accelerometer's
rc, so, se = run("calibrate-gyro", P("sf2.csv"), "-d", "sim:six-face")
rc2, so2, _ = run("config", "-d", "sim:six-face")
m = re.search(r"gyro_bias ([-0-9.]+),([-0-9.]+),([-0-9.]+)", so2)
dg = max(abs(float(a) - b) for a, b in zip(m.groups(), want["gyro_bias"])) if m else 9
check(rc == 0 and "uploaded" in so and dg <= 2e-4 and "acc_offset" in so2,
      "calibrate-gyro -d uploads, the accelerometer part kept: %.5f rad/s off; %r %r" % (dg, so2, se))
run("sim-device", "stop", "six-face")
# the guided flow twice round: it waits for twelve still poses, fits the gyro's axes and uploads them; the
# board keeps them in its flash (--store-image) for the next command. The one-shot board runs ahead of
# the tool by what the link buffers (seconds of reports): its scenario holds the last pose long after
# the twelfth (at 80 s), so that the upload finds it still running under load
dev2 = "sim:six-face,--rounds=2,--duration=200,--noise=mpu6050,--seed=2,--start-paused,--store-image=" + P("st2.img")
rc, so, se = run("calibrate", "--acc", "--rounds", "2", "-d", dev2, "-o", P("guided2.txt"))
rc2, so2, _ = run("config", "-d", dev2)
m = re.search(r"gyro_matrix ([-0-9.,]+)", so2)
if rc == 0 and m and "still poses 12 of 12" in se:
    rot_deg, sym = polar_parts(np.array([float(x) for x in m.group(1).split(",")]).reshape(3, 3),
                               np.array(settings(errs)["gyro_matrix"]).reshape(3, 3))
    check(sym <= 0.003 and rot_deg <= 1.5, "calibrate --acc --rounds 2: the device holds the gyro's axes, within %.3f%%, "
                                           "frame %.2f deg" % (100 * sym, rot_deg))
else:
    check(False, "calibrate --acc --rounds 2: %d %r %r %r" % (rc, so[-300:], se[-300:], so2))

# ---- 3. the magnetometer calibration on the device gives the host's heading ----
HI = "18,-25,9"
run("sim", "shoulder", "--noise", "icm42688", "--seed", "4", "--rate", "100", "--duration", "60", "--hard-iron", HI,
    "-o", P("magrec.csv"))
rc, so, se = run("calibrate-mag", P("magrec.csv"), "-o", P("mag.txt"))
check(rc == 0, "calibrate-mag: %s" % se)
run("sim-device", "start", "shoulder", "--name", "mg", "--noise", "icm42688", "--seed", "4", "--duration", "60",
    "--speed", "10", "--start-paused", "--hard-iron", HI)
rc, so, se = run("config", "-d", "sim:mg", "--calib", P("mag.txt"))
check(rc == 0 and "mag_hard" in so, "config --calib uploads the magnetometer calibration: %r %r" % (so, se))
rc, so, se = run("stream", "-d", "sim:mg", "--raw", "--duration", "30", "-o", P("magdev.csv"))
run("sim-device", "stop", "mg")
dev = table(P("magdev.csv")) if rc == 0 else []
rc2, _, _ = run("fuse", P("magdev.csv"), "--settings", P("mag.txt"), "-o", P("maghost.csv"))
# uncalibrated: the filter as it would be without the calibration, and without learning the hard
# iron in motion (hi_sigma_new 0), which would find most of the 18,-25,9 uT itself (docs/fusion.md)
with open(P("nolearn.txt"), "w") as fh:
    fh.write("hi_sigma_new 0\n")
rc3, _, _ = run("fuse", P("magdev.csv"), "--settings", P("nolearn.txt"), "-o", P("magraw.csv"))
rc4, _, se4 = run("fuse", P("magdev.csv"), "-o", P("maglearn.csv"))
# the hard iron it learned, against the simulator's (HI): the fuse says what it found
m4 = re.search(r"hard iron learned at the end: ([-\d.]+),([-\d.]+),([-\d.]+) uT", se4)
dh = max(abs(float(a) - float(b)) for a, b in zip(m4.groups(), HI.split(","))) if m4 else 99
check(rc4 == 0 and dh <= 1.5, "fuse learns the uncalibrated hard iron %s uT in motion: %.2f uT off; %r" % (HI, dh, se4))
truth = table(P("magrec.csv"))
lost = re.search(r"(\d+) lost", se)
lost = int(lost.group(1)) if lost else -1
if dev and rc2 == 0 and rc3 == 0:
    hst, raw, lrn = table(P("maghost.csv")), table(P("magraw.csv")), table(P("maglearn.csv"))
    d = max_lsb(dev, hst)
    t_dev, t_host, t_raw = rmse(dev, truth)[0], rmse(hst, truth)[0], rmse(raw, truth)[0]
    t_lrn = rmse(lrn, truth)[0] if rc4 == 0 else float("nan")
    # the device holds the calibration rounded to 0.01 uT and 1/8192: a few steps apart at most
    # a sample the link lost is a gap to the host's filter (not to the device's): compared
    # exactly only when none was lost
    check(t_dev < t_raw and (lost != 0 or (d <= 4 and abs(t_dev - t_host) <= 0.02)),
          "mag calibration: device %.3f deg total, host %.3f (largest difference %.1f Q1.14 steps, %d samples lost), "
          "uncalibrated %.3f" % (t_dev, t_host, d, lost, t_raw))
    print("magnetometer calibration: 9D total on the device %.3f deg, on the host %.3f deg, uncalibrated %.3f deg "
          "(learning the hard iron in motion: %.3f deg)" % (t_dev, t_host, t_raw, t_lrn))
else:
    check(False, "mag calibration stream: %s" % se)

# ---- 4. MPU-6050, shoulder, 10 minutes, fused on the device ----
for rest, since, lim_i, lim_t in ((5, 0, 2.0, 4.0), (0, 60, 4.0, 8.0)):
    log = P("mpu%d.csv" % rest)
    rc, _, err = run("stream", "-d", "sim:shoulder,--noise=mpu6050,--duration=600,--rest-start=%d" % rest, "-o", log)
    run("sim", "shoulder", "--noise", "mpu6050", "--duration", "600", "--rest-start", str(rest), "--rate", "100",
        "-o", P("mputruth.csv"))
    dev, truth = table(log), table(P("mputruth.csv"))
    tot, inc = rmse(dev, truth, since)
    check(len(dev) == 60001 + rest * 100 and inc <= lim_i and tot <= lim_t,
          "MPU-6050 shoulder 10 min, rest %d s at power-up, scored from %d s: inclination %.2f (<= %g), 9D total "
          "%.2f deg (<= %g)" % (rest, since, inc, lim_i, tot, lim_t))
    print("MPU-6050 shoulder 10 min on the device, rest %d s, from %d s: inclination %.2f deg, 9D total %.2f deg"
          % (rest, since, inc, tot))

# ---- 5. settings across commands; the mount ----
# a board whose 1 s scenario is over: it lies still, so the raw means are its gravity
run("sim-device", "start", "spin", "--name", "st", "--speed", "20", "--duration", "1", "--noise", "icm42688")
rc, so, se = run("config", "-d", "sim:st", "--rate", "200", "--mode", "6d", "--mount", "-y,x,z")
check(rc == 0 and "rate 200 Hz, mode 6D, mount -y,x,z" in so, "config sets: %r %r" % (so, se))
rc, so, se = run("config", "-d", "sim:st")
check("rate 200 Hz, mode 6D, mount -y,x,z" in so, "a later command sees them: %r" % so)
rc, so, se = run("info", "-d", "sim:st")
check("rate 200 Hz" in so and "mode 6D" in so, "info agrees: %r" % so)
rc, so, se = run("config", "-d", "sim:st", "--mount", "-x,y,z")
check(rc == 2 and "mirror" in se, "a mirror is no mount: %d %r" % (rc, se.strip()))
rc, so, se = run("stream", "-d", "sim:st", "--raw", "--duration", "1", "-o", P("m1.csv"))
run("config", "-d", "sim:st", "--mount", "x,y,z")
rc2, so, se = run("stream", "-d", "sim:st", "--raw", "--duration", "1", "-o", P("m0.csv"))
run("sim-device", "stop", "st")
a, b = table(P("m1.csv")) if rc == 0 else [], table(P("m0.csv")) if rc2 == 0 else []


def mean(rows, k):
    return sum(float(r[k]) for r in rows) / len(rows) if rows else float("nan")


# body = M chip with rows -y, x, z: body x reads the chip's -y, body y the chip's x
want = (-mean(b, "ay"), mean(b, "ax"), mean(b, "az"))
got = (mean(a, "ax"), mean(a, "ay"), mean(a, "az"))
check(a and b and max(abs(x - y) for x, y in zip(got, want)) < 0.05 and abs(mean(b, "az")) > 1,
      "the mount turns the raw axes: %s vs %s" % (["%.3f" % x for x in got], ["%.3f" % x for x in want]))

# ---- 6. bad calibration reports: refused by the device, the reason readable, the old kept ----
good = struct.pack("<BB3h3h3h3h9h", 1, 3, 100, -200, 300, 50, -60, 70, 1000, -2000, 0, 0, 0, 0, *([0] * 9))


def calib_report(body, crc_ok=True):
    r = report(0x27, body)
    return r if crc_ok else r[:62] + bytes([r[62] ^ 1, r[63]])


host = set_feature(calib_report(good))
bad_crc = set_feature(calib_report(good, crc_ok=False))
bad_ver = set_feature(calib_report(struct.pack("<B", 2) + good[1:]))
bad_rng = set_feature(calib_report(good[:2] + struct.pack("<h", 3600) + good[4:]))
get_only = set_feature(calib_report(good + bytes(45 - 1 - len(good)) + b"\x05"))
cfg = set_feature(report(0x21, struct.pack("<HBB9b", 100, 2, 1, *IDENTITY)))
frames_in = host + get_feature(0x27)
for b in (bad_crc, bad_ver, bad_rng, get_only):
    frames_in += b + get_feature(0x27)
p = subprocess.run([BOARD, "spin", "--duration", "0.1", "--start-paused"], input=frames_in + cfg, capture_output=True,
                   timeout=60)
frames = [cobs_dec(f) for f in p.stdout.split(b"\x00") if f]
acks = [f for f in frames if f[0] == 0x05 and f[1] == 0x27]
cal = [f[1:] for f in frames if f[0] == 0x04 and f[1] == 0x27]
check([a[2] for a in acks] == [0, 1, 1, 1, 1], "the good calibration taken, the four bad ones refused: %s" %
      [a[2] for a in acks])
errs_seen = [struct.unpack("<b", c[45:46])[0] for c in cal]
held = [c[1:45] == cal[0][1:45] for c in cal]
# the reasons: a wrong CRC (-66), a version (-100), a range (-101), a reserved field (-67)
check(errs_seen == [0, -66, -100, -101, -67] and all(held),
      "each refusal's reason readable (%s), the good calibration kept (%s)" % (errs_seen, held))

# a settings file out of the device's range: refused by the host, the device untouched
with open(P("bad.txt"), "w") as f:
    f.write("acc_scale 1.5,1,1\n")
rc, so, se = run("config", "-d", "sim:spin,--duration=1,--start-paused", "--calib", P("bad.txt"))
check(rc == 2 and "out of its range" in se, "an out-of-range settings file refused: %d %r" % (rc, se.strip()))
with open(P("bad2.txt"), "w") as f:
    f.write("acc_scale 1,1\n")
rc, so, se = run("config", "-d", "sim:spin,--duration=1,--start-paused", "--calib", P("bad2.txt"))
check(rc == 2 and "bad2.txt:1" in se, "a malformed settings file refused with its line: %d %r" % (rc, se.strip()))

finish("test_calibration")
