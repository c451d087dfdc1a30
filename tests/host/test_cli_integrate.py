#!/usr/bin/python3
"""End-to-end tests of `qtrack integrate` (host/cmd_integrate.c).

References are closed forms computed here with numpy (constant spin: q(t) = exp of the
axis times the angle), independent of the tool. Bad input must stop with
file:line:column and exit code 2, and leave no output file behind.

usage: test_cli_integrate.py QTRACK_BINARY
"""
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, finish  # noqa: E402

QT = sys.argv[1]

def run(*args, stdin=None):
    p = subprocess.run([QT, *args], capture_output=True, text=True, input=stdin)
    return p.returncode, p.stdout, p.stderr


def axis_angle_q(axis, ang):
    axis = np.asarray(axis) / np.linalg.norm(axis)
    return np.concatenate([[np.cos(ang / 2)], np.sin(ang / 2) * axis])


def qmul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def qdist(a, b):
    """rotation angle between a and b (atan2 form: exact near 0, unlike arccos)"""
    e = qmul(np.array([a[0], -a[1], -a[2], -a[3]]), np.asarray(b))
    return 2 * np.arctan2(np.linalg.norm(e[1:]), abs(e[0]))


def read_out(path):
    with open(path) as f:
        head = f.readline().strip()
        rows = np.loadtxt(f, delimiter=",", ndmin=2)
    return head, rows


tmp = tempfile.mkdtemp(prefix="qtrack-test-")


def write(name, text):
    p = os.path.join(tmp, name)
    with open(p, "w") as f:
        f.write(text)
    return p


# --- a constant spin, irregular sample times, rates and increments ---
rng = np.random.default_rng(5)
axis = np.array([0.3, -0.5, 0.8])
axis /= np.linalg.norm(axis)
rate = 3.0  # rad/s
t = np.cumsum(np.concatenate([[0.0], rng.uniform(0.001, 0.004, 2000)]))
q0 = axis_angle_q([1, 1, 0], 0.7)
lines_rate = ["t,gx,gy,gz,qw,qx,qy,qz,extra"]
lines_inc = ["t,dtx,dty,dtz"]
for k, tk in enumerate(t):
    g = axis * rate
    d = axis * rate * (tk - (t[k - 1] if k else 0))
    qcols = ",".join("%.17g" % v for v in q0) if k == 0 else ",,,"
    lines_rate.append("%.17g,%.17g,%.17g,%.17g,%s,note" % (tk, *g, qcols))
    lines_inc.append("%.17g,%.17g,%.17g,%.17g" % (tk, *d))
rate_csv = write("spin_rate.csv", "\n".join(lines_rate) + "\n")
inc_csv = write("spin_inc.csv", "\n".join(lines_inc) + "\n")
truth = [qmul(q0, axis_angle_q(axis, rate * tk)) for tk in t]

for method in ["exp", "coning2", "coning3", "rk4", "first"]:
    out = os.path.join(tmp, "out_%s.csv" % method)
    rc, _, err = run("integrate", rate_csv, "--method", method, "-o", out)
    check(rc == 0, "integrate %s exit %d: %s" % (method, rc, err))
    head, rows = read_out(out)
    check(head == "t,qw,qx,qy,qz", "header %r" % head)
    check(rows.shape == (len(t), 5), "%s: one row per input row, got %s" % (method, rows.shape))
    check(np.array_equal(rows[:, 0], t), "%s: times copied exactly" % method)
    err_end = qdist(rows[-1, 1:], truth[-1])
    # exact schemes: rounding only; first/rk4: their closed-form step error bounds it
    bound = {"exp": 1e-12, "coning2": 1e-12, "coning3": 1e-12, "rk4": 1e-6, "first": 1e-2}[method]
    check(err_end < bound, "%s from rates: end error %.3g rad (bound %g)" % (method, err_end, bound))

out = os.path.join(tmp, "out_inc.csv")
rc, _, err = run("integrate", inc_csv, "--q0", ",".join("%.17g" % v for v in q0), "-o", out)
check(rc == 0, "increments: %s" % err)
_, rows = read_out(out)
check(qdist(rows[-1, 1:], truth[-1]) < 1e-12, "increments + --q0: end error %.3g" % qdist(rows[-1, 1:], truth[-1]))

# no q0 and no q columns: identity start
rc, so, err = run("integrate", inc_csv)
check(rc == 0, "stdout output: %s" % err)
first = so.splitlines()[1].split(",")
check([float(v) for v in first[1:]] == [1.0, 0.0, 0.0, 0.0], "identity start: %r" % first)

# fixed point, rates (Q7.24, dt in us) and increments (Q1.30)
for src in (rate_csv, inc_csv):
    out = os.path.join(tmp, "out_fix.csv")
    args = ["integrate", src, "--fixed", "-o", out] + ([] if src == rate_csv else ["--q0", ",".join(map(str, q0))])
    rc, _, err = run(*args)
    check(rc == 0, "fixed: %s" % err)
    _, rows = read_out(out)
    e = qdist(rows[-1, 1:], truth[-1])
    # rates: the device takes dt in whole microseconds; with these irregular times each
    # step's dt is off by up to 0.5 us (a random walk of 3 rad/s * 0.29 us * sqrt(2000)
    # = 4e-5 rad); increments carry only Q1.30 rounding
    bound = 1e-4 if src == rate_csv else 1e-6
    check(e < bound, "fixed %s: end error %.3g rad (bound %g)" % (os.path.basename(src), e, bound))
    n = np.abs(np.linalg.norm(rows[:, 1:], axis=1) - 1).max()
    check(n < 1e-8, "fixed: | |q|-1 | %.3g" % n)
rc, _, err = run("integrate", rate_csv, "--fixed", "--method", "rk4")
check(rc == 2 and "rk4" in err, "fixed rk4 refused: %d %s" % (rc, err))

# --- bad input: file:line:column, exit 2, no output file ---
bad = {
    "missing.csv": ("t,gx,gy\n0,0,0\n", ":1:", "missing column"),
    "nonnum.csv": ("t,gx,gy,gz\n0,0,0,0\n0.1,0,abc,0\n", ":3:7:", "not a number"),
    "nan.csv": ("t,gx,gy,gz\n0,0,0,0\n0.1,nan,0,0\n", ":3:5:", "not a number"),
    "inf.csv": ("t,gx,gy,gz\n0,0,0,0\n0.1,0,0,1e999\n", ":3:9:", "out of range"),
    "tback.csv": ("t,gx,gy,gz\n0,0,0,0\n0.1,0,0,0\n0.1,0,0,0\n", ":4:1:", "t not increasing"),
    "empty.csv": ("", ":1:", "empty file"),
    "header_only.csv": ("t,gx,gy,gz\n", ":1:", "no data rows"),
    "fields.csv": ("t,gx,gy,gz\n0,0,0,0\n0.1,0,0\n", ":3:", "expected 4 fields"),
    "blank.csv": ("t,gx,gy,gz\n0,0,0,0\n\n0.2,0,0,0\n", ":3:1:", "blank line"),
    "emptyfield.csv": ("t,gx,gy,gz\n0,0,0,0\n0.1,,0,0\n", ":3:5:", "empty field"),
    "hex.csv": ("t,gx,gy,gz\n0,0,0,0\n0.1,0x10,0,0\n", ":3:5:", "not a number"),
    "dup.csv": ("t,gx,gx,gz\n", ":1:6:", "duplicate column"),
    "nul.csv": ("t,gx,gy,gz\n0,0\x00,0,0\n", ":2:", "NUL"),
}
for name, (text, where, what) in bad.items():
    p = write(name, text)
    out = os.path.join(tmp, "should_not_exist.csv")
    rc, _, err = run("integrate", p, "-o", out)
    check(rc == 2, "%s: exit %d (want 2): %s" % (name, rc, err))
    check((p + where) in err, "%s: message names %s%s: %r" % (name, p, where, err))
    check(what in err, "%s: message says %r: %r" % (name, what, err))
    check(not os.path.exists(out), "%s: no output file left" % name)
    check(not [f for f in os.listdir(tmp) if ".tmp" in f], "%s: no temporary left" % name)

rc, _, err = run("integrate", os.path.join(tmp, "nope.csv"))
check(rc == 1 and "cannot open" in err, "missing file: exit %d %r" % (rc, err))
rc, _, err = run("integrate", inc_csv, "--method", "euler")
check(rc == 2 and "unknown method" in err, "bad method: %d %r" % (rc, err))
rc, _, err = run("integrate", inc_csv, "--q0", "1,2,3")
check(rc == 2 and "--q0" in err, "bad q0: %d %r" % (rc, err))
rc, so, _ = run("integrate", "--help")
check(rc == 0 and "--method" in so and "coning3" in so, "--help")
rc, so, _ = run("--help")
check(rc == 0 and "integrate" in so, "qtrack --help")
rc, _, err = run("nosuch")
check(rc == 2 and "unknown command" in err, "unknown command")
# standard input
rc, so, err = run("integrate", "-", stdin="t,gx,gy,gz\n0,0,0,0\n1,0,0,3.141592653589793\n")
last = [float(v) for v in so.splitlines()[-1].split(",")]
check(rc == 0 and abs(last[1]) < 1e-15 and abs(last[4] - 1) < 1e-15, "stdin: half turn about z: %r %s" % (last, err))

finish("test_cli_integrate")
