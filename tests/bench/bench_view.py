#!/usr/bin/python3
"""qtrack view's latency and frame rate (make bench; docs/view.md).

The simulated board (real time, --send-times) writes the wall-clock time each sample's report
went out; the page records, for every frame it draws, the newest sample's sequence number and
the wall-clock time of that frame (performance.timeOrigin + now, at requestAnimationFrame).
Latency = frame time - report time, for every sample that was the newest of a frame: the cost
from the device's link to the picture, the tool's read, check and WebSocket included. Beside it,
from the sample's own making (the firmware holds up to 4 samples a report): frame time minus
(report time - how long the sample waited in its report, in device time), for every sample,
to the first frame that shows it or a newer one.
At 1 kHz: the page's frames per second while the tool logs every sample (the page's recording
control), and the samples the log lost.

usage: bench_view.py QTRACK SIM_BOARD [SECONDS]
"""
import csv
import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "host"))
import cdp  # noqa: E402


def run(qtrack, board, rate, seconds, browser):
    tmp = tempfile.mkdtemp(prefix="qtrack-bench-view-")
    pty, times = os.path.join(tmp, "b.pty"), os.path.join(tmp, "send.csv")
    b = cdp.start_board(board, ["shoulder", "--rate", str(rate), "--duration", "1000", "--send-times", times], pty)
    recdir = os.path.join(tmp, "rec")
    os.makedirs(recdir)
    v, port = cdp.start_view(qtrack, ["-d", "serial:" + pty, "--record-dir", recdir])
    browser.goto("http://127.0.0.1:%d/" % port)
    if not browser.wait("window.qt && window.qt.ready && window.qt.received > 50", 30):
        raise SystemExit("bench_view: the page got no samples")
    browser.eval("document.getElementById('rec').click()")
    time.sleep(1.0)
    browser.eval("window.qt.drawn = []")
    f0, t0 = browser.eval("[window.qt.frames, performance.now()]")
    time.sleep(seconds)
    f1, t1 = browser.eval("[window.qt.frames, performance.now()]")
    drawn = browser.eval("window.qt.drawn")
    browser.eval("document.getElementById('rec').click()")
    time.sleep(1.0)
    v.send_signal(signal.SIGINT)
    out, _ = v.communicate(timeout=20)
    b.terminate()
    b.wait(10)
    sent = {}
    with open(times) as f:
        rows = list(csv.DictReader(f))
    # the last sample of each report: how long the others waited in it
    last_t = {}
    for r in rows:
        last_t[r["wall"]] = max(last_t.get(r["wall"], 0.0), float(r["t"]))
    for r in rows:  # seq wraps at 65536: a run this short holds each seq once or keeps the newest
        sent[int(r["seq"])] = (float(r["wall"]), float(r["wall"]) - (last_t[r["wall"]] - float(r["t"])))
    lat, lat_made = [], []
    seen = set()
    frames = []  # (unwrapped seq, wall ms) of each frame's newest sample
    base, last = 0, None
    for d, seq, wall_ms in drawn:
        if last is not None and seq < last - 32768:
            base += 65536
        last = seq
        frames.append((base + seq, wall_ms))
        if seq in seen or seq not in sent:
            continue
        seen.add(seq)
        lat.append(wall_ms - 1e3 * sent[seq][0])
    # every sample from its making to the first frame that shows it or a newer one
    if frames:
        fseq = np.array([f[0] for f in frames])
        fwall = np.array([f[1] for f in frames])
        base, last = 0, None
        for r in rows:
            sq = int(r["seq"])
            if last is not None and sq < last - 32768:
                base += 65536
            last = sq
            u = base + sq
            if u < fseq[0] or u > fseq[-1]:
                continue
            i = int(np.searchsorted(fseq, u))
            lat_made.append(fwall[i] - 1e3 * sent[sq][1])
    rec = [os.path.join(recdir, x) for x in os.listdir(recdir)]
    nrec, gaps = 0, -1
    if rec:
        a = np.genfromtxt(rec[0], delimiter=",", names=True)
        nrec = len(a)
        gaps = int(((np.diff(a["seq"].astype(int)) % 65536) != 1).sum())
    summary = [ln for ln in out.splitlines() if "samples," in ln]
    return {"fps": (f1 - f0) / ((t1 - t0) / 1e3), "lat": np.array(lat), "made": np.array(lat_made), "rec": nrec,
            "gaps": gaps, "summary": summary[0] if summary else out.strip()}


def main():
    qtrack, board = sys.argv[1], sys.argv[2]
    seconds = float(sys.argv[3]) if len(sys.argv) > 3 else 15
    br = cdp.Browser(1440, 1000)
    try:
        for rate in (100, 1000):
            r = run(qtrack, board, rate, seconds, br)
            lat, made = r["lat"], r["made"]
            print("  %4d Hz: report -> page frame: median %.1f ms, p99 %.1f ms, worst %.1f ms (%d frames); "
                  "sample made -> frame: median %.1f ms, p99 %.1f ms" % (
                      rate, np.median(lat), np.percentile(lat, 99), lat.max(), len(lat), np.median(made),
                      np.percentile(made, 99)))
            print("           page: %.1f frames/s; log: %d rows, %d sequence gaps; %s" % (
                r["fps"], r["rec"], r["gaps"], r["summary"].replace("qtrack view: ", "")))
            sys.stdout.flush()
    finally:
        br.close()


if __name__ == "__main__":
    main()
