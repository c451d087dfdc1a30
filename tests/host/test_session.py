#!/usr/bin/python3
"""qtrack learn -d DEVICE --session shoulder|joystick (host/session.c), end to end against the simulated
board that stays up (qtrack sim-device) playing the shoulder scenario: the session finds the
neutral pose and the thorax's frame by itself, measures every movement's range, learns and
uploads a model. Reference: the scenario's own joint angles (qtrack sim shoulder writes them
beside the motion: flex_deg, abd_deg, hor_deg, rot_deg), their extremes over the same span of
time; the session's ranges must match them within 5 deg (the issue's bound) for the MPU-6050
and ICM-42688 noise profiles. The uploaded model is the file's (its CRC-32, computed here, in
qtrack info), and it holds the session's own poses. The joystick's session against the joystick
scenario's true orientation, the same way. Bad requests: clear refusals.

usage: test_session.py QTRACK
"""
import csv
import os
import re
import subprocess
import sys
import tempfile
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, finish  # noqa: E402

QT = sys.argv[1]
tmp = tempfile.mkdtemp(prefix="qtrack-session-")
env = dict(os.environ, XDG_RUNTIME_DIR=tmp)
SEED, REST = 2, 8


def run(*args, timeout=120):
    p = subprocess.run([QT, *args], capture_output=True, text=True, timeout=timeout, env=env)
    return p.returncode, p.stdout, p.stderr


# the scenario's joint angles, from the simulator (no fusion, no session code)
truth_csv = os.path.join(tmp, "truth.csv")
DUR = 200  # the scenario's first round of every movement, its circumduction included, ends by ~150 s
rc, _, err = run("sim", "shoulder", "--seed", str(SEED), "--rest-start", str(REST), "--rate", "100",
                 "--duration", str(DUR), "-o", truth_csv)
check(rc == 0, "sim shoulder: %s" % err)
truth = [(float(r["t"]), float(r["flex_deg"]), float(r["abd_deg"]), float(r["hor_deg"]), float(r["rot_deg"]),
          [float(r[k]) for k in ("rw", "rx", "ry", "rz")]) for r in csv.DictReader(open(truth_csv))]


def circles(rows):
    """circles the arm's direction drew each way, as docs/host.md defines them, from the true
    arm-to-thorax orientation (the arm along x at its identity, the thorax x left, y up, z
    forward): the winding of the direction about its running centre (2 s average) while 10 deg
    from it and 20 deg up from hanging; a bout's largest rise and fall of the winding"""
    import math
    c = None
    tl = psl = None
    wind = wmin = wmax = best1 = best2 = 0.0
    for r in rows:
        t, (w, x, y, z) = r[0], r[5]
        d = (1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y))  # R(q) e_x
        if c is None:
            c, tl = list(d), t
            continue
        al = min(1.0, max(0.0, (t - tl) / 2.0))
        tl = t
        c = [ci + al * (di - ci) for ci, di in zip(c, d)]
        n = math.sqrt(sum(v * v for v in c))
        c = [v / n for v in c]
        rho = math.degrees(math.acos(max(-1, min(1, sum(a * b for a, b in zip(d, c))))))
        elev = math.degrees(math.acos(max(-1, min(1, -d[1]))))
        e1 = [-c[1] * c[0], 1 - c[1] * c[1], -c[1] * c[2]]
        n1 = math.sqrt(sum(v * v for v in e1))
        if rho < 10 or elev < 20 or n1 < 0.2:
            psl = None
            continue
        e1 = [v / n1 for v in e1]
        e2 = [c[1] * e1[2] - c[2] * e1[1], c[2] * e1[0] - c[0] * e1[2], c[0] * e1[1] - c[1] * e1[0]]
        psi = math.atan2(sum(a * b for a, b in zip(d, e2)), sum(a * b for a, b in zip(d, e1)))
        if psl is None:
            wind = wmin = wmax = 0.0
        else:
            wind += math.remainder(psi - psl, 2 * math.pi)
            wmin, wmax = min(wmin, wind), max(wmax, wind)
            best1, best2 = max(best1, (wind - wmin) / (2 * math.pi)), max(best2, (wmax - wind) / (2 * math.pi))
        psl = psi
    return best1, best2


def truth_ranges(t_end):
    rs = [r for r in truth if r[0] <= t_end]
    f, a, h, o = ([r[k] for r in rs] for k in (1, 2, 3, 4))
    c1, c2 = circles(rs)
    return {"flexion": max(f), "extension": -min(f), "abduction": max(a), "adduction": -min(a),
            "horizontal adduction": max(h), "horizontal abduction": -min(h),
            "external rotation": max(o), "internal rotation": -min(o),
            "circumduction, one way": c1, "circumduction, the other way": c2}


for noise in ("mpu6050", "icm42688"):
    name = "rom-" + noise
    model, poses = os.path.join(tmp, name + ".qvol"), os.path.join(tmp, name + ".csv")
    # 8 s still on a table first (the filter settles, the gyro's bias is learnt), then the
    # session at 8x real time
    rc, out, err = run("sim-device", "start", "shoulder", "--name", name, "--seed", str(SEED), "--noise", noise,
                       "--rest-start", str(REST), "--start-paused", "--speed", "16", "--duration", str(DUR))
    check(rc == 0, "sim-device start: %s %s" % (out, err))
    try:
        rc, out, err = run("learn", "-d", "sim:" + name, "--session", "shoulder", "-o", model, "--poses", poses,
                           timeout=240)
        check(rc == 0, "%s: the session ends by itself, every movement made: exit %d\n%s" % (noise, rc, err[-800:]))
        print(out.strip())
        got = {m.group(1): float(m.group(2)) for m in re.finditer(r"^  ([a-z ]+?)\s+(-?[0-9.]+)°\s+[0-9]+°$", out, re.M)}
        circ = {m.group(1): float(m.group(2)) for m in re.finditer(r"^  (circumduction[a-z ,]+?)\s+([0-9.]+) x\s*$", out, re.M)}
        t_end = float(open(poses).read().strip().splitlines()[-1].split(",")[0]) if os.path.exists(poses) else 0
        want = truth_ranges(t_end)
        check(len(got) == 8 and len(circ) == 2 and "left arm" in out,
              "%s: eight ranges and two circle counts, the left arm (the scenario's): %s %s" % (noise, got, circ))
        wc = {k: want.pop(k) for k in list(want) if k.startswith("circumduction")}
        worst_c = max((abs(circ.get(k, 1e9) - v), k) for k, v in wc.items())
        print("%s: circles drawn %s; from the true motion %s" % (noise, circ, {k: round(v, 2) for k, v in wc.items()}))
        check(worst_c[0] <= 0.3 and min(wc.values()) >= 3, "%s: the circles within 0.3 of the true motion's, "
              "at least three each way (worst %s by %.2f)" % (noise, worst_c[1], worst_c[0]))
        worst = max((abs(got.get(k, 1e9) - v), k) for k, v in want.items())
        print("%s: session ranges vs the scenario's over the session's %.1f s (deg): %s; worst %s %.1f" % (
            noise, t_end, ", ".join("%s %.1f/%.1f" % (k, got.get(k, float("nan")), v) for k, v in want.items()),
            worst[1], worst[0]))
        check(worst[0] <= 5.0, "%s: every range within 5 deg of the scenario's (worst: %s by %.1f)" % (noise, worst[1], worst[0]))
        # the model: written, uploaded (the device's CRC = the file's), holding the session's poses
        blob = open(model, "rb").read() if os.path.exists(model) else b""
        crc = "%08x" % zlib.crc32(blob)
        check(("CRC-32 %s" % crc) in out and "uploaded" in out, "%s: learnt and uploaded, CRC %s:\n%s" % (noise, crc, out))
        rc, info, _ = run("info", "-d", "sim:" + name)
        check(crc in info, "%s: qtrack info shows the uploaded model's CRC %s: %s" % (noise, crc, info.strip()[-300:]))
        rc, info, _ = run("info", model)
        check(rc == 0 and "shoulder session" in info and "sensor" in info, "%s: the model's description: %s" % (noise, info))
        rc, out2, err2 = run("check", model, poses)
        m = re.search(r"(\d+) of (\d+) poses inside", out2 + err2)
        check(m is not None and int(m.group(1)) >= 0.999 * int(m.group(2)),
              "%s: the model holds the session's poses: %s" % (noise, (out2 + err2).strip()))
        share = re.search(r"([0-9.]+)% of rotation space", out)
        check(share is not None and 1 < float(share.group(1)) < 30, "%s: its share of rotation space printed: %s" % (
            noise, share and share.group(0)))
    finally:
        run("sim-device", "stop", name)

# the joystick: tilt toward each direction of the base and the twist either way, against the
# scenario's true orientation (stick axis body z; forward: where the first tilt past 15 deg
# went, the session's own rule applied to the truth). ICM-42688 noise: with the MPU-6050's
# the 6D filter's heading drifts about 5 deg in the session's 25 s, and the twist with it
jt_csv = os.path.join(tmp, "jtruth.csv")
rc, _, err = run("sim", "joystick", "--seed", "3", "--rest-start", str(REST), "--rate", "100", "-o", jt_csv)
check(rc == 0, "sim joystick: %s" % err)
jt = [(float(r["t"]), float(r["qw"]), float(r["qx"]), float(r["qy"]), float(r["qz"])) for r in csv.DictReader(open(jt_csv))]


def joy_truth(t_end):
    import math
    out = {"forward": 0, "back": 0, "left": 0, "right": 0, "twist left": -1e9, "twist right": -1e9}
    fwd = None
    for t, w, x, y, z in jt:
        if t > t_end:
            break
        d = (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))  # R(q) e_z
        tilt = math.degrees(math.acos(max(-1, min(1, d[2]))))
        if fwd is None and tilt >= 15:
            fwd = math.atan2(d[1], d[0])
        if fwd is not None:
            az = math.degrees(math.atan2(d[1], d[0]) - fwd)
            for name, c in (("forward", 0), ("back", 180), ("left", 90), ("right", -90)):
                if abs((az - c + 180) % 360 - 180) <= 30 or tilt < 2:
                    out[name] = max(out[name], tilt)
        sw, sz = (w, z) if w >= 0 else (-w, -z)  # the twist about the stick: q = swing twist_z
        tw = 2 * math.degrees(math.atan2(sz, sw))
        if tilt <= 45:
            out["twist left"], out["twist right"] = max(out["twist left"], tw), max(out["twist right"], -tw)
    return out


name = "joy"
model, poses = os.path.join(tmp, "joy.qvol"), os.path.join(tmp, "joy.csv")
rc, out, err = run("sim-device", "start", "joystick", "--name", name, "--seed", "3", "--noise", "icm42688",
                   "--rest-start", str(REST), "--start-paused", "--speed", "16")
check(rc == 0, "sim-device start joystick: %s %s" % (out, err))
try:
    rc, out, err = run("learn", "-d", "sim:" + name, "--session", "joystick", "-o", model, "--poses", poses, timeout=240)
    check(rc == 0, "joystick: the session ends by itself: exit %d\n%s" % (rc, err[-800:]))
    print(out.strip())
    got = {m.group(1): float(m.group(2)) for m in re.finditer(r"^  ([a-z ]+?)\s+(-?[0-9.]+)°\s*$", out, re.M)}
    t_end = float(open(poses).read().strip().splitlines()[-1].split(",")[0]) if os.path.exists(poses) else 0
    want = joy_truth(t_end)
    worst = max((abs(got.get(k, 1e9) - v), k) for k, v in want.items())
    print("joystick: session ranges vs the scenario's over %.1f s (deg): %s; worst %s %.1f" % (
        t_end, ", ".join("%s %.1f/%.1f" % (k, got.get(k, float("nan")), v) for k, v in want.items()), worst[1], worst[0]))
    check(len(got) == 6 and worst[0] <= 5.0, "joystick: every range within 5 deg (worst %s by %.1f)" % (worst[1], worst[0]))
    blob = open(model, "rb").read() if os.path.exists(model) else b""
    rc, info, _ = run("info", model)
    check("cone" in out and rc == 0 and "joystick session" in info, "joystick: a cone model, named: %s" % info)
    rc, info, _ = run("info", "-d", "sim:" + name)
    check(("%08x" % zlib.crc32(blob)) in info, "joystick: uploaded, the device's CRC is the file's")
finally:
    run("sim-device", "stop", name)

# bad requests
rc, _, err = run("learn", "-d", "sim:shoulder")
check(rc == 2 and "--session" in err, "-d without --session: %d %r" % (rc, err.strip()))
rc, _, err = run("learn", "-d", "sim:shoulder", "--session", "knee")
check(rc == 2 and "--session wants shoulder or joystick" in err, "an unknown session: %r" % err.strip())
rc, _, err = run("learn", "-d", "sim:shoulder", "--session", "shoulder", truth_csv)
check(rc == 2 and "not from files" in err, "a session with files: %r" % err.strip())
rc, _, err = run("learn", truth_csv, "--poses", os.path.join(tmp, "p.csv"))
check(rc == 2 and "belong to a session" in err, "--poses without a session: %r" % err.strip())
# a device that never holds still: no neutral pose, nothing learnt, no model file
spun = os.path.join(tmp, "spin.qvol")
rc, out, err = run("learn", "-d", "sim:spin,--duration=20", "--session", "shoulder", "-o", spun)
check(rc == 1 and "no still neutral pose" in err and not os.path.exists(spun),
      "a sensor that never rests: exit 1, said, no model: %d %r" % (rc, err.strip()[-200:]))
finish("test_session")
