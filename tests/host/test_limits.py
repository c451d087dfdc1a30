#!/usr/bin/python3
"""End-to-end tests of qtrack learn / check / eval-limits (host/cmd_limits.c, host/learn.c).

usage: test_limits.py QTRACK            simulator scenarios and bad model files
       test_limits.py QTRACK --loso DIR leave-one-subject-out on tests/data/shoulder
                                        (the recordings in tests/data/shoulder)
       test_limits.py QTRACK --margin DIR BENCH_MARGIN
                                        the margin of models learned there against the
                                        geodesic search (tests/bench/bench_margin)
"""
import glob
import math
import os
import re
import struct
import subprocess
import sys
import tempfile
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, finish  # noqa: E402

QT = sys.argv[1]
tmp = tempfile.mkdtemp(prefix="qtrack-limits-")



def run(*args):
    p = subprocess.run([QT, *args], capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def evaluate(model, files, cols=None):
    args = ["eval-limits", model, *files] + (["--columns", cols] if cols else [])
    rc, so, err = run(*args)
    check(rc == 0, "eval-limits: %s" % err)
    tpr = float(re.search(r"true-positive rate ([0-9.]+)", so).group(1))
    acc = float(re.search(r"accepted fraction ([0-9.]+)", so).group(1))
    size = int(re.search(r"(\d+) bytes", so).group(1))
    import zlib
    crc = re.search(r"\(CRC ([0-9a-f]{8})\)", so)
    check(crc and int(crc.group(1), 16) == zlib.crc32(open(model, "rb").read()),
          "eval-limits shows the file's CRC-32 (as upload and info do): %s" % (crc and crc.group(1)))
    agree = float(re.search(r"agrees on ([0-9.]+)", so).group(1))
    agree_r = re.search(r", ([0-9.]+) of \d+ random rotations", so)
    # the fixed-point check must say what the float one says on the whole space too (it
    # once accepted every rotation far outside an implicit model)
    check(agree_r and float(agree_r.group(1)) >= 0.99,
          "fixed point agrees on random rotations: %s" % (agree_r and agree_r.group(1)))
    # and where it is hardest, next to the boundary (issue 21: agreement measured there too)
    agree_b = re.search(r", ([0-9.]+) of (\d+) within 2 deg of the boundary", so)
    check(agree_b and int(agree_b.group(2)) >= 500 and float(agree_b.group(1)) >= 0.99,
          "fixed point agrees within 2 deg of the boundary: %s" % (agree_b and agree_b.group(0)))
    nrand = int(re.search(r"random rotations: (\d+)", so).group(1))
    exact = re.search(r"exact share of rotation space .*: ([0-9.]+)", so)
    if "model: grid" in so or "model: field" in so:
        # the closed form (solid angles of the cube-map cells times the allowed share of twist)
        # against the sampled fraction: within 4 standard errors
        sd = (acc * (1 - acc) / nrand) ** 0.5
        check(exact and abs(float(exact.group(1)) - acc) <= 4 * sd + 1e-4,
              "grid / field share: exact %s vs sampled %.4f (+- %.4f)" % (exact and exact.group(1), acc, sd))
        acc = max(acc, float(exact.group(1)) if exact else 1.0)  # the goal holds for both
    return tpr, acc, size, agree



if len(sys.argv) > 3 and sys.argv[2] == "--loso":
    data = sys.argv[3]
    files = sorted(glob.glob(os.path.join(data, "cmu*.csv")))
    check(files, "the recordings are in %s (tests/data)" % data)
    subjects = sorted({os.path.basename(f).split("_")[0] for f in files})
    check(len(subjects) == 4, "four subjects: %s" % subjects)
    # what the default kind reaches (docs/limits.md): the goal, 0.99 on every subject at no
    # more than 30% of rotation space; cmu005 (a dancer, twisting the arm beyond the others)
    # is the closest, at 0.9906
    floor = {"cmu002": 0.998, "cmu005": 0.99, "cmu006": 0.999, "cmu131": 0.999}
    for s in subjects:
        train = [f for f in files if not os.path.basename(f).startswith(s + "_")]
        test = [f for f in files if os.path.basename(f).startswith(s + "_")]
        model = os.path.join(tmp, "loso_%s.qvol" % s)
        rc, so, err = run("learn", *train, "-o", model)
        check(rc == 0, "learn without %s: %s" % (s, err))
        tpr, acc, size, agree = evaluate(model, test)
        print("leave out %s: true-positive rate %.4f, accepted %.4f of rotations, %d bytes" % (s, tpr, acc, size))
        check(tpr >= floor[s], "%s: TPR %.4f below %.3f" % (s, tpr, floor[s]))
        check(acc <= 0.30, "%s: accepts %.4f of rotation space" % (s, acc))
        check(size <= 4096, "%s: model %d bytes" % (s, size))
        check(agree >= 0.999, "%s: fixed point agrees on %.4f" % (s, agree))
    finish("test_limits loso")

if len(sys.argv) > 4 and sys.argv[2] == "--margin":
    # The margin on learned models (issue 21: |error| <= 2 deg within 30 deg of the boundary)
    # against an independent reference: bench_margin searches the geodesic distance to the
    # nearest rotation judged otherwise, from the model's decisions alone. Held here for the
    # kinds whose margin is exact in construction (the cone: docs/limits.md); every fold.
    data, bench_margin = sys.argv[3], sys.argv[4]
    files = sorted(glob.glob(os.path.join(data, "cmu*.csv")))
    subjects = sorted({os.path.basename(f).split("_")[0] for f in files})
    check(len(subjects) == 4, "four subjects: %s" % subjects)
    for s in subjects:
        train = [f for f in files if not os.path.basename(f).startswith(s + "_")]
        model = os.path.join(tmp, "margin_cone_%s.qvol" % s)
        rc, so, err = run("learn", *train, "--kind", "cone", "-o", model)
        check(rc == 0, "learn a cone without %s: %s" % (s, err))
        p = subprocess.run([bench_margin, model, "600"], capture_output=True, text=True)
        check(p.returncode == 0, "bench_margin: %s" % p.stderr)
        bands = re.findall(r"(\d+)-\s*(\d+) deg: inside\s+(\d+) mean ([0-9.]+) worst\s+([0-9.]+) \| outside\s+(\d+) "
                           r"mean ([0-9.]+) worst\s+([0-9.]+)", p.stdout)
        check(len(bands) == 4, "bench_margin prints four bands: %s" % p.stdout)
        n = sum(int(b[2]) + int(b[5]) for b in bands)
        worst = max(max(float(b[4]), float(b[7])) for b in bands)
        print("cone learned without %s: %d poses within 30 deg of the boundary, margin error worst %.2f deg" % (s, n, worst))
        check(n >= 200, "%s: %d poses near the boundary" % (s, n))
        check(worst <= 2.0, "%s: cone margin within 2 deg of the searched distance (worst %.2f)" % (s, worst))
        fx = float(re.search(r"fixed vs float margin: worst ([0-9.]+)", p.stdout).group(1))
        check(fx <= 0.1, "%s: fixed and float margins agree (%.3f deg)" % (s, fx))
    finish("test_limits margin")

# --- simulated shoulder: learn on some people, check others ---
sims = []
for seed in range(1, 6):
    f = os.path.join(tmp, "sh%d.csv" % seed)
    rc, _, err = run("sim", "shoulder", "--seed", str(seed), "--duration", "240", "--rate", "20", "-o", f)
    check(rc == 0, "sim shoulder: %s" % err)
    sims.append(f)
model = os.path.join(tmp, "sh.qvol")
rc, so, err = run("learn", *sims[:3], "--columns", "rw,rx,ry,rz", "-o", model)
check(rc == 0 and "field model" in so, "learn sim shoulder (the default kind, a field): %s %s" % (so, err))
tpr, acc, size, agree = evaluate(model, sims[3:], "rw,rx,ry,rz")
print("sim shoulder, learn seeds 1-3, check 4-5: TPR %.4f, accepted %.4f, %d bytes" % (tpr, acc, size))
check(tpr >= 0.995 and acc <= 0.30 and size <= 4096 and agree >= 0.999, "sim shoulder figures")


def twist_slope_excess(path, k):
    """The largest amount (deg) by which a field's twist bounds, H = c + h and L = c - h at the corners
    (docs/model-format.md), change faster than k deg of twist a deg of the arm's direction between two
    corners of one cell, less the bytes' rounding (c 1.5 deg, h 0.75 deg: 1.125 deg a bound a corner);
    corners allowing any twist are left out. Read from the file itself, not from the learner."""
    b = open(path, "rb").read()
    n = b[16 + 17]
    w, nv = n + 1, 6 * (n + 1) ** 2
    part = 16 + 20
    c = [struct.unpack_from("b", b, part + nv + i)[0] * 1.5 for i in range(nv)]
    h = [b[part + 2 * nv + i] * 0.75 for i in range(nv)]

    def direction(f, i, j):
        d = [0.0, 0.0, 0.0]
        fa = f // 2
        d[fa] = 1.0 if f & 1 else -1.0
        d[(fa + 1) % 3], d[(fa + 2) % 3] = -1 + 2.0 * i / n, -1 + 2.0 * j / n
        r = math.sqrt(sum(x * x for x in d))
        return [x / r for x in d]

    worst = -1e9
    for f in range(6):
        for i in range(n):
            for j in range(n):
                cell = [(i, j), (i, j + 1), (i + 1, j), (i + 1, j + 1)]
                for a in range(4):
                    for e in range(a + 1, 4):
                        (i1, j1), (i2, j2) = cell[a], cell[e]
                        k1, k2 = (f * w + i1) * w + j1, (f * w + i2) * w + j2
                        if h[k1] >= 180 or h[k2] >= 180:
                            continue
                        d1, d2 = direction(f, i1, j1), direction(f, i2, j2)
                        ang = math.degrees(math.acos(max(-1.0, min(1.0, sum(x * y for x, y in zip(d1, d2))))))
                        dc = (c[k2] - c[k1] + 180) % 360 - 180
                        for sg in (1, -1):  # the upper bound, then the lower
                            worst = max(worst, abs(dc + sg * (h[k2] - h[k1])) - k * ang - 2 * 1.125)
    return worst


# --twist-slope: the bounds held to the slope asked (read back from the file), at no cost to the goal
slope_model = os.path.join(tmp, "sh_slope.qvol")
rc, so, err = run("learn", *sims[:3], "--columns", "rw,rx,ry,rz", "--twist-slope", "1", "-o", slope_model)
check(rc == 0 and "field model" in so, "learn --twist-slope 1: %s %s" % (so, err))
tpr, acc, size, agree = evaluate(slope_model, sims[3:], "rw,rx,ry,rz")
print("sim shoulder, --twist-slope 1: TPR %.4f, accepted %.4f" % (tpr, acc))
check(tpr >= 0.995 and acc <= 0.30 and size <= 4096 and agree >= 0.999, "sim shoulder figures with --twist-slope 1")
ex1, ex0 = twist_slope_excess(slope_model, 1), twist_slope_excess(model, 1)
print("twist bounds' slope beyond 1 deg/deg: %.2f deg with --twist-slope 1, %.2f deg as learned" % (ex1, ex0))
check(ex1 <= 0, "--twist-slope 1: bounds within the slope (excess %.2f deg)" % ex1)
check(ex0 > 0, "as learned, the bounds are steeper somewhere (%.2f deg): the check above has teeth" % ex0)
rc, _, err = run("learn", *sims[:3], "--columns", "rw,rx,ry,rz", "--twist-slope", "-1", "-o", slope_model)
check(rc == 2 and "--twist-slope" in err, "a negative --twist-slope refused: %s" % err.strip())

# every kind's fixed-point check against its float one, held out and on random rotations
for kind in ("grid", "cone", "implicit"):
    km = os.path.join(tmp, "sh_%s.qvol" % kind)
    rc, so, err = run("learn", *sims[:3], "--columns", "rw,rx,ry,rz", "--kind", kind, "-o", km)
    check(rc == 0, "learn %s: %s" % (kind, err))
    evaluate(km, sims[3:], "rw,rx,ry,rz")

# --- joystick: learned as a cone, the half-angle comes back within 1 deg ---
for half, tw in [(30, 10), (20, 5), (45, 15)]:
    f = os.path.join(tmp, "js%d.csv" % half)
    rc, _, err = run("sim", "joystick", "--half-angle", str(half), "--twist", str(tw), "--duration", "120", "--rate",
                     "50", "--seed", str(half), "-o", f)
    rc, so, err = run("learn", f, "--kind", "cone", "-o", os.path.join(tmp, "js.qvol"))
    m = re.search(r"swing half-angles ([0-9.]+), ([0-9.]+) deg, twist ([-0-9.]+) \.\. ([-0-9.]+) deg", so)
    check(rc == 0 and m is not None, "learn joystick cone: %s %s" % (so, err))
    if m:
        a1, a2, t1, t2 = map(float, m.groups())
        print("joystick %d deg: learned half-angles %.2f, %.2f deg, twist %.2f .. %.2f" % (half, a1, a2, t1, t2))
        check(abs(a1 - half) <= 1 and abs(a2 - half) <= 1, "joystick half-angle %g: %.2f, %.2f" % (half, a1, a2))
        check(-tw - 1 <= t1 <= -tw + 2 and tw - 2 <= t2 <= tw + 1, "twist bounds %.2f .. %.2f" % (t1, t2))

# --- every kind learns, loads and checks; check writes one row per pose ---
for kind in ["field", "grid", "cone", "implicit"]:
    mk = os.path.join(tmp, "k_%s.qvol" % kind)
    rc, so, err = run("learn", *sims[:2], "--columns", "rw,rx,ry,rz", "--kind", kind, "-o", mk)
    check(rc == 0, "learn %s: %s" % (kind, err))
    out = os.path.join(tmp, "chk.csv")
    rc, so, err = run("check", mk, sims[4], "--columns", "rw,rx,ry,rz", "-o", out)
    check(rc == 0 and "poses inside" in so, "check %s: %s %s" % (kind, so, err))
    with open(out) as fh:
        lines = fh.read().splitlines()
    with open(sims[4]) as fh:
        n_in = len(fh.read().splitlines())
    check(lines[0] == "t,inside,margin_deg" and len(lines) == n_in, "check output rows %d vs %d" % (len(lines), n_in))
    rows = [l.split(",") for l in lines[1:]]
    check(all((r[1] == "1") == (float(r[2]) > 0) for r in rows), "%s: margin sign matches inside" % kind)
    rc, so2, _ = run("check", mk, sims[4], "--columns", "rw,rx,ry,rz", "--fixed", "-o", out)
    check(rc == 0, "check --fixed")

# --- self-describing models: what a model checks travels with it (docs/model-format.md) ---
desc = os.path.join(tmp, "desc.qvol")
rc, so, err = run("learn", *sims[:3], "--columns", "rw,rx,ry,rz", "--name", "sim shoulder, seeds 1-3", "-o", desc)
check(rc == 0, "learn with a name: %s" % err)
blob = open(desc, "rb").read()
n_train = sum(len(open(f).read().splitlines()) - 1 for f in sims[:3])
rc, so, err = run("info", desc)
print("qtrack info MODEL:\n" + so)
share = re.search(r"accepts ([0-9.]+)% of rotation space", so)
_, ev, _ = run("eval-limits", desc, sims[4])
exact = re.search(r"exact share of rotation space .*: ([0-9.]+)", ev)
check(rc == 0 and "format version 2" in so and "the upper arm relative to the thorax" in so and "columns rw,rx,ry,rz" in so
      and "name: sim shoulder, seeds 1-3" in so and ("learned from %d poses" % n_train) in so
      and ("CRC-32 %08x" % zlib.crc32(blob)) in so and share and exact
      and abs(float(share.group(1)) / 100 - float(exact.group(1))) <= 0.0001,
      "info MODEL.qvol: pose, columns, name, %d training poses, the file's CRC-32, the share of rotation space as "
      "eval-limits computes it (%s vs %s)" % (n_train, share and share.group(1), exact and exact.group(1)))
rc, so_d, err = run("check", desc, sims[4], "-o", os.path.join(tmp, "d.csv"))
rc2, so_e, _ = run("check", desc, sims[4], "--columns", "rw,rx,ry,rz", "-o", os.path.join(tmp, "e.csv"))
check(rc == 0 and rc2 == 0 and open(os.path.join(tmp, "d.csv")).read() == open(os.path.join(tmp, "e.csv")).read(),
      "check reads the columns the model was learned on by default: %s" % so_d.strip())
rc, _, err = run("check", desc, sims[4], "--columns", "qw,qx,qy,qz")
check(rc == 2 and "learned on the columns rw,rx,ry,rz" in err and "--any-columns" in err,
      "check on other columns refused: %s" % err.strip())
rc, _, err = run("eval-limits", desc, sims[4], "--columns", "qw,qx,qy,qz")
check(rc == 2 and "rw,rx,ry,rz" in err, "eval-limits on other columns refused: %s" % err.strip())
rc, _, err = run("check", desc, sims[4], "--columns", "qw,qx,qy,qz", "--any-columns", "-o", os.path.join(tmp, "f.csv"))
check(rc == 0, "--any-columns checks anyway")
# a version-1 model (the description cut off, the header resealed here) still loads: qw..qz, said so
plen = struct.unpack("<I", blob[8:12])[0] - 64
v1 = bytearray(blob[:16 + plen])
v1[4], v1[8:12] = 1, struct.pack("<I", plen)
v1[12:16] = struct.pack("<I", zlib.crc32(bytes(v1[:12]) + bytes(v1[16:])))
p1 = os.path.join(tmp, "v1.qvol")
open(p1, "wb").write(bytes(v1))
rc, so, err = run("check", p1, sims[4], "--columns", "rw,rx,ry,rz", "-o", os.path.join(tmp, "g.csv"))
check(rc == 0 and open(os.path.join(tmp, "g.csv")).read() == open(os.path.join(tmp, "d.csv")).read(),
      "a version-1 model checks as its version-2 twin: %s" % err)
rc, so, err = run("check", p1, sims[4], "-o", os.path.join(tmp, "h.csv"))
check(rc == 0 and "version-1 model" in err and "qw,qx,qy,qz" in err, "a version-1 model: the default columns, said so")
rc, so, _ = run("info", p1)
check("no description (format version 1)" in so, "info of a version-1 model")
# a description with a byte out of place (a control character in the name) is refused
bad_d = bytearray(blob)
bad_d[len(blob) - 64 + 24] = 0x01
bad_d[12:16] = struct.pack("<I", zlib.crc32(bytes(bad_d[:12]) + bytes(bad_d[16:])))
p2 = os.path.join(tmp, "badname.qvol")
open(p2, "wb").write(bytes(bad_d))
rc, _, err = run("check", p2, sims[4])
check(rc == 2 and "refused" in err and "parameter" in err, "a bad description refused: %s" % err.strip())
# the device measures one sensor's orientation: a model of the arm relative to the thorax is refused
rc, _, err = run("upload", desc, "-d", "sim:shoulder,--start-paused")
check(rc == 1 and "error -87" in err and "relative" in err, "the device refuses a relative model: %s" % err.strip())
world = os.path.join(tmp, "world.qvol")
run("learn", *sims[:3], "-o", world)
rc, so, err = run("upload", world, "-d", "sim:shoulder,--start-paused")
check(rc == 0 and ("CRC %08x" % zlib.crc32(open(world, "rb").read())) in so, "a sensor model uploads: %s %s" % (so, err))

# --- bad models are refused with the reason, exit 2 ---
with open(model, "rb") as fh:
    good = fh.read()
bad = {"truncated": good[:40], "crc": good[:50] + bytes([good[50] ^ 1]) + good[51:],
       "magic": b"QVOX" + good[4:], "version": good[:4] + b"\x07" + good[5:], "empty": b"",
       "huge": good + b"\0" * 20000}
for name, data in bad.items():
    p = os.path.join(tmp, "bad_%s.qvol" % name)
    with open(p, "wb") as fh:
        fh.write(data)
    rc, _, err = run("check", p, sims[4], "--columns", "rw,rx,ry,rz")
    check(rc == 2 and "refused" in err and p in err, "%s model: %d %r" % (name, rc, err))
    rc, _, err = run("eval-limits", p, sims[4])
    check(rc == 2 and "refused" in err, "%s model (eval): %d %r" % (name, rc, err))
rc, _, err = run("learn", "-o", os.path.join(tmp, "x.qvol"))
check(rc == 2 and "no pose files" in err, "learn without files")
rc, _, err = run("learn", sims[0], "--kind", "blob")
check(rc == 2 and "--kind" in err, "unknown kind")
rc, _, err = run("learn", sims[0], "--columns", "a,b")
check(rc == 2, "bad --columns")
for cmd in ["learn", "check", "eval-limits"]:
    rc, so, _ = run(cmd, "--help")
    check(rc == 0 and "usage" in so, "%s --help" % cmd)
finish("test_limits")
