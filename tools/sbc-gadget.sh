#!/bin/sh
# Make (up) or remove (down) the qtrack USB HID gadget through configfs: VID:PID 1209:0001,
# two HID functions — hid.usb0 with qtrack's vendor report descriptor (/dev/hidg0, 64-byte
# reports, no OUT endpoint: SET_REPORTs arrive on the control pipe) and hid.usb1 with the HID
# Sensor Device Orientation descriptor (/dev/hidg1) — then bind the first UDC.
# usage: sbc-gadget.sh up|down [--configfs DIR] [--udc-dir DIR] [--sbc PATH]
#   --configfs DIR   where configfs is mounted (default /sys/kernel/config)
#   --udc-dir DIR    where the UDCs are listed (default /sys/class/udc)
#   --sbc PATH       qtrack-sbc, which prints the report descriptors (default: next to this
#                    script's install prefix, else on PATH)
# docs/boards/sbc.md. Needs root (configfs) and the dwc2 overlay + libcomposite.
set -eu

cmd=${1:-}
[ $# -gt 0 ] && shift
CFS=/sys/kernel/config
UDCDIR=/sys/class/udc
SBC=
while [ $# -gt 0 ]; do
  case "$1" in
    --configfs) CFS=$2; shift 2 ;;
    --udc-dir) UDCDIR=$2; shift 2 ;;
    --sbc) SBC=$2; shift 2 ;;
    *) echo "sbc-gadget.sh: unexpected '$1'" >&2; exit 2 ;;
  esac
done
if [ -z "$SBC" ]; then
  here=$(dirname "$0")
  if [ -x "$here/../../bin/qtrack-sbc" ]; then SBC="$here/../../bin/qtrack-sbc"; else SBC=qtrack-sbc; fi
fi
G=$CFS/usb_gadget/qtrack

serial() {
  if [ -r /proc/device-tree/serial-number ]; then tr -d '\000' < /proc/device-tree/serial-number
  elif [ -r /etc/machine-id ]; then cut -c1-16 /etc/machine-id
  else echo QTRACK0001; fi
}

func() { # NAME PROTO-FLAVOUR REPORT-LENGTH
  mkdir -p "$G/functions/$1"
  echo 0 > "$G/functions/$1/protocol"
  echo 0 > "$G/functions/$1/subclass"
  echo "$3" > "$G/functions/$1/report_length"
  echo 1 > "$G/functions/$1/no_out_endpoint"
  "$SBC" --print-descriptor "$2" > "$G/functions/$1/report_desc"
  ln -sf "$G/functions/$1" "$G/configs/c.1/"
}

case "$cmd" in
  up)
    if [ "$CFS" = /sys/kernel/config ]; then
      [ "$(id -u)" -eq 0 ] || { echo "sbc-gadget.sh: configfs needs root (sudo)" >&2; exit 1; }
      modprobe libcomposite 2>/dev/null || true
      [ -d "$CFS/usb_gadget" ] || { echo "sbc-gadget.sh: no $CFS/usb_gadget: is configfs mounted and libcomposite loaded?" >&2; exit 1; }
    fi
    udc=$(ls "$UDCDIR" 2>/dev/null | head -n 1)
    [ -n "$udc" ] || { echo "sbc-gadget.sh: no USB device controller in $UDCDIR (dtoverlay=dwc2 in config.txt, and the OTG port: docs/boards/sbc.md)" >&2; exit 1; }
    [ -e "$G/UDC" ] && [ -n "$(cat "$G/UDC" 2>/dev/null)" ] && { echo "sbc-gadget.sh: already up on $(cat "$G/UDC")"; exit 0; }
    mkdir -p "$G/strings/0x409" "$G/configs/c.1/strings/0x409"
    echo 0x1209 > "$G/idVendor"
    echo 0x0001 > "$G/idProduct"
    echo 0x0100 > "$G/bcdDevice"
    echo 0x0200 > "$G/bcdUSB"
    serial > "$G/strings/0x409/serialnumber"
    echo qtrack > "$G/strings/0x409/manufacturer"
    echo "qtrack orientation tracker" > "$G/strings/0x409/product"
    echo "qtrack" > "$G/configs/c.1/strings/0x409/configuration"
    echo 100 > "$G/configs/c.1/MaxPower"
    func hid.usb0 vendor 64
    func hid.usb1 sensor 19
    echo "$udc" > "$G/UDC"
    echo "sbc-gadget.sh: qtrack gadget up on $udc"
    ;;
  down)
    [ -d "$G" ] || exit 0
    echo "" > "$G/UDC" 2>/dev/null || true
    rm -f "$G/configs/c.1/hid.usb0" "$G/configs/c.1/hid.usb1"
    rmdir "$G/configs/c.1/strings/0x409" "$G/configs/c.1" "$G/functions/hid.usb0" "$G/functions/hid.usb1" \
          "$G/strings/0x409" "$G" 2>/dev/null || true
    echo "sbc-gadget.sh: qtrack gadget down"
    ;;
  *) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; [ "$cmd" = -h ] || [ "$cmd" = --help ]; exit $? ;;
esac
