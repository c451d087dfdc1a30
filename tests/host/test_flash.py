#!/usr/bin/python3
"""qtrack flash (host/cmd_flash.c) against a stand-in for dfu-util that logs what it is asked
and keeps what it is given: the Black Pill image goes in two pieces, sector 0 to 0x08000000 and
the rest from sector 3 (0x0800C000, with :leave), so the model store in sectors 1-2 is never
written; a running device is asked to start its bootloader first (the simulated board reports
the request); dfu-util missing, a file that is not an image, and no device at all each get a
clear message and a non-zero exit.

usage: test_flash.py QTRACK IMAGE.bin
"""
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, finish  # noqa: E402

QT, IMAGE = sys.argv[1:3]
if not os.path.exists(IMAGE):
    print("FAIL: need %s (make boards; make test builds it)" % IMAGE)
    sys.exit(1)
tmp = tempfile.mkdtemp(prefix="qtrack-flash-")
fake = os.path.join(tmp, "dfu-util")
with open(fake, "w") as f:
    f.write("""#!/usr/bin/python3
import os, shutil, sys
d = os.path.dirname(os.path.abspath(__file__))
a = sys.argv[1:]
open(os.path.join(d, "calls.txt"), "a").write(" ".join(a) + "\\n")
if a == ["--version"]:
    print("dfu-util 0.11 (stand-in)"); sys.exit(0)
if a == ["-l"]:
    n = int(open(os.path.join(d, "probes")).read()) if os.path.exists(os.path.join(d, "probes")) else 0
    open(os.path.join(d, "probes"), "w").write(str(n + 1))
    appear = int(open(os.path.join(d, "appear_after")).read())
    if n >= appear:
        print('Found DFU: [0483:df11] ver=2200, devnum=7, cfg=1, intf=0, path="1-1", alt=0, '
              'name="@Internal Flash  /0x08000000/04*016Kg,01*064Kg,03*128Kg", serial="3591356E3332"')
    sys.exit(0)
s = a[a.index("-s") + 1]
shutil.copy(a[a.index("-D") + 1], os.path.join(d, "got-" + s.replace(":", "-")))
sys.exit(0)
""")
os.chmod(fake, 0o755)


def reset(appear_after):
    for n in ("calls.txt", "probes"):
        if os.path.exists(os.path.join(tmp, n)):
            os.remove(os.path.join(tmp, n))
    open(os.path.join(tmp, "appear_after"), "w").write(str(appear_after))


def flash(*args):
    p = subprocess.run([QT, "flash", *args], capture_output=True, text=True, timeout=60)
    return p.returncode, p.stdout + p.stderr


img = open(IMAGE, "rb").read()
print("image %s: %d bytes" % (IMAGE, len(img)))

# a DFU device already there: two downloads, the store skipped
reset(0)
rc, out = flash(IMAGE, "--dfu-util", fake)
calls = open(os.path.join(tmp, "calls.txt")).read().splitlines()
downloads = [c for c in calls if "-D" in c]
check(rc == 0, "flash with the bootloader present: %d %s" % (rc, out))
check(len(downloads) == 2 and "-d 0483:df11 -a 0 -s 0x08000000 -D" in downloads[0] and
      "-s 0x0800c000:leave -D" in downloads[1], "two downloads, the last leaves DFU: %s" % downloads)
g0 = open(os.path.join(tmp, "got-0x08000000"), "rb").read()
g1 = open(os.path.join(tmp, "got-0x0800c000-leave"), "rb").read()
check(g0 == img[:0x4000] and g1 == img[0xC000:], "the pieces are the image's sector 0 and its bytes from 0xC000 on "
      "(%d + %d of %d)" % (len(g0), len(g1), len(img)))
check(set(img[0x4000:0xC000]) <= {0xFF}, "the image leaves the store sectors erased (0xFF)")

# a running device asked to start its bootloader; the DFU device shows up three probes later
reset(3)
rc, out = flash(IMAGE, "--dfu-util", fake, "-d", "sim:shoulder,--start-paused")
check(rc == 0 and "asked sim:shoulder,--start-paused to start its bootloader" in out, "BOOT sent: %s" % out)
check("bootloader requested" in out, "the device took the BOOT report: %s" % out)
probes = int(open(os.path.join(tmp, "probes")).read())
check(probes == 4, "waited for the DFU device: %d probes" % probes)

# no DFU device and nothing to ask
reset(99)
rc, out = flash(IMAGE, "--dfu-util", fake, "-d", "serial:/nonexistent/tty")
check(rc == 1 and "BOOT0" in out, "no device: says how to enter DFU by hand: %s" % out)
# dfu-util missing
rc, out = flash(IMAGE, "--dfu-util", os.path.join(tmp, "no-such-dfu-util"))
check(rc == 1 and "apt-get install dfu-util" in out, "dfu-util missing: %s" % out)
# not an image
junk = os.path.join(tmp, "junk.bin")
open(junk, "wb").write(bytes(range(256)) * 300)
rc, out = flash(junk, "--dfu-util", fake)
check(rc == 2 and "not a Black Pill image" in out, "junk refused: %s" % out)
rc, out = flash(os.path.join(tmp, "missing.bin"), "--dfu-util", fake)
check(rc == 2 and "missing.bin" in out, "missing file: %s" % out)
rc, out = flash("--help")
check(rc == 0 and "dfu-util" in out and "BOOT0" in out, "--help")
finish("test_flash")
