#!/usr/bin/python3
"""Unpacks the test recordings (tests/data/*/*.csv.xz) into OUT_DIR/<folder>/*.csv, with their
READMEs; files already there and as new as their source are left alone.

usage: unpack.py OUT_DIR
"""
import glob
import lzma
import os
import shutil
import sys

here = os.path.dirname(os.path.abspath(__file__))
out = sys.argv[1]
n = 0
for folder in sorted(d for d in os.listdir(here) if os.path.isdir(os.path.join(here, d))):
    os.makedirs(os.path.join(out, folder), exist_ok=True)
    for src in sorted(glob.glob(os.path.join(here, folder, "*"))):
        name = os.path.basename(src)
        dst = os.path.join(out, folder, name[:-3] if name.endswith(".xz") else name)
        if os.path.exists(dst) and os.path.getmtime(dst) >= os.path.getmtime(src):
            continue
        tmp = dst + ".tmp"
        if name.endswith(".xz"):
            with lzma.open(src) as f, open(tmp, "wb") as g:
                shutil.copyfileobj(f, g)
        else:
            shutil.copyfile(src, tmp)
        os.replace(tmp, dst)
        n += 1
print("test data in %s (%d files unpacked)" % (out, n))
