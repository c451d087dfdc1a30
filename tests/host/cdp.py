#!/usr/bin/python3
"""Debian's chromium, headless, driven over the DevTools protocol (python3-websocket): the
layer under the page tests of qtrack view (tests/host/test_view.py, tests/bench)."""
import base64
import json
import os
import shutil
import socket
import subprocess
import tempfile
import time
import urllib.request

import websocket


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def chromium_path():
    for c in ("/usr/bin/chromium", "/usr/bin/chromium-browser"):
        if os.path.exists(c):
            return c
    raise SystemExit("chromium is not installed: apt-get install chromium (tools/deps.sh test)")


class Browser:
    """One headless chromium with one page; call() sends a DevTools command and waits for its answer."""

    def __init__(self, width=1440, height=1000):
        self.port = free_port()
        self.prof = tempfile.mkdtemp(prefix="qtrack-chromium-")
        self.proc = subprocess.Popen(
            [chromium_path(), "--headless=new", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
             "--enable-unsafe-swiftshader", "--remote-debugging-port=%d" % self.port, "--user-data-dir=" + self.prof,
             "--window-size=%d,%d" % (width, height), "--no-first-run", "--disable-extensions",
             "--disable-background-timer-throttling", "--disable-renderer-backgrounding", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        t0 = time.time()
        target = None
        while time.time() - t0 < 30:
            try:
                lst = json.load(urllib.request.urlopen("http://127.0.0.1:%d/json" % self.port, timeout=2))
                target = next(t for t in lst if t.get("type") == "page")
                break
            except Exception:
                time.sleep(0.2)
        if not target:
            self.close()
            raise SystemExit("chromium did not offer its DevTools port")
        self.ws = websocket.create_connection(target["webSocketDebuggerUrl"], timeout=60, suppress_origin=True)
        self.n = 0
        self.events = []
        self.call("Page.enable")
        self.call("Runtime.enable")
        self.call("Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1, mobile=False)

    def call(self, method, **params):
        self.n += 1
        my = self.n
        self.ws.send(json.dumps({"id": my, "method": method, "params": params}))
        while True:
            m = json.loads(self.ws.recv())
            if m.get("id") == my:
                if "error" in m:
                    raise RuntimeError("%s: %s" % (method, m["error"]))
                return m.get("result", {})
            self.events.append(m)

    def eval(self, expr):
        r = self.call("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise RuntimeError("page: %s: %s" % (expr[:60], r["exceptionDetails"].get("text")))
        return r["result"].get("value")

    def goto(self, url):
        self.call("Page.navigate", url=url)

    def wait(self, expr, timeout=30):
        t0 = time.time()
        while time.time() - t0 < timeout:
            try:
                if self.eval(expr):
                    return True
            except RuntimeError:
                pass
            time.sleep(0.1)
        return False

    def screenshot(self, path=None):
        data = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        if path:
            with open(path, "wb") as f:
                f.write(data)
        return data

    def console_errors(self):
        return [e for e in self.events if e.get("method") == "Runtime.exceptionThrown" or
                (e.get("method") == "Runtime.consoleAPICalled" and e["params"].get("type") == "error")]

    def close(self):
        try:
            self.ws.close()
        except Exception:
            pass
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        shutil.rmtree(self.prof, ignore_errors=True)


def png_rgb(data):
    """The pixels of an 8-bit, non-interlaced PNG (what chromium writes) as a numpy array
    (height, width, 3) of uint8: a small decoder, so that the tests need no imaging package."""
    import struct
    import zlib
    import numpy as np
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG")
    pos, idat, w = 8, [], None
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or ctype not in (2, 6) or interlace:
                raise ValueError("PNG depth %d colour type %d interlace %d: not handled" % (depth, ctype, interlace))
            bpp = 4 if ctype == 6 else 3
        elif kind == b"IDAT":
            idat.append(body)
        pos += 12 + n
    raw = zlib.decompress(b"".join(idat))
    stride = w * bpp
    out = np.zeros((h, stride), dtype=np.uint8)
    prev = np.zeros(stride, dtype=np.int32)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = np.frombuffer(raw, dtype=np.uint8, count=stride, offset=y * (stride + 1) + 1).astype(np.int32)
        if f == 0:
            cur = line
        elif f == 1:  # Sub: a running sum per channel
            cur = np.cumsum(line.reshape(w, bpp), axis=0).reshape(-1) % 256
        elif f == 2:
            cur = (line + prev) % 256
        else:
            cur = np.zeros(stride, dtype=np.int32)
            lp = line.tolist()
            pp = prev.tolist()
            cl = [0] * stride
            for i in range(stride):
                a = cl[i - bpp] if i >= bpp else 0
                b = pp[i]
                if f == 3:
                    cl[i] = (lp[i] + ((a + b) >> 1)) & 255
                else:
                    c = pp[i - bpp] if i >= bpp else 0
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    pr = a if pa <= pb and pa <= pc else b if pb <= pc else c
                    cl[i] = (lp[i] + pr) & 255
            cur = np.array(cl, dtype=np.int32)
        out[y] = cur
        prev = cur
    return out.reshape(h, w, bpp)[:, :, :3]


def start_board(board, args, pty, log=None):
    """qtrack-sim-board ARGS as a device that stays up on the pseudo-terminal PTY (--listen), once
    its link exists."""
    p = subprocess.Popen([board, *args, "--listen", pty], stdout=subprocess.DEVNULL,
                         stderr=open(log, "w") if log else subprocess.DEVNULL)
    for _ in range(200):
        if os.path.exists(pty) or p.poll() is not None:
            break
        time.sleep(0.05)
    return p


def start_view(qtrack, args):
    """qtrack view ARGS --no-open on a free port, once it accepts connections: (process, port).
    Its output (stdout and stderr) is the process's stdout."""
    port = free_port()
    p = subprocess.Popen([qtrack, "view", *args, "--no-open", "--port", str(port)], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    for _ in range(200):
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            if p.poll() is not None:
                break
            time.sleep(0.05)
    return p, port
