#!/usr/bin/python3
"""The HID report descriptors of `qtrack descriptor`, parsed by an HID parser written here
from the item rules of HID 1.11 section 6.2.2 (short items, global state with push/pop,
local usages, main items), and compared with the reports include/qtrack/proto.h declares
and with what Linux's hid-sensor-hub / hid-sensor-rotation need.

usage: test_descriptor.py QTRACK PROTO_H
"""
import re
import subprocess
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from testlib import check, finish  # noqa: E402

QT, PROTO_H = sys.argv[1], sys.argv[2]



def descriptors():
    out = subprocess.run([QT, "descriptor"], capture_output=True, text=True, check=True).stdout
    blocks, cur = [], None
    for line in out.splitlines():
        if "report descriptor" in line:
            cur = []
            blocks.append(cur)
        elif cur is not None and re.fullmatch(r"([0-9a-f]{2} ?)+", line.strip()):
            cur.extend(int(b, 16) for b in line.split())
    return [bytes(b) for b in blocks]


def parse(d):
    """Returns (reports, collections): reports[(kind, id)] = list of fields; a field is a
    dict with usages, size, count, flags, lmin, lmax, uexp; collections = list of
    (type, usage) in order."""
    g = {"page": 0, "lmin": 0, "lmax": 0, "size": 0, "count": 0, "id": 0, "uexp": 0}
    stack, usages, reports, colls, depth, i = [], [], {}, [], 0, 0
    while i < len(d):
        pre = d[i]
        if pre == 0xFE:
            raise ValueError("long item at %d" % i)
        size = [0, 1, 2, 4][pre & 3]
        typ, tag = (pre >> 2) & 3, pre >> 4
        if i + 1 + size > len(d):
            raise ValueError("truncated item at %d" % i)
        raw = int.from_bytes(d[i + 1:i + 1 + size], "little")
        sval = int.from_bytes(d[i + 1:i + 1 + size], "little", signed=True) if size else 0
        i += 1 + size
        if typ == 1:  # global
            if tag == 0: g["page"] = raw
            elif tag == 1: g["lmin"] = sval
            elif tag == 2: g["lmax"] = sval if size < 4 and sval >= 0 or size == 4 else raw
            elif tag == 5: g["uexp"] = raw - 16 if raw & 8 else raw
            elif tag == 7: g["size"] = raw
            elif tag == 8: g["id"] = raw
            elif tag == 9: g["count"] = raw
            elif tag == 10: stack.append(dict(g))
            elif tag == 11: g = stack.pop()
            elif tag in (3, 4, 6): pass
            else: raise ValueError("unknown global tag %d" % tag)
        elif typ == 2:  # local
            if tag == 0:
                usages.append(raw if size == 4 else (g["page"] << 16) | raw)
            elif tag in (1, 2):
                raise ValueError("usage ranges not expected here")
            else:
                raise ValueError("unknown local tag %d" % tag)
        elif typ == 0:  # main
            if tag in (8, 9, 11):
                kind = {8: "input", 9: "output", 11: "feature"}[tag]
                reports.setdefault((kind, g["id"]), []).append(dict(
                    usages=list(usages), size=g["size"], count=g["count"], flags=raw, lmin=g["lmin"],
                    lmax=g["lmax"], uexp=g["uexp"]))
            elif tag == 10:
                colls.append((raw, usages[0] if usages else None, depth))
                depth += 1
            elif tag == 12:
                depth -= 1
                if depth < 0:
                    raise ValueError("End Collection without Collection")
            else:
                raise ValueError("unknown main tag %d" % tag)
            usages = []
        else:
            raise ValueError("reserved item type")
    if depth != 0:
        raise ValueError("unbalanced collections")
    return reports, colls


def bits(fields):
    return sum(f["size"] * f["count"] for f in fields)


hdr = open(PROTO_H).read()
ids = {m.group(1): int(m.group(2), 16) for m in re.finditer(r"QT_PROTO_ID_(\w+) = 0x([0-9A-Fa-f]+)", hdr)}
report_len = int(re.search(r"#define QT_PROTO_REPORT_LEN (\d+)", hdr).group(1))
sens_in = int(re.search(r"#define QT_PROTO_SENSOR_INPUT_LEN (\d+)", hdr).group(1))
sens_feat = int(re.search(r"#define QT_PROTO_SENSOR_FEATURE_LEN (\d+)", hdr).group(1))
sens_fid = int(re.search(r"#define QT_PROTO_SENSOR_FEATURE_ID (\d+)", hdr).group(1))
sens_iid = int(re.search(r"#define QT_PROTO_SENSOR_INPUT_ID (\d+)", hdr).group(1))
sens_min = int(re.search(r"#define QT_PROTO_SENSOR_MIN_INTERVAL_MS (\d+)", hdr).group(1))
check(set(ids) == {"SAMPLES", "RAW", "SEGMENTS", "INFO", "CONFIG", "TARE", "MODEL", "RECORD", "STATUS", "BOOT", "CALIB", "LOG"},
      "ids %s" % ids)

vendor, sensor = descriptors()

# --- interface 0: vendor reports, exactly those of proto.h, each a full 64-byte report ---
rep, colls = parse(vendor)
check(colls[0][0] == 1 and colls[0][1] == 0xFF000001, "vendor application collection: %s" % colls)
want = {("input", ids["SAMPLES"]), ("input", ids["RAW"]), ("input", ids["SEGMENTS"])} | {("feature", ids[k]) for k in
                                                             ["INFO", "CONFIG", "TARE", "MODEL", "RECORD", "STATUS", "BOOT",
                                                              "CALIB", "LOG"]}
check(set(rep) == want, "vendor reports %s vs proto.h %s" % (sorted(rep), sorted(want)))
for key, fields in rep.items():
    check(bits(fields) == 8 * (report_len - 1), "%s 0x%02x: %d bits, want %d" % (key[0], key[1], bits(fields),
                                                                             8 * (report_len - 1)))
    check(all(f["flags"] & 2 for f in fields), "%s: variable fields" % (key,))

# --- interface 1: HID Sensor Device Orientation as hid-sensor-hub and -rotation need ---
rep, colls = parse(sensor)
check(colls[0][0] == 0 and colls[0][1] == 0x0020008A, "physical collection with Device Orientation: %s" % (colls[0],))
# the input and the feature under their own IDs: a gadget's user space learns only the ID of a
# GET_REPORT (Linux f_hid), and a synchronous read of the input must not get the feature
check(sens_fid != sens_iid and set(rep) == {("input", sens_iid), ("feature", sens_fid)}, "sensor reports %s" % sorted(rep))
inp, feat = rep.get(("input", sens_iid), []), rep.get(("feature", sens_fid), [])
check(bits(inp) == 8 * (sens_in - 1) and bits(feat) == 8 * (sens_feat - 1),
      "sensor report lengths %d/%d bits vs proto.h %d/%d bytes" % (bits(inp), bits(feat), sens_in, sens_feat))
quat = [f for f in inp if f["usages"] == [0x00200483]]
check(len(quat) == 1, "one quaternion field (0x200483)")
if quat:
    q = quat[0]
    # hid-sensor-rotation: size of the field / 4 = bytes per component; 32-bit components
    # are copied as they are by every kernel version (16-bit ones only since 5.12)
    check(q["size"] == 32 and q["count"] == 4, "quaternion 4 x 32 bits: %s" % q)
    check(q["uexp"] == -8 and q["lmin"] == -100000000 and q["lmax"] == 100000000, "units of 1e-8: %s" % q)
    check(q["flags"] & 2 and not q["flags"] & 1, "quaternion Data,Var")


def selector(usage, first, n, fields):
    f = [x for x in fields if x["usages"] and x["usages"][0] == first]
    check(len(f) == 1, "selector array for 0x%06x" % usage)
    if f:
        check(f[0]["usages"] == list(range(first, first + n)), "selectors 0x%06x.. (%d)" % (first, n))
        check(f[0]["size"] == 8 and f[0]["count"] == 1 and not f[0]["flags"] & 2, "8-bit array field")
        # 1-based: the HID array rule (value - Logical Minimum = index), and what Linux's
        # hid-sensor code writes (1 + index) whatever the minimum (tests/kernel)
        check(f[0]["lmin"] == 1 and f[0]["lmax"] == n, "logical range 1..%d" % n)


# the properties hid_sensor_parse_common_attributes reads: reporting state, power state
# (it fails the probe unless power state can be read back), report interval
selector(0x200316, 0x200840, 6, feat)
selector(0x200319, 0x200850, 6, feat)
ri = [f for f in feat if f["usages"] == [0x0020030E]]
check(len(ri) == 1 and ri[0]["size"] == 32 and ri[0]["flags"] & 2, "report interval: 32-bit variable feature")
# Windows' sensor class driver: sensor state as a feature too, minimum report interval, change
# sensitivity of the data field (modifier 0x1000), and the sensor event in the input
selector(0x200201, 0x200800, 7, feat)
mi = [f for f in feat if f["usages"] == [0x00200304]]
check(len(mi) == 1 and mi[0]["size"] == 32 and mi[0]["flags"] & 1, "minimum report interval: 32-bit constant feature")
cs = [f for f in feat if f["usages"] == [0x00201483]]
check(len(cs) == 1 and cs[0]["size"] == 16 and cs[0]["uexp"] == -4 and cs[0]["lmax"] == 10000,
      "quaternion change sensitivity (absolute): 16 bits of 1e-4 up to 1: %s" % cs)
selector(0x200201, 0x200800, 7, inp)
selector(0x200202, 0x200210, 6, inp)
check(sens_min == 4, "minimum interval = the endpoint's 4 ms")
# a sensor collection must be a physical collection (hid-core assigns HID_GROUP_SENSOR_HUB)
check(all(c[0] in (0, 2) for c in colls), "only physical/logical collections on interface 1")

finish("test_descriptor")
