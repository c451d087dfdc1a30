#!/usr/bin/python3
"""`qtrack frame` end to end against closed forms computed here: a helix's Frenet frame,
curvature, torsion and arclength from a CSV; the parallel frame of a closed curve (a tilted
circle) closes with no holonomy; minimal frames refused for an open curve; bad input refused.

usage: test_cli_frame.py QTRACK
"""
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, finish  # noqa: E402

QT = sys.argv[1]
tmp = tempfile.mkdtemp(prefix="qtrack-frame-")


def run(*args):
    p = subprocess.run([QT, *args], capture_output=True, text=True, timeout=60)
    return p.returncode, p.stdout, p.stderr


def rotate(q, v):  # q (w,x,y,z) applied to v
    w, x, y, z = q
    u = np.array([x, y, z])
    return v + 2 * w * np.cross(u, v) + 2 * np.cross(u, np.cross(u, v))


a, b = 1.5, 0.4
c = np.hypot(a, b)
u = np.linspace(0, 3 * np.pi, 301)
curve = os.path.join(tmp, "helix.csv")
np.savetxt(curve, np.c_[u, a * np.cos(u), a * np.sin(u), b * u], delimiter=",", header="t,x,y,z", comments="",
           fmt="%.17g")
out = os.path.join(tmp, "f.csv")
rc, _, err = run("frame", curve, "-o", out)
check(rc == 0, "frame helix: %s" % err)
f = np.loadtxt(out, delimiter=",", skiprows=1)
T = np.c_[-a * np.sin(u), a * np.cos(u), b * np.ones_like(u)] / c
N = np.c_[-np.cos(u), -np.sin(u), np.zeros_like(u)]
worst = max(max(np.linalg.norm(rotate(f[k, 1:5], np.array([1.0, 0, 0])) - T[k]),
                np.linalg.norm(rotate(f[k, 1:5], np.array([0, 1.0, 0])) - N[k])) for k in range(len(u)))
print("helix: frame axes within %.2e of T and N; kappa %.2e, tau %.2e, s %.2e off" % (
    worst, abs(f[:, 5] - a / c ** 2).max(), abs(f[:, 6] - b / c ** 2).max(), abs(f[:, 7] - c * u).max()))
check(worst < 1e-8, "helix Frenet axes vs closed form: %.3g" % worst)
check(abs(f[:, 5] - a / c ** 2).max() < 1e-8 and abs(f[:, 6] - b / c ** 2).max() < 1e-6 and abs(f[:, 7] - c * u).max() < 1e-8,
      "curvature, torsion, arclength vs closed form")
rc, _, err = run("frame", curve, "--method", "minimal", "-o", out)
check(rc == 2 and "not a closed curve" in err, "minimal on an open curve refused: %r" % err.strip())

# a tilted circle, closed: the parallel frame comes back with no holonomy
th = np.linspace(0, 2 * np.pi, 361)
R = np.array([[1, 0, 0], [0, np.cos(0.6), -np.sin(0.6)], [0, np.sin(0.6), np.cos(0.6)]])
pts = (R @ np.c_[np.cos(th), np.sin(th), 0 * th].T).T
pts[-1] = pts[0]
circ = os.path.join(tmp, "circle.csv")
np.savetxt(circ, np.c_[th, pts], delimiter=",", header="t,x,y,z", comments="", fmt="%.17g")
rc, _, err = run("frame", circ, "--method", "parallel", "-o", out)
g = np.loadtxt(out, delimiter=",", skiprows=1) if rc == 0 else None
check(rc == 0 and "holonomy" in err and g is not None and abs(abs(np.dot(g[0, 1:5], g[-1, 1:5])) - 1) < 1e-12,
      "tilted circle: the parallel frame closes: %r" % err.strip())

for text, want in (("t,x,y\n0,0,0\n", "missing column"), ("t,x,y,z\n0,0,0,0\n1,1,0,0\n", "at least 9")):
    bad = os.path.join(tmp, "bad.csv")
    open(bad, "w").write(text)
    rc, _, err = run("frame", bad)
    check(rc == 2 and want in err, "bad curve: %r" % err.strip())
finish("test_cli_frame")
