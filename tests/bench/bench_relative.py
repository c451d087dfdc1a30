#!/usr/bin/python3
"""Two IMUs on one board (issue 20): the shoulder pose the device reports, q_ref* q_mov, against
the truth, on real human motion and on ten simulated minutes of a moving trunk.

Real motion: every take of tests/data/segments (CMU, thorax and both upper arms in the world),
each arm, the icm42688 and mpu6050 profiles, 6D (magnetometer-free): the simulated board with
--two-imu replays the take's thorax on its reference IMU and the arm on the other, after 3 s at
rest in the first pose (each sensor's power-up calibration). 6D filters start each at a heading
of its own, so the pair's relative heading is set once, at 2.5 s, as `qtrack tare --heading`
does on the device (the calibration pose's true relative pose given): h = twist_z(q_mov (q_ref
q_cal)*), q_rel = (h q_ref)* q_mov. Printed: the relative pose's RMSE and worst (geodesic), its
parts (heading: the error's turn about the thorax's vertical; elevation: the humerus's angle from
the thorax's down, estimated less true; axial: the error's turn about the humerus),
each filter's own inclination error, and the same without the calibration (the raw 6D figure).

Ten minutes (simulator, shoulder with the trunk turning +-180 deg and walking in place, 6D): the
relative heading error with the joint constraint (qtrack/joint.h: no calibration pose, the board's
settings name the joint centre from each sensor) beside the same board without it (the heading
set once at 4 s) and each filter's own heading drift.

usage: bench_relative.py QTRACK SEGMENTS_DIR [--quick]
"""
import os
import subprocess
import sys
import tempfile

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "host"))
from testlib import rot, write_path  # noqa: E402

QT, SEG = sys.argv[1], sys.argv[2]
QUICK = "--quick" in sys.argv
tmp = tempfile.mkdtemp(prefix="qtrack-bench-rel-")
REST, CAL_T = 3.0, 2.5


REF_SEED = 7919  # the board's reference IMU draws its chip errors from its seed + this (boards/sim/main.c)


def calibration(prof, seed):
    """one chip's calibration as its user makes it once: held still on its six faces, round them
    twice (qtrack sim six-face --rounds 2, the chip's errors drawn from seed as the board draws
    them), fitted by qtrack calibrate-acc: the accelerometer's offset and matrix and the gyro's
    axes from the turns between the faces. The gyro bias it does not keep: a chip's turn-on bias
    differs at each power-up, the power-up calibration learns it."""
    six, cal = os.path.join(tmp, "six-%s-%d.csv" % (prof, seed)), os.path.join(tmp, "cal-%s-%d.txt" % (prof, seed))
    if not os.path.exists(cal):
        subprocess.run([QT, "sim", "six-face", "--rounds", "2", "--rate", "100", "--seed", str(seed),
                        "--noise", prof, "-o", six], check=True, capture_output=True)
        p = subprocess.run([QT, "calibrate-acc", six, "-o", cal], capture_output=True, text=True)
        if p.returncode != 0 or "gyro_matrix" not in open(cal).read():
            raise SystemExit("bench_relative: calibrate-acc on %s: %s%s" % (six, p.stdout, p.stderr))
    return cal


def calibrated_board(spec, prof, seed):
    """a store image (the board's flash) holding both sensors' calibrations, uploaded as a user
    does (qtrack config --calib, --sensor ref) to the board of spec"""
    img = os.path.join(tmp, "store-%s-%d-%d.img" % (prof, seed, abs(hash(spec)) % 100000))
    if not os.path.exists(img):
        dev = spec + ",--store-image=" + img
        for sensor, s in (("moving", seed), ("ref", seed + REF_SEED)):
            p = subprocess.run([QT, "config", "-d", dev, "--calib", calibration(prof, s), "--sensor", sensor],
                               capture_output=True, text=True, timeout=300)
            if p.returncode != 0:
                raise SystemExit("bench_relative: qtrack config --calib: %s" % p.stderr[-500:])
    return ",--store-image=" + img


def twist_about(r, axis):
    """the turn of r about a unit axis (its swing-twist twist), deg"""
    q = r.as_quat()  # x y z w
    q = q * np.where(q[:, 3:] < 0, -1, 1)  # w >= 0: the turn within +-180
    return np.degrees(2 * np.arctan2(q[:, :3] @ axis, q[:, 3]))


def twist_z(r):
    q = r.as_quat()  # x y z w
    n = np.hypot(q[:, 3], q[:, 2])
    return Rotation.from_quat(np.c_[0 * n, 0 * n, q[:, 2] / n, q[:, 3] / n])


def stream(dev, log):
    p = subprocess.run([QT, "stream", "-d", dev, "--segments", "-o", log], capture_output=True, text=True, timeout=900)
    if p.returncode != 0 or not os.path.exists(log):
        raise SystemExit("bench_relative: qtrack stream failed: %s" % p.stderr[-500:])
    return np.genfromtxt(log, delimiter=",", names=True)


def heading_of(r):
    """the world-frame turn about the vertical of a world-frame error rotation, deg"""
    q = r.as_quat()
    return np.degrees(2 * np.arctan2(q[:, 2], q[:, 3]))


def real_motion(rate, profiles, table, calibrated):
    """every take, both arms, the profiles, the IMUs at rate Hz; the per-run table if table;
    calibrated: each chip calibrated once before (calibration()), else the power-up calibration only"""
    if table:
        print("\n== Two IMUs on one board: the shoulder pose on real motion (6D, magnetometer-free), IMUs at %d Hz, %s =="
              % (rate, "each chip calibrated once (six faces twice round: qtrack calibrate-acc)" if calibrated else
                 "the power-up calibration only"))
        print("  the device's q_ref* q_mov against inverse(thorax) x arm; relative heading set once at %.1f s (the "
              "calibration pose, as qtrack tare --heading); 'raw' without it" % CAL_T)
        print("  parts: head = the error's turn about the thorax's vertical (relative heading), elev = the humerus's "
              "elevation (its angle from the thorax's down), axial = the error's turn about the humerus")
        print("  %-26s %-4s %-8s | %6s %6s | %5s %5s %5s | %5s %5s | %6s" % (
            "take", "arm", "profile", "RMSE", "worst", "head", "elev", "axial", "incl", "incl", "raw"))
        print("  %-26s %-4s %-8s | %6s %6s | %17s | %5s %5s | %6s" % ("", "", "", "deg", "deg", "parts RMSE, deg",
                                                                     "thor", "arm", "RMSE"))
    takes = sorted(f[:-4] for f in os.listdir(SEG) if f.endswith(".csv"))
    if QUICK:
        takes = takes[:2]
    allr = {}
    for take in takes:
        a = np.genfromtxt(os.path.join(SEG, take + ".csv"), delimiter=",", names=True)
        t = a["t"] - a["t"][0]
        pre = np.arange(0, REST, 1 / 100)
        tt = np.r_[pre, t + REST]
        qt = np.c_[a["tw"], a["tx"], a["ty"], a["tz"]]
        tpath = os.path.join(tmp, take + "-t.csv")
        write_path(tpath, tt, np.r_[np.repeat(qt[:1], len(pre), 0), qt])
        for arm in ("l", "r"):
            qa = np.c_[a[arm + "w"], a[arm + "x"], a[arm + "y"], a[arm + "z"]]
            apath = os.path.join(tmp, take + "-" + arm + ".csv")
            write_path(apath, tt, np.r_[np.repeat(qa[:1], len(pre), 0), qa])
            from scipy.spatial.transform import Slerp
            st, sa = Slerp(tt, rot(np.r_[np.repeat(qt[:1], len(pre), 0), qt])), Slerp(tt, rot(np.r_[np.repeat(qa[:1], len(pre), 0), qa]))
            for prof in profiles:
                log = os.path.join(tmp, "%s-%s-%s-%d.log" % (take, arm, prof, rate))
                spec = "sim:replay,%s,--two-imu,--ref-replay=%s,--noise=%s,--mode=6d,--rate=%d,--start-paused" % (
                    apath, tpath, prof, rate)
                d = stream(spec + (calibrated_board(spec, prof, 1) if calibrated and prof != "ideal" else ""), log)
                te = d["t"]
                keep = (te >= REST) & (te <= tt[-1])
                qr, qm = rot(np.c_[d["tw"], d["tx"], d["ty"], d["tz"]]), rot(np.c_[d["uw"], d["ux"], d["uy"], d["uz"]])
                k0 = int(np.searchsorted(te, CAL_T))
                qcal = st(te[k0:k0 + 1]).inv() * sa(te[k0:k0 + 1])
                h = twist_z(qm[k0:k0 + 1] * (qr[k0:k0 + 1] * qcal).inv())
                est = (h * qr[keep]).inv() * qm[keep]
                truth = st(te[keep]).inv() * sa(te[keep])
                err = truth.inv() * est
                ang = np.degrees(err.magnitude())
                # the parts (thorax: x left, y up, z forward; the arm's +x the humerus)
                ex, ey = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
                hd = twist_about(est * truth.inv(), ey)  # in the thorax's frame, about its vertical
                elev = np.degrees(np.arccos(np.clip(-est.apply(ex)[:, 1], -1, 1)) -
                                  np.arccos(np.clip(-truth.apply(ex)[:, 1], -1, 1)))
                ax = twist_about(err, ex)  # in the arm's frame, about the humerus
                parts = [np.sqrt(np.mean(p ** 2)) for p in (hd, elev, ax)]
                raw = np.degrees((truth.inv() * rot(np.c_[d["qw"], d["qx"], d["qy"], d["qz"]])[keep]).magnitude())

                def incl(e, tr):  # the filter's inclination error: the angle between its up and the truth's
                    up = np.array([0, 0, 1.0])
                    return np.degrees(np.arccos(np.clip(np.sum(e.inv().apply(up) * tr.inv().apply(up), axis=1), -1, 1)))
                it, ia = incl(qr[keep], st(te[keep])), incl(qm[keep], sa(te[keep]))
                rmse = np.sqrt(np.mean(ang ** 2))
                allr.setdefault(prof, []).append((rmse, ang.max(), np.sum(ang ** 2), len(ang), *parts))
                if table:
                    print("  %-26s %-4s %-8s | %6.2f %6.2f | %5.2f %5.2f %5.2f | %5.2f %5.2f | %6.1f" % (
                        take, arm, prof, rmse, ang.max(), *parts, np.sqrt(np.mean(it ** 2)), np.sqrt(np.mean(ia ** 2)),
                        np.sqrt(np.mean(raw ** 2))))
                    sys.stdout.flush()
    for prof, v in allr.items():
        v = np.array(v)
        print("  %4d Hz %-8s %-10s: %d runs, RMSE mean %.2f deg, median %.2f, worst run %.2f; over all their samples "
              "%.2f (goal <= 2); worst single error %.1f deg; parts (mean of the runs' RMSE) head %.2f, elev %.2f, "
              "axial %.2f" % (rate, prof, "calibrated" if calibrated and prof != "ideal" else "power-up", len(v),
                              v[:, 0].mean(), np.median(v[:, 0]), v[:, 0].max(), np.sqrt(v[:, 2].sum() / v[:, 3].sum()),
                              v[:, 1].max(), v[:, 4].mean(), v[:, 5].mean(), v[:, 6].mean()))


def ten_minutes():
    minutes = 2 if QUICK else 10
    print("\n== Two IMUs: %d simulated minutes of the trunk turning (+-180 deg) and walking in place, 6D ==" % minutes)
    print("  the relative heading error (moving filter's world heading error minus the reference's, the device's"
          " correction included), deg; the joint constraint (qtrack/joint.h, no calibration pose: it acquires the"
          " filters' heading difference) beside the same board without it (--no-joint, heading set at 4 s as by"
          " qtrack tare --heading), and each filter's own heading drift")
    dur = 60 * minutes
    truth = os.path.join(tmp, "truth.csv")
    opts = ["--trunk-turn", "180", "--walk", "1.8", "--seed", "11", "--rate", "100", "--duration", str(dur), "--rest-start", "5"]
    subprocess.run([QT, "sim", "shoulder", *opts, "-o", truth], check=True, capture_output=True)
    tr = np.genfromtxt(truth, delimiter=",", names=True)
    for prof, cal in (("icm42688", 1), ("mpu6050", 1), ("icm42688", 0), ("mpu6050", 0)):
        if not cal and prof == "icm42688":
            print("  without the chips' calibration:")
        for joint in (1, 0):
            spec = "sim:shoulder,--two-imu,--trunk-turn=180,--walk=1.8,--seed=11,--duration=%d,--rest-start=5,--mode=6d," \
                   "--noise=%s,--start-paused%s" % (dur, prof, "" if joint else ",--no-joint")
            d = stream(spec + (calibrated_board(spec, prof, 11) if cal else ""),
                       os.path.join(tmp, "ten-%s-%d-%d.log" % (prof, joint, cal)))
            n = min(len(tr), len(d))
            qa = rot(np.c_[tr["qw"], tr["qx"], tr["qy"], tr["qz"]][:n])
            qt = qa * rot(np.c_[tr["rw"], tr["rx"], tr["ry"], tr["rz"]][:n]).inv()
            er, em = rot(np.c_[d["tw"], d["tx"], d["ty"], d["tz"]][:n]), rot(np.c_[d["uw"], d["ux"], d["uy"], d["uz"]][:n])
            t = d["t"][:n]
            hr = np.degrees(np.unwrap(np.radians(heading_of(er * qt.inv()))))
            hm = np.degrees(np.unwrap(np.radians(heading_of(em * qa.inv()))))
            k0 = int(np.searchsorted(t, 4.0))
            rel = hm - hr
            if joint:
                rel = (rel + 180) % 360 - 180
                bad = np.nonzero(np.abs(rel) >= 3)[0]
                t_acq = "%.0f s" % t[bad[-1] + 1] if len(bad) and bad[-1] + 1 < n else "the start" if not len(bad) else "never"
                t_in = t[np.argmax(np.abs(rel) < 3)]
                after = t >= 65.0
                slope = np.polyfit(t[after] / 60, rel[after], 1)[0]
                print("  %-8s joint:    the filters' headings %.1f deg apart at the start, within 3 deg at %.0f s, for good from"
                      " %s; after 60 s of the scenario max %.2f deg, RMS %.2f, drift %+.3f deg/min (goal <= 3 max, no trend)" % (
                          prof, ((hm - hr)[k0] + 180) % 360 - 180, t_in, t_acq, np.abs(rel[after]).max(),
                          np.sqrt(np.mean(rel[after] ** 2)), slope))
            else:
                rel = rel - rel[k0]
                after = t >= 4.0
                own = [(np.abs(h[after] - h[k0]).max(), np.polyfit(t[after] / 60, h[after] - h[k0], 1)[0]) for h in (hr, hm)]
                print("  %-8s no joint: relative heading max %.2f deg, drift %+.2f deg/min; the filters' own heading:"
                      " thorax max %.2f (%+.2f deg/min), arm max %.2f (%+.2f deg/min)" % (
                          prof, np.abs(rel[after]).max(), np.polyfit(t[after] / 60, rel[after], 1)[0], *own[0], *own[1]))
            sys.stdout.flush()


# the IMUs at 400 Hz, the table; then the same at 100 Hz and 1 kHz, and an ideal sensor (no errors at all):
# the simulated gyro reports the rate at its sample instant (no decimation filter), so fast arm motion
# (the dancer's 2,200 deg/s) sampled at 100 Hz integrates to an orientation that drifts from the truth
# even with a perfect sensor; the sample rate, not the sensor's errors, is most of the 100 Hz figure
real_motion(400, ("icm42688", "mpu6050"), True, True)
print("  without the chips' calibration (their scale, axes and accelerometer offset as they come):")
real_motion(400, ("icm42688", "mpu6050"), False, False)
print("  the sample rate:")
for r in (100, 1000):
    real_motion(r, ("icm42688", "mpu6050"), False, True)
for r in (100, 400):
    real_motion(r, ("ideal",), False, False)
ten_minutes()
