#!/usr/bin/python3
"""Boot Debian's own kernel in qemu-system-x86_64 (TCG) with a small initramfs and run a test
script inside it: the layer under tests/kernel (docs/boards/sbc.md, "Tested kernels").

- fetch(): Debian's kernel packages, found through the linux-image-amd64 metapackage of
  bookworm (6.1) and bookworm-backports (6.12) with apt-get download and a private package
  list under build/kernel/apt (the machine's own sources are not touched), each .deb checked
  against the lists' SHA256 before use, cached in build/kernel/<series>/ and extracted with
  dpkg-deb; `guest.py fetch BUILD` does it alone (the kernel_fetch fixtures, make test's
  background prefetch), under a lock so that concurrent fetchers wait for each other.
- initramfs(): busybox-static, the named modules and everything they depend on (read from
  each module's .modinfo, decompressed when they are .ko.xz) in load order, the given
  programs with the libraries ldd names, data files and the test script; a newc cpio.
- run(): boots it (serial console to a file), returns the lines the guest marked "QTK " and
  whether it reached "QTK-END"; a guest that does not reach its end marker fails.
"""
import fcntl
import glob
import hashlib
import lzma
import os
import re
import shutil
import struct
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SUITES = {"6.1": "bookworm", "6.12": "bookworm-backports"}


def log(msg):
    print("guest: " + msg, flush=True)


def _apt_opts(base):
    return ["-o", "Dir::Etc::SourceList=" + os.path.join(base, "sources.list"), "-o", "Dir::Etc::SourceParts=/dev/null",
            "-o", "Dir::State::Lists=" + os.path.join(base, "lists"), "-o", "Dir::Cache=" + os.path.join(base, "cache"),
            "-o", "APT::Get::List-Cleanup=0", "-o", "Debug::NoLocking=1"]


def _lists(top, refresh=False):
    """apt options for the private package lists of bookworm and bookworm-backports under
    TOP/apt, made (or REFRESHed) first."""
    apt = os.path.join(top, "apt")
    os.makedirs(os.path.join(apt, "lists", "partial"), exist_ok=True)
    os.makedirs(os.path.join(apt, "cache", "archives", "partial"), exist_ok=True)
    with open(os.path.join(apt, "sources.list"), "w") as f:
        f.write("deb http://deb.debian.org/debian bookworm main\n"
                "deb http://deb.debian.org/debian bookworm-backports main\n")
    o = _apt_opts(apt)
    if refresh or not glob.glob(os.path.join(apt, "lists", "*Packages*")):
        log("apt-get update (bookworm, bookworm-backports) into " + apt)
        subprocess.run(["apt-get", *o, "update", "-qq"], check=True)
    return o


class _Lock:
    """An exclusive lock on TOP/fetch.lock: the background prefetch (make test), the
    kernel_fetch fixtures and a test run by hand may fetch at once; the second one waits and
    then finds the first one's result."""

    def __init__(self, top):
        os.makedirs(top, exist_ok=True)
        self.path = os.path.join(top, "fetch.lock")

    def __enter__(self):
        self.f = open(self.path, "w")
        try:
            fcntl.flock(self.f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            log("waiting for another fetch into " + os.path.dirname(self.path))
            fcntl.flock(self.f, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc):
        self.f.close()


def _sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _download(pkg, o, dl):
    """PKG's .deb in DL, checked against the Size and SHA256 the package lists give (a
    download cut by a timeout once left a truncated .deb under its final name, and every later
    test failed on it). apt-get writes into DL/partial; only a checked file is moved into DL.
    A file already in DL that does not match is removed and fetched again."""
    show = subprocess.run(["apt-cache", *o, "show", pkg], check=True, capture_output=True, text=True).stdout
    para = show.split("\n\n")[0]
    name = os.path.basename(re.search(r"^Filename: (\S+)", para, re.M).group(1))
    size = int(re.search(r"^Size: (\d+)", para, re.M).group(1))
    sha = re.search(r"^SHA256: ([0-9a-f]{64})", para, re.M).group(1)
    deb = os.path.join(dl, name)
    if os.path.exists(deb):
        if os.path.getsize(deb) == size and _sha256(deb) == sha:
            return deb
        log("%s does not match its package list (size or SHA256): fetched again" % name)
        os.remove(deb)
    part = os.path.join(dl, "partial")
    shutil.rmtree(part, ignore_errors=True)
    os.makedirs(part)
    for attempt in range(3):
        log("apt-get download %s (%.1f MB)%s" % (pkg, size / 1e6, " again" if attempt else ""))
        t0 = time.time()
        r = subprocess.run(["apt-get", *o, "-o", "Acquire::Retries=3", "-o", "Acquire::http::Timeout=60",
                            "download", pkg], cwd=part)
        got = (glob.glob(os.path.join(part, "*.deb")) or [""])[0]  # apt names it with the epoch (1%3a...)
        if r.returncode == 0 and got and os.path.getsize(got) == size and _sha256(got) == sha:
            log("%s: %.1f MB in %.0f s, SHA256 checked" % (name, size / 1e6, time.time() - t0))
            os.rename(got, deb)
            shutil.rmtree(part, ignore_errors=True)
            return deb
        log("%s: download failed or does not match its package list" % name)
        for f in glob.glob(os.path.join(part, "*")):
            os.remove(f)
    raise SystemExit("guest: could not fetch %s from deb.debian.org" % pkg)


def fetch(series, build):
    """The kernel of SERIES ("6.1" or "6.12"): (vmlinuz, modules dir, version), cached in build/kernel."""
    top = os.path.join(os.path.abspath(build), "kernel")
    kdir = os.path.join(top, series)
    stamp = os.path.join(kdir, "version")
    with _Lock(top):
        if os.path.exists(stamp):
            ver = open(stamp).read().strip()
            return os.path.join(kdir, "boot", "vmlinuz-" + ver), os.path.join(kdir, "lib", "modules", ver), ver
        for attempt in (0, 1):  # stale package lists name a version the archive no longer has: refresh once
            o = _lists(top, refresh=attempt == 1)
            try:
                return _fetch_from_lists(series, top, kdir, o)
            except subprocess.CalledProcessError:
                if attempt:
                    raise


def _fetch_from_lists(series, top, kdir, o):
    pol = subprocess.run(["apt-cache", *o, "show", "linux-image-amd64"], check=True, capture_output=True,
                         text=True).stdout
    pkg = None
    for para in pol.split("\n\n"):
        v = re.search(r"^Version: (\S+)", para, re.M)
        d = re.search(r"^Depends: (linux-image-\S+)", para, re.M)
        if v and d and (("bpo" in v.group(1)) == (series == "6.12")) and d.group(1).startswith("linux-image-" + series):
            pkg = d.group(1)
    if not pkg:
        raise SystemExit("guest: no linux-image package of the %s series in %s" % (series, SUITES[series]))
    dl = os.path.join(top, "debs")
    os.makedirs(dl, exist_ok=True)
    deb = _download(pkg, o, dl)
    tmp = kdir + ".tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    subprocess.run(["dpkg-deb", "-x", deb, tmp], check=True)
    ver = os.listdir(os.path.join(tmp, "lib", "modules"))[0]
    with open(os.path.join(tmp, "version"), "w") as f:
        f.write(ver + "\n")
    shutil.rmtree(kdir, ignore_errors=True)
    os.rename(tmp, kdir)
    return os.path.join(kdir, "boot", "vmlinuz-" + ver), os.path.join(kdir, "lib", "modules", ver), ver


def busybox(build):
    """busybox-static's binary, from the package downloaded into build/kernel (the machine's own
    busybox, if any, may be the dynamic one)."""
    top = os.path.join(os.path.abspath(build), "kernel")
    out = os.path.join(top, "busybox")
    with _Lock(top):
        if os.path.exists(out):
            return out
        dl = os.path.join(top, "debs")
        os.makedirs(dl, exist_ok=True)
        deb = _download("busybox-static", _lists(top), dl)
        tmp = os.path.join(top, "bb.tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        subprocess.run(["dpkg-deb", "-x", deb, tmp], check=True)
        shutil.copy(os.path.join(tmp, "bin", "busybox"), out + ".tmp")
        os.rename(out + ".tmp", out)
        shutil.rmtree(tmp)
        return out


def _read_module(path):
    data = open(path, "rb").read()
    return lzma.decompress(data) if path.endswith(".xz") else data


def _modinfo(elf):
    """key=value pairs of an ELF64 module's .modinfo section."""
    shoff, = struct.unpack_from("<Q", elf, 0x28)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", elf, 0x3A)
    secs = [struct.unpack_from("<IIQQQQIIQQ", elf, shoff + i * shentsize) for i in range(shnum)]
    stro = secs[shstrndx][4]
    for s in secs:
        name = elf[stro + s[0]:elf.index(b"\0", stro + s[0])]
        if name == b".modinfo":
            raw = elf[s[4]:s[4] + s[5]]
            out = {}
            for kv in raw.split(b"\0"):
                if b"=" in kv:
                    k, v = kv.split(b"=", 1)
                    out.setdefault(k.decode(), []).append(v.decode(errors="replace"))
            return out
    return {}


def modules(moddir, names):
    """[(name, bytes)] for NAMES and their dependencies, each after what it depends on."""
    index = {}
    for p in glob.glob(os.path.join(moddir, "kernel", "**", "*.ko*"), recursive=True):
        n = os.path.basename(p).split(".ko")[0].replace("-", "_")
        index[n] = p
    builtin = set()
    bf = os.path.join(moddir, "modules.builtin")
    if os.path.exists(bf):
        builtin = {os.path.basename(ln.strip()).split(".ko")[0].replace("-", "_") for ln in open(bf)}
    order, seen = [], set()

    def visit(n):
        n = n.replace("-", "_")
        if n in seen:
            return
        seen.add(n)
        if n not in index and n in builtin:
            return
        if n not in index:
            raise SystemExit("guest: module %s not in %s (built in?)" % (n, moddir))
        elf = _read_module(index[n])
        info = _modinfo(elf)
        for d in ",".join(info.get("depends", [""])).split(","):
            if d:
                visit(d)
        order.append((n, elf))

    for n in names:
        visit(n)
    return order


def _libs(prog):
    out = subprocess.run(["ldd", prog], capture_output=True, text=True).stdout
    libs = []
    for line in out.splitlines():
        m = re.search(r"(/\S+) \(0x", line)
        if m:
            libs.append(m.group(1))
    return libs


def _cpio(entries):
    """newc archive of [(path, mode, data)] (directories have data None)."""
    out = bytearray()
    ino = 1
    for path, mode, data in entries + [("TRAILER!!!", 0, b"")]:
        data = data or b""
        name = path.encode() + b"\0"
        hdr = "070701%08X%08X%08X%08X%08X%08X%08X%08X%08X%08X%08X%08X%08X" % (
            ino, mode, 0, 0, 1, 0, len(data), 0, 0, 0, 0, len(name), 0)
        out += hdr.encode() + name
        out += b"\0" * ((4 - len(out) % 4) % 4)
        out += data
        out += b"\0" * ((4 - len(out) % 4) % 4)
        ino += 1
    return bytes(out)


def initramfs(out, build, moddir, mods, progs, files, script):
    """Writes the archive: busybox, MODS (load list /modules.order), PROGS (name -> host path,
    into /bin with their libraries), FILES (guest path -> host path or bytes), /test.sh = SCRIPT."""
    ent, dirs = [], set()

    def mkdir(d):
        parts = d.strip("/").split("/")
        for i in range(1, len(parts) + 1):
            p = "/".join(parts[:i])
            if p and p not in dirs:
                dirs.add(p)
                ent.append((p, 0o040755, None))

    def add(path, data, mode=0o100644):
        path = path.lstrip("/")
        mkdir(os.path.dirname(path))
        ent.append((path, mode, data))

    for d in ("bin", "dev", "proc", "sys", "tmp", "etc", "var/lib/qtrack", "lib/modules", "run"):
        mkdir(d)
    add("bin/busybox", open(busybox(build), "rb").read(), 0o100755)
    order = modules(moddir, mods)
    for n, elf in order:
        add("lib/modules/%s.ko" % n, elf)
    add("modules.order", "".join(n + "\n" for n, _ in order).encode())
    libs = set()
    for name, p in progs.items():
        add("bin/" + name, open(p, "rb").read(), 0o100755)
        libs.update(_libs(p))
    for lib in sorted(libs):
        real = os.path.realpath(lib)
        add(lib, open(real, "rb").read(), 0o100755)
    for gp, src in files.items():
        add(gp, src if isinstance(src, bytes) else open(src, "rb").read(), 0o100755 if gp.endswith(".sh") else 0o100644)
    add("etc/passwd", b"root:x:0:0:root:/:/bin/sh\n")
    add("etc/group", b"root:x:0:\n")
    add("test.sh", script.encode(), 0o100755)
    add("init", INIT.encode(), 0o100755)
    with open(out, "wb") as f:
        f.write(_cpio(ent))
    return [n for n, _ in order]


# The guest's /init: mounts, loads the modules in order (no udev: all of them before the test
# binds anything), runs /test.sh, marks its end and powers off.
INIT = r"""#!/bin/busybox sh
/bin/busybox --install -s /bin
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
mount -t tmpfs tmp /tmp
mkdir -p /dev/pts && mount -t devpts devpts /dev/pts
for m in $(cat /modules.order); do
  insmod /lib/modules/$m.ko 2>/tmp/insmod.err || { echo "QTK insmod-failed $m $(cat /tmp/insmod.err)"; }
done
grep -q " /sys/kernel/config " /proc/mounts || mount -t configfs none /sys/kernel/config
echo "QTK kernel $(uname -r)"
echo "QTK boot-s $(cut -d' ' -f1 /proc/uptime)"
sh /test.sh > /dev/console 2>&1
echo "QTK-END rc=$?"
poweroff -f
"""


def run(vmlinuz, initrd, timeout, memory=1024, smp=2, console=None, outdisk=None):
    """Boots the guest; returns (marked lines, reached end, rc of the script, wall seconds).
    OUTDISK: a file the guest sees as /dev/vda (virtio_blk): the test writes a tar of its
    results there (`tar -cf /dev/vda -C /out .`), read back with files_from().
    A kernel that panics before the test script has printed anything (once in a CI run: an
    int3 oops in sched_clock_cpu 1.4 s into the boot, TCG patching the kernel's text on two
    vCPUs) is booted once more, and says so; a panic after the script began is the test's."""
    for attempt in range(2):
        r = _run_once(vmlinuz, initrd, timeout, memory, smp, console, outdisk)
        if r[0] or r[1] or attempt:
            return r
        text = open(console or initrd + ".console", "rb").read().decode(errors="replace")
        if "Kernel panic" not in text:
            return r
        log("the kernel panicked while booting, before the test began: booting it once more (%s)" %
            next((ln.strip() for ln in text.splitlines() if "Oops" in ln or "Kernel panic" in ln), ""))
    return r


def _run_once(vmlinuz, initrd, timeout, memory, smp, console, outdisk):
    console = console or initrd + ".console"
    cmd = ["qemu-system-x86_64", "-accel", "tcg", "-m", str(memory), "-smp", str(smp), "-nographic", "-no-reboot",
           "-kernel", vmlinuz, "-initrd", initrd, "-serial", "file:" + console, "-monitor", "none",
           "-append", "console=ttyS0 panic=-1 quiet loglevel=4 rdinit=/init", "-nic", "none"]
    if outdisk:
        with open(outdisk, "wb") as f:
            f.truncate(256 << 20)
        cmd += ["-drive", "file=%s,format=raw,if=virtio" % outdisk]
    t0 = time.time()
    try:
        subprocess.run(cmd, timeout=timeout, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        log("the guest did not finish in %d s" % timeout)
    wall = time.time() - t0
    text = open(console, "rb").read().decode(errors="replace") if os.path.exists(console) else ""
    marked = [ln.split("QTK ", 1)[1].strip() for ln in text.splitlines() if "QTK " in ln and "QTK-END" not in ln]
    end = re.search(r"QTK-END rc=(\d+)", text)
    return marked, bool(end), int(end.group(1)) if end else None, wall


def files_from(outdisk, into):
    """Extracts the tar the guest wrote to its /dev/vda; returns the names."""
    import tarfile
    with tarfile.open(outdisk, "r:") as t:
        t.extractall(into)
        return t.getnames()


def values(marked, key):
    """The fields after KEY in the marked lines that start with it."""
    return [ln.split()[1:] for ln in marked if ln.split() and ln.split()[0] == key]


if __name__ == "__main__":
    # guest.py fetch BUILD [SERIES...]: the kernels (default both) and busybox into BUILD/kernel,
    #   as the kernel_fetch fixtures and make test's background prefetch do;
    # guest.py SERIES BUILD: a smoke boot that prints the marked lines.
    if sys.argv[1:2] == ["fetch"]:
        build = sys.argv[2]
        for series in sys.argv[3:] or ["6.12", "6.1"]:
            vml, moddir, ver = fetch(series, build)
            log("kernel %s ready: %s" % (series, ver))
        busybox(build)
        log("busybox-static ready")
        sys.exit(0)
    series, build = sys.argv[1], sys.argv[2]
    vml, moddir, ver = fetch(series, build)
    rd = os.path.join(build, "kernel", "smoke-%s.cpio" % series)
    initramfs(rd, build, moddir, ["dummy_hcd", "libcomposite", "usb_f_hid", "usbhid"], {}, {}, "ls /sys/class/udc\n")
    print(run(vml, rd, 120))
