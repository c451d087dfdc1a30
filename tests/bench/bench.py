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


def callgrind_counts(exe, args, fns):
    """Instructions executed inside the functions fns (callees included) in each of the program's
    callgrind dumps, in order: one figure for a program that does not dump, else one per dump (a
    program that dumps after each call it wants counted alone)."""
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "cg.out")
        subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=" + out, "--collect-atstart=no"] +
                       ["--toggle-collect=" + f for f in fns] + [exe] + args, check=True, capture_output=True)
        counts = {}
        for name in os.listdir(d):
            m = re.match(r"cg\.out(?:\.(\d+))?$", name)
            if not m:
                continue
            with open(os.path.join(d, name)) as f:
                for line in f:
                    t = re.match(r"(summary|totals):\s+(\d+)", line)
                    if t:
                        counts[int(m.group(1) or 0)] = int(t.group(2))
                        break
    if len(counts) > 1:
        counts.pop(0, None)  # the dumps, not what was left at the program's end
    if not counts:
        raise RuntimeError("no totals in callgrind output")
    return [counts[k] for k in sorted(counts)]


def callgrind_ir(exe, args, fn="bench_loop"):
    """Instructions executed inside fn (callees included)."""
    return callgrind_counts(exe, args, [fn])[0]


def fusion_sample_cost(bench, mode, rate, n=600, corr_rate=None):
    """One sample of the filter as the firmware runs it, the update and the orientation's
    read-out (bench_fusion's bench_sample; the two calls counted, not the loop around them),
    past the start-up (8 s: the bias's motion update runs from 6 s on): mean and worst over n
    samples (whole correction windows)."""
    fns = (["qt_madgwick_update"] if mode.startswith("madgwick") else  # its read-out is its state (inline)
           ["qt_fusionx_update", "qt_fusionx_quat"] if mode.endswith("x") else ["qt_fusion_update", "qt_fusion_quat"])
    opt = ["--corr-rate", corr_rate] if corr_rate else []
    c = callgrind_counts(os.path.join(bench, "bench_fusion"), opt + [mode, rate, str(int(8 * float(rate))), str(n)], fns)
    return sum(c) / len(c), max(c), c


def eval_scores(build, est, truth, *opts):
    """qtrack eval-orientation's figures (deg): RMSE total, heading, inclination, worst total, worst inclination"""
    o = run_qt(build, "eval-orientation", est, truth, *opts)
    m = re.search(r"RMSE total ([0-9.]+) deg, heading ([0-9.]+) deg, inclination ([0-9.]+) deg", o)
    w = re.search(r"worst total ([0-9.]+) deg, inclination ([0-9.]+)", o)
    return dict(zip(["total", "heading", "incl", "worst", "worst_incl"], map(float, m.groups() + w.groups())))


def filter_broad(build, data, filt, beta="0.041", fuse_opts=()):
    """A filter (qtrack's, or Madgwick's: firmware/core/madgwick.c) on the BROAD trials of tests/data, through
    qtrack fuse (with fuse_opts) and eval-orientation: per mode the trials' average total (offset removed),
    total (kept), inclination, and the worst row's total and inclination."""
    out = {}
    trials = sorted(f for f in os.listdir(data) if f.endswith(".csv"))
    with tempfile.TemporaryDirectory() as tmp:
        for mode in ["6d", "9d"]:
            acc = [0.0, 0.0, 0.0, 0.0, 0.0]
            for t in trials:
                est = os.path.join(tmp, "est.csv")
                run_qt(build, "fuse", os.path.join(data, t), "--filter", filt, *(["--beta", beta] if filt == "madgwick" else []),
                       "--mode", mode, *fuse_opts, "-o", est)
                r = eval_scores(build, est, os.path.join(data, t))
                k = eval_scores(build, est, os.path.join(data, t), "--keep-heading-offset")
                for i, v in enumerate([r["total"], k["total"], r["incl"], r["worst"], r["worst_incl"]]):
                    acc[i] += v / len(trials)
            out[mode] = acc
    return out


def sim_scores(build, rec, est, *fuse_opts):
    """A simulated recording fused (qtrack fuse with fuse_opts) and scored after 10 s with the offset kept (the
    simulator's world is ENU): 9D total and 6D inclination RMSE, deg"""
    fig = []
    for mode, k in [("9d", "total"), ("6d", "incl")]:
        run_qt(build, "fuse", rec, "--mode", mode, *fuse_opts, "-o", est)
        fig.append(eval_scores(build, est, rec, "--from", "10", "--keep-heading-offset")[k])
    return tuple(fig)


def sim_like_for_like(build):
    """Ours and Madgwick's filter on the same simulated recordings (qtrack sim, 10 minutes at 100 Hz, every
    noise profile), both through qtrack fuse and scored by eval-orientation after 10 s: 9D total (the
    simulator's world is ENU: nothing to align, the offset kept) and 6D inclination."""
    print("simulator, like with like (qtrack sim, 10 min at 100 Hz; qtrack fuse, then eval-orientation --from 10\n"
          "  --keep-heading-offset): 9D total / 6D inclination RMSE, deg")
    print("  %-9s %-9s %18s %18s" % ("profile", "scenario", "qtrack", "Madgwick 0.041"))
    with tempfile.TemporaryDirectory() as tmp:
        sim, est = os.path.join(tmp, "sim.csv"), os.path.join(tmp, "est.csv")
        cases = [(p, s, []) for p in ["ideal", "mpu6050", "icm42688", "bmi270", "lsm6dso"] for s in ["random", "shoulder"]]
        # a start in motion, and strong translation throughout (up to 8 and 20 m/s^2 at 0.2-1 Hz)
        cases += [("icm42688", "random", ["--translation", tr]) for tr in ["0.2", "0.5"]]
        for prof, scen, opt in cases:
            run_qt(build, "sim", scen, "--noise", prof, "--duration", "600", "--rate", "100", "--seed", "1", *opt,
                   "-o", sim)
            row = ["%.2f / %.2f" % sim_scores(build, sim, est, "--filter", filt) for filt in ["qtrack", "madgwick"]]
            print("  %-9s %-9s %18s %18s" % (prof, scen + (" " + opt[1] + " m" if opt else ""), *row))


def run_qt(build, *args):
    return subprocess.run([os.path.join(build, "host", "qtrack"), *args], capture_output=True, text=True,
                          check=True).stdout


def fusion(build, bench):
    """Drift correction: BROAD accuracy (when the data is there), the simulator table
    (test_fusion), and instructions per update."""
    print("\n== Drift correction (fusion) ==")
    data = os.path.join(test_data(build), "broad")
    p = subprocess.run(["/usr/bin/python3", os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "host",
                                                           "test_fusion_broad.py"),
                        os.path.join(build, "host", "qtrack"), data], capture_output=True, text=True)
    print("BROAD (9D total / 6D inclination RMSE; the peers as published, over all 39 trials, without our heading\n"
          "  alignment: VQF 1.68 / 0.71, Madgwick 5.48 / 2.84, Fusion 4.98 / 2.69 -- not like with like):")
    for line in p.stdout.splitlines():
        print("  " + line)
    print("Ours and Madgwick's filter on the same two trials, run and scored alike (qtrack fuse [--filter madgwick],\n"
          "  the same alignment by the first row, the same eval-orientation), averages of the two trials:")
    print("  %-34s %10s %12s %15s %15s %15s" % ("filter", "9D total", "offset kept", "6D inclination", "9D worst total",
                                                 "6D worst incl."))
    for filt, beta in [("qtrack", None), ("madgwick", "0.02"), ("madgwick", "0.041"), ("madgwick", "0.1")]:
        r = filter_broad(build, data, filt, beta or "0.041")
        name = "qtrack" if filt == "qtrack" else "Madgwick beta %s%s" % (beta, " (his MARG value)" if beta == "0.041" else "")
        print("  %-34s %10.3f %12.3f %15.3f %15.2f %15.2f" % (name, r["9d"][0], r["9d"][1], r["6d"][2], r["9d"][3], r["6d"][4]))
    sim_like_for_like(build)
    print("simulator, 10-minute runs:")
    p = subprocess.run([os.path.join(build, "tests", "unit", "test_fusion"), "600"], capture_output=True, text=True)
    for line in p.stdout.splitlines()[:-1]:
        print("  " + line)
    print("instructions per sample, the update and the orientation's read-out (x86-64 -O2, callgrind), mean / the\n"
          "dearest sample over 440 samples past the start-up (Madgwick's read-out is its state):")
    print("  %-8s %12s %12s %12s %14s %14s %14s %14s %14s" % ("rate", "gyro", "6d", "9d", "gyro fix", "6d fix", "9d fix",
                                                              "Madgwick 6d", "Madgwick 9d"))
    for rate in ["100", "286", "1000"]:
        row = []
        for mode in ["gyro", "6d", "9d", "gyrox", "6dx", "9dx", "madgwick6d", "madgwick9d"]:
            mean, worst, _ = fusion_sample_cost(bench, mode, rate, 440)
            row.append("%.0f / %d" % (mean, worst))
        print("  %-8s %12s %12s %12s %14s %14s %14s %14s %14s" % (rate + " Hz", *row))
    print("  (Madgwick: firmware/core/madgwick.c, the same samples and boundary; the Cortex-M4F's figures are in the\n"
          "   board table below)")
    print("  (the plain integrator, exp scheme: see the table above)")
    corr_rate_tradeoff(build, bench, data)


def corr_rate_tradeoff(build, bench, data):
    """Why the corrections run at 25 Hz: a sample's cost against the accuracy, at the default correction rate and
    sparser ones (settings corr_rate; a window holds at most 64 samples). The cost (x86-64 callgrind, the update
    and its read-out, mean a sample) falls toward the plain sample's ~208; the accuracy (BROAD's two trials as
    above, the simulator's random motion as above) gets worse."""
    print("the correction rate's trade-off (settings corr_rate; default 25 Hz): x86-64 mean instructions a sample,\n"
          "  6D and 9D at 100 / 286 / 1000 Hz; BROAD averages of the two trials (9D total, offset removed / 6D\n"
          "  inclination); the simulator's random motion, 10 min at 100 Hz (9D total / 6D inclination, as above)")
    print("  %-9s %-16s %-16s %-15s %-15s %-15s" % ("corr_rate", "6D cost", "9D cost", "BROAD", "sim icm42688",
                                                    "sim mpu6050"))
    with tempfile.TemporaryDirectory() as tmp:
        sims = []
        for prof in ["icm42688", "mpu6050"]:
            sims.append(os.path.join(tmp, prof + ".csv"))
            run_qt(build, "sim", "random", "--noise", prof, "--duration", "600", "--rate", "100", "--seed", "1",
                   "-o", sims[-1])
        est, cfg = os.path.join(tmp, "est.csv"), os.path.join(tmp, "settings.txt")
        for cr in ["25", "12.5", "8.33", "5"]:
            with open(cfg, "w") as f:
                f.write("corr_rate %s\n" % cr)
            cost = ["/".join("%.0f" % fusion_sample_cost(bench, mode, rate, 300, cr)[0] for rate in ["100", "286", "1000"])
                    for mode in ["6d", "9d"]]
            b = filter_broad(build, data, "qtrack", fuse_opts=("--settings", cfg))
            sim = ["%.2f / %.2f" % sim_scores(build, rec, est, "--settings", cfg) for rec in sims]
            print("  %-9s %-16s %-16s %-15s %-15s %-15s" % (cr + " Hz", *cost, "%.3f / %.3f" % (b["9d"][0], b["6d"][2]), *sim))
    print("  (a sample's own work is ~208 at any rate; the correction ~2,150 a window in 6D; the 64-sample cap\n"
          "   holds 6D above ~242 at any rate)")


def calibration(build):
    """Each noise profile's orientation error before and after calibration: the shoulder
    scenario, 10 minutes at 100 Hz, fused as the device fuses it (qtrack fuse is the device's
    code, raw logs replay it to the report's resolution: test_calibration)."""
    print("\n== Calibration: shoulder, 10 min at 100 Hz, RMSE deg (worst inclination) ==")
    print("  %-9s %-34s %-22s %-22s" % ("profile", "uncalibrated, moving from t = 0", "5 s rest at power-up",
                                        "+ calibrate-acc"))
    print("  %-9s %-16s %-17s %-22s %-22s" % ("", "whole", "after 60 s", "incl / 9D total", "incl / 9D total"))
    tmp = tempfile.mkdtemp(prefix="qtrack-bench-cal-")

    def score(est, truth, since=0):
        out = run_qt(build, "eval-orientation", est, truth, "--from", str(since))
        m = re.search(r"inclination ([0-9.]+) deg\n", out)
        t = re.search(r"RMSE total ([0-9.]+)", out)
        w = re.search(r"worst total [0-9.]+ deg, inclination ([0-9.]+)", out)
        return "%s / %s (%s)" % (m.group(1)[:4], t.group(1)[:4], w.group(1)[:4])

    for prof in ["mpu6050", "icm42688", "bmi270", "lsm6dso"]:
        cells = []
        for rest in [0, 5]:
            rec = os.path.join(tmp, "s%d.csv" % rest)
            run_qt(build, "sim", "shoulder", "--noise", prof, "--duration", "600", "--rate", "100",
                   "--rest-start", str(rest), "-o", rec)
            est = os.path.join(tmp, "e.csv")
            run_qt(build, "fuse", rec, "-o", est)
            cells += [score(est, rec), score(est, rec, 60)] if rest == 0 else [score(est, rec)]
        six, acc = os.path.join(tmp, "six.csv"), os.path.join(tmp, "acc.txt")
        run_qt(build, "sim", "six-face", "--noise", prof, "--rate", "100", "-o", six)
        run_qt(build, "calibrate-acc", six, "-o", acc)
        run_qt(build, "fuse", rec, "--settings", acc, "-o", est)
        cells.append(score(est, rec))
        print("  %-9s %-16s %-17s %-22s %-22s" % (prof, *cells))
    print("  (inclination / 9D total, worst inclination in brackets; the same sensor, seed 1, in every column)")


def test_data(build):
    """The recordings of tests/data, unpacked into the build tree (as the data_unpack test does)."""
    here = os.path.dirname(os.path.abspath(__file__))
    out = os.path.join(build, "tests", "data")
    subprocess.run(["/usr/bin/python3", os.path.join(here, "..", "data", "unpack.py"), out], check=True,
                   capture_output=True)
    return out


def shoulder_folds(build):
    """Leave-one-subject-out on tests/data/shoulder: (training files, the subject's files,
    subject) per subject, and all files."""
    import glob
    data = os.path.join(test_data(build), "shoulder")
    files = sorted(glob.glob(os.path.join(data, "cmu*.csv")))
    subjects = sorted({os.path.basename(f).split("_")[0] for f in files})
    return [([f for f in files if not os.path.basename(f).startswith(s + "_")],
             [f for f in files if os.path.basename(f).startswith(s + "_")], s) for s in subjects], files


def limits(build, bench):
    """Joint-limit models: leave-one-subject-out on the shared shoulder data (or the
    simulator when it is absent), and instructions per check."""
    print("\n== Joint limits (quaternion volumes) ==")
    tmp = tempfile.mkdtemp(prefix="qtrack-bench-")
    cols = []
    folds, files = shoulder_folds(build)
    if files:
        print("leave one subject out, tests/data/shoulder (TPR on the unseen person / share of rotation space):")
        all_files = files
    else:
        print("(tests/data absent: simulated shoulders; learn seeds 1-3, check 4-5)")
        sims = []
        for seed in range(1, 6):
            p = os.path.join(tmp, "sh%d.csv" % seed)
            run_qt(build, "sim", "shoulder", "--seed", str(seed), "--duration", "240", "--rate", "20", "-o", p)
            sims.append(p)
        folds = [(sims[:3], sims[3:], "sim")]
        all_files = sims
        cols = ["--columns", "rw,rx,ry,rz"]
    print("  %-9s %s %8s %8s %9s %9s %13s" % ("kind", " ".join("%15s" % f[2] for f in folds), "bytes", "min TPR",
                                              "ins/float", "ins/fixed", "+margin f/x"))
    margins = []
    for label, kind, opt in [("field", "field", []), ("field k=1", "field", ["--twist-slope", "1"]), ("grid", "grid", []),
                             ("cone", "cone", []), ("implicit", "implicit", [])]:
        cells, tprs = [], []
        size = 0
        for train, test, name in folds:
            m = os.path.join(tmp, "%s_%s.qvol" % (label.replace(" ", "_"), name))
            run_qt(build, "learn", *train, "--kind", kind, "-o", m, *cols, *opt)
            out = run_qt(build, "eval-limits", m, *test, "--random", "100000", *cols)
            tpr = float(re.search(r"true-positive rate ([0-9.]+)", out).group(1))
            acc = float(re.search(r"accepted fraction ([0-9.]+)", out).group(1))
            size = int(re.search(r"(\d+) bytes", out).group(1))
            cells.append("%.4f / %.3f" % (tpr, acc))
            tprs.append(tpr)
            if kind == "field" or name == folds[0][2]:  # every fold's field, the first fold's other kinds
                margins.append((label, name, subprocess.run([os.path.join(bench, "bench_margin"), m,
                                                            "400" if kind == "implicit" else "1000"],
                                                           capture_output=True, text=True, check=True).stdout))
        m = os.path.join(tmp, "%s_all.qvol" % label.replace(" ", "_"))
        run_qt(build, "learn", *all_files, "--kind", kind, "-o", m, *cols, *opt)
        cost = []
        for prec in ["float-decision", "fixed-decision", "float", "fixed"]:
            exe = os.path.join(bench, "bench_qvol")
            c1 = callgrind_ir(exe, [m, prec, "2000"])
            c2 = callgrind_ir(exe, [m, prec, "4000"])
            cost.append("%.0f" % ((c2 - c1) / 2000))
        print("  %-9s %s %8d %8.4f %9s %9s %13s" % (label, " ".join("%15s" % c for c in cells), size, min(tprs),
                                                  cost[0], cost[1], "%s / %s" % (cost[2], cost[3])))
    print("  (instructions per check on random rotations, x86-64 -O2, callgrind: the decision alone, float and fixed,"
          " then with the margin; goal: TPR >= 0.99 at <= 0.30, <= 4096 bytes, <= 2000 instructions a decision)")
    print("  (field k=1: learn --twist-slope 1, the twist bounds held to 1 deg of twist a deg of the arm's direction)")
    print("\nThe margin on the learned models against the geodesic search (tests/unit/qvol_search.h), random\n"
          "rotations, every one searched, by band of the searched distance (goal: |error| <= 2 deg within 30 deg);\n"
          "every fold's field (as learned, and with --twist-slope 1), the other kinds on the first fold:")
    for kind, name, out in margins:
        print("  %s, %s held out: %s" % (kind, name, out.rstrip().replace("\n", "\n  ")))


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

    fusion(a.build, bench)
    calibration(a.build)
    limits(a.build, bench)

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


    boards(a.build)
    sample_log(a.build)
    view(a.build)
    relative(a.build)


def relative(build):
    """Two IMUs on one board (tests/bench/bench_relative.py): the shoulder pose on every real take,
    both arms, two profiles, 6D; ten simulated minutes of a moving trunk, the relative heading
    with and without the joint constraint."""
    sys.stdout.flush()
    subprocess.run(["/usr/bin/python3", os.path.join(os.path.dirname(os.path.abspath(__file__)), "bench_relative.py"),
                    os.path.join(build, "host", "qtrack"), os.path.join(build, "tests", "data", "segments")], check=True)


def view(build):
    """qtrack view in headless chromium (tests/bench/bench_view.py): latency from the report
    leaving the simulated board to the page's frame, the frame rate at 1 kHz, the log's losses."""
    print("\n== qtrack view: sample -> page latency and frame rate (headless chromium, real time) ==")
    sys.stdout.flush()
    subprocess.run(["/usr/bin/python3", os.path.join(os.path.dirname(os.path.abspath(__file__)), "bench_view.py"),
                    os.path.join(build, "host", "qtrack"), os.path.join(build, "boards", "sim", "qtrack-sim-board"), "15"],
                   check=True)


def sample_log(build):
    """The device's sample log (docs/log.md): its packing, and qtrack download's throughput over
    the simulated board's link and over HID in the real-kernel guest."""
    print("\n== Sample log (docs/log.md) ==")
    per = 17  # samples a 256-byte block (include/qtrack/log.h)
    print("  packing: %d samples a 256-byte block, %.2f bytes a sample, %.3f hours a MiB at 100 Hz (%.2f h in a 16 MiB "
          "W25Q128)" % (per, 256 / per, (1 << 20) / 256 * per / 100 / 3600, (16 << 20) / 256 * per / 100 / 3600))
    print("  (the log's cost per sample on the M0 image: the table of the QEMU boards above)")
    qt = os.path.join(build, "host", "qtrack")
    tmp = tempfile.mkdtemp(prefix="qtrack-bench-log-")
    env = dict(os.environ, XDG_RUNTIME_DIR=tmp)
    img = os.path.join(tmp, "flash.bin")
    subprocess.run([qt, "sim-device", "start", "random", "--name", "b", "--speed", "50", "--log-image", img], env=env,
                   check=True, capture_output=True)
    try:
        subprocess.run([qt, "record", "-d", "sim:b", "-o", os.path.join(tmp, "p.csv"), "--duration", "600"], env=env,
                       check=True, capture_output=True, timeout=300)
        rates = []
        for k in range(5):
            p = subprocess.run([qt, "download", "-d", "sim:b", "-o", os.path.join(tmp, "d.csv")], env=env,
                               capture_output=True, text=True, timeout=300)
            m = re.search(r"(\d+) samples of .*\(([\d.]+) samples/s", p.stderr)
            if m:
                rates.append(float(m.group(2)))
                n = int(m.group(1))
        if rates:
            print("  download over the simulated board's link (pty, COBS frames): %d samples, %.0f samples/s median, "
                  "%.0f slowest of %d" % (n, sorted(rates)[len(rates) // 2], min(rates), len(rates)))
    finally:
        subprocess.run([qt, "sim-device", "stop", "b"], env=env, capture_output=True)
    kt = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "kernel", "test_kernel.py")
    sbc, emu = os.path.join(build, "boards", "sbc", "qtrack-sbc"), os.path.join(build, "tests", "kernel", "cp2112_emu")
    hg = os.path.join(build, "tests", "kernel", "hidraw_get")
    if not all(os.path.exists(x) for x in (sbc, emu, hg)):
        print("  download over HID: the kernel layer is not built (make test builds it)")
        return
    p = subprocess.run(["/usr/bin/python3", kt, "download", "6.12", "--build", os.path.dirname(os.path.abspath(build)),
                        "--qtrack", qt, "--sbc", sbc, "--emu", emu, "--hidraw-get", hg, "--gadget",
                        os.path.join(os.path.dirname(kt), "..", "..", "tools", "sbc-gadget.sh")],
                       capture_output=True, text=True, timeout=900)
    line = [ln for ln in p.stdout.splitlines() if ln.startswith("download over HID")]
    print("  " + (line[0] if line else "download over HID: the guest failed: " + (p.stdout + p.stderr)[-300:]))


BOARD_IMAGES = [  # (preset, machine, image, what)
    ("qemu-mps2-an386", "mps2-an386", "qtrack-bench-mps2-an386", "Cortex-M4F float"),
    ("qemu-microbit", "microbit", "qtrack-bench-microbit", "Cortex-M0 fixed point"),
    ("qemu-microbit", "microbit", "qtrack-bench-microbit-soft", "Cortex-M0 soft-float"),
]
# flash, RAM for the program (the Black Pill's sectors 3-5: 512 KiB less the boot sector, the 32 KiB
# of the model store and the 256 KiB of its internal sample log)
BUDGET = {"qemu-microbit": (256 * 1024, 16 * 1024), "qemu-mps2-an386": (4 << 20, 4 << 20),
          "blackpill-f411": (208 * 1024, 128 * 1024)}


def board_dir(preset):
    """Where a board preset puts its images: the QEMU family is boards/qemu/<machine>."""
    sub = os.path.join("qemu", preset[len("qemu-"):]) if preset.startswith("qemu-") else preset
    return os.path.join("build", preset, "boards", sub)


def section_sizes(elf):
    """text (code and constants in flash), data (initialized RAM, code run from RAM included),
    bss (zeroed and uninitialized RAM), from the section table (arm-none-eabi-size -A)."""
    o = subprocess.run(["arm-none-eabi-size", "-A", elf], capture_output=True, text=True, check=True).stdout
    t = d = b = 0
    for line in o.splitlines():
        f = line.split()
        if len(f) != 3 or not f[0].startswith(".") or not f[1].isdigit():
            continue
        name, size, addr = f[0], int(f[1]), int(f[2])
        if name in (".data",):
            d += size
        elif name in (".bss", ".noinit", ".heap", ".stack"):
            b += size
        elif addr < 0x20000000 and not name.startswith((".ARM.attributes", ".comment", ".debug")):
            t += size
    return t, d, b


def held_out_poses(build, tmp):
    """The shoulder folds for the on-target check: per subject, the others' files and the
    subject's poses as Q1.30 int32 (w, x, y, z) in a .bin file (bench.c's POSES.bin)."""
    import csv
    import struct
    out_folds = []
    for train, test, s in shoulder_folds(build)[0]:
        poses = os.path.join(tmp, s + ".bin")
        with open(poses, "wb") as out:
            for f in test:
                for r in csv.DictReader(open(f)):
                    out.write(struct.pack("<4i", *(int(round(float(r[k]) * 2 ** 30)) for k in ("qw", "qx", "qy", "qz"))))
        out_folds.append((s, train, poses))
    return out_folds


def boards(build):
    """The firmware's own cost on the QEMU images (SysTick under -icount shift=0, calibrated
    in instructions per tick) and the size of every image."""
    import shutil
    print("\n== Firmware on the QEMU boards: instructions per call (SysTick, -icount shift=0) ==")
    qemu = shutil.which("qemu-system-arm")
    tmp = tempfile.mkdtemp(prefix="qtrack-bench-")
    imu, sim, model = (os.path.join(tmp, n) for n in ("imu.bin", "sh.csv", "m.qvol"))
    subprocess.run([os.path.join(build, "boards", "sim", "qtrack-sim-board"), "shoulder", "--duration", "5",
                    "--imu-out", imu], stdin=subprocess.DEVNULL, capture_output=True, check=True)
    run_qt(build, "sim", "shoulder", "--seed", "1", "--duration", "25", "--rate", "50", "-o", sim)
    run_qt(build, "learn", sim, "-o", model)  # the default kind (a field)
    runs = [(None, model, None)]
    folds = held_out_poses(build, tmp)
    for subject, train, poses in folds:  # the default kind on a person it has not seen
        m = os.path.join(tmp, subject + ".qvol")
        run_qt(build, "learn", *train, "-o", m)
        runs.append((subject, m, poses))
    for subject, train, poses in folds:  # and the cone (a joystick's kind)
        m = os.path.join(tmp, subject + "_cone.qvol")
        run_qt(build, "learn", *train, "--kind", "cone", "-o", m)
        runs.append((subject + " (cone)", m, poses))
    table = {}
    for preset, machine, name, what in BOARD_IMAGES:
        elf = os.path.join(board_dir(preset), name + ".elf")
        if not qemu or not os.path.exists(elf):
            print("  %s: not built (make boards)" % name)
            continue
        for subject, m, poses in runs:
            args = "enable=on,target=native,arg=bench,arg=%s,arg=%s" % (imu, m) + (",arg=" + poses if poses else "")
            p = subprocess.run([qemu, "-M", machine, "-icount", "shift=0", "-display", "none", "-monitor", "none",
                                "-serial", "null", "-semihosting-config", args, "-kernel", elf],
                               capture_output=True, text=True, timeout=300)
            out = p.stdout + p.stderr
            if subject is None:
                for line in out.splitlines():
                    mm = re.match(r"(.+): (\d+) instructions per call", line)
                    if mm and "poses file" not in mm.group(1):
                        table.setdefault(mm.group(1), {})[what] = mm.group(2)
            else:
                mean = re.search(r"poses file: (\d+) instructions per call", out)
                top = re.search(r"largest: (\d+) instructions or fewer \((\d+) poses\)", out)
                if mean and top:
                    row = "limit check, %s held out" % subject
                    table.setdefault(row, {})[what] = "%s, max %s" % (mean.group(1), top.group(1))
    cols = [b[3] for b in BOARD_IMAGES]
    print("  %-42s %s" % ("", " ".join("%22s" % c for c in cols)))
    for stage, row in table.items():
        print("  %-42s %s" % (stage, " ".join("%22s" % row.get(c, "-") for c in cols)))
    print("  (limit check, with its margin: the bench's own model and poses; held out: the default kind (a field),\n"
          "   and a cone, learned from the other three subjects, every pose of the fourth, mean and the largest\n"
          "   single check to within a SysTick tick; goal <= 2000)")
    plain = [k for k in table if not k.startswith(("limit check, ", "Madgwick"))]  # Madgwick: float images only
    if all(c in table[k] for k in plain for c in cols[1:]):
        print("  fixed point on the M0 saves: " + ", ".join(
            "%s %.1fx" % (k.split(" (")[0], int(table[k][cols[2]]) / int(table[k][cols[1]])) for k in plain))
    print("\n== Board images (arm-none-eabi-size) ==")
    for preset in BUDGET:
        d = board_dir(preset)
        if not os.path.isdir(d):
            print("  %s: not built (make boards)" % preset)
            continue
        flash, ram = BUDGET[preset]
        for elf in sorted(f for f in os.listdir(d) if f.endswith(".elf")):
            t, dd, b = section_sizes(os.path.join(d, elf))
            print("  %-32s text %6d data %4d bss %6d  flash %5.1f%% of %d KiB, RAM %5.1f%% of %d KiB" % (
                elf, t, dd, b, 100.0 * (t + dd) / flash, flash // 1024, 100.0 * (dd + b) / ram, ram // 1024))


if __name__ == "__main__":
    main()
