#!/usr/bin/python3
"""qtrack plot (host/plot.c): PNG, SVG and PDF of a simulation and of a log with a model,
with the labels a reader needs; bad input refused. From the drawing's own list of primitives
(--primitives): ticks at round values (1, 2 or 5 times a power of ten, evenly spaced; a 42 s
log reads 0 10 20 30 40, a 1 s log 0 0.2 .. 1), the markers (start, end, q0, -q0, the w = 0
crossings) and the arrows present, one meaning per colour across the panels, and the caption
telling how many samples the hemisphere chaining flipped (none with --raw).

usage: test_plot.py QTRACK
"""
import math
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
pdf = open(os.path.join(tmp, "belt720.pdf"), "rb").read()
check(pdf[:5] == b"%PDF-", "PDF signature")
# the PDF's labels are text (show-text operators over an embedded font with a Unicode map)
import re  # noqa: E402
import zlib  # noqa: E402
ops = undecoded = 0
for mm in re.finditer(rb"stream\r?\n(.*?)\r?\nendstream", pdf, re.S):
    try:
        body = zlib.decompress(mm.group(1))
    except zlib.error:
        undecoded += 1
        continue
    ops += body.count(b"Tj") + body.count(b"TJ")
# (a CI run once saw 0 operators here; the fonts and streams are named so that a repeat says why)
check(ops >= 30 and b"/ToUnicode" in pdf, "PDF text as text: %d show-text operators (%d bytes, %d streams not zlib, "
      "fonts %s)" % (ops, len(pdf), undecoded, sorted(set(re.findall(rb"/BaseFont\s*/(\S+)", pdf)))))
svg = open(os.path.join(tmp, "belt720.svg")).read()
check(svg.startswith("<?xml") and "<svg" in svg, "SVG")
# real text, not glyph outlines: an XML parser finds the labels as <text> elements
import xml.etree.ElementTree as ET  # noqa: E402
texts = ["".join(e.itertext()) for e in ET.fromstring(svg).iter("{http://www.w3.org/2000/svg}text")]
check(any("orientations over" in t for t in texts) and "time (s)" in texts and "component" in texts
      and "glyph" not in svg, "SVG text as text: %d <text> elements, e.g. %s" % (len(texts), texts[:4]))
# with a model: learned from the simulation itself
model = os.path.join(tmp, "m.qvol")
csv = os.path.join(tmp, "sh.csv")
run("sim", "shoulder", "--duration", "60", "--rate", "20", "-o", csv)
run("learn", csv, "-o", model)
rc, _, err = run("plot", csv, "--model", model, "-o", os.path.join(tmp, "sh.png"))
check(rc == 0, "plot with a model: %s" % err)


def primitives(path):
    out = {"tick": {}, "marker": [], "arrow": 0, "colour": [], "caption": ""}
    for line in open(path):
        f = line.split()
        if f[0] == "tick":
            out["tick"].setdefault(f[1], []).append(f[2])
        elif f[0] == "marker":
            out["marker"].append(f[1])
        elif f[0] == "arrow":
            out["arrow"] += 1
        elif f[0] == "colour":
            out["colour"].append((f[1], " ".join(f[2:])))
        elif f[0] == "caption":
            out["caption"] = line[8:].strip()
    return out


def round_ticks(labels):
    """evenly spaced multiples of a 1-2-5 step"""
    v = [float(x) for x in labels]
    if len(v) < 3:
        return False
    step = v[1] - v[0]
    m = step / 10 ** math.floor(math.log10(step))
    even = all(abs((v[k + 1] - v[k]) - step) < 1e-9 * max(1, abs(step)) for k in range(len(v) - 1))
    return even and any(abs(m - c) < 1e-9 for c in (1, 2, 5)) and all(abs(x / step - round(x / step)) < 1e-9 for x in v)


for sc, dur, want in [("gimbal", None, ["0", "10", "20", "30", "40"]), ("belt360", "1", ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"])]:
    c2 = os.path.join(tmp, "t_%s.csv" % sc)
    run("sim", sc, "-o", c2, *(["--duration", dur] if dur else []))
    pr = os.path.join(tmp, "p_%s.txt" % sc)
    rc, _, err = run("plot", c2, "-o", os.path.join(tmp, "t.png"), "--primitives", pr)
    P = primitives(pr) if rc == 0 else {"tick": {}}
    t = P["tick"].get("time", [])[:len(want)]
    check(t == want, "%s: time ticks %s, want %s" % (sc, t, want))
    for axis, labels in P["tick"].items():
        if axis != "degrees":
            check(round_ticks(labels[:len(labels) // 2] if axis == "time" else labels),
                  "%s: %s ticks at round values: %s" % (sc, axis, labels))
    check(P["tick"].get("degrees", [])[:5] == ["-180", "-90", "0", "90", "180"], "angles in quarter turns")

# belt 360: its ends at q0 and -q0 marked, a crossing of w = 0, arrows along the path
c2 = os.path.join(tmp, "b360.csv")
run("sim", "belt360", "-o", c2)
pr = os.path.join(tmp, "p_b.txt")
run("plot", c2, "-o", os.path.join(tmp, "b.png"), "--primitives", pr)
P = primitives(pr)
check(all(m in P["marker"] for m in ("start", "end", "q0", "-q0", "crossing")) and P["arrow"] >= 6,
      "belt360: start, end, q0, -q0, a w = 0 crossing and %d arrows" % P["arrow"])
# one meaning per colour, and one colour per meaning, across the panels (a model's too)
rc, _, err = run("plot", csv, "--model", model, "-o", os.path.join(tmp, "shm.png"), "--primitives", pr)
P = primitives(pr)
reg = [line.split() for line in open(pr) if line.startswith("region")]
check(reg and int(reg[0][2]) > 500 and 0 < int(reg[0][4]) < int(reg[0][2]),
      "the model's region shaded in both views with its outline: %s" % reg)
cols = {}
for col, meaning in P["colour"]:
    cols.setdefault(col, set()).add(meaning)
check(len(P["colour"]) >= 8 and all(len(v) == 1 for v in cols.values()) and len(cols) == len(P["colour"]),
      "one meaning per colour: %s" % P["colour"])
# the hemisphere: a log with qw >= 0 everywhere is chained (and says so), drawn as given with --raw
rows = open(c2).read().splitlines()
hdr = rows[0].split(",")
iw = hdr.index("qw")
pos = [hdr]
flips = 0
for r in rows[1:]:
    f = r.split(",")
    if float(f[iw]) < 0:
        f = f[:iw] + [repr(-float(x)) for x in f[iw:iw + 4]] + f[iw + 4:]
        flips += 1
    pos.append(f)
c3 = os.path.join(tmp, "pos.csv")
open(c3, "w").write("\n".join(",".join(f) for f in pos) + "\n")
run("plot", c3, "-o", os.path.join(tmp, "pos.png"), "--primitives", pr)
cap = primitives(pr)["caption"]
check(flips > 100 and ("%d of" % flips) in cap, "the chaining says it flipped %d samples: %r" % (flips, cap))
run("plot", c3, "--raw", "-o", os.path.join(tmp, "pos.png"), "--primitives", pr)
cap = primitives(pr)["caption"]
check("as given" in cap and "flipped" not in cap, "--raw: the samples as given: %r" % cap)
rc, _, err = run("plot", c3, "--euler", "XYZ", "-o", os.path.join(tmp, "pos.png"), "--primitives", pr)
check(rc == 0 and "1: about x" in " ".join(m for _, m in primitives(pr)["colour"]), "--euler XYZ: %s" % err)
rc, _, err = run("plot", c3, "--euler", "XQZ", "-o", os.path.join(tmp, "pos.png"))
check(rc == 2 and "--euler" in err, "--euler XQZ refused: %r" % err)

# one panel, a size, the second view's components, the view angle
for pn, size in [("ball", (700, 530)), ("view", (700, 530)), ("components", (700, 410)), ("euler", (700, 410))]:
    out = os.path.join(tmp, "panel_%s.png" % pn)
    rc, _, err = run("plot", c3, "--panel", pn, "-o", out)
    b = open(out, "rb").read() if rc == 0 else b""
    check(rc == 0 and struct.unpack(">II", b[16:24]) == size, "--panel %s: %s %s" % (pn, b[16:24] and struct.unpack(">II", b[16:24]), err))
out = os.path.join(tmp, "sized.png")
rc, _, err = run("plot", c3, "--size", "700x500", "--font-scale", "1.3", "--view", "60,30", "--components", "qy,qx,q0",
                 "-o", out, "--primitives", pr)
b = open(out, "rb").read() if rc == 0 else b""
check(rc == 0 and struct.unpack(">II", b[16:24]) == (700, 500), "--size 700x500: %s" % err)
for bad in (["--size", "50x50"], ["--size", "700"], ["--view", "10,95"], ["--components", "qx,qx,qz"],
            ["--components", "qa,qx,qz"], ["--panel", "top"], ["--font-scale", "9"]):
    rc, _, err = run("plot", c3, *bad, "-o", os.path.join(tmp, "bad.png"))
    check(rc == 2 and bad[0] in err and not os.path.exists(os.path.join(tmp, "bad.png")), "%s refused: %r" % (bad, err.strip()))

# the gimbal figure: a surface for each phi, the last (90 deg) the lock
gcsv = os.path.join(tmp, "t_gimbal.csv")
rc, _, err = run("plot", gcsv, "--gimbal-surface", "60", "-o", os.path.join(tmp, "gs.png"), "--primitives", pr)
surf = [line.split()[2:] for line in open(pr) if line.startswith("surface")] if rc == 0 else []
check([x[0] for x in surf] == ["0", "30", "60", "80", "90"] and surf[-1][1:] == ["lock"],
      "--gimbal-surface: phi 0..90 with the lock last: %s %s" % (surf, err))
# the gimbal log carries its own angles: drawn in their sequence (R(theta,x) R(phi,y) R(psi,z))
check("1: about x" in [m for _, m in primitives(pr)["colour"]], "the gimbal log's own sequence, XYZ")

# the framed tube: a torus knot's frames beside their path
knot = os.path.join(tmp, "knot.csv")
with open(knot, "w") as f:
    f.write("t,x,y,z\n")
    for i in range(301):
        u = 2 * math.pi * i / 300
        r = 2 + math.cos(3 * u)
        f.write("%d,%.9f,%.9f,%.9f\n" % (i, r * math.cos(2 * u), r * math.sin(2 * u), -math.sin(3 * u)))
kf = os.path.join(tmp, "knotf.csv")
run("frame", knot, "--method", "minimal", "-o", kf)
rc, _, err = run("plot", kf, "--tube", knot, "-o", os.path.join(tmp, "tube.png"), "--primitives", pr)
tb = [line.split() for line in open(pr) if line.startswith("tube")] if rc == 0 else []
check(tb and int(tb[0][2]) >= 290 and int(tb[0][4]) >= 30, "--tube: the ribbon's quads and stripes: %s %s" % (tb, err))
rc, _, err = run("plot", kf, "--tube", c3, "-o", os.path.join(tmp, "tube2.png"))
check(rc == 2 and "x,y,z" in err, "--tube with a file that is no curve refused: %r" % err.strip())

for args, what in [(["plot", csv], "no output"), (["plot", csv, "-o", "x.gif"], "unknown format"),
                   (["plot", os.path.join(tmp, "nope.csv"), "-o", os.path.join(tmp, "n.png")], "missing file"),
                   (["plot", csv, "--model", csv, "-o", os.path.join(tmp, "n.png")], "not a model")]:
    rc, _, err = run(*args)
    check(rc in (1, 2) and err.strip(), "%s refused: %d %r" % (what, rc, err))
rc, so, _ = run("plot", "--help")
check(rc == 0 and "--model" in so, "--help")
finish("test_plot")
