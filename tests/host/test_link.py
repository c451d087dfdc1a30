#!/usr/bin/python3
"""The tool's byte-stream links (host/link.c) end to end through `qtrack`, against devices
that run the real firmware:

  sim      host <-> simulated board (sim: child process, pipes): ten minutes of 1 kHz
           samples, as fast as the two processes go;
  qemu     host <-> a bare-metal image under qemu-system-arm over a serial port (the
           board's UART on QEMU's pty, serial:/dev/pts/N): ten minutes of 1 kHz samples;
  faults   the same QEMU board behind a relay that can cut or spoil the traffic: a model
           upload killed halfway (SIGKILL, mid-frame) leaves the old model active and the
           next upload works; a report spoiled on the wire is dropped and counted while the
           stream goes on.

Zero lost and zero corrupted is checked against what the device itself computed: the
device writes every output quaternion to a trace file (4 float32 a sample, outside the
link); the log must hold every sample in order (sequence and time step) and each must
equal the device's value to the Q1.14 rounding of the report (half an LSB, 3.05e-5) plus
the log's 5-decimal print (5e-6).

usage: test_link.py QTRACK SIM_BOARD sim|qemu|faults [IMAGE MACHINE]
"""
import csv
import os
import re
import shutil
import select
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
import tty
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, cobs_dec, limit_model, finish  # noqa: E402

QT, BOARD, MODE = sys.argv[1:4]
IMAGE, MACHINE = (sys.argv[4:6] + [None, None])[:2]
tmp = tempfile.mkdtemp(prefix="qtrack-link-")
RATE, MINUTES = 1000, float(os.environ.get("QTRACK_LINK_MINUTES", "10"))  # shorter only by hand
Q_TOL = 0.5 / 16384 + 5e-6 + 1e-7
ID_MODEL, OP_CHUNK = 0x23, 2


def read_log(path):
    with open(path) as f:
        r = csv.reader(f)
        head = next(r)
        check(head[:9] == "t,seq,qw,qx,qy,qz,inside,margin_deg,flags".split(","), "log header: %s" % head)
        return [row for row in r]


def read_trace(path):
    """float32 w x y z a sample, or Q1.30 int32 from the fixed-point image (the micro:bit)."""
    b = open(path, "rb").read()
    if MACHINE == "microbit":
        return [v / 2.0 ** 30 for v in struct.unpack("<%di" % (len(b) // 4), b)]
    return struct.unpack("<%df" % (len(b) // 4), b)


def summary(err):
    m = re.search(r"(\d+) samples, (\d+) lost, (\d+) rejected reports", err)
    check(m is not None, "the tool prints its summary: %s" % err[-400:])
    return tuple(int(x) for x in m.groups()) if m else (0, -1, -1)


def check_complete(name, rows, trace, want_n):
    """Every sample, in order, equal to the device's own output."""
    check(len(rows) >= want_n, "%s: %d samples logged, want >= %d" % (name, len(rows), want_n))
    seq_bad = t_bad = q_bad = 0
    worst = 0.0
    for i, row in enumerate(rows):
        if int(row[1]) != i % 65536:
            seq_bad += 1
        if abs(float(row[0]) - i / RATE) > 2e-6:
            t_bad += 1
        if 4 * i + 4 <= len(trace):
            for k in range(4):
                d = abs(float(row[2 + k]) - trace[4 * i + k])
                worst = max(worst, d)
                if d > Q_TOL:
                    q_bad += 1
    check(len(trace) // 4 >= len(rows), "%s: the trace holds every logged sample (%d / %d)" %
          (name, len(trace) // 4, len(rows)))
    check(seq_bad == 0 and t_bad == 0, "%s: sequence and time in order (%d, %d off)" % (name, seq_bad, t_bad))
    check(q_bad == 0, "%s: %d quaternion components differ from the device's beyond %.2e" % (name, q_bad, Q_TOL))
    print("%s: %d samples (%.3f s of device time), sequence and time step exact, worst |log - device| %.2e "
          "(bound %.2e)" % (name, len(rows), float(rows[-1][0]) if rows else 0, worst, Q_TOL))


def start_qemu(imu, trace):
    """The image in live mode (host frames on the UART); returns (process, pty path)."""
    qemu = shutil.which("qemu-system-arm")
    if not qemu or not IMAGE or not os.path.exists(IMAGE):
        print("FAIL: need %s (make boards; make test does it) and qemu-system-arm (tools/deps.sh test)" % IMAGE)
        sys.exit(1)
    q = subprocess.Popen([qemu, "-M", MACHINE, "-display", "none", "-monitor", "none", "-serial", "pty",
                          "-semihosting-config", "enable=on,target=native,arg=qtrack,arg=%s,arg=uart,arg=%s" %
                          (imu, trace), "-kernel", IMAGE], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    line = b""
    t0 = time.time()
    while time.time() - t0 < 30:
        line = q.stdout.readline()
        m = re.search(rb"(/dev/pts/\d+)", line)
        if m:
            return q, m.group(1).decode()
        if not line and q.poll() is not None:
            break
    check(False, "QEMU names its pty: %r" % line)
    finish("test_link")


def record_imu(path, seconds, rate, scenario="shoulder"):
    p = subprocess.run([BOARD, scenario, "--rate", str(rate), "--duration", str(seconds), "--imu-out", path],
                       stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, timeout=600)
    check(p.returncode == 0, "recording the IMU samples: %s" % p.stderr)


def ten_minutes(uri, trace_path, wait_device=None):
    log = os.path.join(tmp, "log.csv")
    t0 = time.time()
    p = subprocess.run([QT, "stream", "-d", uri, "--duration", str(int(60 * MINUTES)), "-o", log], capture_output=True,
                       text=True, timeout=1800)
    wall = time.time() - t0
    check(p.returncode == 0, "stream over %s: exit %d %s" % (uri, p.returncode, p.stderr[-400:]))
    n, lost, bad = summary(p.stderr)
    check(lost == 0 and bad == 0, "%s: %d lost, %d rejected" % (uri, lost, bad))
    if wait_device:
        wait_device()
    rows = read_log(log)
    check(n == len(rows), "the summary counts what the log holds (%d / %d)" % (n, len(rows)))
    check_complete(MODE, rows, read_trace(trace_path), int(60 * MINUTES * RATE) + 1)
    print("%s: %d samples in %.1f s of wall time (%.1f x real time), %d lost, %d rejected" %
          (MODE, n, wall, n / RATE / wall, lost, bad))


if MODE == "sim":
    tr = os.path.join(tmp, "trace.bin")
    ten_minutes("sim:shoulder,--rate=%d,--duration=%g,--trace=%s" % (RATE, 60 * MINUTES + 0.5, tr), tr)

elif MODE == "qemu":
    imu, tr = os.path.join(tmp, "imu.bin"), os.path.join(tmp, "trace.bin")
    record_imu(imu, 60 * MINUTES + 0.5, RATE)
    q, pty = start_qemu(imu, tr)
    # the cable plugged in before the tool starts; QEMU passes the board's bytes on once it has
    # noticed a listener, which the board's idle delimiters show
    cable = os.open(pty, os.O_RDWR | os.O_NOCTTY)
    tty.setraw(cable)
    t0 = time.time()
    while time.time() - t0 < 60 and b"\x00" not in (os.read(cable, 64) if select.select([cable], [], [], 1)[0] else b""):
        pass
    check(time.time() - t0 < 60, "the board's idle delimiters arrive")

    def wait_qemu():  # the device runs to the end of its recording, then closes the trace
        out = q.communicate(timeout=300)[0].decode()
        check(q.returncode == 0, "QEMU exit %d: %s" % (q.returncode, out))
        print(out.strip().splitlines()[-1])
    ten_minutes("serial:" + pty, tr, wait_qemu)

elif MODE == "faults":
    class Relay:
        """tool <-> relay pty | relay <-> QEMU's pty. Passes whole frames host -> device (so
        that the cut lands where asked), bytes device -> tool while a tool is attached (none
        attached: the device's bytes are dropped, as a UART with nobody listening)."""

        def __init__(self, dev_path):
            self.dev = os.open(dev_path, os.O_RDWR | os.O_NOCTTY)
            tty.setraw(self.dev)
            self.m, self.s = os.openpty()
            tty.setraw(self.s)
            os.set_blocking(self.m, False)
            self.path = os.ttyname(self.s)
            self.tool = None
            self.cut_after = None  # model chunks to pass before the tool is killed
            self.chunks = 0
            self.spoil = set()  # (frame since attach, byte in frame) to spoil, device -> tool
            self.frames_out = 0
            self.spoiled = 0
            self.lock = threading.Lock()
            self.alive = True
            threading.Thread(target=self.up, daemon=True).start()
            threading.Thread(target=self.down, daemon=True).start()

        def up(self):  # tool -> device
            buf = b""
            while self.alive:
                if not select.select([self.m], [], [], 0.05)[0]:
                    continue
                try:
                    b = os.read(self.m, 4096)
                except OSError:
                    time.sleep(0.01)
                    continue
                buf += b
                while b"\x00" in buf:
                    f, buf = buf.split(b"\x00", 1)
                    out = f + b"\x00"
                    with self.lock:
                        if self.tool is None:
                            continue
                        d = cobs_dec(f) if f else b""
                        if d and len(d) >= 3 and d[0] == 0x02 and d[1] == ID_MODEL and d[2] == OP_CHUNK:
                            self.chunks += 1
                            if self.cut_after is not None and self.chunks > self.cut_after:
                                # the tool dies in the middle of sending this frame
                                out = f[:len(f) // 2]
                                os.kill(self.tool.pid, signal.SIGKILL)
                                self.tool = None
                                buf = b""
                    try:
                        os.write(self.dev, out)
                    except OSError:
                        return  # QEMU exited
                    if not out.endswith(b"\x00"):
                        break

        def down(self):  # device -> tool, only while a tool is attached: otherwise the UART
            pos = 0      # backs up and the device waits (its watchdog is kicked meanwhile)
            while self.alive:
                with self.lock:
                    tool = self.tool
                if tool is None or not select.select([self.dev], [], [], 0.05)[0]:
                    if tool is None:
                        time.sleep(0.005)
                    continue
                try:
                    b = bytearray(os.read(self.dev, 4096))
                except OSError:
                    return  # QEMU exited
                with self.lock:
                    if self.tool is not tool:
                        continue  # the tool left meanwhile: dropped, as on a wire with nobody there
                    for i, c in enumerate(b):
                        if c == 0:
                            # frames are counted by their content: a delimiter right after
                            # another (the board starts a frame with one after a cut, so that
                            # the cut bytes end there) is no frame, and must not take a
                            # spoil's place (a CI run under load spoiled one report, not two)
                            if pos:
                                self.frames_out += 1
                            pos = 0
                            continue
                        # one bit, in frame F at byte P (0: the COBS code byte, which the
                        # framing must catch; further in: the report's CRC must)
                        if (self.frames_out, pos) in self.spoil and c != 0x80:
                            b[i] ^= 0x80
                            self.spoiled += 1
                        pos += 1
                data = bytes(b)  # written without the lock, given up when the tool goes
                while data and self.alive and self.tool is tool:
                    if select.select([], [self.m], [], 0.05)[1]:
                        try:
                            data = data[os.write(self.m, data):]
                        except BlockingIOError:
                            pass

        def run(self, args, **kw):
            """Runs the tool through the relay; returns (returncode, stderr+stdout)."""
            with self.lock:
                self.chunks = self.frames_out = 0
                self.tool = subprocess.Popen([QT, *args, "-d", "serial:" + self.path], stdout=subprocess.PIPE,
                                             stderr=subprocess.PIPE, text=True)
                tool = self.tool
            out, err = tool.communicate(timeout=120)
            with self.lock:
                self.tool = None
                self.cut_after, self.spoil = None, set()
            import termios
            termios.tcflush(self.s, termios.TCIOFLUSH)  # what the dead tool left unread
            return tool.returncode, out + err

    imu, tr = os.path.join(tmp, "imu.bin"), os.path.join(tmp, "trace.bin")
    record_imu(imu, 900, 100)  # 15 minutes at 100 Hz: the device outlives every tool run below
    old = limit_model(QT, tmp)
    open(os.path.join(tmp, "old.qvol"), "wb").write(old)
    sh = os.path.join(tmp, "sh2.csv")
    subprocess.run([QT, "sim", "shoulder", "--seed", "3", "--duration", "120", "--rate", "50", "-o", sh], check=True,
                   capture_output=True)
    new_path = os.path.join(tmp, "new.qvol")
    subprocess.run([QT, "learn", sh, "-o", new_path], check=True, capture_output=True)
    new = open(new_path, "rb").read()
    check(len(new) > 20 * 48, "the new model needs many chunks (%d bytes)" % len(new))
    crc_old, crc_new = zlib.crc32(old), zlib.crc32(new)

    q, pty = start_qemu(imu, tr)
    r = Relay(pty)
    rc, out = r.run(["upload", os.path.join(tmp, "old.qvol")])
    check(rc == 0 and "%08x read back" % crc_old in out, "old model uploaded: %s" % out)

    r.cut_after = 12
    rc, out = r.run(["upload", new_path])
    check(rc == -signal.SIGKILL, "the second upload was killed halfway (exit %s): %s" % (rc, out))
    check(r.chunks == 13, "killed inside chunk 13 of %d (%d)" % ((len(new) + 47) // 48, r.chunks))
    rc, out = r.run(["info"])
    print("after the interrupted upload, qtrack info: " + " | ".join(out.strip().splitlines()))
    check(rc == 0 and "model %d bytes, CRC %08x" % (len(old), crc_old) in out,
          "the old model is still the active one: %s" % out)
    check("an upload is open: 576 of %d bytes received" % len(new) in out, "the device holds 12 chunks: %s" % out)

    # the old model is applied: every sample flagged MODEL, inside as the host's check of the old model says
    log = os.path.join(tmp, "s1.csv")
    rc, out = r.run(["stream", "--duration", "20", "-o", log])
    check(rc == 0, "stream after the cut: %s" % out)
    rows = read_log(log)
    check(len(rows) >= 2000 and all(int(x[8]) & 0x02 for x in rows), "a model is active on every sample (%d)" %
          len(rows))
    poses = os.path.join(tmp, "s1poses.csv")
    with open(poses, "w") as f:
        f.write("t,qw,qx,qy,qz\n")
        for x in rows:
            f.write(",".join(x[:1] + x[2:6]) + "\n")
    chk = os.path.join(tmp, "chk.csv")
    subprocess.run([QT, "check", os.path.join(tmp, "old.qvol"), poses, "-o", chk], check=True, capture_output=True)
    host_in = [(int(a["inside"]), float(a["margin_deg"])) for a in csv.DictReader(open(chk))]
    # the margin (signed degrees to the boundary) is the model's fingerprint: the device's
    # equals the host's check of the old model to the report's 1/64 deg and the log's rounding
    dm = max(abs(float(x[7]) - host_in[i][1]) for i, x in enumerate(rows))
    dis = [i for i, x in enumerate(rows) if int(x[6]) != host_in[i][0] and abs(host_in[i][1]) > 0.05]
    n_out = sum(1 for x in rows if x[6] == "0")
    check(dm <= 0.05, "device margins = the host's check of the old model: worst %.4f deg (bound 0.05)" % dm)
    check(not dis, "device and host agree on inside/outside away from the boundary (%d differ)" % len(dis))
    print("stream after the cut: %d samples, %d outside the old model, margins within %.4f deg of the host's "
          "check of the old model" % (len(rows), n_out, dm))

    rc, out = r.run(["upload", new_path])
    check(rc == 0 and "%08x read back" % crc_new in out, "the next upload works: %s" % out)

    # two reports spoiled on the wire, one in its payload, one in its framing: dropped and
    # counted, the stream goes on
    log = os.path.join(tmp, "s2.csv")
    r.spoil = {(300, 20), (400, 0)}
    rc, out = r.run(["stream", "--duration", "20", "-o", log])
    n, lost, bad = summary(out)
    rows = read_log(log)
    check(rc == 0 and r.spoiled == 2, "stream with spoiled reports ends normally (%d, spoiled %d)" % (rc, r.spoiled))
    # samples a report carries at this rate (docs/protocol.md: a report goes out once its next
    # sample would make its first wait 10 ms, or at 4): at 100 Hz one
    per = min(4, -(-10000 // (1000000 // 100)))
    check(bad == 2 and lost == 2 * per, "both spoiled reports counted, their %d sample(s) each a gap (%d, %d)" %
          (per, bad, lost))
    # in whole microseconds, as the log writes them (two %.6f times subtracted in binary floating
    # point can come out a hair under 20 when the tool, in its own arithmetic, saw exactly 20)
    span_us = round(float(rows[-1][0]) * 1e6) - round(float(rows[0][0]) * 1e6)
    check(span_us >= 20000000 and len(rows) == n, "the stream went on to the end (%d samples, %d us)" % (n, span_us))
    gaps = [i for i in range(1, len(rows)) if (int(rows[i][1]) - int(rows[i - 1][1])) % 65536 != 1]
    check(len(gaps) == 2, "two gaps in the log (%s)" % gaps)
    check(all(int(x[8]) & 0x02 for x in rows), "the new model is active")
    print("spoiled reports: %d samples, %d rejected, %d lost, gaps at rows %s; new model CRC %08x active" %
          (n, bad, lost, gaps, crc_new))
    r.alive = False
    q.send_signal(signal.SIGTERM)
    q.wait(timeout=30)
else:
    print(__doc__)
    sys.exit(2)

shutil.rmtree(tmp, ignore_errors=True)  # the ten-minute recordings are 26 MB
finish("test_link " + MODE)
