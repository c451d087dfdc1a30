#!/usr/bin/python3
"""The real-kernel tests (ctest -R kernel): Debian's kernel in qemu-system-x86_64 with the
project's programs inside, the real drivers between them (tests/kernel/guest.py boots it).

The guest's hardware: dummy_hcd (a USB device controller and a host controller joined in
one machine), the qtrack gadget made by tools/sbc-gadget.sh through configfs (f_hid: /dev/hidg0
vendor, /dev/hidg1 HID sensor), and a CP2112 USB-HID-to-I2C bridge emulated over /dev/uhid
(cp2112_emu) with an MPU-6050 register model behind it fed by `qtrack sim`; hid-cp2112 turns
it into a real /dev/i2c-N and gpiochip. qtrack-sbc runs as the device (IMU on that adapter,
LED and button on those lines), the qtrack host tool as the host over hidraw, the HID sensor
stack (hid-sensor-hub, hid-sensor-rotation) binds the sensor interface to IIO.

usage: test_kernel.py WHICH SERIES --build BUILD --qtrack Q --sbc S --emu E --gadget G
  WHICH: usb (qtrack list/info/upload/tare/stream/record over hidraw), iio (the orientation
  sensor in IIO), i2c-gpio (the IMU and the GPIO lines through hid-cp2112)
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "host"))
import guest  # noqa: E402
from testlib import check, finish  # noqa: E402

MODULES = ["dummy_hcd", "libcomposite", "usb_f_hid", "usbhid", "hid_generic", "uhid", "hid_cp2112", "i2c_dev",
           "hid_sensor_hub", "hid_sensor_rotation"]

# the guest side common to every test: the bridge, the gadget, the device program
PRELUDE = r"""
fail() { echo "QTK fail $*"; exit 1; }
cp2112_emu --csv /data/imu.csv --ctl /tmp/button {emu_opts} > /tmp/emu.log 2>&1 &
EMU=$!
for i in $(seq 50); do
  for d in /sys/bus/i2c/devices/i2c-*; do grep -q CP2112 $d/name 2>/dev/null && I2C=/dev/$(basename $d); done
  [ -n "$I2C" ] && [ -e "$I2C" ] && break; sleep 0.1
done
[ -n "$I2C" ] || { cat /tmp/emu.log; fail no CP2112 adapter; }
echo "QTK i2c $I2C $(cat /sys/bus/i2c/devices/$(basename $I2C)/name | tr ' ' _)"
echo "QTK gpiochip $(for c in /sys/bus/gpio/devices/gpiochip*; do cat $c/../label 2>/dev/null || basename $c; done | tr '\n' ' ')"
cat > /etc/qtrack.conf <<EOF
i2c = $I2C
imu = mpu6050
rate = {rate}
mode = 6d
gpiochip = cp2112_gpio
drdy = {drdy}
led = 1
button = 2
model = /var/lib/qtrack/model.qvol
realtime = 0
EOF
sh /bin/sbc-gadget.sh up --sbc /bin/qtrack-sbc || fail gadget
qtrack-sbc -c /etc/qtrack.conf > /tmp/sbc.log 2>&1 &
SBC=$!
for i in $(seq 50); do ls /dev/hidraw* >/dev/null 2>&1 && [ $(ls /dev/hidraw* | wc -l) -ge 3 ] && break; sleep 0.1; done
echo "QTK hidraw $(ls /dev/hidraw* | tr '\n' ' ')"
echo "QTK sbc-start $(head -c 300 /tmp/sbc.log | tr '\n' '|')"
"""

EPILOGUE = r"""
kill $SBC; wait $SBC; echo "QTK sbc-exit $? $(tail -n 2 /tmp/sbc.log | tr '\n' '|')"
kill $EMU; wait $EMU; grep QTK /tmp/emu.log
"""


def explore(a):
    return ("T0=$(cut -d' ' -f1 /proc/uptime); qtrack stream --duration 10 -o /tmp/s.csv 2>&1 | tail -c 400; "
            "echo QTK wall $T0 $(cut -d' ' -f1 /proc/uptime); wc -l /tmp/s.csv; ls /sys/bus/iio/devices/; "
            "cat /sys/bus/iio/devices/*/name; qtrack info | tail -3\n")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("which")
    ap.add_argument("series")
    ap.add_argument("--build", required=True)
    ap.add_argument("--qtrack", required=True)
    ap.add_argument("--sbc", required=True)
    ap.add_argument("--emu", required=True)
    ap.add_argument("--gadget", required=True)
    ap.add_argument("--rate", type=int, default=200)
    ap.add_argument("--minutes", type=float, default=10)
    a = ap.parse_args()
    vml, moddir, ver = guest.fetch(a.series, a.build)
    work = tempfile.mkdtemp(prefix="qtrack-kernel-")
    csv = os.path.join(work, "imu.csv")
    subprocess.run([a.qtrack, "sim", "shoulder", "--rate", str(a.rate), "--duration", "30", "--noise", "mpu6050",
                    "-o", csv], check=True)
    body = {"explore": explore}[a.which](a)
    script = PRELUDE.replace("{emu_opts}", "--loop").replace("{rate}", str(a.rate)).replace("{drdy}", "-1") + body + EPILOGUE
    rd = os.path.join(work, "initrd.cpio")
    guest.initramfs(rd, a.build, moddir, MODULES, {"qtrack": a.qtrack, "qtrack-sbc": a.sbc, "cp2112_emu": a.emu},
                    {"data/imu.csv": csv, "bin/sbc-gadget.sh": a.gadget}, script)
    marked, end, rc, wall = guest.run(vml, rd, 300)
    print(open(rd + ".console", errors="replace").read()[-6000:])
    for ln in marked:
        print("  " + ln)
    check(end and rc == 0, "the guest reached its end (rc %s) in %.1f s" % (rc, wall))
    finish("kernel_" + a.which + "_" + a.series)


if __name__ == "__main__":
    main()
