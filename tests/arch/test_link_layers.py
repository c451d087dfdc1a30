#!/usr/bin/python3
"""The configure-time layer check (cmake/layers.cmake) fails on a forbidden link: configuring
the tree with QTRACK_INJECT_LAYER_VIOLATION (the simulator linked to the CLI library) must
stop with the offending edge named, and the same tree configures cleanly without it.

usage: test_link_layers.py SOURCE_ROOT
"""
import os
import shutil
import subprocess
import sys
import tempfile

src = sys.argv[1]
fails = 0
for inject in (True, False):
    d = tempfile.mkdtemp(prefix="qtrack-layers-")
    p = subprocess.run(["cmake", "-S", src, "-B", d, "-DQTRACK_INJECT_LAYER_VIOLATION=%s" % ("ON" if inject else "OFF")],
                       capture_output=True, text=True)
    out = p.stdout + p.stderr
    shutil.rmtree(d, ignore_errors=True)
    if inject:
        ok = p.returncode != 0 and "layer violation" in out and "qtrack_sim (sim) -> qtrack_host (host)" in out
    else:
        ok = p.returncode == 0 and "all allowed" in out
    print("%s: configure %s the injected link: exit %d" % ("ok" if ok else "FAIL", "with" if inject else "without",
                                                          p.returncode))
    if not ok:
        print(out[-2000:])
        fails += 1
sys.exit(1 if fails else 0)
