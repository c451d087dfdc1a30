#!/usr/bin/python3
"""The Linux board's parts that run without a board: tools/sbc-gadget.sh against a stand-in
configfs tree and UDC list (the attributes the kernel's f_hid and composite gadget read:
IDs, strings, report length, no OUT endpoint, the report descriptors qtrack-sbc prints, the
functions linked into the configuration, the UDC bound; its refusals), and qtrack-sbc's
start-up errors (a bad configuration line, no gadget, no IMU) naming what to do.
The descriptor bytes are checked against the hex that `qtrack descriptor` prints, which
host_descriptor parses independently.

usage: test_sbc.py QTRACK QTRACK_SBC GADGET_SH
"""
import os
import re
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, finish  # noqa: E402

QT, SBC, GADGET = sys.argv[1:4]
tmp = tempfile.mkdtemp(prefix="qtrack-sbc-")
cfs, udc = os.path.join(tmp, "config"), os.path.join(tmp, "udc")
os.makedirs(os.path.join(cfs, "usb_gadget"))


def gadget(*a):
    p = subprocess.run(["sh", GADGET, *a, "--configfs", cfs, "--udc-dir", udc, "--sbc", SBC], capture_output=True,
                       text=True, timeout=30)
    return p.returncode, p.stdout + p.stderr


rc, out = gadget("up")
check(rc == 1 and "dwc2" in out, "no UDC: says to enable dwc2: %s" % out)
os.makedirs(os.path.join(udc, "fe980000.usb"))
rc, out = gadget("up")
check(rc == 0 and "fe980000.usb" in out, "up: %d %s" % (rc, out))
G = os.path.join(cfs, "usb_gadget", "qtrack")


def attr(p):
    return open(os.path.join(G, p), "rb").read()


check(attr("idVendor") == b"0x1209\n" and attr("idProduct") == b"0x0001\n", "IDs 1209:0001")
check(attr("UDC") == b"fe980000.usb\n", "the UDC bound")
check(attr("strings/0x409/product") == b"qtrack orientation tracker\n" and attr("strings/0x409/serialnumber").strip(),
      "strings")
hexes = {}
for iface in (0, 1):
    o = subprocess.run([QT, "descriptor", "--interface", str(iface)], capture_output=True, text=True, check=True).stdout
    rows = [ln for ln in o.splitlines() if re.fullmatch(r"(?:[0-9a-f]{2} ?)+", ln.strip())]
    hexes[iface] = bytes(int(h, 16) for ln in rows for h in ln.split())
for fn, iface, length in (("hid.usb0", 0, b"64\n"), ("hid.usb1", 1, b"19\n")):
    check(attr("functions/%s/report_length" % fn) == length and attr("functions/%s/no_out_endpoint" % fn) == b"1\n",
          "%s: report length %r, no OUT endpoint" % (fn, length))
    d = attr("functions/%s/report_desc" % fn)
    check(d == hexes[iface] and len(d) > 20, "%s: the report descriptor of interface %d (%d bytes, qtrack descriptor "
          "%d)" % (fn, iface, len(d), len(hexes[iface])))
    # and what f_hid and the host's HID drivers key on, read from the bytes (HID 1.11 6.2.2.7,
    # HID Usage Tables: vendor page 0xFF00; Sensors page 0x20, Device Orientation 0x8A):
    # the first item sets the usage page, the last closes the application collection
    want = bytes([0x06, 0x00, 0xFF]) if iface == 0 else bytes([0x05, 0x20])
    check(d.startswith(want) and d.endswith(b"\xc0"), "%s: usage page %s first, End Collection last" %
          (fn, "0xFF00" if iface == 0 else "0x20 (Sensors)"))
    check(os.path.islink(os.path.join(G, "configs/c.1", fn)), "%s linked into configuration 1" % fn)
rc, out = gadget("up")
check(rc == 0 and "already up" in out, "up twice: %s" % out)
rc, out = gadget("down")
check(rc == 0 and attr("UDC").strip() == b"" and not os.path.islink(os.path.join(G, "configs/c.1/hid.usb0")),
      "down: unbound, unlinked: %s" % out)
rc, out = gadget("sideways")
check(rc != 0 and "usage" in out.lower() or "up|down" in out, "an unknown command shows the usage: %s" % out)

# qtrack-sbc start-up
bad = os.path.join(tmp, "bad.conf")
open(bad, "w").write("rate = 200\nled = twenty-seven\n")
p = subprocess.run([SBC, "-c", bad], capture_output=True, text=True, timeout=30)
check(p.returncode == 2 and "bad.conf:2: bad value 'twenty-seven' for led" in p.stderr, "bad conf: %s" % p.stderr)
conf = os.path.join(tmp, "q.conf")
open(conf, "w").write("i2c = %s/no-i2c\nhidg = %s/no-hidg\nrealtime = 0\n" % (tmp, tmp))
p = subprocess.run([SBC, "-c", conf], capture_output=True, text=True, timeout=30)
check(p.returncode == 1 and "no-i2c" in p.stderr and "running without an IMU" in p.stderr and
      "sbc-gadget.sh up" in p.stderr, "no IMU (warning) and no gadget (error): %s" % p.stderr)
p = subprocess.run([SBC, "--help"], capture_output=True, text=True, timeout=30)
check(p.returncode == 0 and "qtrack.conf" in p.stdout, "--help")
finish("test_sbc")
