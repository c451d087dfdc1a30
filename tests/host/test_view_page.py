#!/usr/bin/python3
"""qtrack view in a real browser (Debian's chromium, headless, over DevTools): known
orientations streamed from the simulated board (a replayed path that holds each pose), and for
each, measured from the screenshot's pixels:
- the body's axes (pure red, green, blue rods) point where the streamed quaternion says: the
  top view gives their (east, north) parts, the front view (east, up); within 3 degrees;
- the ball's point sits at (qx, qy) in the top view and (qx, qz) in the front view, in units of
  the ball's radius measured from its silhouette ring; within 0.02;
- the model's boundary (a cone learned from poses within 30 degrees of identity, uploaded
  through the page's own file control) is drawn, and poses 10 degrees from identity show
  INSIDE (a green point) and poses 70 degrees and more OUTSIDE (red).
The reference is the quaternion the tool streamed (read by a second WebSocket client of the
test's own, by sequence number), checked against the path's truth. That second client also
sends junk and requests it may not make: each is refused with a reason, and neither the page's
stream, the recording started from the page (every sample, no sequence gap) nor the device
(not tared) is disturbed. A page from another origin is refused. The page's Euler angles
agree with scipy's for every sequence it offers. The README's screenshot is made here.

usage: test_view_page.py QTRACK SIM_BOARD OUTDIR
"""
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
from scipy.spatial.transform import Rotation
import websocket

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cdp  # noqa: E402
import testlib  # noqa: E402
from testlib import check  # noqa: E402

testlib.verbose = True

QTRACK, BOARD, OUT = sys.argv[1], sys.argv[2], sys.argv[3]
os.makedirs(OUT, exist_ok=True)




def quat_of(rotvec_deg):
    r = Rotation.from_rotvec(np.radians(rotvec_deg))
    x, y, z, w = r.as_quat()
    return np.array([w, x, y, z])


def slerp(a, b, u):
    d = float(np.dot(a, b))
    th = math.acos(max(-1.0, min(1.0, d)))
    if th < 1e-9:
        return a.copy()
    return (math.sin((1 - u) * th) * a + math.sin(u * th) * b) / math.sin(th)


def angle_deg(a, b):
    return math.degrees(2 * math.acos(min(1.0, abs(float(np.dot(a, b))))))


# ---- the poses: (name, rotation vector in degrees, expected side of the model) ----
POSES = [("a", [6, 6, 0], "in"), ("b", [0, 0, 70], "out"), ("c", [69, -69, 69], "out"),
         ("d", [0, 106, 106], "out"), ("e", [7, 0, -7], "in")]
REST, MOVE, HOLD, RATE = 5.0, 1.5, 5.0, 100.0
tmp = tempfile.mkdtemp(prefix="qtrack-view-")
path = os.path.join(tmp, "path.csv")
holds = []  # (start, end) s of device time
rows = []
t = 0.0
prev = quat_of(POSES[0][1])
segs = [(REST, prev, prev)]
holds_at = []
tt = REST
for k, (_, rv, _) in enumerate(POSES):
    q = quat_of(rv)
    if np.dot(q, prev) < 0:
        q = -q
    if k:
        segs.append((MOVE, prev, q))
        tt += MOVE
    segs.append((HOLD, q, q))
    holds.append((tt, tt + HOLD))
    tt += HOLD
    prev = q
# a last movement: the arm's axis circling 40 degrees off, for the README's picture
circle = [quat_of(40 * np.array([math.cos(a), math.sin(a), 0.3])) for a in np.linspace(0, 2 * math.pi, 25)]
for c in circle:
    c2 = c if np.dot(c, prev) >= 0 else -c
    segs.append((0.3, prev, c2))
    prev = c2
segs.append((3.0, prev, prev))
with open(path, "w") as f:
    f.write("t,qw,qx,qy,qz\n")
    t0 = 0.0
    for dur, a, b in segs:
        n = int(round(dur * RATE))
        for i in range(n):
            q = slerp(a, b, i / n)
            f.write("%.4f,%.9f,%.9f,%.9f,%.9f\n" % (t0 + i / RATE, *q))
        t0 += n / RATE
    f.write("%.4f,%.9f,%.9f,%.9f,%.9f\n" % (t0, *prev))
total = t0

# ---- the model: a cone learned from poses within 30 degrees of identity ----
rng = np.random.default_rng(7)
train = os.path.join(tmp, "train.csv")
with open(train, "w") as f:
    f.write("t,qw,qx,qy,qz\n")
    for i in range(4000):
        v = rng.normal(size=3)
        v *= 30 * rng.random() ** (1 / 3) / np.linalg.norm(v)
        f.write("%d,%.9f,%.9f,%.9f,%.9f\n" % (i, *quat_of(v)))
model = os.path.join(tmp, "cone.qvol")
r = subprocess.run([QTRACK, "learn", train, "--kind", "cone", "--reference", "1,0,0,0", "--name", "view test",
                    "-o", model], capture_output=True, text=True)
check(r.returncode == 0, "learn the test's cone: " + (r.stdout + r.stderr).strip().splitlines()[-1])

# ---- the board, the tool, the browser ----
pty = os.path.join(tmp, "board.pty")
board = cdp.start_board(BOARD, ["replay", path, "--rate", "100"], pty, os.path.join(tmp, "board.log"))
recdir = os.path.join(tmp, "rec")
os.makedirs(recdir)
view, port = cdp.start_view(QTRACK, ["-d", "serial:" + pty, "--record-dir", recdir])
url = "http://127.0.0.1:%d/" % port

browser = cdp.Browser(1440, 1000)


class Watcher(threading.Thread):
    """The test's own page: every sample by sequence, the notes, the status."""

    def __init__(self):
        super().__init__(daemon=True)
        self.ws = websocket.create_connection("ws://127.0.0.1:%d/ws" % port, subprotocols=["qtrack-view"], timeout=30)
        self.samples = {}
        self.order = []
        self.notes = []
        self.status = None
        self.hello = None
        self.lock = threading.Lock()
        self.alive = True

    def run(self):
        while self.alive:
            try:
                m = json.loads(self.ws.recv())
            except Exception:
                break
            with self.lock:
                if m["t"] == "s":
                    for s in m["s"]:
                        self.samples[s[0]] = s
                        self.order.append(s)
                elif m["t"] == "note":
                    self.notes.append(m)
                elif m["t"] == "st":
                    self.status = m
                elif m["t"] == "hello":
                    self.hello = m

    def last_t(self):
        with self.lock:
            return self.order[-1][1] if self.order else -1


def set_preset(br, preset):
    f0 = br.eval("window.qt.frames")
    br.eval("var p=document.getElementById('preset'); p.value='%s'; p.dispatchEvent(new Event('change'))" % preset)
    br.wait("window.qt.frames > %d + 3" % f0, 5)


def canvas_shot(br, selector):
    import base64
    rect = br.eval("(function(){var r=document.querySelector('%s').getBoundingClientRect();"
                   "return [r.left + window.scrollX, r.top + window.scrollY, r.width, r.height];})()" % selector)
    png = br.call("Page.captureScreenshot", format="png", captureBeyondViewport=True,
                  clip={"x": rect[0], "y": rect[1], "width": rect[2], "height": rect[3], "scale": 1})
    return cdp.png_rgb(base64.b64decode(png["data"])).astype(int)


def body_axes_error(shots, q):
    """deg between each body axis measured from the top and front views' pixels and q's"""
    R = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
    errs = []
    for i in range(3):
        parts = {}
        for preset in ("top", "front"):
            img = shots[preset]
            h, wd = img.shape[:2]
            mask = (img[:, :, i] >= 200) & (np.delete(img, i, axis=2).max(axis=2) <= 60)
            ys, xs = np.nonzero(mask)
            parts[preset] = (0.0, 0.0) if len(xs) < 5 else (2 * (xs.mean() - (wd - 1) / 2), 2 * ((h - 1) / 2 - ys.mean()))
        v = np.array([(parts["top"][0] + parts["front"][0]) / 2, parts["top"][1], parts["front"][1]])
        errs.append(math.degrees(math.acos(max(-1, min(1, float(np.dot(v, R[:, i])) / (np.linalg.norm(v) + 1e-12))))))
    return errs



def stop(proc):
    proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out or ""


try:
    browser.goto(url)
    check(browser.wait("window.qt && window.qt.ready && window.qt.received > 20", 30), "the page connects and gets samples")
    w = Watcher()
    w.start()
    time.sleep(0.5)
    check(w.hello is not None and w.hello["controller"] is False, "a second page is told it only watches")

    # upload the model through the page's own file control
    doc = browser.call("DOM.getDocument")
    node = browser.call("DOM.querySelector", nodeId=doc["root"]["nodeId"], selector="#upload")
    browser.call("DOM.setFileInputFiles", files=[model], nodeId=node["nodeId"])
    check(browser.wait("window.qt.modelFaces > 0", 15), "the uploaded model's boundary reaches the page")
    check(browser.wait("document.getElementById('notes').textContent.includes('model uploaded')", 15),
          "the page shows the device took the model")
    browser.eval("document.getElementById('rec').click()")
    check(browser.wait("document.querySelector('.recst').textContent.includes('qtrack-view-')", 10),
          "recording from the page starts")

    # junk and forbidden requests from the watching page
    received0 = browser.eval("window.qt.received")
    bad = ["junk", "{\"t\":\"tare\",\"d\":0}", "{\"t\":\"tare\",\"d\":7}", "{\"t\":\"rec\",\"on\":1}",
           "{\"t\":\"upload\",\"d\":0,\"model\":\"!!!\"}", "[1,2,3]", "{\"t\":\"fly\"}", "{\"t\":\"seek\"}",
           "{\"t\":\"tare\",\"d\":0,\"extra\":1}", "x" * 40000]
    for b in bad:
        w.ws.send(b)
    w.ws.send_binary(b"\x00\x01\x02")
    time.sleep(1.5)
    with w.lock:
        refused = [n["msg"] for n in w.notes if n["msg"].startswith("refused")]
    check(len(refused) == len(bad) + 1, "every junk or forbidden message refused with a reason: %d of %d (%s)" %
          (len(refused), len(bad) + 1, "; ".join(sorted(set(refused)))[:300]))
    time.sleep(0.5)
    check(browser.eval("window.qt.received") > received0 + 100, "the page's stream goes on meanwhile")

    truth = {}
    for k, (name, rv, side) in enumerate(POSES):
        t_at = holds[k][0] + 2.5
        while w.last_t() < t_at:
            time.sleep(0.05)
        browser.eval("document.getElementById('pause').click()")
        time.sleep(0.3)
        seq = browser.eval("window.qt.drawn[window.qt.drawn.length-1][1]")
        with w.lock:
            s = w.samples.get(seq)
        check(s is not None, "pose %s: the drawn sample %s is in the stream" % (name, seq))
        q = np.array(s[2:6])
        qt = quat_of(rv)
        check(angle_deg(q, qt) < 4, "pose %s: the streamed pose is %.2f deg from the path's truth" % (name, angle_deg(q, qt)))
        shots = {}
        for preset in ("top", "front"):
            set_preset(browser, preset)
            shots[preset] = {cls: canvas_shot(browser, "canvas." + cls) for cls in ("body", "ball")}
        errs = body_axes_error({p: shots[p]["body"] for p in shots}, q)
        check(max(errs) <= 3.0, "pose %s: the body's axes x, y, z drawn %.2f, %.2f, %.2f deg from the quaternion's"
              % (name, *errs))
        # the ball's point, in units of the radius of its silhouette ring (grey 128)
        for preset, comps in (("top", (1, 2)), ("front", (1, 3))):
            img = shots[preset]["ball"]
            h, wd = img.shape[:2]
            cx, cy = (wd - 1) / 2, (h - 1) / 2
            ring = (np.abs(img - 128).max(axis=2) <= 6)
            ys, xs = np.nonzero(ring)
            rad = np.hypot(xs - cx, ys - cy)
            rad = float(np.median(rad[rad > 0.8 * min(h, wd) / 2 * 0.5]))
            colours = {"in": (32, 192, 64), "out": (224, 32, 32)}
            want_col = colours[side]
            other_col = colours["out" if side == "in" else "in"]
            pm = (np.abs(img - np.array(want_col)).max(axis=2) <= 12)
            po = (np.abs(img - np.array(other_col)).max(axis=2) <= 12)
            ys, xs = np.nonzero(pm)
            check(len(xs) > 30 and po.sum() < 5, "pose %s (%s view): the point is %s (%d pixels of its colour, %d of the other)"
                  % (name, preset, "green: inside" if side == "in" else "red: outside", len(xs), po.sum()))
            if len(xs):
                got = ((xs.mean() - cx) / rad, (cy - ys.mean()) / rad)
                want = (q[comps[0]], q[comps[1]])
                d = math.hypot(got[0] - want[0], got[1] - want[1])
                check(d <= 0.02, "pose %s (%s view): the ball's point at (%.3f, %.3f), the quaternion's (%.3f, %.3f): off %.4f "
                      "of the radius (%.1f px)" % (name, preset, got[0], got[1], want[0], want[1], d, rad))
            if preset == "top":
                teal = ((img[:, :, 0] < 45) & (img[:, :, 1] - img[:, :, 0] > 12) & (img[:, :, 2] - img[:, :, 0] > 12) & (img[:, :, 1] < 140)).sum()
                check(teal > 400, "pose %s: the model's boundary drawn in the ball (%d pixels)" % (name, teal))
        badge = browser.eval("document.querySelector('.badge').textContent")
        check(badge == ("INSIDE" if side == "in" else "OUTSIDE"), "pose %s: the badge says %s" % (name, badge))
        browser.eval("var p=document.getElementById('preset'); p.value='iso'; p.dispatchEvent(new Event('change'))")
        browser.eval("document.getElementById('pause').click()")

    # the README's picture: the circling movement with its trail, the model in the ball
    t_at = holds[-1][1] + 0.3 * len(circle) * 0.8
    while w.last_t() < t_at:
        time.sleep(0.05)
    rect = browser.eval("(function(){var r=document.querySelector('section.src').getBoundingClientRect();"
                        "return [0, 0, 1440, r.bottom + 4];})()")
    import base64
    png = base64.b64decode(browser.call("Page.captureScreenshot", format="png",
                                        clip={"x": 0, "y": 0, "width": rect[2], "height": rect[3], "scale": 0.6})["data"])
    with open(os.path.join(OUT, "view.png"), "wb") as f:
        f.write(png)
    print("the README's screenshot: %s (%d bytes)" % (os.path.join(OUT, "view.png"), len(png)))

    # Euler angles against scipy, every sequence the page offers
    seqs = browser.eval("Array.from(document.getElementById('seq').options).map(o => o.value)")
    qs = Rotation.random(300, random_state=3)
    worst = 0
    for sq in seqs:
        got = np.array(browser.eval("%s.map(q => window.qtEuler(q, '%s'))" % (
            json.dumps([[float(x[3]), float(x[0]), float(x[1]), float(x[2])] for x in qs.as_quat()]), sq)))
        ref = qs.as_euler(sq)
        d = np.abs((got - ref + math.pi) % (2 * math.pi) - math.pi)
        worst = max(worst, float(d.max()))
    check(worst < 1e-9, "the page's Euler angles equal scipy's for %s: worst %.2e rad" % (" ".join(seqs), worst))

    # the page checks the tool's messages too: each of these is dropped with a reason
    junk_in = [None, 5, [], {}, {"t": 3}, {"t": "what"}, {"t": "s", "d": 9, "s": []}, {"t": "s", "d": 0, "s": [[1, 2]]},
               {"t": "s", "d": 0, "s": [[1, 0.1, 2, 0, 0, 0, 1, 0, 0, 0]]}, {"t": "s", "d": 0, "s": "x"},
               {"t": "s", "d": 0, "s": [[1, 0.1, 1, 0, 0, 0, 7, 0, 0, 0]]},
               {"t": "model", "n": 40, "faces": [1, 2, 3]}, {"t": "model", "n": 40, "faces": [1, 2, 40, 0]},
               {"t": "model", "n": 40, "faces": [1, 2, 3, 6]}, {"t": "st", "src": []}, {"t": "st", "src": [{"rate": "x"}]},
               {"t": "hello", "sources": []}, {"t": "note"}]
    verdicts = browser.eval("%s.map(m => window.qtCheckMessage(m))" % json.dumps(junk_in))
    check(all(isinstance(v, str) and v for v in verdicts), "the page refuses each malformed message of the tool: %s" %
          "; ".join(sorted(set(str(v) for v in verdicts))))
    good = [{"t": "s", "d": 0, "s": [[1, 0.1, 1, 0, 0, 0, -1, 0, 0, 0.5]]}, {"t": "note", "level": "ok", "msg": "x"},
            {"t": "model", "none": True}]
    check(browser.eval("%s.every(m => window.qtCheckMessage(m) === null)" % json.dumps(good)),
          "and takes well-formed ones")
    check(not browser.eval("window.qt.dropped || 0"), "no message of the tool itself was dropped")

    # a page from another origin may not connect
    try:
        websocket.create_connection("ws://127.0.0.1:%d/ws" % port, subprotocols=["qtrack-view"], timeout=5,
                                    origin="http://evil.example").close()
        check(False, "a page from another origin is refused")
    except Exception:
        check(True, "a page from another origin is refused")

    browser.eval("document.getElementById('rec').click()")
    check(browser.wait("document.querySelector('.recst').textContent === 'off'", 10), "recording stops")
    errs = browser.console_errors()
    check(not errs, "no script errors on the page (%d)" % len(errs))
finally:
    vout = stop(view)
    board.terminate()
    board.wait(10)

print(vout.strip())
check(view.returncode == 0, "qtrack view ends at Ctrl-C with 0 (%s)" % view.returncode)
check(" 0 lost," in vout, "the tool lost no sample")
recs = [os.path.join(recdir, f) for f in os.listdir(recdir)]
check(len(recs) == 1, "one recording: %s" % recs)
if recs:
    a = np.genfromtxt(recs[0], delimiter=",", names=True)
    seqs = a["seq"].astype(int)
    gaps = int(((np.diff(seqs) % 65536) != 1).sum())
    check(len(a) > 20 * RATE and gaps == 0, "the recording holds every sample while it ran: %d rows, %d gaps, %.1f s"
          % (len(a), gaps, a["t"][-1] - a["t"][0]))
    tared = np.array([a["qw"], a["qx"], a["qy"], a["qz"]]).T
    # not tared by the watcher: where the path holds pose a, the log shows pose a itself
    hold_a = (a["t"] > holds[0][0] + 1) & (a["t"] < holds[0][1] - 0.5)
    if hold_a.any():
        check(angle_deg(tared[hold_a][0], quat_of(POSES[0][1])) < 4, "the device was not tared by the watching page")
check(w is not None and len(w.order) > 0 and int(((np.diff([s[0] for s in w.order]) % 65536) != 1).sum()) == 0,
      "the watching page saw every sample in order")


# ---- replay: the recording plays at its real speed, the scrubber seeks, pause holds ----
try:
    if recs:
        rv, port2 = cdp.start_view(QTRACK, [recs[0]])
        browser.goto("http://127.0.0.1:%d/" % port2)
        check(browser.wait("window.qt.ready && window.qt.received > 5", 20), "replay: the page gets the log's samples")
        check(browser.eval("!document.getElementById('replay').classList.contains('hidden')"), "replay: the scrubber shows")
        dur = a["t"][-1] - a["t"][0]
        check(abs(float(browser.eval("document.getElementById('scrub').max")) - dur) < 0.05,
              "replay: the scrubber spans the log (%.2f s)" % dur)
        p0 = browser.eval("+document.getElementById('scrub').value")
        time.sleep(3.0)
        p1 = browser.eval("+document.getElementById('scrub').value")
        check(2.4 <= p1 - p0 <= 3.6, "replay: real speed, %.2f s of the log in 3 s" % (p1 - p0))
        # seek with the scrubber to the middle of pose c's hold, then pause there
        kc = 2
        t_seek = holds[kc][0] + HOLD / 2 - a["t"][0]
        browser.eval("var s=document.getElementById('scrub'); s.value=%f; s.dispatchEvent(new Event('input'));"
                     "s.dispatchEvent(new Event('change'))" % t_seek)
        time.sleep(0.3)
        browser.eval("document.getElementById('play').click()")
        check(browser.wait("document.getElementById('play').textContent === 'play'", 5), "replay: paused from the page")
        time.sleep(0.5)
        q0 = browser.eval("+document.getElementById('scrub').value")
        time.sleep(1.0)
        q1 = browser.eval("+document.getElementById('scrub').value")
        check(abs(q1 - q0) < 0.02 and abs(q0 - t_seek) < 0.6, "replay: holds at %.2f s (sought %.2f s)" % (q0, t_seek))
        seq = browser.eval("window.qt.drawn[window.qt.drawn.length-1][1]")
        row = np.nonzero(seqs == seq)[0]
        check(len(row) == 1, "replay: the drawn sample %s is the log's" % seq)
        if len(row):
            qlog = np.array([a["qw"][row[0]], a["qx"][row[0]], a["qy"][row[0]], a["qz"][row[0]]])
            shots = {}
            for preset in ("top", "front"):
                set_preset(browser, preset)
                shots[preset] = canvas_shot(browser, "canvas.body")
            errs = body_axes_error(shots, qlog)
            check(max(errs) <= 3.0, "replay: the body's axes %.2f, %.2f, %.2f deg from the log's pose at %.2f s" %
                  (*errs, q0))
        out = stop(rv)
        check(rv.returncode == 0, "replay: qtrack view ends with 0: %s" % out.strip().splitlines()[-2:])

    # ---- two devices on one page, and as one skeleton ----
    ptys = [os.path.join(tmp, "two%d.pty" % i) for i in range(2)]
    boards2 = [cdp.start_board(BOARD, ["shoulder", "--seed", str(i + 1)], ptys[i]) for i in range(2)]
    tv, port3 = cdp.start_view(QTRACK, ["-d", "serial:" + ptys[0], "-d", "serial:" + ptys[1]])
    browser.goto("http://127.0.0.1:%d/" % port3)
    check(browser.wait("window.qt.ready && document.querySelectorAll('section.src').length === 2 && "
                       "!document.getElementById('skeleton').classList.contains('hidden')", 20),
          "two devices: two rows and the skeleton")
    time.sleep(1.0)
    n2 = browser.eval("Array.from(document.querySelectorAll('.n')).map(e => +e.textContent)")
    check(len(n2) == 2 and min(n2) > 50, "two devices: both stream (%s samples)" % n2)
    sk = canvas_shot(browser, "#skel")
    drawn_px = int((np.abs(sk - np.array([17, 19, 23])).max(axis=2) > 20).sum())
    check(drawn_px > 2000, "two devices: the skeleton is drawn (%d pixels)" % drawn_px)
    browser.screenshot(os.path.join(OUT, "view-two.png"))
    out = stop(tv)
    for b in boards2:
        b.terminate()
        b.wait(10)
    check(tv.returncode == 0 and out.count(" 0 lost,") == 2, "two devices: both sources end without losses")

    # ---- two devices as one joint (--relative): the trunk turns 180 deg, the arm hangs still in it ----
    rt = np.arange(0, 12.0, 0.01)
    psi = np.radians(180) * np.clip((rt - 3.0) / 4.0, 0, 1)
    thor = Rotation.from_euler("z", psi) * Rotation.from_euler("x", 90, degrees=True)  # thorax y up, turning about up
    hang = Rotation.from_euler("z", -90, degrees=True)  # the arm hanging (docs/simulator.md)
    paths = []
    for i, r in enumerate((thor, thor * hang)):
        pth = os.path.join(tmp, "rel%d.csv" % i)
        qx = r.as_quat()
        with open(pth, "w") as f:
            f.write("t,qw,qx,qy,qz\n")
            for ti, qi in zip(rt, qx):
                f.write("%.4f,%.9f,%.9f,%.9f,%.9f\n" % (ti, qi[3], qi[0], qi[1], qi[2]))
        paths.append(pth)
    v = rng.normal(size=(3000, 3))
    v *= (np.radians(25) * rng.random(3000) ** (1 / 3) / np.linalg.norm(v, axis=1))[:, None]
    tr_rel = os.path.join(tmp, "train-rel.csv")
    with open(tr_rel, "w") as f:
        f.write("t,qw,qx,qy,qz\n")
        for i, qi in enumerate((Rotation.from_rotvec(v) * hang).as_quat()):
            f.write("%d,%.9f,%.9f,%.9f,%.9f\n" % (i, qi[3], qi[0], qi[1], qi[2]))
    mrel = os.path.join(tmp, "rel.qvol")
    subprocess.run([QTRACK, "learn", tr_rel, "--kind", "cone", "--pose", "arm-thorax", "-o", mrel], check=True,
                   capture_output=True)
    rptys = [os.path.join(tmp, "relb%d.pty" % i) for i in range(2)]
    rboards = [cdp.start_board(BOARD, ["replay", paths[i]], rptys[i]) for i in range(2)]
    rview, port4 = cdp.start_view(QTRACK, ["-d", "serial:" + rptys[0], "-d", "serial:" + rptys[1], "--relative",
                                           "--model", mrel])
    browser.goto("http://127.0.0.1:%d/" % port4)
    check(browser.wait("window.qt.ready && document.querySelectorAll('section.src').length === 3", 20),
          "--relative: a third row for the joint")
    badges = []
    t_end = time.time() + 9.0
    while time.time() < t_end:  # through the turn (3..7 s of the boards' time)
        badges.append(browser.eval("document.querySelectorAll('.badge')[2].textContent"))
        time.sleep(0.25)
    ins = sum(b == "INSIDE" for b in badges[4:])
    check(ins == len(badges) - 4, "--relative: the joint stays INSIDE while the trunk turns 180 deg (%d of %d looks)"
          % (ins, len(badges) - 4))
    qs = browser.eval("Array.from(document.querySelectorAll('td.q')).map(e => e.textContent)")
    qn = [np.array([float(x) for x in q.split()]) for q in qs]
    d_rel = math.degrees(2 * math.acos(min(1, abs(float(np.dot(qn[2], [hang.as_quat()[3], *hang.as_quat()[:3]]))))))
    d_thor = math.degrees(2 * math.acos(min(1, abs(float(np.dot(qn[0], [math.sqrt(0.5), math.sqrt(0.5), 0, 0]))))))
    check(d_rel < 4 and d_thor > 170, "--relative: the thorax turned %.1f deg, the joint's pose is %.2f deg from the "
          "arm hanging" % (d_thor, d_rel))
    teal = []
    for k in range(3):
        img = canvas_shot(browser, "section.src:nth-of-type(%d) canvas.ball" % (k + 1))
        teal.append(int(((img[:, :, 0] < 45) & (img[:, :, 1] - img[:, :, 0] > 12) & (img[:, :, 2] - img[:, :, 0] > 12) & (img[:, :, 1] < 140)).sum()))
    check(teal[2] > 300 and teal[0] < 50 and teal[1] < 50, "--relative: the model drawn in the joint's ball only (%s)" % teal)
    browser.screenshot(os.path.join(OUT, "view-relative.png"))
    out = stop(rview)
    for b in rboards:
        b.terminate()
        b.wait(10)
    check(rview.returncode == 0 and out.count(" 0 lost,") == 3, "--relative: all three sources end without losses: %s"
          % [ln for ln in out.splitlines() if "samples," in ln])
finally:
    browser.close()

shutil.rmtree(tmp, ignore_errors=True)
testlib.finish("test_view_page")
