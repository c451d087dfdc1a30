#!/usr/bin/python3
"""The layering of docs/architecture.md, checked from the sources: every #include "..." of
firmware/, hal/, sim/, host/, boards/ and include/ must name a header of a layer the including
folder may use (the same table as cmake/layers.cmake, which checks the link dependencies at
configure time). A header is found beside the including file first, then anywhere in those
folders (the build's include paths); a header that is not the project's is ignored.

usage: check_layers.py SOURCE_ROOT            check the tree, list every violation (exit 1)
       check_layers.py --self-test            the checker against trees with known violations
"""
import os
import re
import sys
import tempfile

ALLOWED = {
    "include": {"include"},
    "core": {"include", "core"},
    "app": {"include", "app"},
    "hal": {"include", "hal"},
    "sim": {"include", "sim"},
    "hostlib": {"include", "hostlib"},
    "host": {"include", "host", "hostlib", "sim", "hal"},
    "board": {"include", "app", "hal", "board"},
    "simboard": {"include", "app", "hal", "sim", "hostlib", "simboard"},
}
ROOTS = ["include", "firmware", "hal", "sim", "host", "boards"]


def layer(rel):
    rel = rel.replace(os.sep, "/")
    for prefix, name in [("include/", "include"), ("firmware/core/", "core"), ("firmware/app/", "app"),
                         ("hal/", "hal"), ("sim/", "sim"), ("host/lib/", "hostlib"), ("host/", "host"),
                         ("boards/sim/", "simboard"), ("boards/", "board")]:
        if rel.startswith(prefix):
            return name
    return None


def family(rel):
    """boards/<family>/...: a board may include its own family's headers, not another's."""
    p = rel.replace(os.sep, "/").split("/")
    return p[1] if p[0] == "boards" and len(p) > 2 else None


def check(root):
    files, headers = [], {}
    for r in ROOTS:
        for d, _, names in os.walk(os.path.join(root, r)):
            for n in names:
                rel = os.path.relpath(os.path.join(d, n), root)
                if n.endswith((".c", ".h", ".inc")):
                    files.append(rel)
                if n.endswith((".h", ".inc")):
                    headers.setdefault(n, []).append(rel)
    bad, edges = [], 0
    for f in sorted(files):
        src = layer(f)
        for ln, line in enumerate(open(os.path.join(root, f), errors="replace"), 1):
            m = re.match(r'\s*#\s*include\s+"([^"]+)"', line)
            if not m:
                continue
            inc = m.group(1)
            beside = os.path.normpath(os.path.join(os.path.dirname(f), inc))
            if inc.startswith("qtrack/"):
                target = os.path.join("include", inc)
            elif os.path.exists(os.path.join(root, beside)):
                target = beside
            elif os.path.basename(inc) in headers:
                cands = headers[os.path.basename(inc)]
                same = [c for c in cands if family(c) and family(c) == family(f)]
                target = (same or cands)[0]
            else:
                continue
            dst = layer(target)
            edges += 1
            ok = dst in ALLOWED.get(src, set())
            if ok and src == "board" and dst == "board" and family(target) != family(f):
                ok = False
            if not ok:
                bad.append("%s:%d: %s (%s) includes %s (%s)" % (f, ln, f, src, target, dst))
    return bad, edges


def self_test():
    cases = [
        ("sim/sim_x.c", '#include "cmd.h"\n', "host/cmd.h", True),            # simulator -> CLI
        ("host/lib/poses.c", '#include "sim_motion.h"\n', "sim/sim_motion.h", True),  # shared lib -> simulator
        ("hal/store/ramstore.c", '#include "app.h"\n', "firmware/app/app.h", True),  # hal -> app
        ("firmware/core/quat.c", '#include "usbd.h"\n', "hal/usb/usbd.h", True),  # core -> hal
        ("boards/qemu/replay.c", '#include "conf.h"\n', "boards/sbc/conf.h", True),  # another board family
        ("host/learn.c", '#include "qtrack/rng.h"\n', "include/qtrack/rng.h", False),
        ("boards/sim/main.c", '#include "poses.h"\n', "host/lib/poses.h", False),
        ("host/cmd_descriptor.c", '#include "usbd.h"\n', "hal/usb/usbd.h", False),
    ]
    fails = 0
    for src, text, hdr, want_bad in cases:
        with tempfile.TemporaryDirectory() as d:
            for rel, body in [(src, text), (hdr, "/* header */\n")]:
                os.makedirs(os.path.join(d, os.path.dirname(rel)), exist_ok=True)
                open(os.path.join(d, rel), "w").write(body)
            bad, _ = check(d)
            if bool(bad) != want_bad:
                fails += 1
                print("FAIL: %s including %s: %s" % (src, hdr, bad or "not reported"))
    print("check_layers self-test: %d cases, %d failed" % (len(cases), fails))
    return 1 if fails else 0


if __name__ == "__main__":
    if sys.argv[1] == "--self-test":
        sys.exit(self_test())
    bad, edges = check(sys.argv[1])
    for b in bad:
        print(b)
    print("check_layers: %d project includes, %d against the layering" % (edges, len(bad)))
    sys.exit(1 if bad else 0)
