#!/usr/bin/python3
"""qtrack stream -d REFERENCE -d MOVING --relative: two simulated boards (each its own clock,
started apart) replay a thorax and an upper arm, and the tool pairs them into the shoulder pose.

- Real motion (tests/data/segments: CMU takes, thorax and left upper arm in the world): each
  board also writes when each report went out (--send-times), which gives each board's clock
  against the wall clock; so for every row the true instant on the reference's clock is known:
  the tool's t_ref is within 5 ms of it, and its relative pose is compared with the truth
  inverse(thorax) x arm at that instant: its error is within the sum of the two segments' own
  errors (the triangle inequality: the pairing adds none); RMSE, worst and its parts printed.
- A trunk turning 180 deg with the arm still relative to it, then the arm raised past a cone
  learned around its resting pose: no violation during the turn, violations after the raise.
- The reference's board killed mid-stream: a message, the moving segment keeps streaming,
  its rows have no relative pose and never say inside; exit code 1.

usage: test_relative.py QTRACK SIM_BOARD SEGMENTS_DIR
"""
import csv
import math
import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cdp  # noqa: E402  (start_board)
import testlib  # noqa: E402
from testlib import check, rot, wxyz, write_path  # noqa: E402

testlib.verbose = True  # the measures are the output

QT, BOARD, SEG = sys.argv[1], sys.argv[2], sys.argv[3]


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def clock_start(times_csv):
    """a board's t = 0 on the wall clock: the least (wall - t) of its reports"""
    rows = read_csv(times_csv)
    return min(float(r["wall"]) - float(r["t"]) for r in rows)


def run_pair(tmp, name, ref_path, mov_path, extra, kill_ref_after=None, stream_s=None):
    ptys = [os.path.join(tmp, "%s-%d.pty" % (name, i)) for i in range(2)]
    times = [os.path.join(tmp, "%s-%d.times" % (name, i)) for i in range(2)]
    boards = []
    for i, p in enumerate((ref_path, mov_path)):
        boards.append(cdp.start_board(BOARD, ["replay", p, "--send-times", times[i]], ptys[i]))
        time.sleep(0.35 if i == 0 else 0)  # the clocks start apart: the tool must align them
    log = os.path.join(tmp, name + ".csv")
    args = [QT, "stream", "-d", "serial:" + ptys[0], "-d", "serial:" + ptys[1], "--relative", "-o", log, *extra]
    if stream_s:
        args += ["--duration", str(stream_s)]
    tool = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if kill_ref_after is not None:
        time.sleep(kill_ref_after)
        boards[0].send_signal(signal.SIGKILL)
    try:
        out, err = tool.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        tool.kill()
        out, err = tool.communicate()
    for b in boards:
        if b.poll() is None:
            b.terminate()
        b.wait(10)
    return tool.returncode, err, read_csv(log) if os.path.exists(log) else [], times


tmp = tempfile.mkdtemp(prefix="qtrack-rel-")

# ---- real motion: thorax and left upper arm ----
for take in ("cmu002_02-10-iclone", "cmu005_05-02-iclone"):
    a = np.genfromtxt(os.path.join(SEG, take + ".csv"), delimiter=",", names=True)
    t = a["t"] - a["t"][0]
    qt = np.c_[a["tw"], a["tx"], a["ty"], a["tz"]]
    ql = np.c_[a["lw"], a["lx"], a["ly"], a["lz"]]
    # 2 s still in the first pose first (the filters settle), then the take
    pre = np.arange(0, 2.0, 1 / 100)
    tt = np.r_[pre, t + 2.0]
    write_path(os.path.join(tmp, take + "-t.csv"), tt, np.r_[np.repeat(qt[:1], len(pre), 0), qt])
    write_path(os.path.join(tmp, take + "-l.csv"), tt, np.r_[np.repeat(ql[:1], len(pre), 0), ql])
    rc, err, rows, times = run_pair(tmp, take, os.path.join(tmp, take + "-t.csv"), os.path.join(tmp, take + "-l.csv"), [],
                                    stream_s=tt[-1] - 0.6)
    summary = [ln for ln in err.splitlines() if "rows:" in ln or "clocks aligned" in ln]
    check(rc == 0 and rows, "%s: the relative stream ends normally (%s): %s" % (take, rc, " | ".join(summary)))
    if not rows:
        continue
    s_ref, s_mov = clock_start(times[0]), clock_start(times[1])
    trow = np.array([float(r["t"]) for r in rows])
    tref = np.array([float(r["t_ref"]) if r["t_ref"] else np.nan for r in rows])
    true_ref_t = trow + s_mov - s_ref  # the same wall instant on the reference's clock
    keep = (trow > 3.0) & (true_ref_t > 0) & (true_ref_t < tt[-1]) & ~np.isnan(tref)
    align = np.abs(tref[keep] - true_ref_t[keep])
    check(keep.sum() > 300 and align.max() < 0.005, "%s: clocks %.3f s apart, aligned within %.2f ms (worst of %d rows)"
          % (take, s_mov - s_ref, 1e3 * align.max(), keep.sum()))
    slt = Slerp(tt, rot(np.r_[np.repeat(qt[:1], len(pre), 0), qt]))
    sll = Slerp(tt, rot(np.r_[np.repeat(ql[:1], len(pre), 0), ql]))
    truth = slt(true_ref_t[keep]).inv() * sll(trow[keep])
    est = rot(np.array([[float(r[k]) for k in ("rw", "rx", "ry", "rz")] for r, k2 in zip(rows, keep) if k2]))
    err_r = truth.inv() * est
    ang = np.degrees(err_r.magnitude())
    # the parts, in the thorax frame: heading about its y (up), elevation and axial of the arm's +x
    ev = err_r.as_rotvec()
    rmse = math.sqrt(np.mean(ang ** 2))
    # each segment's own error (the filters'), against its truth at the same instant
    kr = [r for r, k2 in zip(rows, keep) if k2]
    e_ref = np.degrees((slt(true_ref_t[keep]).inv() * rot(np.array([[float(r[k]) for k in ("tw", "tx", "ty", "tz")]
                                                                    for r in kr]))).magnitude())
    e_mov = np.degrees((sll(trow[keep]).inv() * rot(np.array([[float(r[k]) for k in ("uw", "ux", "uy", "uz")]
                                                               for r in kr]))).magnitude())
    print("  %s: relative pose error RMSE %.2f deg, worst %.2f; rotation-vector parts (thorax x, y = heading, z) "
          "RMSE %.2f, %.2f, %.2f deg; the filters' own: thorax %.2f, arm %.2f deg RMSE" % (
              take, rmse, ang.max(), *np.degrees(np.sqrt(np.mean(ev ** 2, axis=0))), math.sqrt(np.mean(e_ref ** 2)),
              math.sqrt(np.mean(e_mov ** 2))))
    # the pairing adds nothing: the relative error is within the sum of the two segments' errors
    # (the triangle inequality on SO(3)) and what 1 ms of misalignment can add
    excess = ang - (e_ref + e_mov)
    check(excess.max() <= 0.5, "%s: the relative pose's error within the two filters' own errors: worst excess %.3f deg"
          % (take, excess.max()))

# ---- a trunk turn with the arm still, then the arm raised past its limit ----
rate = 100.0
tt = np.arange(0, 16.0, 1 / rate)
psi = np.radians(180) * np.clip((tt - 3.0) / 5.0, 0, 1)  # the trunk turns 180 deg from 3 s to 8 s
raise_ = np.radians(80) * np.clip((tt - 10.0) / 2.0, 0, 1)  # the arm rises 80 deg from 10 s to 12 s
hang = Rotation.from_euler("z", -90, degrees=True)  # arm hanging: its +x (humerus) down (docs/simulator.md)
rel_true = Rotation.from_euler("z", raise_) * hang  # raised about the thorax's z (forward): abduction
thor = Rotation.from_euler("z", psi) * Rotation.from_euler("x", 90, degrees=True)  # thorax y up in ENU, turning about up
arm = thor * rel_true
write_path(os.path.join(tmp, "turn-t.csv"), tt, wxyz(thor))
write_path(os.path.join(tmp, "turn-a.csv"), tt, wxyz(arm))
# the model: a cone around the hanging pose, learned from relative poses within 25 deg of it
rng = np.random.default_rng(4)
v = rng.normal(size=(3000, 3))
v *= (np.radians(25) * rng.random(3000) ** (1 / 3) / np.linalg.norm(v, axis=1))[:, None]
train = Rotation.from_rotvec(v) * hang
write_path(os.path.join(tmp, "train.csv"), np.arange(3000), wxyz(train))
model = os.path.join(tmp, "cone.qvol")
subprocess.run([QT, "learn", os.path.join(tmp, "train.csv"), "--kind", "cone", "--pose", "arm-thorax", "-o", model],
               check=True, capture_output=True)
rc, err, rows, _ = run_pair(tmp, "turn", os.path.join(tmp, "turn-t.csv"), os.path.join(tmp, "turn-a.csv"),
                            ["--model", model], stream_s=15.0)
check(rc == 0 and len(rows) > 1000, "trunk turn: the stream ends normally (%s, %d rows)" % (rc, len(rows)))
if rows:
    tr = np.array([float(r["t"]) for r in rows])
    ins = np.array([int(r["inside"]) for r in rows])
    turn = (tr > 1.0) & (tr < 9.5)
    raised = tr > 12.5
    head = np.array([float(r["tw"]) for r in rows])  # the thorax did turn: its w goes from cos 45 to about 0
    print("  trunk turn: %d rows while turning, %.1f%% inside; %d after the raise, %.1f%% inside" %
          (turn.sum(), 100 * np.mean(ins[turn] == 1), raised.sum(), 100 * np.mean(ins[raised] == 1)))
    check(np.all(ins[turn] == 1), "trunk turn of 180 deg with the arm still: every row inside (%d rows)" % turn.sum())
    check(raised.sum() > 100 and np.all(ins[raised] == 0), "the arm raised 80 deg with the trunk turned: outside")
    check(abs(head[turn][0]) > 0.6 and abs(head[turn & (tr > 8.5)][0]) < 0.2, "the thorax turned meanwhile")
    check("1 violations" in err or " 1 violation" in err, "one violation counted: %s" %
          [ln for ln in err.splitlines() if "violations" in ln][-1:])

# ---- the reference's board dies mid-stream ----
rc, err, rows, _ = run_pair(tmp, "kill", os.path.join(tmp, "turn-t.csv"), os.path.join(tmp, "turn-a.csv"),
                            ["--model", model], kill_ref_after=4.0, stream_s=8.0)
msg = [ln for ln in err.splitlines() if "reference segment's device" in ln]
check(rc == 1 and msg and "keeps streaming" in msg[0], "the reference dies: exit 1 and a message: %s" % msg)
if rows:
    tr = np.array([float(r["t"]) for r in rows])
    norel = np.array([r["rw"] == "" for r in rows])
    ins = np.array([int(r["inside"]) for r in rows])
    late = tr > tr[-1] - 2.0
    check(tr[-1] > 7.0 and np.all(norel[late]) and np.all(ins[late] == -1) and all(r["uw"] for r, k in zip(rows, late) if k),
          "after it the arm's rows go on (to %.1f s) with no relative pose and inside -1" % tr[-1])
    check(not np.any((ins == 1) & norel), "no row says inside without a relative pose")

testlib.finish("test_relative")
