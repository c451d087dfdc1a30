#!/usr/bin/python3
"""make bench: prints the project's accuracy and cost figures.

- Tait integrator accuracy (bench_tait): spin, coning drift against theory, one hour of
  fixed point against double.
- Instructions per update of every scheme in float, double and Q1.30 fixed point, counted
  by valgrind's callgrind (repeatable, unlike timings on a shared machine): the counts of
  bench_loop() for N and 2N updates are subtracted, so setup cost drops out.
- Size of the portable core for Cortex-M0 and Cortex-M4F (arm-none-eabi-size).
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile

METHODS = ["first", "rk4", "exp", "coning2", "coning3"]
PRECS = ["float", "double", "fixed"]


def callgrind_ir(exe, args):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "cg.out")
        subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=" + out, "--collect-atstart=no",
                        "--toggle-collect=bench_loop", exe] + args, check=True, capture_output=True)
        with open(out) as f:
            for line in f:
                m = re.match(r"(summary|totals):\s+(\d+)", line)
                if m:
                    return int(m.group(2))
    raise RuntimeError("no totals in callgrind output")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default="build/host")
    a = ap.parse_args()
    bench = os.path.join(a.build, "tests", "bench")

    print("== Tait integrator accuracy ==")
    sys.stdout.flush()
    subprocess.run([os.path.join(bench, "bench_tait")], check=True)

    print("\n== Instructions per update (x86-64 host, callgrind; gcc -O2) ==")
    print("  %-8s %10s %10s %10s" % ("scheme", *PRECS))
    n = 2000
    for m in METHODS:
        row = []
        for p in PRECS:
            if p == "fixed" and m == "rk4":
                row.append("-")
                continue
            exe = os.path.join(bench, "bench_cost")
            c1 = callgrind_ir(exe, [m, p, str(n)])
            c2 = callgrind_ir(exe, [m, p, str(2 * n)])
            row.append("%.0f" % ((c2 - c1) / n))
        print("  %-8s %10s %10s %10s" % (m, *row))

    print("\n== Portable core size (arm-none-eabi-size, MinSizeRel) ==")
    for preset in ["core-m0", "core-m4f"]:
        lib = os.path.join("build", preset, "firmware", "core", "libqtrack_core.a")
        img = os.path.join("build", preset, "tests", "cross", "fixonly")
        if not os.path.exists(lib):
            print("  %s: not built" % preset)
            continue
        out = subprocess.run(["arm-none-eabi-size", "-t", lib], capture_output=True, text=True, check=True).stdout
        tot = out.strip().splitlines()[-1].split()
        print("  %-9s core library: text %s data %s bss %s bytes" % (preset, tot[0], tot[1], tot[2]))
        if os.path.exists(img):
            o = subprocess.run(["arm-none-eabi-size", img], capture_output=True, text=True, check=True).stdout
            v = o.strip().splitlines()[-1].split()
            print("  %-9s fixed-point-only image (no libc/libm): text %s data %s bss %s" % ("", v[0], v[1], v[2]))


if __name__ == "__main__":
    main()
