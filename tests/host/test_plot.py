#!/usr/bin/python3
"""qtrack plot (host/plot.c): PNG, SVG and PDF of a simulation and of a log with a model,
with the labels a reader needs; bad input refused.

usage: test_plot.py QTRACK
"""
import os
import struct
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, finish  # noqa: E402

QT = sys.argv[1]
tmp = tempfile.mkdtemp(prefix="qtrack-plot-")


def run(*a):
    p = subprocess.run([QT, *a], capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


for sc in ["belt720", "belt360", "rolling-ball", "gimbal"]:
    csv = os.path.join(tmp, sc + ".csv")
    run("sim", sc, "-o", csv)
    for ext in ["png", "svg", "pdf"]:
        out = os.path.join(tmp, "%s.%s" % (sc, ext))
        rc, _, err = run("plot", csv, "-o", out)
        check(rc == 0 and os.path.getsize(out) > 5000, "%s %s: %s" % (sc, ext, err))
png = open(os.path.join(tmp, "belt720.png"), "rb").read()
check(png[:8] == b"\x89PNG\r\n\x1a\n", "PNG signature")
w, h = struct.unpack(">II", png[16:24])
check((w, h) == (1400, 1000), "PNG size %dx%d" % (w, h))
check(open(os.path.join(tmp, "belt720.pdf"), "rb").read(5) == b"%PDF-", "PDF signature")
svg = open(os.path.join(tmp, "belt720.svg")).read()
check(svg.startswith("<?xml") and "<svg" in svg, "SVG")
# with a model: learned from the simulation itself
model = os.path.join(tmp, "m.qvol")
csv = os.path.join(tmp, "sh.csv")
run("sim", "shoulder", "--duration", "60", "--rate", "20", "-o", csv)
run("learn", csv, "-o", model)
rc, _, err = run("plot", csv, "--model", model, "-o", os.path.join(tmp, "sh.png"))
check(rc == 0, "plot with a model: %s" % err)
for args, what in [(["plot", csv], "no output"), (["plot", csv, "-o", "x.gif"], "unknown format"),
                   (["plot", os.path.join(tmp, "nope.csv"), "-o", os.path.join(tmp, "n.png")], "missing file"),
                   (["plot", csv, "--model", csv, "-o", os.path.join(tmp, "n.png")], "not a model")]:
    rc, _, err = run(*args)
    check(rc in (1, 2) and err.strip(), "%s refused: %d %r" % (what, rc, err))
rc, so, _ = run("plot", "--help")
check(rc == 0 and "--model" in so, "--help")
finish("test_plot")
