#!/usr/bin/python3
"""The device's own sample log read back (qtrack download, docs/log.md) on the simulated board
that stays up, its flash kept in a file across power cycles (--log-image):
- two sessions recorded with qtrack record --log: the download equals the live stream of the
  same sessions (every sample the device logged, the same seq, time, pose, margin, flags), and
  the log image decoded here from docs/log.md's layout (zlib's CRC-32) equals the download;
- the board powered off and on: the log is still there and logs on (a third session, the
  block sequence continuing); --session N; qtrack info's sessions;
- an interrupted download (the board stops answering) keeps LOG.csv.part and the same command
  continues, with the same result as an uninterrupted one;
- power cuts at a random block program in two sessions of 100,000 samples (--power-cut-at): every
  block before the cut downloads intact (= the live stream up to the cut, less at most the
  block being written and the samples waiting for it), and the board logs on after power-up;
- bad input: a session that does not exist (exit 2), a block index past the end (refused, the
  summary names it), a flipped bit and two blocks swapped in the flash (named and skipped, the
  rest kept, --erase refused and nothing erased), --erase while recording (refused), and
  --erase after a whole verified copy (the log empty afterwards).

With "qemu SIM_BOARD IMAGE MACHINE": the same download = live stream comparison on a
bare-metal image under qemu-system-arm (its UART on QEMU's pty, its log in the board's RAM flash).

usage: test_download.py QTRACK [qemu SIM_BOARD IMAGE MACHINE]
"""
import csv
import os
import re
import signal
import struct
import subprocess
import sys
import tempfile
import time
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, cobs_dec, finish, get_feature, report, set_feature  # noqa: E402

QT = sys.argv[1]
QEMU_MODE = len(sys.argv) > 2 and sys.argv[2] == "qemu"
tmp = tempfile.mkdtemp(prefix="qtrack-download-")
env = dict(os.environ, XDG_RUNTIME_DIR=tmp)
IMG = os.path.join(tmp, "flash.bin")
NAME = "dl"
PTY = os.path.join(tmp, "qtrack", NAME + ".pty")
PIDF = os.path.join(tmp, "qtrack", NAME + ".pid")


def run(*args, timeout=120):
    p = subprocess.run([QT, *args], capture_output=True, text=True, timeout=timeout, env=env)
    return p.returncode, p.stdout, p.stderr


def start(speed="100", *extra):
    rc, _, se = run("sim-device", "start", "shoulder", "--name", NAME, "--speed", speed, "--seed", "3", "--log-image", IMG,
                    *extra)
    check(rc == 0, "sim-device start: %s" % se)
    time.sleep(0.3)


def stop():
    run("sim-device", "stop", NAME)
    time.sleep(0.2)


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


# --- the log image, decoded from docs/log.md ---
def blocks(img):
    out = []
    for i in range(len(img) // 256):
        b = img[256 * i:256 * i + 256]
        if b == b"\xff" * 256:
            continue
        ok = struct.unpack("<I", b[252:256])[0] == zlib.crc32(b[:252])
        magic, ver, kind, seq, sess, fseq, t0, cnt = struct.unpack("<HBBIHHIB", b[:17])
        out.append(dict(i=i, ok=ok and magic == 0x4C51 and ver == 1, kind=kind, seq=seq, session=sess, fseq=fseq, t0=t0,
                        count=cnt, raw=b))
    return out


def samples_of(b):
    t, out = b["t0"], []
    for k in range(b["count"]):
        r = b["raw"][20 + 13 * k:33 + 13 * k]
        dt, w, x, y, z, margin, flags = struct.unpack("<HhhhhhB", r)
        t += dt
        out.append(dict(seq=(b["fseq"] + k) & 0xFFFF, t=t, q=(w, x, y, z), margin=margin, flags=flags,
                        session=b["session"]))
    return out


def image_samples(img, skip=()):
    out = []
    for b in sorted(blocks(img), key=lambda b: b["seq"]):
        if b["ok"] and b["kind"] == 1 and b["i"] not in skip:
            out += samples_of(b)
    return out


def same_rows(rows, ref):
    """CSV rows against decoded samples: the numbers the stream's formatting gives them."""
    if len(rows) != len(ref):
        return "%d rows, %d samples" % (len(rows), len(ref))
    for r, s in zip(rows, ref):
        want = ["%.6f" % (s["t"] * 1e-6), str(s["seq"])] + ["%.5f" % (v / 16384.0) for v in s["q"]] + [
            str(s["flags"] & 1 if s["flags"] & 2 else -1), "%.3f" % (s["margin"] / 64.0), str(s["flags"]),
            str(s["session"])]
        got = [r[k] for k in ["t", "seq", "qw", "qx", "qy", "qz", "inside", "margin_deg", "flags", "session"]]
        if got != want:
            return "seq %s: %s vs %s" % (s["seq"], got, want)
    return ""


# --- raw frames on the board's terminal (no tool attached meanwhile) ---
def frames_exchange(data, want_kind, n_answers=1, timeout=10.0, resend=False):
    """Sends data (frames) on the board's PTY and returns the first n_answers frames of the
    kinds wanted. The board drops a frame it cannot write (a full PTY: its stream of samples
    fills it while no tool reads), so what is waiting is read first, and with resend an
    idempotent request goes again every 2 s that brings no answer (its answer was dropped)."""
    fd = os.open(PTY, os.O_RDWR | os.O_NOCTTY)
    import termios
    a = termios.tcgetattr(fd)
    a[0] = a[1] = a[3] = 0
    a[6][termios.VMIN], a[6][termios.VTIME] = 0, 1
    termios.tcsetattr(fd, termios.TCSANOW, a)
    drain_end = time.time() + 0.5
    while time.time() < drain_end and len(os.read(fd, 65536)) == 65536:
        pass
    os.write(fd, b"\x00" + data)
    # what is read first may begin inside a frame (the tail of one the stream was writing):
    # a frame counts only with its kind's shape (an ACK is kind, ID, status 0 or 1; a FEAT
    # kind and one report)
    def shaped(d):
        if d[0] == 0x05:
            return len(d) == 3 and d[2] in (0, 1)
        return len(d) == 1 + 64 if d[0] == 0x04 else True

    buf, got, end, again = b"", [], time.time() + timeout, time.time() + 2
    while len(got) < n_answers and time.time() < end:
        chunk = os.read(fd, 65536)
        buf += chunk
        while b"\x00" in buf:
            fr, buf = buf.split(b"\x00", 1)
            if fr:
                d = cobs_dec(fr)
                if d and d[0] in want_kind and shaped(d):
                    got.append(d)
        if resend and not got and time.time() > again:
            os.write(fd, b"\x00" + data)
            again = time.time() + 2
    os.close(fd)
    return got


def rec_op(op):
    ans = frames_exchange(set_feature(report(0x24, bytes([op]))), (0x05,))
    return ans and ans[0][1:3] == bytes([0x24, 0])


def session_starts(listing):
    """session number -> its start (s of device time: the marker's) from download --list"""
    return {int(m.group(1)): float(m.group(2)) for m in re.finditer(r"^(\d+)\s+([0-9.]+)\s", listing, re.M)}


def compare_live(dl, live_path, sess, what, t0, after_max=0):
    live = {r["seq"]: r for r in read_csv(live_path)}
    d = [r for r in dl if r["session"] == str(sess)]
    seqs = [int(r["seq"]) for r in d]
    check(len(d) > 500 and all((b - a) & 0xFFFF == 1 for a, b in zip(seqs, seqs[1:])),
          "%s session %d: %d samples, seq without gaps" % (what, sess, len(d)))
    common = [r for r in d if r["seq"] in live]
    same = sum(1 for r in common if all(r[k] == live[r["seq"]][k] for k in live[r["seq"]]))
    missing = [s for s in live if d and int(d[0]["seq"]) <= int(s) <= int(d[-1]["seq"]) and s not in {r["seq"] for r in d}]
    lo, hi = min(int(s) for s in live), max(int(s) for s in live)
    inner = [r for r in d if lo <= int(r["seq"]) <= hi and r["seq"] not in live]
    # the live stream's rows that the log does not hold lie at its ends only: before the
    # session's marker (streamed before RECORD start took effect: the marker's time, from
    # --list, to its 1 ms print) or after the stop (a QEMU image runs as fast as it can until
    # the stop arrives: after_max None, reported only)
    t_lo, t_hi = (float(d[0]["t"]), float(d[-1]["t"])) if d else (0, 0)
    pre = [float(r["t"]) for r in live.values() if float(r["t"]) < t_lo]
    after = sum(1 for r in live.values() if float(r["t"]) > t_hi)
    check(same == len(common) and not missing and not inner and all(t <= t0 + 0.0005 for t in pre) and
          t_lo >= t0 - 0.0005 and (after_max is None or after <= after_max),
          "%s session %d: download = live stream: %d of %d common samples the same, %d of the stream's missing, %d "
          "logged within the stream's span but not streamed, %d streamed before the marker at %.3f s (the log from "
          "%.3f s), %d after (stream %d rows, log %d)" % (what, sess, same, len(common), len(missing), len(inner),
                                                         len(pre), t0, t_lo, after, len(live), len(d)))


def qemu_mode(board, image, machine):
    import shutil
    qemu = shutil.which("qemu-system-arm")
    if not qemu or not os.path.exists(image):
        print("FAIL: need %s (make boards; make test does it) and qemu-system-arm (tools/deps.sh test)" % image)
        sys.exit(1)
    imu = os.path.join(tmp, "imu.bin")
    subprocess.run([board, "shoulder", "--seed", "5", "--duration", "60", "--imu-out", imu], input=b"",
                   capture_output=True, timeout=120, check=True)
    q = subprocess.Popen([qemu, "-M", machine, "-display", "none", "-monitor", "none", "-serial", "pty",
                          "-semihosting-config", "enable=on,target=native,arg=qtrack,arg=%s,arg=uart,arg=stay" % imu,
                          "-kernel", image], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    pty = None
    t0 = time.time()
    while time.time() - t0 < 30 and not pty:
        m = re.search(rb"(/dev/pts/\d+)", q.stdout.readline())
        pty = m.group(1).decode() if m else None
    check(pty is not None, "QEMU names its pty")
    try:
        dev = "serial:" + pty
        live = os.path.join(tmp, "qlive.csv")
        rc, _, se = run("record", "-d", dev, "-o", os.path.join(tmp, "qp.csv"), "--log", live, "--duration", "20")
        check(rc == 0, "record on %s: %s" % (machine, se))
        rc, so, se = run("download", "-d", dev, "--list")
        check(rc == 0 and re.search(r"^1 ", so, re.M), "%s --list: %s%s" % (machine, so, se))
        out = os.path.join(tmp, "qdl.csv")
        rc, _, se = run("download", "-d", dev, "-o", out)
        check(rc == 0 and "0 bad blocks" in se, "%s download: %s" % (machine, se))
        rate = re.search(r"\(([\d.]+) samples/s", se)
        print("download over %s's UART (QEMU pty): %s samples/s" % (machine, rate.group(1) if rate else "?"))
        compare_live(read_csv(out), live, 1, machine, session_starts(so).get(1, -1), after_max=None)
    finally:
        q.kill()
        q.wait()
    finish("test_download (%s)" % machine)


if QEMU_MODE:
    qemu_mode(*sys.argv[3:6])

# ---------------------------------------------------------------------------------------
start()
rc, _, se = run("record", "-d", "sim:" + NAME, "-o", os.path.join(tmp, "p1.csv"), "--log", os.path.join(tmp, "live1.csv"),
                "--duration", "30")
check(rc == 0, "record session 1: %s" % se)
rc, _, se = run("record", "-d", "sim:" + NAME, "-o", os.path.join(tmp, "p2.csv"), "--log", os.path.join(tmp, "live2.csv"),
                "--duration", "8")
check(rc == 0, "record session 2: %s" % se)
rc, so, se = run("download", "-d", "sim:" + NAME, "--list")
check(rc == 0 and re.search(r"^1 .* 100 +9D +none +0$", so, re.M) and re.search(r"^2 ", so, re.M),
      "--list: two sessions, 100 Hz 9D, no calibration, no bad blocks:\n%s%s" % (so, se))
out = os.path.join(tmp, "all.csv")
rc, _, se = run("download", "-d", "sim:" + NAME, "-o", out)
check(rc == 0 and "0 bad blocks" in se, "download of both sessions: %s" % se)
rate = re.search(r"\(([\d.]+) samples/s", se)
print("download over the sim link: %s samples/s" % (rate.group(1) if rate else "?"))
dl = read_csv(out)
check(list(dl[0].keys()) == ["t", "seq", "qw", "qx", "qy", "qz", "inside", "margin_deg", "flags", "session"],
      "the stream's columns and the session: %s" % list(dl[0].keys()))
starts = session_starts(so)
for sess, live_path in ((1, "live1.csv"), (2, "live2.csv")):
    compare_live(dl, os.path.join(tmp, live_path), sess, "sim", starts.get(sess, -1))
rc, so, _ = run("config", "-d", "sim:" + NAME, "--log-full", "wrap")
check(rc == 0 and "sample log: wraps when full" in so, "config --log-full wrap: %s" % so)
rc, so, _ = run("info", "-d", "sim:" + NAME)
check("wraps when full" in so, "info: the log wraps when full")
rc, so, _ = run("config", "-d", "sim:" + NAME, "--log-full", "stop")
check(rc == 0 and "sample log: stops when full" in so, "config --log-full stop: %s" % so)
rc, so, _ = run("info", "-d", "sim:" + NAME)
check(re.search(r"sample log: 2 sessions \(1\.\.2\), %d samples" % len(dl), so) is not None, "info: %s" % so)

# power off and on: the log stays, and logs on
stop()
img = open(IMG, "rb").read()
check(len(img) == 2 << 20, "the board's flash saved at power-off: %d bytes" % len(img))
msg = same_rows(dl, image_samples(img))
check(msg == "", "the download = the flash image decoded from docs/log.md: %s" % msg)
start()
rc, _, se = run("record", "-d", "sim:" + NAME, "-o", os.path.join(tmp, "p3.csv"), "--duration", "5")
rc, so, se = run("download", "-d", "sim:" + NAME, "--list")
check(rc == 0 and re.search(r"^3 ", so, re.M) and re.search(r"^1 ", so, re.M), "after a power cycle: sessions 1-3\n%s" % so)
out3 = os.path.join(tmp, "s3.csv")
rc, _, se = run("download", "-d", "sim:" + NAME, "--session", "3", "-o", out3)
s3 = read_csv(out3)
check(rc == 0 and len(s3) > 400 and {r["session"] for r in s3} == {"3"}, "--session 3: %d rows" % len(s3))
rc, _, se = run("download", "-d", "sim:" + NAME, "--session", "9", "-o", os.path.join(tmp, "s9.csv"))
check(rc == 2 and "session 9 is not in the log" in se and "1..3" in se and not os.path.exists(os.path.join(tmp, "s9.csv")),
      "a session that does not exist: exit %d, %s" % (rc, se.strip()))

# a block index past the end: refused; the summary names it
ans = frames_exchange(set_feature(report(0x28, struct.pack("<BIB", 2, 8192, 0))), (0x05,), resend=True)
check(ans and ans[0][1:3] == bytes([0x28, 1]), "READ at block 8192 of 8192 refused: %s" % ans)
ans = frames_exchange(set_feature(report(0x28, b"\x01")) + get_feature(0x28), (0x04,), resend=True)
check(ans and struct.unpack("b", ans[0][1 + 39:1 + 40])[0] == -121, "the summary's last error: past the end (-121)")

# an interrupted download continues (a longer session first: about 1,200 blocks)
rc, _, se = run("record", "-d", "sim:" + NAME, "-o", os.path.join(tmp, "p4.csv"), "--duration", "200", timeout=300)
check(rc == 0, "record session 4 (200 s): %s" % se)
ref = os.path.join(tmp, "ref.csv")
rc, _, se = run("download", "-d", "sim:" + NAME, "-o", ref)
check(rc == 0, "an uninterrupted download: %s" % se)
part_out = os.path.join(tmp, "resumed.csv")
pid = int(open(PIDF).read().split()[0])
p = subprocess.Popen([QT, "download", "-d", "sim:" + NAME, "-o", part_out], env=env, stdout=subprocess.PIPE,
                     stderr=subprocess.PIPE, text=True)
part = part_out + ".part"
end = time.time() + 20
while time.time() < end and (not os.path.exists(part) or os.path.getsize(part) < 20 + 260 * 300):
    time.sleep(0.0005)
os.kill(pid, signal.SIGSTOP)  # the board stops answering mid-download
_, se = p.communicate(timeout=60)
os.kill(pid, signal.SIGCONT)
kept = (os.path.getsize(part) - 20) // 260 if os.path.exists(part) else 0
check(p.returncode == 1 and "the same command continues" in se and 300 <= kept < 1150 and not os.path.exists(part_out),
      "interrupted: exit %s, %d blocks kept in .part: %s" % (p.returncode, kept, se.strip()[-300:]))
rc, _, se = run("download", "-d", "sim:" + NAME, "-o", part_out)
check(rc == 0 and ("%d of" % kept) in se and "continuing" in se and not os.path.exists(part),
      "resumed from block %d: %s" % (kept, se.strip()))
check(open(part_out).read() == open(ref).read(), "the resumed download = the uninterrupted one")

# --erase is refused while the device records, and leaves everything
check(rec_op(1), "RECORD start over the terminal")
rc, _, se = run("download", "-d", "sim:" + NAME, "-o", os.path.join(tmp, "busy.csv"), "--erase")
check(rc == 1 and "recording" in se, "--erase while recording refused: %s" % se.strip()[-200:])
check(rec_op(2), "RECORD stop")

# a flipped bit and two blocks swapped in the flash: named, skipped, the rest kept, not erased
def damage(flip, sw):
    """flips a bit of block flip and swaps blocks sw and sw + 1 in the saved flash (twice: undone)"""
    img = bytearray(open(IMG, "rb").read())
    img[flip * 256 + 100] ^= 0x04
    a, b = img[sw * 256:sw * 256 + 256], img[(sw + 1) * 256:(sw + 2) * 256]
    img[sw * 256:sw * 256 + 256], img[(sw + 1) * 256:(sw + 2) * 256] = b, a
    open(IMG, "wb").write(img)
    return bytes(img)


stop()
bl = [b for b in blocks(open(IMG, "rb").read()) if b["ok"] and b["kind"] == 1]
flip, sw = bl[10]["i"], bl[40]["i"]
img = damage(flip, sw)
start()
bad_out = os.path.join(tmp, "bad.csv")
rc, _, se = run("download", "-d", "sim:" + NAME, "-o", bad_out, "--erase")
check(rc == 1 and ("block %d" % flip) in se and "CRC-32 mismatch" in se and ("block %d out of order" % (sw + 1)) in se
      and "not erased" in se, "damaged blocks named, --erase refused: %s" % se.strip())
want = image_samples(img, skip=(flip, sw + 1))  # the swapped pair: the one behind in sequence is skipped
got = read_csv(bad_out)
# the CSV is in flash order; the swapped block that is kept comes one place early
got_sorted = sorted(got, key=lambda r: (int(r["session"]), float(r["t"])))
msg = same_rows(got_sorted, sorted(want, key=lambda s: (s["session"], s["t"])))
check(msg == "", "every other block's samples kept: %s" % msg)
rc, so, _ = run("download", "-d", "sim:" + NAME, "--list")
check(rc == 0 and re.search(r"^4 ", so, re.M), "nothing erased:\n%s" % so)

# after a whole verified copy, --erase empties the log
stop()
damage(flip, sw)  # repaired
# a .part file that is not one (another program's, or cut in its header): started over
final = os.path.join(tmp, "final.csv")
open(final + ".part", "wb").write(b"QTDLPRT1" + os.urandom(300))
start()
rc, _, se = run("download", "-d", "sim:" + NAME, "-o", final, "--erase")
check(rc == 0 and "the log is erased" in se, "--erase after a verified copy: %s" % se.strip()[-300:])
fin = read_csv(final)
check([r for r in fin if r["session"] != "5"] == read_csv(ref) and {r["session"] for r in fin} == {"1", "2", "3", "4", "5"},
      "the copy holds every sample: sessions 1-4 as before, and session 5 (the terminal's start and stop)")
rc, so, se = run("download", "-d", "sim:" + NAME, "--list")
check(rc == 0 and "the log is empty" in se, "afterwards the log is empty: %s" % se)
stop()
check(image_samples(open(IMG, "rb").read()) == [], "the flash holds no block")

# power cuts in sessions of 100,000 samples: at a random flash operation the board dies; every
# block written before the cut downloads intact (= the live stream up to the cut), and after
# the next power-up the board logs on
import random
rng = random.Random(24)
for trial in range(2):
    os.remove(IMG) if os.path.exists(IMG) else None
    cut = rng.randrange(50, 100000 // 17)  # a block program of the session (an erased flash needs no erase)
    start("400", "--power-cut-at", str(cut))
    live = os.path.join(tmp, "cut%d.csv" % trial)
    rc, _, se = run("record", "-d", "sim:" + NAME, "-o", os.path.join(tmp, "pc.csv"), "--log", live, "--duration", "1000",
                    timeout=300)
    check(rc == 1 and "went away" in se, "trial %d: the board died at flash operation %d mid-record: %s" % (
        trial, cut, se.strip()[-160:]))
    # what the live link itself lost (a loaded machine: its reports dropped and counted as gaps)
    m_lost = re.search(r"(\d+) samples, (\d+) lost", se)
    live_lost = int(m_lost.group(2)) if m_lost else 0
    time.sleep(0.3)
    run("sim-device", "stop", NAME)
    start("400")
    rc, _, se = run("record", "-d", "sim:" + NAME, "-o", os.path.join(tmp, "pc2.csv"), "--duration", "5")
    check(rc == 0, "trial %d: records after the power-up: %s" % (trial, se.strip()[-160:]))
    out = os.path.join(tmp, "cutdl%d.csv" % trial)
    rc, so, se = run("download", "-d", "sim:" + NAME, "-o", out)
    d = [r for r in read_csv(out) if r["session"] == "1"] if rc == 0 else []
    lv = {r["t"]: r for r in read_csv(live)}  # by device time: seq wraps at 65536 in 100,000 samples
    same = sum(1 for r in d if r["t"] in lv and all(r[k] == lv[r["t"]][k] for k in lv[r["t"]]))
    unseen = sum(1 for r in d if r["t"] not in lv)  # in the log but lost on the live link (counted there)
    # of them, after the live stream's last sample: lost on the link in the last moment before the
    # cut (a report dropped or still queued when the power went), which no later sample could show
    # the tool as a gap; a loaded machine (CI) lags the link by some of a second
    t_live = max((float(t) for t in lv), default=0.0)
    tail = sum(1 for r in d if r["t"] not in lv and float(r["t"]) > t_live)
    t_lo, t_hi = (float(d[0]["t"]), float(d[-1]["t"])) if d else (0, 0)
    have = {r["t"] for r in d}
    missing = sum(1 for t in lv if t_lo <= float(t) <= t_hi and t not in have)
    after = sum(1 for t in lv if float(t) > t_hi)
    print("power cut %d at block %d: %d samples downloaded = the live stream (%d lost on the link, %d of them just before"
          " the cut), %d streamed after the last block kept; %s" % (trial, cut, len(d), unseen, tail, after,
                                                                   "the cut block named" if "bad block" in se and " 0 bad"
                                                                   not in se else "no block left half-written"))
    # lost to the cut: the block being written and the samples not yet in a block (17 each); a
    # downloaded sample the live link lost (and counted) has nothing to be compared with
    check(rc == 0 and len(d) > 17 and same == len(d) - unseen and unseen - tail <= live_lost and tail <= 400 and
          not missing and after <= 2 * 17 + 8,
          "trial %d (cut at block %d): %d samples downloaded, %d = the live stream, %d the live link lost (it counted %d;"
          " %d of them in the last moment, at most 1 s: 400), %d missing, %d streamed after the last block kept: %s" % (
              trial, cut, len(d), same, unseen, live_lost, tail, missing, after, se.strip()[-200:]))
    rc, so, _ = run("download", "-d", "sim:" + NAME, "--list")
    check(re.search(r"^2 ", so, re.M) is not None, "trial %d: the session after the power-up is logged:\n%s" % (trial, so))
    stop()
finish("test_download")
